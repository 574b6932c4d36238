"""Studies and LMI sweeps on a Dask LocalCluster give the numbers of a serial run, exactly."""

from __future__ import annotations

import numpy as np
import pytest

import cac_design as cd
from cac_design.errors import InputError
from cac_design.spec.scenario import OperatorSpec
from cac_design.study import DaskExecutor, ParameterVariation, SerialExecutor, parse_grid, run_batch
from cac_design.study.search import SearchSettings
from cac_design.study.stabmap import stability_map
from cac_design.study.worstcase import worst_case_delays

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster of two worker processes for the module (each test's work is small)."""
    with DaskExecutor(workers=2) as ex:
        yield ex


@pytest.fixture(scope="module")
def scenario():
    return cd.scenario("A", horizon=8.0, operator=OperatorSpec(onset=1.0, duration=2.0))


def test_a_batch_is_the_same_on_a_cluster(cluster, scenario):
    from cac_design.reporting.batch_report import batch_csv

    kw = dict(runs=5, seed=21, parameters=ParameterVariation(), gains=(parse_grid("lam=0.5,1"),))
    serial = run_batch(scenario, executor=SerialExecutor(), **kw)
    dask = run_batch(scenario, executor=cluster, **kw)
    assert dask.meta["executor"] == "dask" and dask.meta["workers"] == 2 and dask.meta["chunks"] > 1
    assert batch_csv(dask) == batch_csv(serial)  # byte for byte
    assert set(serial.column("status")) == {"ok"}


def test_progress_counts_every_run(cluster, scenario):
    done = []
    run_batch(scenario, runs=7, seed=1, executor=cluster, progress=done.append)
    assert sum(done) == 7


def test_a_worst_case_search_is_the_same_on_a_cluster(cluster, scenario):
    st = SearchSettings(restarts=4, local=3, local_starts=2, seed=5)
    a = worst_case_delays(scenario, settings=st)
    b = worst_case_delays(scenario, settings=st, executor=cluster)
    assert [e["score"] for e in a.evaluations] == [e["score"] for e in b.evaluations]
    assert a.best["z"] == b.best["z"] and a.replay == b.replay


def test_a_map_is_the_same_on_a_cluster(cluster, scenario):
    st = SearchSettings(restarts=2, local=2, local_starts=1, harmonics=1, seed=3)
    axes = [("h", (0.4, 1.5)), ("d", (0.2, 0.9))]
    a = stability_map(scenario, axes, settings=st)
    b = stability_map(scenario, axes, settings=st, executor=cluster)
    keys = ("lmi_margin", "own_behaviour", "behaviour", "witness", "best_score", "evaluations")
    assert [[p[k] for k in keys] for p in a.points] == [[p[k] for k in keys] for p in b.points]


def test_lmi_sweeps_on_a_scheduler_match_the_serial_sweep(cluster):
    from cac_design.analysis import LmiInputs
    from cac_design.analysis.sweep import parse_axis, run_sweep

    base = LmiInputs(
        h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, rho_m=0.8941923316101117, rho_s=1.6694596963407133
    )
    axes = [parse_axis("h=0.1:2:40"), parse_axis("d=0,0.9")]
    serial = run_sweep(base, axes, method="both", jobs=1)
    remote = run_sweep(base, axes, method="both", jobs=2, scheduler=cluster._cluster.scheduler_address)
    assert remote.meta["scheduler"] == cluster._cluster.scheduler_address
    for k, v in serial.columns.items():
        w = remote.columns[k]
        assert np.array_equal(v, w, equal_nan=v.dtype.kind == "f"), k
    assert serial.counts() == remote.counts() and "check_failed" not in serial.counts()


def test_a_scheduler_address_reuses_a_running_cluster(cluster, scenario):
    addr = cluster._cluster.scheduler_address
    with DaskExecutor(scheduler=addr) as ex:
        assert ex.workers == 2 and ex.describe()["scheduler"] == addr
        assert ex.map(pow, [(2, 5), (3, 3)]) == [32, 27]
    # leaving the block closed the client only: the cluster still computes
    assert cluster.map(pow, [(2, 2)]) == [4]


def test_workers_of_another_build_are_refused(cluster, monkeypatch):
    from cac_design import executors

    monkeypatch.setattr(executors, "package_fingerprint", lambda: "0.0.0:" + "0" * 64)
    with pytest.raises(InputError) as e, DaskExecutor(scheduler=cluster._cluster.scheduler_address):
        pass
    assert e.value.field == "scheduler" and "same version" in e.value.reason


def test_bad_executor_input_names_its_field():
    with pytest.raises(InputError) as e:
        DaskExecutor(workers=0)
    assert e.value.field == "workers"
    with pytest.raises(InputError) as e:
        DaskExecutor(scheduler="localhost")
    assert e.value.field == "scheduler"
    with pytest.raises(InputError) as e, DaskExecutor(scheduler="tcp://127.0.0.1:9", timeout=1.0):
        pass
    assert e.value.field == "scheduler" and "cannot connect" in e.value.reason

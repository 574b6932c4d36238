"""Monte-Carlo batches: admissible draws, physically consistent model error, reproducible runs, replay, outcomes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import cac_design as cd
from cac_design.errors import InputError
from cac_design.study import BatchSpec, DelayVariation, ForceVariation, ParameterVariation, parse_grid, run_batch
from cac_design.study.measures import run_measures
from cac_design.study.plan import make_plan
from cac_design.study.spec import spec_from_dict

H = 8.0


@pytest.fixture(scope="module")
def scenario():
    """Scenario A shortened: the pulse on [1, 3] s, 8 s in all (a quiet window remains after the force's echo)."""
    from cac_design.spec.scenario import OperatorSpec

    return cd.scenario("A", horizon=H, operator=OperatorSpec(onset=1.0, duration=2.0))


@pytest.fixture(scope="module")
def batch(scenario):
    return run_batch(
        scenario,
        runs=5,
        seed=11,
        parameters=ParameterVariation(spread=0.2),
        force=ForceVariation(amplitude=(60.0, 140.0), onset=(1.0, 2.0)),
        gains=(parse_grid("k=60,100"),),
    )


def test_every_run_is_drawn_inside_its_box_and_ranges(batch):
    assert len(batch.rows) == 10 and [r["run"] for r in batch.rows] == list(range(10))
    assert set(batch.column("status")) == {"ok"}
    for tag, (h, d) in (("m", (0.6, 0.9)), ("s", (1.2, 0.95))):
        assert np.all(batch.column(f"h_{tag}_run") <= h + 1e-12)
        assert np.all(batch.column(f"d_{tag}_run") <= d + 1e-12)
        assert np.all(batch.column(f"T_min_{tag}_run") >= 0.0)
    for c in batch.columns:
        if c.startswith("factor_"):
            f = batch.column(c)
            assert np.all((f >= 0.8) & (f <= 1.2)) and np.ptp(f) > 0.0
    amp = batch.column("force_amplitude")
    assert np.all((amp >= 60.0) & (amp <= 140.0))
    assert set(batch.column("k")) == {60.0, 100.0}


def test_model_error_perturbs_masses_and_keeps_theta_physical(batch):
    # the paper robots are point masses: θ = [l1²(m1+m2) + l2² m2, l1 l2 m2, l2² m2, l2 m2, l1 (m1+m2)],
    # lengths fixed (they are compiled into the kinematics), masses × factor
    for side, (l1, l2, m1, m2) in (("m", (0.5, 0.3, 1.5, 0.75)), ("s", (0.5, 0.3, 2.5, 1.5))):
        assert {c for c in batch.columns if c.startswith(f"factor_{side}_")} == {
            f"factor_{side}_m1",
            f"factor_{side}_m2",
        }
        a, b = m1 * batch.column(f"factor_{side}_m1"), m2 * batch.column(f"factor_{side}_m2")
        want = np.stack([l1**2 * (a + b) + l2**2 * b, l1 * l2 * b, l2**2 * b, l2 * b, l1 * (a + b)], axis=1)
        got = np.stack([batch.column(f"theta_{side}_{j}") for j in range(1, 6)], axis=1)
        np.testing.assert_allclose(got, want, rtol=1e-12)


def test_common_random_numbers_across_the_gain_grid(batch):
    first, second = batch.rows[:5], batch.rows[5:]
    for a, b in zip(first, second):
        assert a["sample"] == b["sample"] and a["k"] != b["k"]
        for key in ("h_m_run", "d_s_run", "factor_m_m1", "theta_s_3", "force_amplitude", "force_onset"):
            assert a[key] == b[key]
    assert any(a["Delta_p_1"] != b["Delta_p_1"] for a, b in zip(first, second))


def test_a_run_does_not_depend_on_the_batch_around_it(scenario):
    a = make_plan(BatchSpec(scenario=scenario, runs=3, seed=4, parameters=ParameterVariation()))
    b = make_plan(BatchSpec(scenario=scenario, runs=7, seed=4, parameters=ParameterVariation()))
    c = make_plan(BatchSpec(scenario=scenario, runs=3, seed=5, parameters=ParameterVariation()))
    for ra, rb in zip(a.recipes, b.recipes):
        assert ra.scenario == dataclasses.replace(rb.scenario, name=ra.scenario.name) and ra.info == rb.info
    assert all(ra.scenario != rc.scenario for ra, rc in zip(a.recipes, c.recipes))


def test_runs_replay_exactly_with_simulate(batch, tmp_path):
    row = batch.rows[7]
    paths = batch.export_run(7, tmp_path / "r7")
    assert [p.name for p in paths] == ["scenario.toml"]
    sim = cd.simulate(tmp_path / "r7" / "scenario.toml")
    s = sim.summary
    assert s["Delta_J"]["Delta_p"] == [row["Delta_p_1"], row["Delta_p_2"]]
    # the same quadrature; simulate() also halves every panel for an error estimate, the batch does not
    assert s["Delta_J"]["robust_position"] == pytest.approx([row["robust_1"], row["robust_2"]], rel=1e-8)
    assert s["convergence"]["t_master"] == row["t_conv_m"]
    assert s["integrator"]["steps"] == row["steps"]


def test_light_measures_equal_the_simulators(scenario):
    from cac_design.sim.measure import measure
    from cac_design.sim.run import build, integrate, resolve

    sc = dataclasses.replace(scenario, plant=cd.scenario("A").plant.__class__(theta_master=(0.7, 0.1, 0.06, 0.2, 1.2)))
    b = build(resolve(sc))
    sol = integrate(b)
    row = run_measures(b, sol)
    s = measure(b, sol).summary
    assert [row["Delta_p_1"], row["Delta_p_2"]] == s["Delta_J"]["Delta_p"]
    assert [row["robust_1"], row["robust_2"]] == pytest.approx(s["Delta_J"]["robust_position"], rel=1e-8)
    assert row["t_conv_m"] == s["convergence"]["t_master"]
    assert row["theta_err_m"] == pytest.approx(s["final"]["theta_rel_error_m"], rel=1e-12)
    Pd = s["excitation"]["m"]["lambda_min_P_final"]  # λ_min(P) ≥ λ_min(P_d): P = P_d + s P0 with s > 0
    assert 0 < row["lmin_Pd_m"] <= Pd


def test_recorded_traces_are_resampled_and_replayed(scenario, tmp_path):
    t = np.linspace(0.0, 4.0, 81)
    v = 0.25 + 0.15 * np.sin(2 * t)
    (tmp_path / "net.csv").write_text("t,T\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, v)))
    res = run_batch(
        scenario, runs=3, seed=2, delays=DelayVariation(kind="recorded", traces=("net.csv",)), base_dir=str(tmp_path)
    )
    assert set(res.column("status")) == {"ok"}
    assert np.all(res.column("trace_scale_m") == 1.0)  # inside the default box (0.6, 0.9)
    assert len(set(res.column("trace_start_m"))) > 1
    out = tmp_path / "replay"
    names = sorted(p.name for p in res.export_run(1, out))
    assert names == ["delay_master.csv", "delay_slave.csv", "scenario.toml"]
    sim = cd.simulate(out / "scenario.toml")
    assert sim.summary["Delta_J"]["Delta_p"] == [res.rows[1]["Delta_p_1"], res.rows[1]["Delta_p_2"]]


def test_failures_and_divergences_are_outcomes(scenario, monkeypatch):
    # run 1's plant is not a physical robot (θ1 < 0: M indefinite), so it blows up; the others run
    from cac_design.study import worker

    base = BatchSpec(scenario=scenario, runs=3, seed=1, delays=None)
    plan = make_plan(base)
    bad = dataclasses.replace(
        plan.recipes[1].scenario, plant=scenario.plant.__class__(theta_master=(-0.63, 0.1125, 0.0675, 0.225, 1.125))
    )
    recipes = [plan.recipes[0], dataclasses.replace(plan.recipes[1], scenario=bad), plan.recipes[2]]
    rows = worker.simulate_chunk(recipes, worker.RunContext())
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert rows[1]["behaviour"] == "diverged" and rows[0]["behaviour"] in ("settled", "decaying", "bounded")
    assert rows[1]["status"] == "failed" and "blow-up" in rows[1]["message"] and math.isnan(rows[1]["Delta_p_1"])
    # an integrator limit is a numerical failure (no verdict on the loop)
    tight = dataclasses.replace(scenario, integrator=dataclasses.replace(scenario.integrator, max_steps=40))
    res = run_batch(tight, runs=2, seed=0)
    assert list(res.column("behaviour")) == ["failed", "failed"]
    assert all("too many steps" in m for m in res.column("message"))

    # an exception inside one run is that run's outcome, not the batch's end
    real = worker.run_measures

    def flaky(built, sol, criteria=None, **kw):
        if built.resolved.scenario.name.endswith("run00001"):
            raise RuntimeError("injected")
        return real(built, sol, criteria, **kw)

    monkeypatch.setattr(worker, "run_measures", flaky)
    res = run_batch(scenario, runs=3, seed=0)
    assert list(res.column("status")) == ["ok", "error", "ok"]
    assert "injected" in res.rows[1]["message"] and res.rows[1]["behaviour"] == "failed"


def test_statistics_match_the_table(batch):
    stats = batch.statistics()
    assert [s["point"] for s in stats] == [0, 1]
    for s in stats:
        assert sum(s["behaviour"].values()) == s["runs"] == 5
        assert s["fraction_stable"] == (s["behaviour"]["settled"] + s["behaviour"]["decaying"]) / 5
        assert s["fraction_settled"] == s["behaviour"]["settled"] / 5
        pts = batch.column("point") == s["point"]
        x = batch.column("robust_1")[pts]
        assert s["measures"]["robust_1"]["median"] == pytest.approx(float(np.median(x)), rel=1e-15)
        assert s["measures"]["robust_1"]["q95"] == pytest.approx(float(np.quantile(x, 0.95)), rel=1e-15)
    assert stats[0]["gains"] == {"k": 60.0}


def test_the_spec_round_trips_through_its_json(batch):
    d = batch.spec.as_dict()
    import json

    assert spec_from_dict(json.loads(json.dumps(d))) == batch.spec


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(runs=0), "runs"),
        (dict(seed=-1), "seed"),
        (dict(delays=DelayVariation(d_m=0.999)), None),
        (dict(gains=(("k", (50.0,)), ("km", (60.0,)))), "grid"),
        (dict(measures="heavy"), "measures"),
    ],
)
def test_bad_specs_name_their_field(scenario, kw, field):
    if field is None:  # the box check is at planning: 0.999 is fine, a box value >= 1 is not
        with pytest.raises(InputError) as e:
            DelayVariation(d_m=1.0)
        assert e.value.field == "delays.d_m"
        return
    with pytest.raises(InputError) as e:
        BatchSpec(scenario=scenario, **kw)
    assert e.value.field == field


def test_bad_variations_name_their_field(scenario):
    cases = [
        (lambda: ParameterVariation(spread=1.5), "parameters.spread"),
        (lambda: ParameterVariation(mode="mass"), "parameters.mode"),
        (lambda: ForceVariation(duration=(2.0, 1.0)), "force.duration"),
        (lambda: ForceVariation(kind="chirp"), "force.kind"),
        (lambda: DelayVariation(kind="recorded"), "delays.traces"),
        (lambda: parse_grid("k=1:2"), "grid"),
        (lambda: parse_grid("k=" + ",".join(["1"] * 1_000_001)), "grid"),  # a list beyond MAX_AXIS_POINTS
        (lambda: parse_grid("k=1:2:x"), "grid"),
        (lambda: BatchSpec(scenario=cd.scenario("A", controller="baseline"), gains=(parse_grid("mu0=1,2"),)), "grid"),
        (
            lambda: make_plan(
                BatchSpec(scenario=scenario, delays=DelayVariation(kind="recorded", traces=("missing.csv",)))
            ),
            "delays.traces",
        ),
        (lambda: make_plan(BatchSpec(scenario=scenario, gains=(parse_grid("kappa0=5"),))), "grid"),
    ]
    for make, field in cases:
        with pytest.raises(InputError) as e:
            make()
        assert e.value.field == field, (field, e.value)


def test_history_values_are_the_histories_own_numbers(scenario):
    from cac_design.sim.run import build, integrate, resolve
    from cac_design.study.measures import history_values

    sol = integrate(build(resolve(scenario)))
    rng = np.random.default_rng(0)
    for hist in sol.histories:
        tau = np.r_[-0.5, 0.0, rng.uniform(-1.0, H + 0.5, 3000), sol.t_final]  # before 0, inside, beyond the end
        idx = rng.choice(hist.nx, 7, replace=False)
        np.testing.assert_array_equal(history_values(hist, tau, idx), hist.evaluate(tau, idx))

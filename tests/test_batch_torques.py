"""The actuators' columns of a batch row against the trajectory ``cd.simulate`` computes for the same run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cac_design as cd
from cac_design.spec.scenario import ActuatorSpec
from cac_design.study import run_batch


def _tau(res, side: str, n: int) -> np.ndarray:
    """The applied torques of one side from a simulation's trajectory table (columns taum1.., taus1..)."""
    return np.column_stack([res.column(f"tau{side}{j + 1}") for j in range(n)])


def test_peak_torque_columns_match_simulate():
    bat = run_batch(cd.scenario("A"), runs=2, seed=11)
    n = bat.joints()
    for c in ("peak_tau_m", "peak_tau_s", "peak_tau_m_1", "peak_tau_s_2"):
        assert c in bat.columns
    assert not any(c.startswith("sat_frac") for c in bat.columns)  # no saturation: no time at the limit
    for k, row in enumerate(bat.rows):
        sim = cd.simulate(bat.scenario_of(k))  # the same run, integrated and measured again
        for tag in ("m", "s"):
            peak = np.max(np.abs(_tau(sim, tag, n)), axis=0)
            got = np.array([row[f"peak_tau_{tag}_{j + 1}"] for j in range(n)])
            np.testing.assert_allclose(got, peak, rtol=1e-9)
            assert row[f"peak_tau_{tag}"] == pytest.approx(peak.max(), rel=1e-9)
    # the paper's gains on A drive the master harder than the slave (the 67.0 / 27.8 against 25.0 / 4.9 N m)
    assert np.all(bat.column("peak_tau_m") > bat.column("peak_tau_s"))
    st = bat.statistics()[0]["measures"]
    assert st["peak_tau_m"]["n"] == 2 and st["peak_tau_m"]["max"] == pytest.approx(bat.column("peak_tau_m").max())


def test_saturation_fraction_matches_simulate():
    base = cd.scenario("A")
    sc = dataclasses.replace(
        base, actuators=ActuatorSpec(saturate=True, effort_master=(40.0, 15.0), effort_slave=(15.0, 4.0))
    )
    bat = run_batch(sc, runs=1, seed=3)
    row = bat.rows[0]
    n = bat.joints()
    sim = cd.simulate(bat.scenario_of(0))
    t = sim.t
    H = t[-1] - t[0]
    dt = t[1] - t[0]
    for tag, lim in (("m", (40.0, 15.0)), ("s", (15.0, 4.0))):
        tau = _tau(sim, tag, n)  # applied: the command clipped at the limits
        assert np.all(np.abs(tau) <= np.asarray(lim) * (1 + 1e-12))
        at = np.abs(tau) >= np.asarray(lim) * (1 - 1e-12)
        for j in range(n):
            # the commanded peak lies at or beyond the limit exactly when the applied torque reaches it
            assert (row[f"peak_tau_{tag}_{j + 1}"] >= lim[j]) == bool(at[:, j].any())
            # time at the limit: the trapezoid of the indicator against the fraction of grid samples at the limit,
            # which differ by at most one grid step per switch of the indicator
            switches = int(np.sum(at[1:, j] != at[:-1, j])) + 1
            assert row[f"sat_frac_{tag}_{j + 1}"] == pytest.approx(at[:, j].mean(), abs=switches * dt / H)
        anyj = at.any(axis=1)
        switches = int(np.sum(anyj[1:] != anyj[:-1])) + 1
        assert row[f"sat_frac_{tag}"] == pytest.approx(anyj.mean(), abs=switches * dt / H)
        assert row[f"sat_frac_{tag}"] >= max(row[f"sat_frac_{tag}_{j + 1}"] for j in range(n)) - 1e-12
    assert row["sat_frac_m"] > 0.0 and row["sat_frac_s"] > 0.0  # the limits bite: the test is not vacuous

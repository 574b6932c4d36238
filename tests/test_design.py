"""Gain design (cac_design.design) against known answers, and the simulator's actuator limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import cac_design as cd
from cac_design.design import Budget, design_gains
from cac_design.design.objective import PENALTY
from cac_design.spec.scenario import ActuatorSpec, OperatorSpec
from cac_design.study.search import SearchSettings

pytest.importorskip("cma")

#: a short Scenario A: 0.5 N-pulse window, quiet after it and its echo
SHORT = dict(horizon=5.0, operator=OperatorSpec(onset=0.5, duration=1.0))
TINY = Budget(popsize=3, generations=2, seed=3)
WC = SearchSettings(objective="tracking", restarts=2, local=0, local_starts=0)


def _lmi_boundary(lmi, lam_m: float, k_m: float, k_s: float) -> float:
    """λ_s on the LMI's boundary (h_m + h_s)² = α_m α_s, λ_m, K fixed: the smaller root of a quadratic.

    α_m = 1/λ_m − a λ_s, a = c ρ_s² d_m² / ((1 − d_m) k_s²); α_s = 1/λ_s − b, b = c λ_m ρ_m² d_s² / ((1 − d_s) k_m²);
    multiplying by λ_s: a b λ² − (a + b/λ_m + H²) λ + 1/λ_m = 0.
    """
    x = lmi.base
    c = x.form.nu_factor
    a = c * x.rho_s**2 * x.d_m**2 / ((1 - x.d_m) * k_s**2)
    b = c * lam_m * x.rho_m**2 * x.d_s**2 / ((1 - x.d_s) * k_m**2)
    H2 = (x.h_m + x.h_s) ** 2
    A, B, C = a * b, -(a + b / lam_m + H2), 1 / lam_m
    return float((-B - math.sqrt(B * B - 4 * A * C)) / (2 * A))


def test_one_gain_monotone_objective_lands_on_the_lmi_boundary():
    def objective(prob, u):  # larger lambda_s is better; the LMI is the only limit
        sc = prob.candidate(u)
        t = prob.lmi.value(sc)
        v = prob.lmi.violation(t)
        lam = sc.cac.slave.lam
        return {
            "u": list(u),
            "gains": {"lam_s": lam},
            "lmi_margin": t,
            "feasible": v == 0,
            "f": -lam if v == 0 else PENALTY + v,
        }

    res = design_gains(
        cd.scenario("A"),
        free=["lam_s"],
        bounds={"lam": (0.05, 2.0)},
        max_torque=(80.0, 40.0),
        budget=Budget(popsize=6, generations=25, seed=1),
        worst_case=None,
        random_profiles=0,
        margin=0.0,
        objective=objective,
    )
    lam = res.scenario.cac.slave.lam
    exact = _lmi_boundary(res.problem.lmi, 0.5, 100.0, 100.0)
    assert res.problem.lmi.value(res.scenario) <= 0.0
    assert abs(lam - exact) <= 0.01 * exact, (lam, exact)
    assert lam > 0.5  # the paper's λ_s = 0.5 lies inside: the boundary is found, not the start


@pytest.fixture(scope="module")
def small_design():
    sc = cd.scenario("A", **SHORT)
    return design_gains(sc, free=["K", "lam"], max_torque=(80.0, 40.0), budget=TINY, random_profiles=1, worst_case=WC)


def test_design_never_violates_a_constraint_in_its_ensemble(small_design):
    res = small_design
    a = res.after
    assert res.success and a["feasible"]
    assert a["lmi_margin"] <= -res.problem.lmi.margin
    lim_m, lim_s = res.problem.limits
    assert len(a["runs"]) == len(res.problem.members) == 4  # nominal, constant, 1 random, worst
    for r in a["runs"]:
        assert r["status"] == "ok"
        assert np.all(np.asarray(r["peak_torque"]["master"]) <= lim_m)
        assert np.all(np.asarray(r["peak_torque"]["slave"]) <= lim_s)
    for r in res.evaluations:  # every record called feasible is: the LMI holds and every member is within limits
        if r["feasible"]:
            assert r["lmi_margin"] <= -res.problem.lmi.margin
            assert all(max(p["peak_torque"]["slave"]) <= 40.0 for p in r["runs"])
    assert res.certificate["feasible"] and res.certificate["status"] == "feasible"


def test_two_runs_with_one_seed_give_one_design(small_design):
    again = design_gains(
        cd.scenario("A", **SHORT),
        free=["K", "lam"],
        max_torque=(80.0, 40.0),
        budget=TINY,
        random_profiles=1,
        worst_case=WC,
    )
    assert again.after["u"] == small_design.after["u"]
    assert [r["f"] for r in again.evaluations] == [r["f"] for r in small_design.evaluations]


def test_the_designed_scenario_replays_to_the_reported_numbers(small_design, tmp_path):
    from cac_design.sim.run import build, integrate, resolve
    from cac_design.study.measures import run_measures

    small_design.write(tmp_path / "d", figures=False)
    sc = cd.load_scenario(tmp_path / "d" / "scenario.toml")
    nominal = next(r for r in small_design.after["runs"] if r["member"] == "nominal")
    run = cd.simulate(sc)
    assert run.summary["actuators"]["peak_torque"] == nominal["peak_torque"]
    assert run.summary["actuators"]["within_limits"]
    b = build(resolve(sc))
    assert run_measures(b, integrate(b))["rms_tracking"] == nominal["rms_tracking"]
    assert cd.check_lmi(cd.lmi_inputs(sc)).feasible
    from cac_design.cli import main

    assert main(["lmi", "--scenario", str(tmp_path / "d" / "scenario.toml"), "--check"]) == 0


def test_resume_reuses_the_recorded_generations(small_design):
    first = list(small_design.evaluations)[: TINY.popsize]  # the first generation only
    calls = []

    def counting(prob, u):
        from cac_design.design.objective import evaluate

        calls.append(u)
        return evaluate(prob, u)

    res = design_gains(
        cd.scenario("A", **SHORT),
        free=["K", "lam"],
        max_torque=(80.0, 40.0),
        budget=TINY,
        random_profiles=1,
        worst_case=WC,
        resume=first,
        objective=counting,
    )
    assert len(calls) == 1 + TINY.popsize  # the initial gains, then the second generation only
    assert [r["f"] for r in res.evaluations] == [r["f"] for r in small_design.evaluations]


def test_saturation_clips_the_applied_torque_and_reports_time_beyond():
    sc = cd.scenario("A", horizon=3.0)
    free = cd.simulate(sc)
    peaks = free.summary["actuators"]["peak_torque"]
    assert peaks["master"] == pytest.approx(np.abs(free.columns_like("taum")).max(axis=0).tolist(), rel=0, abs=0)
    assert free.summary["actuators"]["saturated_time"]["master"] is None  # no limits known for the paper arms
    lim = ActuatorSpec(saturate=True, effort_master=(30.0,), effort_slave=(10.0,))
    sat = cd.simulate(dataclasses.replace(sc, actuators=lim))
    act = sat.summary["actuators"]
    assert np.abs(sat.columns_like("taum")).max() <= 30.0 and np.abs(sat.columns_like("taus")).max() <= 10.0
    assert act["saturated_time"]["master"][0] > 0 and not act["within_limits"]
    assert act["peak_torque"]["master"][0] > 30.0  # the command, beyond the limit
    # limits above every peak: the clip never acts and the run is the unsaturated one
    high = ActuatorSpec(saturate=True, effort_master=(1000.0,), effort_slave=(1000.0,))
    same = cd.simulate(dataclasses.replace(sc, actuators=high))
    assert np.allclose(same.data[:, : free.data.shape[1]], free.data, rtol=0, atol=1e-12)
    assert same.summary["actuators"]["saturated_time"]["slave"] == [0.0, 0.0]


def test_saturation_without_limits_is_refused():
    with pytest.raises(cd.InputError, match="actuators.effort_master"):
        cd.simulate(cd.scenario("A", horizon=1.0, actuators=ActuatorSpec(saturate=True)))


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--max-torque", "abc"], "--max-torque"),
        (["--free", "K_x"], "--free"),
        (["--bound", "K=5"], "--bound"),
        (["--popsize", "1"], "--popsize"),
    ],
)
def test_cli_bad_input_names_the_flag(tmp_path, capsys, args, flag):
    from cac_design.cli import main

    assert main(["design", "--scenario", "A", "--out", str(tmp_path / "o"), "--max-torque", "80,40", *args]) == 2
    err = capsys.readouterr().err
    assert flag in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_cli_without_limits_for_the_paper_arms_is_refused(tmp_path, capsys):
    from cac_design.cli import main

    assert main(["design", "--scenario", "A", "--out", str(tmp_path / "o")]) == 2
    assert "--max-torque" in capsys.readouterr().err


def test_examples_of_the_design_modules():
    import doctest

    import cac_design.design.pareto as pareto
    import cac_design.design.space as space
    import cac_design.sim.resolve as resolve_mod

    for mod in (space, resolve_mod, pareto):
        res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
        assert res.attempted > 0 and res.failed == 0


@pytest.mark.slow
def test_dask_and_serial_give_the_same_design(small_design):
    from cac_design.executors import DaskExecutor

    with DaskExecutor(workers=2) as ex:
        res = design_gains(
            cd.scenario("A", **SHORT),
            free=["K", "lam"],
            max_torque=(80.0, 40.0),
            budget=TINY,
            random_profiles=1,
            worst_case=WC,
            executor=ex,
        )
    assert [r["f"] for r in res.evaluations] == [r["f"] for r in small_design.evaluations]
    assert res.after["u"] == small_design.after["u"]


def test_default_bounds_are_relative_to_the_initial_gains():
    from cac_design.design.space import GainSpace

    sc = cd.scenario("so101")  # K = 2 I: outside the paper's decade around 100
    sp = GainSpace.of(dof=5, initial=sc)
    vals = sp.read(sc)
    assert vals["K_m"] == 2.0 and [g.lo for g in sp.gains][:2] == pytest.approx([0.2, 0.2])
    assert sp.values(sp.unit(vals)) == pytest.approx(list(vals.values()), rel=1e-12)


def test_h_target_maximises_the_certified_delay_bound_within_the_tracking_budget():
    sc = cd.scenario("A", **SHORT)
    res = design_gains(
        sc, free=["K", "lam"], max_torque=(80.0, 40.0), budget=TINY, random_profiles=0, worst_case=None, h_target=0.5
    )
    lmi = res.problem.lmi
    a = res.after
    assert a["feasible"] and a["terms"]["position"] <= 0.5
    # the closed-form scale: at s* the LMI's margin is zero, just below it negative
    s = a["delay_scale"]
    assert s >= lmi.delay_scale(sc) and s == pytest.approx(lmi.delay_scale(res.scenario))
    x = lmi.inputs(res.scenario)
    assert (s * (x.h_m + x.h_s)) ** 2 == pytest.approx(x.alpha_m * x.alpha_s, rel=1e-12)


def test_pareto_front_of_a_simulated_design(small_design):
    res = small_design
    front = res.pareto(("position", "effort"))
    feas = [(-1, res.before)] + [(i, r) for i, r in enumerate(res.evaluations)]
    feas = [(i, (r["terms"]["position"], r["terms"]["effort"])) for i, r in feas if r["feasible"]]
    on = {p["evaluation"] for p in front.points}
    assert on and front.counts["feasible"] == len(feas)
    for i, v in feas:
        dominated = any(w[0] <= v[0] and w[1] <= v[1] and w != v for j, w in feas if j != i)
        assert (i in on) == (not dominated)
    best = next(i for i, r in enumerate(res.evaluations) if r is res.after) if res.after is not res.before else -1
    assert best in on or any(p["position"] <= res.after["terms"]["position"] for p in front.points)

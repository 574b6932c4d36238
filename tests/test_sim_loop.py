"""The closed loop against independent truth: tolerance convergence, a second method, z-identity, passivity, events,
and the compiled engine against the Python reference engine."""

import dataclasses
import json

import numpy as np
import pytest

from cac_design.cli import main
from cac_design.codegen import build_model
from cac_design.codegen.compiler import have_compiler
from cac_design.sim import SimStatus, simulate
from cac_design.sim.controllers import unpack_sym_np
from cac_design.spec.scenario import (
    PRESETS,
    BaselineGains,
    BaselineSpec,
    EnvironmentSpec,
    IntegratorSpec,
    OutputSpec,
    scenario_to_toml,
)

needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler")


@pytest.fixture(scope="module")
def models():
    return build_model("paper-master"), build_model("paper-slave")


def _sc(base="A", **kw):
    return dataclasses.replace(PRESETS[base], **kw)


def _rel(a, b, floor=1e-3):
    return float(np.max(np.abs(a - b) / (np.abs(b) + floor)))


@pytest.mark.slow
def test_tolerance_tightening_converges(models):
    # the full horizon: the force pulse and the T_m dips to ~7 ms (delayed time inside the step)
    out = {}
    for rtol in (1e-6, 1e-7):
        sc = _sc(horizon=20.0, integrator=IntegratorSpec(rtol=rtol, atol=rtol * 1e-2))
        r = simulate(sc, models=models)
        assert r.status is SimStatus.OK
        out[rtol] = r
    a, b = out[1e-6], out[1e-7]
    assert a.summary["delays"]["master"]["T_min"] < 0.01  # the run crosses the ~7 ms dip of T_m
    assert a.summary["integrator"]["delay_iterations"] > 0  # ... and a delayed time fell inside a step
    xa, xb = a.states[-1], b.states[-1]
    assert _rel(xa, xb) < 1e-4
    for key in ("Delta_p", "robust_position"):
        assert _rel(np.array(a.summary["Delta_J"][key]), np.array(b.summary["Delta_J"][key]), 0) < 1e-4


@pytest.mark.slow
def test_second_method_scipy_bdf_agrees(models):
    for ctl, horizon in (("baseline", 8.0), ("cac", 3.0)):
        res = {}
        for method in ("rodas4", "scipy-bdf"):
            sc = _sc(horizon=horizon, controller=ctl, integrator=IntegratorSpec(method=method, rtol=1e-8, atol=1e-10))
            r = simulate(sc, models=models)
            assert r.status is SimStatus.OK, r.message
            res[method] = r
        a, b = res["rodas4"], res["scipy-bdf"]
        q = [c for c in a.columns if c[:2] in ("qm", "qs") and c[2:].isdigit()]
        qa = np.array([a.column(c)[-1] for c in q])
        qb = np.array([b.column(c)[-1] for c in q])
        assert np.max(np.abs(qa - qb)) < 1e-6 * max(1.0, np.abs(qb).max()) + 1e-8, (ctl, qa - qb)


@needs_cc
@pytest.mark.parametrize(
    "ctl,kw", [("cac", {}), ("cac", {"variant": "exact", "prediction": "filtered"}), ("baseline", {})]
)
def test_compiled_engine_matches_python_engine(models, ctl, kw):
    # same scenario, same tolerance: the structured C linear algebra (Schur complement, Gram assembly,
    # Sherman-Morrison for mu) against dense AD Jacobians and LAPACK in the Python engine
    sc = _sc(
        "B",
        horizon=3.0,
        controller=ctl,
        environment=EnvironmentSpec(kind="wall", position=0.01),
        integrator=IntegratorSpec(rtol=1e-7, atol=1e-9),
    )
    rc = simulate(sc, models=models, compile=True, **kw)
    rp = simulate(sc, models=models, compile=False, **kw)
    assert rc.summary["integrator"]["engine"] == "compiled" and rp.summary["integrator"]["engine"] == "python"
    # the same algorithm: the step sequences agree up to rounding-level decisions (an error estimate ≈ 1 that
    # one engine accepts and the other retakes), so the counts agree to a fraction of a percent, not exactly
    ic, ip = rc.summary["integrator"], rp.summary["integrator"]
    assert abs(ic["steps"] - ip["steps"]) <= max(3, 0.005 * ip["steps"]), (ic, ip)
    assert rc.summary["contact_events"] and len(rc.summary["contact_events"]) == len(rp.summary["contact_events"])
    assert np.abs(rc.data - rp.data).max() < 1e-7 * (1 + np.abs(rp.data).max())


def _z_gap(r, tag, variant, th_true, P0=1.0):
    sl = r.slices
    X = r.states
    th = X[:, sl[f"th_{tag}"]]
    z = X[:, sl[f"z_{tag}"]]
    p = th.shape[1]
    Pd = unpack_sym_np(X[:, sl[f"Pd_{tag}"]], p)
    s = X[:, sl[f"s_{tag}"]][:, 0]
    tt = th_true[None, :] - th
    if variant == "exact":
        return z - np.einsum("kij,kj->ki", Pd, tt), None
    P = Pd + s[:, None, None] * np.eye(p) * P0
    closed = -s[:, None] * P0 * (th_true - th[0])[None, :]
    return z - np.einsum("kij,kj->ki", P, tt), closed


def test_z_identity_exact_and_printed_violation(models):
    for variant in ("exact", "printed"):
        sc = _sc(horizon=3.0, integrator=IntegratorSpec(rtol=1e-8, atol=1e-10))
        r = simulate(sc, models=models, variant=variant)
        assert r.status is SimStatus.OK
        for tag, mf in (("m", models[0]), ("s", models[1])):
            gap, closed = _z_gap(r, tag, variant, mf.theta)
            scale = np.abs(r.states[:, r.slices[f"z_{tag}"]]).max() + 1.0
            if variant == "exact":
                assert np.abs(gap).max() < 1e-6 * scale  # z = P_d theta~ along the run
            else:
                assert np.abs(closed).max() > 1e-2  # the printed law really violates z = P theta~
                assert np.abs(gap - closed).max() < 1e-6 * scale  # ... exactly by -exp(-int mu) P0 theta~(0)


def test_baseline_energy_balance_true_parameters(models):
    # theta_hat = theta, Gamma = 0: M eps' + C eps + K eps = F, hence d/dt(1/2 eps^T M eps) = -eps^T K eps + eps^T F
    mm, ms = models
    g = BaselineGains(Gamma=0.0)
    sc = _sc(
        horizon=4.0,
        controller="baseline",
        baseline=BaselineSpec(master=g, slave=g),
        initial=dataclasses.replace(PRESETS["A"].initial, theta_hat_m=tuple(mm.theta), theta_hat_s=tuple(ms.theta)),
        operator=dataclasses.replace(PRESETS["A"].operator, kind="sine", amplitude=10.0, frequency=0.5),
        integrator=IntegratorSpec(rtol=1e-9, atol=1e-11),
        output=OutputSpec(dt=2e-4),
    )
    r = simulate(sc, models=models)
    assert r.status is SimStatus.OK
    t = r.t
    hist = r.history
    from cac_design.spec import delays

    Tm, Ts = delays.paper_master(), delays.paper_slave()
    for tag, mf, T in (("m", mm, Ts), ("s", ms, Tm)):
        X = r.states
        q, dq = X[:, r.slices[f"q_{tag}"]], X[:, r.slices[f"dq_{tag}"]]
        rem = hist.evaluate(t - T.value(t))
        other = "s" if tag == "m" else "m"
        qr = rem[:, r.slices[f"q_{other}"]]
        eps = dq + 0.5 * (q - qr)
        M = np.array([np.array(mf.M(qq)) for qq in q])
        E = 0.5 * np.einsum("ki,kij,kj->k", eps, M, eps)
        F = r.columns_like("Fm" if tag == "m" else "Fs")
        power = -100.0 * np.einsum("ki,ki->k", eps, eps) + np.einsum("ki,ki->k", eps, F)
        integral = np.concatenate([[0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
        scale = np.abs(integral).max() + np.abs(E).max()
        assert np.abs(E - E[0] - integral).max() < 1e-5 * scale + 1e-14


def test_wall_contact_is_located(models):
    sc = _sc(
        "B",
        horizon=6.0,
        controller="baseline",
        force_scale=1.0,
        environment=EnvironmentSpec(kind="wall", position=0.05),
    )
    r = simulate(sc, models=models)
    assert r.status is SimStatus.OK
    ev = r.summary["contact_events"]
    assert ev and ev[0][1] == "contact"
    gap = r.column("wall_gap")
    # once in contact the penetration is small (10^4 N/m against ~tens of N)
    assert 0 < gap.max() < 0.02
    assert abs(np.interp(ev[0][0], r.t, gap)) < 1e-4
    assert r.summary["Delta_J"]["Delta_f"] is not None


def test_divergence_is_reported(models, tmp_path):
    g = BaselineGains(Gamma=1e9)
    sc = _sc(
        horizon=2.0,
        controller="baseline",
        baseline=BaselineSpec(master=g, slave=g),
        integrator=IntegratorSpec(max_steps=300),
    )
    r = simulate(sc, models=models)
    assert r.status is SimStatus.FAILED
    assert "t = " in r.message and "'" in r.message  # names the time and the signal
    assert r.t.size >= 1 and r.summary["status"] == "failed"
    f = tmp_path / "bad.toml"
    f.write_text(scenario_to_toml(sc))
    out = tmp_path / "o"
    assert main(["simulate", "--config", str(f), "--out", str(out), "--no-figures"]) == 1
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"


def test_cli_columns_exit_codes_and_no_clobber(tmp_path, capsys):
    sc = _sc(horizon=1.0, controller="baseline", output=OutputSpec(dt=0.01))
    f = tmp_path / "s.toml"
    f.write_text(scenario_to_toml(sc))
    out = tmp_path / "run"
    assert main(["simulate", "--config", str(f), "--out", str(out)]) == 0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    n, p = 2, 5
    design = (
        ["t"]
        + [f"qm{i}" for i in range(1, n + 1)]
        + [f"dqm{i}" for i in range(1, n + 1)]
        + [f"qs{i}" for i in range(1, n + 1)]
        + [f"dqs{i}" for i in range(1, n + 1)]
        + [f"taum{i}" for i in range(1, n + 1)]
        + [f"taus{i}" for i in range(1, n + 1)]
        + [f"Fm{i}" for i in range(1, n + 1)]
        + [f"Fs{i}" for i in range(1, n + 1)]
        + [f"thm{i}" for i in range(1, p + 1)]
        + [f"ths{i}" for i in range(1, p + 1)]
        + ["Tm", "Ts"]
    )
    assert header[: len(design)] == design
    data = np.load(out / "trajectory.npz")
    assert list(data["columns"]) == header
    summ = json.loads((out / "summary.json").read_text())
    assert summ["status"] == "ok" and summ["delays"]["master"]["d"] == pytest.approx(0.9)
    assert (out / "joints.png").exists()
    before = (out / "trajectory.csv").read_text()
    assert main(["simulate", "--config", str(f), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "trajectory.csv").read_text() == before
    assert main(["simulate", "--scenario", "Z", "--out", str(tmp_path / "z")]) == 2
    assert "--scenario" in capsys.readouterr().err


@pytest.mark.slow
def test_wall_event_location_agrees_with_switching_bdf(models):
    # RODAS4 steps onto y = wall (located event); SciPy BDF switches the wall force inside the RHS.
    sc = _sc("B", horizon=6.0, controller="baseline", environment=EnvironmentSpec(kind="wall", position=0.05))
    ra = simulate(dataclasses.replace(sc, integrator=IntegratorSpec(rtol=1e-9, atol=1e-11)), models=models)
    rb = simulate(
        dataclasses.replace(sc, integrator=IntegratorSpec(method="scipy-bdf", rtol=1e-8, atol=1e-10)), models=models
    )
    assert ra.summary["contact_events"] and ra.status is SimStatus.OK and rb.status is SimStatus.OK
    for c in ("qm1", "qm2", "qs1", "qs2"):
        assert np.abs(ra.column(c) - rb.column(c)).max() < 1e-7


def test_filtered_regressor_identity_along_a_run(models):
    # The Remark: W[tau + F] = (a Y_Mdq - a W[Y_Mdq] - W[Y_CtG]) theta = (a Y_Mdq - V) theta with the true theta,
    # V = W[a Y_Mdq + Y_CtG]: the filtered prediction error evaluated with theta (not theta_hat) must vanish.
    sc = _sc(
        horizon=4.0,
        integrator=IntegratorSpec(rtol=1e-9, atol=1e-11),
        cac=dataclasses.replace(PRESETS["A"].cac, prediction="filtered"),
    )
    r = simulate(sc, models=models)
    assert r.status is SimStatus.OK
    a = sc.cac.filter_pole
    for tag, mf in (("m", models[0]), ("s", models[1])):
        X = r.states
        q, dq = X[:, r.slices[f"q_{tag}"]], X[:, r.slices[f"dq_{tag}"]]
        yw = X[:, r.slices[f"yw_{tag}"]]
        V = X[:, r.slices[f"V_{tag}"]].reshape(-1, 5, 2).transpose(0, 2, 1)  # column-major n x p
        Ym = np.array([np.array(mf.Y_Mdq(a_, b_)) for a_, b_ in zip(q, dq)])
        res = yw - (a * Ym - V) @ mf.theta
        assert np.abs(yw).max() > 1.0  # the filter carries the gravity load
        assert np.abs(res).max() < 1e-6 * np.abs(yw).max()

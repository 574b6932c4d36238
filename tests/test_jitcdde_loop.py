"""The jitcdde peer of the simulator benchmark (tests/jitcdde_loop.py) models the same loop as the engine."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("jitcdde")
se = pytest.importorskip("symengine")

import jitcdde_loop as jl  # noqa: E402  (tests/ is on sys.path under pytest)
from jitcdde import t as T_SYM, y  # noqa: E402

from cac_design.codegen import build_model  # noqa: E402
from cac_design.sim.controllers import build_loop  # noqa: E402
from cac_design.sim.symlinalg import pack_sym_np  # noqa: E402
from cac_design.spec.scenario import PRESETS, IntegratorSpec  # noqa: E402
from cac_design.symbolic.model import derive  # noqa: E402


def _evaluate(eq, x, delayed, t, force):
    """ẋ of the SymEngine loop at state x, remote delayed values, time t and force profile value."""
    n, nm = eq.n, eq.offsets[1]
    Tm, Ts = eq.delays
    ysub = {y(i): se.RealDouble(v) for i, v in enumerate(x)}
    for i in range(2 * n):  # master reads the slave's [q, dq] at t − T_s, the slave the master's at t − T_m
        ysub[y(nm + i, T_SYM - Ts)] = se.RealDouble(delayed["s"][i])
        ysub[y(i, T_SYM - Tm)] = se.RealDouble(delayed["m"][i])
    ysub[T_SYM] = se.RealDouble(t)
    ysub[eq.force_par] = se.RealDouble(force)
    vals = {}
    for sym, expr in eq.helpers:
        e = expr.xreplace(ysub)
        vals[sym] = se.RealDouble(float(e.xreplace({s: vals[s] for s in e.free_symbols if s in vals})))
    out = []
    for fi in eq.f:
        e = fi.xreplace(ysub)
        out.append(float(e.xreplace({s: vals[s] for s in e.free_symbols if s in vals})))
    return np.array(out)


def _random_state(loop, eq, rng):
    x = np.zeros(loop.nx)
    for tag, p in (("m", eq.p_m), ("s", eq.p_s)):
        sl = loop.slices
        x[sl[f"q_{tag}"]] = rng.uniform(-1, 1, eq.n)
        x[sl[f"dq_{tag}"]] = rng.uniform(-1, 1, eq.n)
        x[sl[f"th_{tag}"]] = rng.uniform(0.1, 1.0, p)
        x[sl[f"z_{tag}"]] = rng.uniform(-1, 1, p)
        A = rng.normal(size=(p, p))
        x[sl[f"Pd_{tag}"]] = pack_sym_np(A @ A.T + np.diag(rng.uniform(0.5, 3.0, p)))
        x[sl[f"s_{tag}"]] = rng.uniform(0.2, 1.0)
    return x


@pytest.mark.parametrize("n", [2, 3])
def test_rhs_matches_the_engine_loop(n):
    """At random states the SymEngine right-hand side equals the engine's CasADi loop to rounding."""
    sc = PRESETS["A"]
    ms, ss = jl.planar_pair(n)
    dm, ds = derive(ms), derive(ss)
    eq = jl.loop_equations(jl.robot_expressions(dm), jl.robot_expressions(ds), sc)
    mm, mf = build_model(ms), build_model(ss)
    loop = build_loop(mm, mf, controller="cac", cac=sc.cac, wall_stiffness=0.0)
    assert eq.names == loop.state_names
    f = loop.function()
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = _random_state(loop, eq, rng)
        dl = {"s": rng.uniform(-1, 1, 2 * n), "m": rng.uniform(-1, 1, 2 * n)}
        t, prof = float(rng.uniform(0, 20)), 100.0
        dTm = float(sc.delay_master.profile().rate(t))
        dTs = float(sc.delay_slave.profile().rate(t))
        u = np.concatenate([dl["s"], dl["m"], [dTm, dTs], np.asarray(sc.operator.direction) * prof, [0.0]])
        ref = np.asarray(f(x, u)).ravel()
        got = _evaluate(eq, x, dl, t, prof)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * (1 + np.abs(ref).max()))


def test_state_layout_and_initial_values():
    sc = PRESETS["A"]
    eq = jl.loop_equations(*(jl.robot_expressions(derive(r)) for r in ("paper-master", "paper-slave")), sc)
    loop = build_loop(build_model("paper-master"), build_model("paper-slave"), controller="cac", cac=sc.cac,
                      th0_m=np.array(sc.initial.theta_hat_m), th0_s=np.array(sc.initial.theta_hat_s))
    assert eq.x0.size == loop.nx == 60
    np.testing.assert_array_equal(eq.x0, loop.x0)
    assert list(eq.q_index) == [0, 1, 30, 31]


@pytest.mark.slow
@pytest.mark.needs_compiler
def test_exact_jumps_reach_the_engine_reference():
    """Switched at the exact jump times, jitcdde at rtol 1e-6 meets the engine's 1e-10 trajectory to 1e-8;
    switched after integrate() returns (past the jump), it is off by more than 1e-5."""
    sc = PRESETS["A"]
    models = (derive("paper-master"), derive("paper-slave"))
    et, eq_, _ = jl.engine_reference(sc, *models)
    loop = jl.build(models=models)
    for mode in ("truncate", "step"):
        r = jl.integrate(loop, rtol=1e-6, jumps=mode)
        assert r.landings == (2.0, 6.0)
        assert jl.max_q_error(r.t, r.q, et, eq_) < 1e-8
    late = jl.integrate(loop, rtol=1e-6, jumps="late")
    assert jl.max_q_error(late.t, late.q, et, eq_) > 1e-5


def test_engine_scenario_fits_other_robots():
    ms, ss = jl.planar_pair(3)
    dm, ds = derive(ms), derive(ss)
    sc = jl.engine_scenario(PRESETS["A"], dm, ds)
    assert sc.initial.qm == (0.0,) * 3
    np.testing.assert_allclose(sc.initial.theta_hat_m, jl.THETA_HAT_FACTOR * np.asarray(dm.theta_values))
    assert sc.integrator == IntegratorSpec(rtol=1e-10, atol=1e-12)
    assert (sc.master, sc.slave) == ("arm3-master", "arm3-slave")


@pytest.mark.parametrize("p", [5, 9])
def test_numpy_jacobi_mirrors_the_engine(p):
    """The NumPy mirror used for the λ_min diagnostic is the engine's Jacobi (6 sweeps) to rounding."""
    import casadi as ca

    from cac_design.sim.symlinalg import jacobi_eig_min

    rng = np.random.default_rng(p)
    Q, _ = np.linalg.qr(rng.normal(size=(p, p)))
    P = (Q * np.logspace(-1, 3, p)) @ Q.T
    a = ca.SX.sym("a", p, p)
    lam = ca.Function("lam", [a], [jacobi_eig_min(a, p, vectors=False)[0]])
    assert jl.jacobi_lambda_min_np(P) == pytest.approx(float(lam(P)), rel=1e-9)


def test_helpers_come_in_dependency_order():
    """Each helper uses only earlier ones, so jitcdde's sort returns the list unchanged (``presorted``)."""
    from jitcxde_common.helpers import sort_helpers

    eq = jl.loop_equations(*(jl.robot_expressions(derive(r)) for r in ("paper-master", "paper-slave")), PRESETS["A"])
    seen = set()
    names = {s for s, _ in eq.helpers}
    for sym, expr in eq.helpers:
        assert (expr.free_symbols & names) <= seen
        seen.add(sym)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(10 * len(eq.helpers) + 10000)  # the sort recurses once per helper
    try:
        assert [s for s, _ in sort_helpers(list(eq.helpers))] == [s for s, _ in eq.helpers]
    finally:
        sys.setrecursionlimit(limit)

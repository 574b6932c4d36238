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
from cac_design.sim.controllers import ProposedController, pack_sym_np  # noqa: E402
from cac_design.sim.engine_py import forgetting_factor  # noqa: E402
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


class _Loop:
    """The engine's two blocks (the proposed controller's kernels, parameters as the simulator sets them)."""

    def __init__(self, mm, ms, sc):
        from cac_design.sim.blocks import kernels

        ctl = ProposedController(variant=sc.cac.variant, prediction=sc.cac.prediction, norm=sc.cac.norm)
        self.sides = []
        off, names, slices = 0, [], {}
        for mf, tag, gains in ((mm, "m", sc.cac.master), (ms, "s", sc.cac.slave)):
            bs = ctl.build_side(mf, tag)
            funs, meta = kernels(bs)
            vals = ctl.parameters(gains, mf)
            w = mf.task_dim
            direction = np.asarray(sc.operator.direction or [0.0, 1.0], float) * sc.force_scale
            vals.update(
                theta=mf.theta,
                force_dir=direction if tag == "m" else np.zeros(w),
                wall_normal=np.eye(w)[1],
                wall_position=0.6,
                wall_stiffness=0.0,
                filter_pole=sc.cac.filter_pole,
            )
            self.sides.append((funs, meta, bs.params.pack(vals), off, bs.nx))
            names += list(bs.state_names)
            slices.update({f"{k}_{tag}": slice(v.start + off, v.stop + off) for k, v in bs.slices.items()})
            th0 = np.asarray(sc.initial.theta_hat_m if tag == "m" else sc.initial.theta_hat_s, float)
            th0 = th0 if th0.size == mf.n_params else jl.THETA_HAT_FACTOR * mf.theta
            x0 = ctl.initial_state(meta, np.zeros(mf.dof), th0)
            self.sides[-1] = (*self.sides[-1], x0)
            off += bs.nx
        self.nx, self.state_names, self.slices = off, tuple(names), slices
        self.x0 = np.concatenate([s[-1] for s in self.sides])
        self.norm = sc.cac.norm

    def rhs(self, x, delayed, dT, prof):
        out = []
        for (funs, meta, par, off, nx, _), tag in zip(self.sides, ("m", "s")):
            xb = x[off : off + nx]
            remote = delayed["s"] if tag == "m" else delayed["m"]
            u = np.concatenate([remote, [dT["s" if tag == "m" else "m"], prof if tag == "m" else 0.0, 0.0]])
            mu, _ = forgetting_factor(xb, par, meta["aux_layout"], self.norm)
            out.append(np.asarray(funs["rhs"](xb, u, par, mu)).ravel())
        return np.concatenate(out)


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
    loop = _Loop(build_model(ms), build_model(ss), sc)
    assert eq.names == loop.state_names
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = _random_state(loop, eq, rng)
        dl = {"s": rng.uniform(-1, 1, 2 * n), "m": rng.uniform(-1, 1, 2 * n)}
        t, prof = float(rng.uniform(0, 20)), 100.0
        dT = {"m": float(sc.delay_master.profile().rate(t)), "s": float(sc.delay_slave.profile().rate(t))}
        ref = loop.rhs(x, dl, dT, prof)
        got = _evaluate(eq, x, dl, t, prof)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * (1 + np.abs(ref).max()))


def test_state_layout_and_initial_values():
    sc = PRESETS["A"]
    eq = jl.loop_equations(*(jl.robot_expressions(derive(r)) for r in ("paper-master", "paper-slave")), sc)
    loop = _Loop(build_model("paper-master"), build_model("paper-slave"), sc)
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
        assert r.landings == (2.0, 8.0)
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


def test_the_peers_jacobi_is_exact_for_the_paper_pair():
    """The peer's λ_min(P) is 6 cyclic Jacobi sweeps (the engine computes it to rounding with Householder + QL):
    for the paper pair's p = 5 that is rounding-level too, so both model the same μ."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        Q, _ = np.linalg.qr(rng.normal(size=(5, 5)))
        P = (Q * np.logspace(-1, 3.6, 5)) @ Q.T
        P = (P + P.T) / 2
        assert jl.jacobi_lambda_min_np(P) == pytest.approx(np.linalg.eigvalsh(P)[0], rel=1e-9)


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

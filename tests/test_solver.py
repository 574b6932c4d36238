"""The Rosenbrock solver as a unit: standard stiff problems against SciPy's Radau, an exactly solvable delay equation,
the method's order, and the compiled engine against the Python reference engine."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from cac_design.codegen.compiler import have_compiler
from cac_design.sim.solver import Rosenbrock, SimStatus, ode_system
from cac_design.sim.system import SLOT_DELAYED, SLOT_SIGNAL, Channel, Slot
from cac_design.spec.signals import PiecewiseSignal

BACKENDS = ["python"] + (["compiled"] if have_compiler() else [])


def _robertson():
    y = ca.SX.sym("y", 3)
    f = ca.vertcat(-0.04 * y[0] + 1e4 * y[1] * y[2], 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2)
    return y, f


def _robertson_np(t, y):
    return [-0.04 * y[0] + 1e4 * y[1] * y[2], 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2]


@pytest.mark.parametrize("backend", BACKENDS)
def test_robertson_against_radau(backend):
    y, f = _robertson()
    system = ode_system(y, f, [1.0, 0.0, 0.0], name="robertson", compiled=backend == "compiled")
    ts = np.array([0.4, 4.0, 40.0, 400.0])
    ref = solve_ivp(_robertson_np, (0, 400), [1, 0, 0], method="Radau", rtol=1e-12, atol=1e-20, t_eval=ts).y.T
    sol = Rosenbrock(rtol=1e-8, atol=1e-14, backend=backend).integrate(system, 400.0)
    assert sol.status is SimStatus.OK
    got = sol.evaluate(ts)
    assert np.all(np.abs(got - ref) <= 1e-6 * np.abs(ref) + 1e-12), got - ref
    assert abs(got[:, :].sum(axis=1) - 1.0).max() < 1e-9  # the linear invariant y1 + y2 + y3 = 1


@pytest.mark.skipif(not have_compiler(), reason="no C compiler")
def test_compiled_and_python_engines_take_the_same_steps():
    y, f = _robertson()
    runs = {}
    for backend in ("python", "compiled"):
        system = ode_system(y, f, [1.0, 0.0, 0.0], name="robertson", compiled=backend == "compiled")
        runs[backend] = Rosenbrock(rtol=1e-7, atol=1e-13, backend=backend).integrate(system, 40.0)
    a, b = runs["python"], runs["compiled"]
    # the same algorithm: the same accepted and rejected steps; step sizes and states differ by rounding only
    # (different LU orders and a different eigen-solver for mu feed the step-size controller)
    assert a.stats["steps"] == b.stats["steps"] and a.stats["rejected"] == b.stats["rejected"]
    np.testing.assert_allclose(a.histories[0].t, b.histories[0].t, rtol=1e-6, atol=1e-14)
    ts = np.geomspace(1e-4, 40.0, 50)
    np.testing.assert_allclose(a.evaluate(ts), b.evaluate(ts), rtol=1e-8, atol=1e-14)


@pytest.mark.skipif(not have_compiler(), reason="no C compiler")
def test_van_der_pol_mu_1000_against_radau():
    mu = 1000.0
    y = ca.SX.sym("y", 2)
    f = ca.vertcat(y[1], mu * (1 - y[0] ** 2) * y[1] - y[0])
    system = ode_system(y, f, [2.0, 0.0], name="vdp")
    ts = np.array([100.0, 500.0, 1200.0, 2000.0])
    ref = solve_ivp(
        lambda t, v: [v[1], mu * (1 - v[0] ** 2) * v[1] - v[0]],
        (0, 2000),
        [2, 0],
        method="Radau",
        rtol=1e-12,
        atol=1e-12,
        t_eval=ts,
        jac=lambda t, v: [[0, 1], [-2 * mu * v[0] * v[1] - 1, mu * (1 - v[0] ** 2)]],
    ).y.T
    sol = Rosenbrock(rtol=1e-9, atol=1e-11).integrate(system, 2000.0)
    assert sol.status is SimStatus.OK
    got = sol.evaluate(ts)
    # y1 of the slow branches (|y1| in [1, 2]) to 1e-5: the limit cycle's period is matched to that accuracy
    assert np.abs(got[:, 0] - ref[:, 0]).max() < 1e-5, got - ref
    assert sol.stats["steps"] < 20000  # stiff: an explicit method needs ~1e6 steps here


def _delay_exact(t_end: int):
    """x'(t) = -x(t - 1), x = 1 for t <= 0: the method of steps in exact rational arithmetic."""
    t = sp.symbols("t")
    pieces, prev = [], sp.Integer(1)
    x0 = sp.Integer(1)
    for k in range(t_end):
        xk = x0 - sp.integrate(prev.subs(t, t - 1), (t, k, t))
        pieces.append(sp.lambdify(t, sp.expand(xk)))
        x0, prev = xk.subs(t, k + 1), xk
    return lambda tt: np.array([pieces[min(int(np.floor(v)), t_end - 1)](v) for v in tt], float)


@pytest.mark.parametrize("backend", BACKENDS)
def test_linear_delay_equation_solved_exactly_by_the_method_of_steps(backend):
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u", 1)
    system = ode_system(
        x,
        -u,
        [1.0],
        name="dde",
        u=u,
        compiled=backend == "compiled",
        channels=(Channel(src=0, comps=np.array([0]), delay=0),),
        signals=(PiecewiseSignal.constant(1.0),),
        slots=(Slot(kind=SLOT_DELAYED, arg=0, offset=0),),
    )
    from dataclasses import replace

    system = replace(system, breakpoints=(1.0, 2.0, 3.0, 4.0))  # derivative jumps propagate to the integers
    exact = _delay_exact(5)
    ts = np.linspace(0.0, 5.0, 51)
    sol = Rosenbrock(rtol=1e-10, atol=1e-12, hmax=0.5, backend=backend).integrate(system, 5.0)
    assert sol.status is SimStatus.OK
    err = np.abs(sol.evaluate(ts)[:, 0] - exact(ts)).max()
    assert err < 1e-8, err


def _pendulum(backend):
    """x'' = -sin x + 0.3 cos t, the forcing arriving as a signal input (the non-autonomous terms D_i h f_t)."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    sig = PiecewiseSignal.build([(-np.inf, 0.0, (0.0,), [(0.3, 1.0, np.pi / 2)])], use_ref=True)
    return ode_system(
        x,
        ca.vertcat(x[1], -ca.sin(x[0]) + u[0]),
        [1.0, 0.0],
        name="pend",
        u=u,
        compiled=backend == "compiled",
        signals=(sig,),
        slots=(Slot(kind=SLOT_SIGNAL, arg=0, offset=0),),
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_rodas4_is_fourth_order_and_its_dense_output_third(backend):
    system = _pendulum(backend)
    T = 2.0

    def run(N):
        return Rosenbrock(h0=T / N, fixed_step=True, backend=backend).integrate(system, T)

    ref = run(4000)
    probe = np.linspace(0.013, 1.987, 37)  # inside steps, where the dense output is used
    e_end, e_dense = [], []
    for N in (20, 40, 80):
        s = run(N)
        e_end.append(np.abs(s.evaluate([T]) - ref.evaluate([T])).max())
        e_dense.append(np.abs(s.evaluate(probe) - ref.evaluate(probe)).max())
    r_end = np.log2(np.array(e_end[:-1]) / np.array(e_end[1:]))
    r_dense = np.log2(np.array(e_dense[:-1]) / np.array(e_dense[1:]))
    assert np.all(r_end > 3.8), r_end
    assert np.all(r_dense > 2.8), r_dense


def test_bad_backend_is_named():
    with pytest.raises(ValueError, match="backend"):
        Rosenbrock(backend="fortran").engine(None, 1.0)

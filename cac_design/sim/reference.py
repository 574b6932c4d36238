"""A second, independent integration of the same loop: SciPy's BDF/Radau stepped by hand with a dense history.

Used to cross-check the RODAS4 engine and as the "straightforward SciPy" benchmark.  The delayed
inputs come from the accepted steps' own SciPy dense outputs (the last one extrapolated for
delayed times inside the current step); the Jacobian is CasADi's exact ∂f/∂x with the inputs
held.  A wall, if any, is switched inside the right-hand side (contact ⇔ gap > 0): no event
location, so this method is only a check, not the main engine.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from scipy.integrate import BDF, Radau


class ScipyHistory:
    """The :class:`~cac_design.sim.history.DenseHistory` interface over SciPy dense outputs."""

    def __init__(self, x_rest):
        self.x_rest = np.asarray(x_rest, float).copy()
        self.nx = self.x_rest.size
        self.t0s: list[float] = []
        self.sols: list = []
        self.prov = None

    @property
    def t_end(self):
        return self.sols[-1].t if self.sols else 0.0

    def append(self, sol):
        self.t0s.append(sol.t_old)
        self.sols.append(sol)

    def query(self, tau, idx, *, deriv=True):
        tau = np.asarray(tau, float)
        val = np.empty((tau.size, idx.size))
        for i, tq in enumerate(tau):
            if tq <= 0.0 or not self.sols:
                val[i] = self.x_rest[idx]
            else:
                k = max(0, min(len(self.sols) - 1, int(np.searchsorted(self.t0s, tq, side="right")) - 1))
                val[i] = self.sols[k](tq)[idx]
        return val, np.zeros_like(val)

    def evaluate(self, tgrid):
        return self.query(np.asarray(tgrid, float), np.arange(self.nx))[0]


def integrate_scipy(loop, inputs, hist: ScipyHistory, *, t_end: float, rtol: float, atol: float,
                    method: str = "BDF", wall: bool = False, max_step: float = np.inf, fun=None, jac=None):
    """Integrate with SciPy; returns (status_ok, message, stats, wall_time)."""
    f = fun or loop.function()
    J = jac or ca.Function("loop_jac", [loop.x, loop.u], [ca.densify(loop.jacobian_x())])
    gap = ca.Function("gap", [loop.x], [loop.outputs[4 * loop.n]]) if wall else None
    lay = loop.u_layout()
    ic = lay["contact"].start
    nf = [0, 0]

    def u_at(t, x):
        U, _ = inputs.stage(np.array([t]), None, 0.0, np.inf)
        u = U[:, 0]
        if wall:
            u[ic] = 1.0 if float(gap(x)) > 0 else 0.0
        return u

    def rhs(t, x):
        nf[0] += 1
        return np.asarray(f(x, u_at(t, x))).ravel()

    def jacf(t, x):
        nf[1] += 1
        return np.asarray(J(x, u_at(t, x)))

    cls = {"BDF": BDF, "Radau": Radau}[method]
    t0 = time.perf_counter()
    solver = cls(rhs, 0.0, hist.x_rest.copy(), t_end, rtol=rtol, atol=atol, jac=jacf, max_step=max_step)
    steps = 0
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            return False, f"SciPy {method} failed at t = {solver.t:.6g} s: {msg}", \
                {"steps": steps, "rhs_evals": nf[0], "jac_evals": nf[1]}, time.perf_counter() - t0
        hist.append(solver.dense_output())
        steps += 1
    return True, "", {"steps": steps, "rhs_evals": nf[0], "jac_evals": nf[1]}, time.perf_counter() - t0

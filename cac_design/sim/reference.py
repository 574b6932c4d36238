"""A second, independent integration of the same system: SciPy's BDF/Radau stepped by hand with a dense history.

Used to cross-check the Rosenbrock engines and as the "straightforward SciPy" benchmark.  The delayed
inputs come from the accepted steps' own SciPy dense outputs (the last one extrapolated for delayed
times inside the current step); the Jacobian is CasADi's exact ∂f/∂x of each block (``jfull``) with
the inputs held, plus the forgetting factor's rank-one term.  A wall, if any, is switched inside the
right-hand side (contact ⇔ gap > 0): no event location, so this method is only a check.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy.integrate import BDF, Radau

from .engine_py import forgetting_factor
from .history import DenseHistory
from .inputs import InputAssembler
from .solver import SimStatus, Solution
from .system import BlockInstance, DelaySystem


class _ScipyHistory:
    """The :class:`~.history.DenseHistory` query interface for one block over SciPy's dense outputs."""

    def __init__(self, shared, off, x_rest):
        self.shared, self.off = shared, off
        self.x_rest = np.asarray(x_rest, float)
        self.nx = self.x_rest.size

    def query(self, tau, idx=None, *, deriv=True):
        tau = np.atleast_1d(np.asarray(tau, float))
        idx = np.arange(self.nx) if idx is None else np.asarray(idx, int)
        val = np.empty((tau.size, idx.size))
        sols, t0s = self.shared["sols"], self.shared["t0s"]
        for i, tq in enumerate(tau):
            if tq <= 0.0 or not sols:
                val[i] = self.x_rest[idx]
            else:
                k = max(0, min(len(sols) - 1, int(np.searchsorted(t0s, tq, side="right")) - 1))
                val[i] = sols[k](tq)[self.off + idx]
        return val, (np.zeros_like(val) if deriv else None)


class _ScipyProblem:
    """The delayed loop as SciPy's ODE right-hand side and Jacobian (delayed inputs from SciPy's dense outputs)."""

    def __init__(self, system: DelaySystem, shared: dict[str, list]):
        self.blocks = system.blocks
        self.offs = system.offsets()
        hists = [_ScipyHistory(shared, off, b.x0) for b, off in zip(self.blocks, self.offs)]
        self.inputs = InputAssembler(system, hists)
        self.nf = [0, 0]  # right-hand side and Jacobian evaluations

    def modes_at(self, x: np.ndarray) -> list[float]:
        modes = []
        for b, off in zip(self.blocks, self.offs):
            if b.events and b.lib.meta["has_event"]:
                modes.append(1.0 if float(b.lib.functions["event"](x[off : off + b.nx], b.par)) > 0 else 0.0)
            else:
                modes.append(0.0)
        return modes

    @staticmethod
    def mu(b: BlockInstance, xb: np.ndarray, grad: bool) -> tuple[Any, Any]:
        if not b.lib.meta["naux"] or b.aux_kind == "none":
            return 0.0, None
        with np.errstate(all="ignore"):
            try:
                return forgetting_factor(xb, b.par, b.lib.meta["aux_layout"], b.aux_kind, grad, strict=False)
            except np.linalg.LinAlgError:
                return np.nan, (np.full(xb.size, np.nan) if grad else None)

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        self.nf[0] += 1
        md = self.modes_at(x)
        out = []
        for i, (b, off) in enumerate(zip(self.blocks, self.offs)):
            U, _, _ = self.inputs.at(i, np.array([t]), modes=md)
            xb = x[off : off + b.nx]
            out.append(np.asarray(b.lib.functions["rhs"](xb, U[0], b.par, self.mu(b, xb, False)[0])).ravel())
        return np.concatenate(out)

    def jac(self, t: float, x: np.ndarray) -> np.ndarray:
        self.nf[1] += 1
        md = self.modes_at(x)
        J = np.zeros((x.size, x.size))
        for i, (b, off) in enumerate(zip(self.blocks, self.offs)):
            U, _, _ = self.inputs.at(i, np.array([t]), modes=md)
            xb = x[off : off + b.nx]
            m, g = self.mu(b, xb, True)
            _, _, Jb, Ja = b.lib.functions["jfull"](xb, U[0], b.par, m, np.zeros(b.nu))
            Jb = np.asarray(Jb)
            if g is not None:
                Jb = Jb + np.asarray(Ja).reshape(b.nx, -1) @ g[None, :]
            J[off : off + b.nx, off : off + b.nx] = Jb
        return J


def _resampled(system: DelaySystem, sols: list) -> list[DenseHistory]:
    """Each block's history re-sampled as dense steps (cubic Hermite through SciPy's dense output at 4 points
    per step)."""
    out = []
    for b, off in zip(system.blocks, system.offsets()):
        hist = DenseHistory(b.x0)
        for sol in sols:
            ta, tb = sol.t_old, sol.t
            h = tb - ta
            xa, xb = sol(ta)[off : off + b.nx], sol(tb)[off : off + b.nx]
            x13, x23 = sol(ta + h / 3)[off : off + b.nx], sol(ta + 2 * h / 3)[off : off + b.nx]
            # x(s) = xa(1-s) + s(xb + (1-s)(c3 + s c4)): solve for c3, c4 at s = 1/3, 2/3
            r1 = (x13 - xa * (2 / 3) - xb / 3) / (1 / 3 * 2 / 3)
            r2 = (x23 - xa / 3 - xb * (2 / 3)) / (2 / 3 * 1 / 3)
            c4 = (r2 - r1) * 3.0
            c3 = r1 - c4 / 3.0
            hist.append(ta, h, np.stack([xa, xb, c3, c4]))
        out.append(hist)
    return out


def integrate_scipy(
    system: DelaySystem, *, t_end: float, rtol: float, atol: float, method: str = "BDF", max_step: float = np.inf
) -> Solution:
    """Integrate with SciPy (status, histories on SciPy's own steps re-sampled as dense steps)."""
    shared: dict[str, list] = {"sols": [], "t0s": []}  # SciPy's accepted steps and their start times
    prob = _ScipyProblem(system, shared)
    nf = prob.nf
    cls = {"BDF": BDF, "Radau": Radau}[method]
    x0 = np.concatenate([b.x0 for b in system.blocks])
    t0 = time.perf_counter()
    solver = cls(prob.rhs, 0.0, x0, t_end, rtol=rtol, atol=atol, jac=prob.jac, max_step=max_step)
    steps, failure = 0, None
    while solver.status == "running":
        solver.step()
        if solver.status == "failed":
            failure = ("scipy", float(solver.t), 0.0, -1)
            break
        sol = solver.dense_output()
        shared["sols"].append(sol)
        shared["t0s"].append(sol.t_old)
        steps += 1
    wall = time.perf_counter() - t0
    t_final = float(shared["sols"][-1].t) if shared["sols"] else 0.0
    out = _resampled(system, shared["sols"])
    return Solution(
        status=SimStatus.OK if failure is None else SimStatus.FAILED,
        failure=failure,
        t_final=t_final,
        histories=tuple(out),
        events=(),
        stats={
            "steps": steps,
            "rejected": 0,
            "step_calls": steps,
            "delay_iterations": 0,
            "nonfinite_rejections": 0,
            "aux_failures": 0,
            "rhs_evals": nf[0],
            "jac_evals": nf[1],
        },
        wall_time=wall,
        backend=f"scipy-{method.lower()}",
    )

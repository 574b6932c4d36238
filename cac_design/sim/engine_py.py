"""The Python reference engine: the compiled engine's algorithm, step for step, with dense linear algebra.

It integrates the same :class:`~.system.DelaySystem` with the same tableau and step-size control
(:mod:`.tableau`) but evaluates the kernels through CasADi's virtual machine, takes the Jacobian by
automatic differentiation of the whole right-hand side (``jfull``: no core/tail structure, no Gram
assembly), solves with LAPACK's dense LU (SciPy) and the Sherman–Morrison-free full matrix
I/(γh) − J − J_a ∂μ/∂x, and computes μ with numpy's eigh.  It is the fallback without a C compiler
and the independent check of the compiled engine (tests compare the two).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from .history import DenseHistory, dense_eval
from .inputs import InputAssembler
from .system import DelaySystem
from .tableau import RosenbrockTableau, StepControl

ST_RUNNING, ST_DONE, ST_MAX_STEPS, ST_DELAY_ITER, ST_NONFINITE, ST_UNDERFLOW, ST_BLOWUP = 0, 1, 2, 3, 4, 5, 6
#: a stage's verdict: the step was rejected and is retried (with the smaller step it set); no status
_AGAIN = -1


def forgetting_factor(x: np.ndarray, par: np.ndarray, layout: dict, kind: str, grad: bool = False, strict: bool = True):
    """μ = μ₀(1 − κ₀‖P⁻¹‖) of eq. (update_lambda) at the block state x, and ∂μ/∂x (if ``grad``).

    P = unpack(P_d) + s·diag(P₀); ``kind`` "spectral" (‖P⁻¹‖ = 1/λ_min(P)) or "frobenius".  A P that
    is not positive definite (a rejected trial step) raises ArithmeticError when ``strict``, else the
    formula is evaluated as it stands (SciPy's Newton iterations then see the bad value and shrink).
    """
    p = layout["p"]
    iu = np.triu_indices(p)
    pd = x[layout["pd_offset"] : layout["pd_offset"] + p * (p + 1) // 2]
    P = np.zeros((p, p))
    P[iu] = pd
    P = P + np.triu(P, 1).T
    P0 = par[layout["par_P0"] : layout["par_P0"] + p]
    s = x[layout["s_index"]]
    P[np.diag_indices(p)] += s * P0
    mu0, kap = par[layout["par_mu0"]], par[layout["par_kappa0"]]
    w2 = np.where(iu[0] == iu[1], 1.0, 2.0)
    if kind == "spectral":
        w, V = np.linalg.eigh(P)
        lam, v = w[0], V[:, 0]
        if strict and not lam > 0:
            raise ArithmeticError("P is not positive definite")
        mu = mu0 * (1 - kap / lam)
        if not grad:
            return mu, None
        g = np.zeros(x.size)
        c = mu0 * kap / lam**2
        g[layout["pd_offset"] : layout["pd_offset"] + pd.size] = c * w2 * np.outer(v, v)[iu]
        g[layout["s_index"]] = c * float(P0 @ (v * v))
        return mu, g
    Pinv = np.linalg.inv(P)
    N = np.linalg.norm(Pinv)
    mu = mu0 * (1 - kap * N)
    if not grad:
        return mu, None
    P3 = Pinv @ Pinv @ Pinv
    g = np.zeros(x.size)
    c = mu0 * kap / N
    g[layout["pd_offset"] : layout["pd_offset"] + pd.size] = c * w2 * P3[iu]
    g[layout["s_index"]] = c * float(P0 @ np.diag(P3))
    return mu, g


class PyEngine:
    """One integration of a :class:`~.system.DelaySystem` (interface of :class:`~.engine_c.CEngine`)."""

    def __init__(
        self,
        system: DelaySystem,
        tab: RosenbrockTableau,
        ctl: StepControl,
        *,
        rtol,
        atol,
        h0,
        hmax,
        t_end,
        max_steps,
        fixed_step=False,
    ):
        self.sys, self.tab, self.ctl = system, tab, ctl
        self.o = dict(rtol=rtol, atol=atol, h0=h0, hmax=hmax, t_end=t_end, max_steps=max_steps, fixed_step=fixed_step)
        self.off = system.offsets()
        self.nx = system.nx
        self.hist = [DenseHistory(b.x0) for b in system.blocks]
        self.inputs = InputAssembler(system, self.hist)
        self.x = np.concatenate([b.x0 for b in system.blocks])
        self.xprev = self.x.copy()
        self.t = 0.0
        self.h = min(h0, hmax)
        self.errold, self.hold, self.first, self.reject = 1.0, self.h, True, False
        self.bps = sorted(b for b in system.breakpoints if 0 < b < t_end) + [t_end]
        self.ib = 0
        self.status, self.fail_index, self.fail_t, self.fail_h = ST_RUNNING, -1, 0.0, 0.0
        self.stats = dict(steps=0, rejected=0, step_calls=0, delay_iterations=0, nonfinite_rejections=0, aux_failures=0)
        self.ev: list[tuple[float, int, int]] = []  # (time, block, new mode) of each event
        self.modes = [0] * len(system.blocks)
        self.gap_prev = [-1.0] * len(system.blocks)
        for i, b in enumerate(system.blocks):
            if self._events(i):
                self.gap_prev[i] = self._gap(i, b.x0)
        self.jfull = [b.lib.functions.get("jfull") for b in system.blocks]
        if any(j is None for j in self.jfull):
            raise ValueError("the Python engine needs the blocks' jfull kernels (build them uncompiled)")

    def _events(self, i):
        return self.sys.blocks[i].events and self.sys.blocks[i].lib.meta["has_event"]

    def _gap(self, i, xb):
        b = self.sys.blocks[i]
        return float(b.lib.functions["event"](xb, b.par))

    def _mu(self, i, xb, grad=False):
        b = self.sys.blocks[i]
        if not b.lib.meta["naux"] or b.aux_kind == "none":
            return 0.0, None
        return forgetting_factor(xb, b.par, b.lib.meta["aux_layout"], b.aux_kind, grad)

    def _step(self, h, Us, uds):
        """One step of every block: (x1, c3, c4, errsq) or None on a failure."""
        tab, o = self.tab, self.o
        s = tab.stages
        x1, c3, c4 = np.empty(self.nx), np.empty(self.nx), np.empty(self.nx)
        errsq = 0.0
        for i, b in enumerate(self.sys.blocks):
            sl = slice(self.off[i], self.off[i] + b.nx)
            x0 = self.x[sl]
            try:
                mu, ga = self._mu(i, x0, grad=True)
            except (ArithmeticError, np.linalg.LinAlgError):
                self.stats["aux_failures"] += 1
                return None
            f0, ft, J, Ja = (np.asarray(r, float) for r in self.jfull[i](x0, Us[i][0], b.par, mu, uds[i]))
            f0, ft = f0.ravel(), ft.ravel()
            if ga is not None:
                J = J + Ja.reshape(b.nx, -1) @ ga[None, :]
            A = np.eye(b.nx) / (tab.gamma * h) - J
            if not np.all(np.isfinite(A)):
                return None
            lu = lu_factor(A, check_finite=False)
            k = np.zeros((s, b.nx))
            for st in range(s):
                if st == 0:
                    fy = f0
                else:
                    y = x0 + tab.A[st, :st] @ k[:st]
                    try:
                        m, _ = self._mu(i, y)
                    except (ArithmeticError, np.linalg.LinAlgError):
                        self.stats["aux_failures"] += 1
                        return None
                    fy = np.asarray(b.lib.functions["rhs"](y, Us[i][tab.node[st]], b.par, m), float).ravel()
                rhs = fy + tab.D[st] * h * ft + (tab.CC[st, :st] @ k[:st]) / h
                k[st] = lu_solve(lu, rhs, check_finite=False)
            x1[sl] = x0 + tab.M @ k
            c3[sl] = tab.d3 @ k
            c4[sl] = tab.d4 @ k
            er = tab.E @ k
            sc = o["atol"] + o["rtol"] * np.maximum(np.abs(x0), np.abs(x1[sl]))
            errsq += float(np.sum((er / sc) ** 2))
        return x1, c3, c4, errsq

    def _inputs(self, t, h, ref):
        ts = t + self.tab.c * h
        Us, uds, inside = [], [], False
        for i in range(len(self.sys.blocks)):
            U, ud, ins = self.inputs.at(i, ts, ref=ref, modes=self.modes, t0=t, rates=True)
            Us.append(U)
            uds.append(ud)
            inside = inside or ins
        return Us, uds, inside

    def _set_prov(self, t, h, x1, c3, c4):
        for i, b in enumerate(self.sys.blocks):
            sl = slice(self.off[i], self.off[i] + b.nx)
            self.hist[i].prov = None if x1 is None else (t, h, np.stack([self.x[sl], x1[sl], c3[sl], c4[sl]]))

    def _fail(self, status, index):
        self.status, self.fail_index, self.fail_t, self.fail_h = status, index, self.t, self.h
        return status

    def run(self, t_stop: float) -> int:
        """Integrate until ``t_stop`` is passed (status ST_RUNNING), the end is reached or a failure: the status.

        Each step: land on the next breakpoint (:meth:`_plan`), take the step with the delayed inputs iterated
        inside it (:meth:`_attempt`), reject a non-finite or too inaccurate step (:meth:`_check`), retake it to
        end on an event (:meth:`_event_retake`), then accept it (:meth:`_accept`).
        """
        o = self.o
        if self.status != ST_RUNNING:
            return self.status
        while self.t < o["t_end"]:
            t = self.t
            if self.stats["steps"] >= o["max_steps"]:
                return self._fail(ST_MAX_STEPS, int(np.argmax(self._rel_change(self.x, self.xprev))))
            h, tbp, land = self._plan(t)
            out, err, verdict = self._attempt(t, h)
            if verdict is None:
                verdict = self._check(t, h, out, err)
            if verdict == _AGAIN:
                continue
            if verdict is not None:
                return verdict
            x1, c3, c4 = out[0], out[1], out[2]
            g1, retake = self._event_retake(h, x1, c3, c4)
            if retake is not None:
                self.h = retake * h
                continue
            verdict = self._accept(t, h, tbp if land else t + h, land, (x1, c3, c4), g1, err)
            if verdict is not None:
                return verdict
            if self.t >= t_stop:
                return ST_RUNNING
        self.status = ST_DONE
        return ST_DONE

    def _rel_change(self, x: np.ndarray, xr: np.ndarray) -> np.ndarray:
        o = self.o
        return np.abs(x - xr) / (o["atol"] + o["rtol"] * np.abs(x))

    def _plan(self, t: float) -> tuple[float, float, bool]:
        """The step from ``t``: ``(h, next breakpoint, lands on it)``; h limited by hmax and the breakpoint."""
        o, c = self.o, self.ctl
        while self.ib < len(self.bps) and self.bps[self.ib] <= t + c.bp_tol:
            self.ib += 1
        tbp = self.bps[self.ib] if self.ib < len(self.bps) else o["t_end"]
        h = min(self.h, o["hmax"])
        land = t + h >= tbp - 1e-12
        if land:
            h = tbp - t
        self.h = h
        return h, tbp, land

    def _attempt(self, t: float, h: float) -> tuple[Any, float, int | None]:
        """The step ``(out, err, verdict)``: delayed times inside it are iterated on the step's own dense output.

        ``verdict``: None (go on to the checks), :data:`_AGAIN` (the iteration did not settle: retried smaller)
        or the failure status.
        """
        c = self.ctl
        ref = t + 0.5 * h
        self._set_prov(t, h, None, None, None)
        Us, uds, inside = self._inputs(t, h, ref)
        out = self._step(h, Us, uds)
        self.stats["step_calls"] += 1
        err = np.sqrt(out[3] / self.nx) if out is not None else np.nan
        if not (inside and np.isfinite(err)):
            return out, err, None
        ok = False
        x1, c3, c4 = out[0], out[1], out[2]
        for _ in range(c.max_delay_iters):
            self._set_prov(t, h, x1, c3, c4)
            Us, uds, _ = self._inputs(t, h, ref)
            out = self._step(h, Us, uds)
            self.stats["step_calls"] += 1
            self.stats["delay_iterations"] += 1
            err = np.sqrt(out[3] / self.nx) if out is not None else np.nan
            if not np.isfinite(err):
                break
            chg = float(np.max(self._rel_change(out[0], x1)))
            x1, c3, c4 = out[0], out[1], out[2]
            if chg < c.delay_iter_tol:
                ok = True
                break
        self._set_prov(t, h, None, None, None)
        if not ok and np.isfinite(err):
            self.stats["rejected"] += 1
            self.h = h * c.delay_fail_shrink
            self.reject = True
            if self.h < c.hmin_rel * max(1.0, t):
                return out, err, self._fail(ST_DELAY_ITER, -1)
            return out, err, _AGAIN
        return out, err, None

    def _check(self, t: float, h: float, out: Any, err: float) -> int | None:
        """Reject a non-finite step or one above the tolerance: :data:`_AGAIN` (retried smaller), a failure status,
        or None (accepted so far)."""
        o, c = self.o, self.ctl
        finite = np.isfinite(err) and out is not None and np.all(np.isfinite(out[0]))
        if not finite:
            bad = np.where(~np.isfinite(out[0]))[0] if out is not None else np.array([], int)
            self.stats["nonfinite_rejections"] += 1
            self.stats["rejected"] += 1
            self.h = h * c.nonfinite_shrink
            self.reject = True
            if o["fixed_step"] or self.h < c.hmin_rel * max(1.0, t):
                return self._fail(ST_NONFINITE, int(bad[0]) if bad.size else -1)
            return _AGAIN
        x1 = out[0]
        if not o["fixed_step"] and err > 1.0:
            self.stats["rejected"] += 1
            fac = max(c.fac_min, min(c.fac_max, err ** (1.0 / (self.tab.err_order + 1)) / c.safety))
            self.h = h / fac
            self.reject = True
            if self.h < c.hmin_rel * max(1.0, t):
                return self._fail(ST_UNDERFLOW, int(np.argmax(np.abs(x1) / (np.abs(x1) + 1))))
            return _AGAIN
        return None

    def _event_retake(
        self, h: float, x1: np.ndarray, c3: np.ndarray, c4: np.ndarray
    ) -> tuple[dict[int, float], float | None]:
        """The event gaps at the step's end, and the fraction of the step to retake it with so that it ends on the
        earliest sign change inside it (None: no event inside)."""
        c = self.ctl
        g1 = {}
        smin, retake = 2.0, False
        for i, b in enumerate(self.sys.blocks):
            if not self._events(i):
                continue
            sl = slice(self.off[i], self.off[i] + b.nx)
            g1[i] = self._gap(i, x1[sl])
            crossing = (self.modes[i] == 0 and g1[i] > 0.0) or (self.modes[i] == 1 and g1[i] < 0.0)
            if crossing and h > 1e-12:

                def gs(sv, sl=sl, i=i, x1=x1, c3=c3, c4=c4):
                    return self._gap(i, dense_eval(self.x[sl], x1[sl], c3[sl], c4[sl], sv))

                g0 = gs(0.0)
                if g0 * g1[i] < 0:
                    from scipy.optimize import brentq

                    ss = brentq(gs, 0.0, 1.0, xtol=c.event_xtol)
                    if ss * h > 1e-11 and ss < 1 - 1e-9 and ss < smin:
                        smin, retake = ss, True
        return g1, (smin if retake else None)

    def _accept(
        self,
        t: float,
        h: float,
        t_new: float,
        land: bool,
        step: tuple[np.ndarray, np.ndarray, np.ndarray],
        g1: dict[int, float],
        err: float,
    ) -> int | None:
        """Accept the step: histories, blow-up check, event modes, the next step size; a failure status or None."""
        o, c = self.o, self.ctl
        x1, c3, c4 = step
        for i, b in enumerate(self.sys.blocks):
            sl = slice(self.off[i], self.off[i] + b.nx)
            self.hist[i].append(t, h, np.stack([self.x[sl], x1[sl], c3[sl], c4[sl]]))
        self.stats["steps"] += 1
        if np.any(np.abs(x1) > c.blowup):
            self.xprev, self.x, self.t = self.x, x1, t_new
            return self._fail(ST_BLOWUP, int(np.argmax(np.abs(x1))))
        self._switch_modes(g1, t_new)
        hnew = self._next_h(h, err)
        self.reject = False
        self.xprev, self.x, self.t = self.x, x1, t_new
        if land and self.ib < len(self.bps) - 1:
            self.ib += 1
        self.h = o["h0"] if o["fixed_step"] else hnew
        return None

    def _switch_modes(self, g1: dict[int, float], t_new: float) -> None:
        """Flip the mode of each block whose gap changed sign over the accepted step (an event at ``t_new``)."""
        for i in g1:
            g = g1[i]
            m = self.modes[i]
            if (m == 0 and g > -1e-9 and self.gap_prev[i] <= 0.0 and g >= self.gap_prev[i]) or (
                m == 1 and g < 1e-9 and self.gap_prev[i] >= 0.0 and g <= self.gap_prev[i]
            ):
                self.modes[i] = 1 - m
                self.ev.append((t_new, i, self.modes[i]))
            self.gap_prev[i] = g

    def _next_h(self, h: float, err: float) -> float:
        """The next step size from the accepted one's error (Gustafsson's predictive control; h itself when fixed)."""
        o, c = self.o, self.ctl
        expo = 1.0 / (self.tab.err_order + 1)
        hnew = h
        if not o["fixed_step"]:
            ef = max(err, c.err_floor)
            fac = max(c.fac_min, min(c.fac_max, ef**expo / c.safety))
            hnew = h / fac
            if not self.first:
                facp = (self.hold / h) * (ef * ef / self.errold) ** expo / c.safety
                facp = max(c.fac_min, min(c.fac_max, facp))
                hnew = h / max(fac, facp)
            self.first = False
            self.hold, self.errold = h, max(c.errold_floor, err)
            if self.reject:
                hnew = min(hnew, h)
        return hnew

    # --- the CEngine read-out interface
    def history(self, i):
        hst = self.hist[i]
        return hst.t[: hst.n].copy(), hst.h[: hst.n].copy(), hst.coef[: hst.n].copy()

    def state(self):
        return self.x.copy()

    def report_dict(self):
        return dict(
            t=self.t,
            h=self.h,
            fail_t=self.fail_t,
            fail_h=self.fail_h,
            status=self.status,
            fail_index=self.fail_index,
            nev=len(self.ev),
            **self.stats,
        )

    def events(self, n=None):
        return list(self.ev)

    def close(self):
        pass

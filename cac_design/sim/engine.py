"""The integration loop: adaptive RODAS4 steps, delayed inputs from the dense history, breakpoints, wall events.

Per step: the stage inputs u(t + c_i h) are assembled from the history at the delayed times
t + c_i h − T(t + c_i h); if any of those lies inside the current step (T(t) < c_i h, e.g. T_m ≈ 7 ms
near t = 8.5 s), the step is repeated with the inputs taken from its own dense output until the
step end changes by less than 1 % of the tolerance (fixed-point iteration, at most
``MAX_DELAY_ITERS`` passes, else the step is rejected and halved).  Step size control:
Gustafsson's predictive controller on the embedded order-3 error (err ∝ h⁴).
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from . import rodas
from .history import DenseHistory

MAX_DELAY_ITERS = 8
BLOWUP = 1e8


class SimStatus(enum.Enum):
    """Outcome of a simulation run."""

    OK = "ok"
    FAILED = "failed"


@dataclass(frozen=True, kw_only=True)
class EngineResult:
    status: SimStatus
    message: str
    t_final: float
    stats: dict = field(default_factory=dict)
    wall_time: float = 0.0
    contact_events: tuple = ()


class LoopInputs:
    """u(t) of :class:`~cac_design.sim.controllers.LoopModel`: delayed remote signals, Ṫ, F_h, contact."""

    def __init__(self, loop, history: DenseHistory, delay_m, delay_s, force, direction, scale: float):
        self.loop, self.hist = loop, history
        self.Tm, self.Ts, self.force = delay_m, delay_s, force
        self.dirv = np.asarray(direction, float) * float(scale)
        lay = loop.u_layout()
        self.n = loop.n
        self.i_s = slice(lay["qs_d"].start, lay["dqs_d"].stop)
        self.i_m = slice(lay["qm_d"].start, lay["dqm_d"].stop)
        self.i_tdm, self.i_tds = lay["Tdot_m"].start, lay["Tdot_s"].start
        self.i_fh, self.i_c = lay["Fh"], lay["contact"].start
        self._Ubuf = np.empty((5, loop.nu))
        from .delays import SinusoidDelay

        self._sin = None
        if isinstance(delay_m, SinusoidDelay) and isinstance(delay_s, SinusoidDelay):
            am, wm, pm = delay_m._a, delay_m._w, delay_m._p
            as_, ws, ps = delay_s._a, delay_s._w, delay_s._p
            W = np.concatenate([wm, ws])
            Ph = np.concatenate([pm, ps])
            Av = np.zeros((W.size, 2))
            Av[: wm.size, 0], Av[wm.size:, 1] = am, as_
            Ar = Av * W[:, None]
            Ar2 = -Av * (W**2)[:, None]
            self._sin = (W, Ph, Av, Ar, Ar2, np.array([delay_m.offset, delay_s.offset]))

    def _delayed(self, ts):
        """[x_s(t−T_s); x_m(t−T_m)] transmitted components and their d/ds at the delayed times."""
        tau_s = ts - self.Ts.value(ts)
        tau_m = ts - self.Tm.value(ts)
        k = ts.size
        if getattr(self.hist, "tx_split", None) is not None:
            v, d = self.hist.query_tx(np.concatenate([tau_s, tau_m]))
            a = self.hist.tx_split
            return tau_s, tau_m, v[:k, a:], d[:k, a:], v[k:, :a], d[k:, :a]
        vs, ds = self.hist.query(tau_s, self.loop.tx_s)
        vm, dm = self.hist.query(tau_m, self.loop.tx_m)
        return tau_s, tau_m, vs, ds, vm, dm

    def stage(self, ts: np.ndarray, ref: float, contact: float, t0: float):
        """U (nu × len(ts)) and whether a delayed time falls after t0 (inside the current step)."""
        U = np.empty((self.loop.nu, ts.size))
        tau_s, tau_m, vs, _, vm, _ = self._delayed(ts)
        U[self.i_s] = vs.T
        U[self.i_m] = vm.T
        U[self.i_tdm] = self.Tm.rate(ts)
        U[self.i_tds] = self.Ts.rate(ts)
        U[self.i_fh] = np.outer(self.dirv, self.force.scalar(ts, ref))
        U[self.i_c] = contact
        inside = bool((tau_s > t0).any() or (tau_m > t0).any())
        return U, inside

    def _pair3(self, ts):
        """(T_m, Ṫ_m, T̈_m, T_s, Ṫ_s, T̈_s) at ts; one sin/cos evaluation when both are sinusoid sums."""
        if self._sin is None:
            return (*self.Tm.eval3(ts), *self.Ts.eval3(ts))
        W, Ph, Av, Ar, Ar2, off = self._sin
        arg = np.multiply.outer(ts, W)
        arg += Ph
        sn, cs = np.sin(arg), np.cos(arg)
        v = sn @ Av
        v += off
        r = cs @ Ar
        r2 = sn @ Ar2
        return v[:, 0], r[:, 0], r2[:, 0], v[:, 1], r[:, 1], r2[:, 1]

    def stage_and_rates(self, ts: np.ndarray, ref: float, contact: float, t0: float):
        """:meth:`stage` and :meth:`rates` (at ts[0] = t0) in one pass over the history (the hot path).

        Returns U as a (len(ts), nu) array (row k = u at ts[k]), udot and the in-step flag.
        """
        Tm, dTm, ddTm, Ts, dTs, ddTs = self._pair3(ts)
        k = ts.size
        tau = np.empty(2 * k)
        np.subtract(ts, Ts, out=tau[:k])
        np.subtract(ts, Tm, out=tau[k:])
        v, d = self.hist.query_tx(tau)
        a = self.hist.tx_split
        U = self._Ubuf if self._Ubuf.shape[0] == k else np.empty((k, self.loop.nu))
        U[:, self.i_s] = v[:k, a:]
        U[:, self.i_m] = v[k:, :a]
        U[:, self.i_tdm] = dTm
        U[:, self.i_tds] = dTs
        U[:, self.i_fh] = np.multiply.outer(self.force.scalar(ts, ref), self.dirv)
        U[:, self.i_c] = contact
        ud = np.zeros(self.loop.nu)
        ud[self.i_s] = d[0, a:] * (1 - dTs[0])
        ud[self.i_m] = d[k, :a] * (1 - dTm[0])
        ud[self.i_tdm] = ddTm[0]
        ud[self.i_tds] = ddTs[0]
        fr = self.force.scalar_rate(ts[:1], ref)[0]
        if fr != 0.0:
            ud[self.i_fh] = self.dirv * fr
        inside = bool(tau.max() > t0)
        return U, ud, inside

    def rates(self, t: float, ref: float):
        """du/dt at t: d/dt x_j(t − T(t)) = ẋ_j(t − T)(1 − Ṫ), T̈, Ḟ_h; the contact flag is constant."""
        ud = np.zeros(self.loop.nu)
        tt = np.array([t])
        tdm, tds = float(self.Tm.rate(tt)[0]), float(self.Ts.rate(tt)[0])
        _, _, _, ds, _, dm = self._delayed(tt)
        ud[self.i_s] = ds[0] * (1 - tds)
        ud[self.i_m] = dm[0] * (1 - tdm)
        ud[self.i_tdm] = float(self.Tm.rate2(tt)[0])
        ud[self.i_tds] = float(self.Ts.rate2(tt)[0])
        ud[self.i_fh] = self.dirv * float(self.force.scalar_rate(tt, ref)[0])
        return ud

    def grid(self, tg: np.ndarray, contact: np.ndarray):
        """u on an output grid (after integration); the force uses the right-continuous branch."""
        U, _ = self.stage(tg, None, 0.0, np.inf)
        U[self.i_fh] = np.outer(self.dirv, self.force.scalar(tg))
        U[self.i_c] = contact
        return U


def propagated_breakpoints(base, Tm, Ts, t_end) -> list[float]:
    """Jumps of F_h at b reach the other robot when t − T(t) = b (first propagation level)."""
    out = set(float(b) for b in base if 0 < b < t_end)
    for b in list(out):
        for T in (Tm, Ts):
            g = lambda t: t - float(T.value(np.array([t]))[0]) - b  # noqa: E731 - monotone since |Ṫ| < 1
            lo, hi = b, b + 2.0 + float(T.value(np.array([b]))[0]) * 4
            if g(lo) < 0 < g(hi):
                tb = brentq(g, lo, hi, xtol=1e-13)
                if tb < t_end:
                    out.add(tb)
    return sorted(out)



def _stage_inputs(inputs, fast: bool, ts, ref, contact, t):
    """Delayed inputs at the stage times ``ts`` and their rates; ``inside``: a delayed time falls in the step."""
    if fast:
        return inputs.stage_and_rates(ts, ref, contact, t)
    U, inside = inputs.stage(ts, ref, contact, t)
    return U, inputs.rates(t, ref), inside

def integrate(step_fn, loop, inputs: LoopInputs, hist: DenseHistory, *, t_end: float, rtol: float, atol: float,
              h0: float, hmax: float, max_steps: int, breakpoints=(), wall: bool = False, gap_fn=None,
              progress=None) -> EngineResult:
    """Integrate the loop from the history's rest state to ``t_end``; the history is filled in place.

    Returns an :class:`EngineResult`; a failure (non-finite values, blow-up, step-size underflow,
    too many steps, a delayed-input iteration that does not converge) stops the run with status
    FAILED and a message naming the time and the signal, keeping everything computed so far.
    """
    wall_t0 = time.perf_counter()
    if not isinstance(step_fn, StepCaller):
        step_fn = StepCaller(step_fn)
    fast = getattr(hist, "tx_split", None) is not None
    x = hist.x_rest.copy()
    t = 0.0
    h = min(h0, hmax)
    bps = [b for b in sorted(breakpoints) if 0 < b < t_end] + [t_end]
    ib = 0
    stats = dict(steps=0, rejected=0, step_calls=0, delay_iterations=0, nonfinite_rejections=0)
    names = loop.state_names
    contact = 0.0
    gap_prev = float(gap_fn(x)) if wall else -1.0
    events = []
    errold, hold, first, reject = 1.0, h, True, False
    hmin_abs = 1e-14
    msg = ""
    last_prog = 0.0

    def fail(text):
        return EngineResult(status=SimStatus.FAILED, message=text, t_final=t, stats=stats,
                            wall_time=time.perf_counter() - wall_t0, contact_events=tuple(events))

    x_prev = x.copy()
    while t < t_end:
        if stats["steps"] >= max_steps:
            rate = np.abs(x - x_prev) / (atol + rtol * np.abs(x))
            return fail(f"too many steps ({max_steps}) before t = {t:.6g} s (integrator.max_steps); fastest-changing "
                        f"signal '{names[int(np.argmax(rate))]}' (h = {h:.3g} s)")
        while ib < len(bps) and bps[ib] <= t + 1e-13:
            ib += 1
        tb = bps[ib] if ib < len(bps) else t_end
        h = min(h, hmax)
        land = t + h >= tb - 1e-12
        if land:
            h = tb - t
        ref = t + 0.5 * h
        ts = t + rodas.C * h
        hist.set_provisional(None)
        U, udot, inside = _stage_inputs(inputs, fast, ts, ref, contact, t)
        x1, err, c3, c4, ev = _call(step_fn, x, h, U, udot, rtol, atol)
        stats["step_calls"] += 1
        if inside and np.isfinite(err):
            ok = False
            for _ in range(MAX_DELAY_ITERS):
                hist.set_provisional((t, h, x, x1, c3, c4))
                U, udot, _ = _stage_inputs(inputs, fast, ts, ref, contact, t)
                x1n, err, c3, c4, ev = _call(step_fn, x, h, U, udot, rtol, atol)
                stats["step_calls"] += 1
                stats["delay_iterations"] += 1
                chg = np.max(np.abs(x1n - x1) / (atol + rtol * np.abs(x1n)))
                x1 = x1n
                if chg < 1e-2:
                    ok = True
                    break
            hist.set_provisional(None)
            if not ok:
                stats["rejected"] += 1
                h *= 0.5
                reject = True
                if h < hmin_abs * max(1.0, t):
                    return fail(f"delayed-input iteration did not converge at t = {t:.9g} s "
                                f"(delay shorter than the step; step size underflow)")
                continue
        finite = np.isfinite(err) and np.all(np.isfinite(x1))
        if not finite:
            stats["nonfinite_rejections"] += 1
            stats["rejected"] += 1
            bad = np.where(~np.isfinite(x1))[0]
            h *= 0.25
            reject = True
            if h < hmin_abs * max(1.0, t):
                sig = names[bad[0]] if bad.size else "error estimate"
                return fail(f"non-finite value of '{sig}' at t = {t:.9g} s (step size underflow)")
            continue
        if err > 1.0:
            stats["rejected"] += 1
            fac = max(1 / 6, min(5.0, err**0.25 / 0.9))
            h = h / fac
            reject = True
            if h < hmin_abs * max(1.0, t):
                sc = np.abs(x1) + 1.0
                return fail(f"step size underflow at t = {t:.9g} s (h = {h:.3g} s); largest state "
                            f"'{names[int(np.argmax(np.abs(x1) / sc))]}'")
            continue
        # wall contact switching: locate y = wall position on the step's dense output
        if wall:
            g1 = float(ev)
            crossing = (contact == 0.0 and g1 > 0.0) or (contact == 1.0 and g1 < 0.0)
            if crossing and h > 1e-12:
                def gs(s, x1=x1, c3=c3, c4=c4):
                    return float(gap_fn(rodas.dense_eval(x, x1, c3, c4, s)))
                if gs(0.0) * g1 < 0:
                    s_star = brentq(gs, 0.0, 1.0, xtol=1e-12)
                    if s_star * h > 1e-11 and s_star < 1 - 1e-9:
                        h = s_star * h
                        continue  # retake the step so that it ends on the contact surface
        # accept
        hist.append(t, h, x, x1, c3, c4)
        t_new = tb if land else t + h
        stats["steps"] += 1
        big = np.abs(x1) > BLOWUP
        if big.any():
            t = t_new
            x = x1
            return fail(f"blow-up: |{names[int(np.argmax(np.abs(x1)))]}| > {BLOWUP:g} at t = {t:.9g} s")
        if wall:
            g1 = float(ev)
            if (contact == 0.0 and g1 > -1e-9 and gap_prev <= 0.0 and g1 >= gap_prev) or \
               (contact == 1.0 and g1 < 1e-9 and gap_prev >= 0.0 and g1 <= gap_prev):
                if (contact == 0.0 and g1 > -1e-9) or (contact == 1.0 and g1 < 1e-9):
                    contact = 1.0 - contact
                    events.append((t_new, "contact" if contact else "release"))
            gap_prev = g1
        # step size proposal (Gustafsson predictive control)
        fac = max(1 / 6, min(5.0, max(err, 1e-10) ** 0.25 / 0.9))
        hnew = h / fac
        if not first:
            facp = (hold / h) * (max(err, 1e-10) ** 2 / errold) ** 0.25 / 0.9
            facp = max(1 / 6, min(5.0, facp))
            hnew = h / max(fac, facp)
        first = False
        hold, errold = h, max(0.01, err)
        if reject:
            hnew = min(hnew, h)
        reject = False
        t, x, x_prev = t_new, x1, x
        if land and ib < len(bps) - 1:
            ib += 1
        h = hnew
        if progress is not None and t - last_prog > 0.05:
            progress(t)
            last_prog = t
    return EngineResult(status=SimStatus.OK, message=msg, t_final=t, stats=stats,
                        wall_time=time.perf_counter() - wall_t0, contact_events=tuple(events))


class StepCaller:
    """Low-overhead numeric evaluation of the step Function through CasADi's FunctionBuffer.

    Arguments and results live in preallocated NumPy arrays (matrices column-major), which
    removes the ~50 µs of per-call conversion that a plain ``Function.__call__`` costs.
    """

    def __init__(self, fun):
        self.fun = fun
        nx = fun.size1_in(0)
        nu = fun.size1_in(2)
        self.x0 = np.zeros(nx)
        self.h = np.zeros(1)
        self.U = np.zeros((5, nu))  # C-order (5, nu) == column-major (nu, 5)
        self.ud = np.zeros(nu)
        self.rtol = np.zeros(1)
        self.atol = np.zeros(1)
        self.out = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        self.buf, self.ev = fun.buffer()
        for i, a in enumerate((self.x0, self.h, self.U, self.ud, self.rtol, self.atol)):
            self.buf.set_arg(i, memoryview(a))
        for i, o in enumerate(self.out):
            self.buf.set_res(i, memoryview(o))

    def __call__(self, x, h, U, udot, rtol, atol):
        self.x0[:] = x
        self.h[0] = h
        if U.shape == self.U.shape:
            self.U[:] = U  # rows = stage times
        else:
            self.U[:] = U.T
        self.ud[:] = udot
        self.rtol[0] = rtol
        self.atol[0] = atol
        self.ev()
        o = self.out
        return o[0].copy(), float(o[1][0]), o[2].copy(), o[3].copy(), (float(o[4][0]) if len(o) > 4 else 0.0)


def _call(step_fn, x, h, U, udot, rtol, atol):
    if isinstance(step_fn, StepCaller):
        return step_fn(x, h, U, udot, rtol, atol)
    if U.shape[0] == 5 and U.shape[1] != 5:
        U = U.T
    r = step_fn(x, h, U, udot, rtol, atol)
    x1 = np.asarray(r[0]).ravel()
    err = float(r[1])
    c3 = np.asarray(r[2]).ravel()
    c4 = np.asarray(r[3]).ravel()
    ev = float(r[4]) if len(r) > 4 else 0.0
    return x1, err, c3, c4, ev

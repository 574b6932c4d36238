"""What one run of a study reports: its measures (a table row) and its observed behaviour.

The measures are those of a single simulation (:mod:`cac_design.sim.measure`, the same formulas from
:mod:`cac_design.analysis.metrics` on the same 1 ms grid of the dense output, so a batch's Δ_p equals
``simulate(...).summary["Delta_J"]["Delta_p"]`` exactly), computed without the output grids a
trajectory file needs.  The observed behaviour classifies the end of the run against the Theorem's
limit (q_m − q_s → 0, q̇_m, q̇_s → 0):

- ``settled``: in the second half of the quiet window (after the operator's force and its delayed echo
  have ended) the synchronisation error ‖q_m − q_s‖∞ and the velocities ‖q̇_i‖∞ stay below
  :attr:`ObservedCriteria.settle_q` and :attr:`ObservedCriteria.settle_v`;
- ``decaying``: not settled, but each envelope (the synchronisation error's and the velocities') that is
  not yet below its tolerance is, over the second half of the quiet window, below its value over the first
  half divided by :attr:`ObservedCriteria.growth`: converging, more slowly than the horizon shows;
- ``growing``: the envelope of the synchronisation error or of the velocities over the second half of the
  quiet window exceeds that over the first half by more than :attr:`ObservedCriteria.growth`: an
  instability in progress, caught within the horizon;
- ``bounded``: none of these (still moving at the horizon, neither clearly decaying nor growing);
- ``diverged``: the integrator stopped on a blow-up (a state beyond 10⁸) or a non-finite value;
- ``failed``: the integrator stopped for a numerical reason (too many steps, step-size underflow, a
  delayed-input iteration that did not converge): no verdict on the loop;
- ``undecided``: the horizon leaves no quiet window (the operator's force, or its echo through the slower
  channel, lasts into the horizon's last quarter): no verdict either.

The quiet window starts when a pulse (or a recorded force) has ended and its echo has crossed both
channels; a force that never ends (step, ramp, sine) is judged over the second half of the horizon, under
the force.

Observed *unstable* means ``growing`` or ``diverged``; *stable* means ``settled`` or ``decaying``.  A finite horizon can
only ever give evidence: a ``bounded`` run may settle later, and a slowly growing one may look bounded.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis import metrics


class Behaviour(enum.Enum):
    """Observed behaviour of a run at the end of its horizon (see the module docstring).

    Examples
    --------
    >>> Behaviour("growing").unstable, Behaviour.SETTLED.unstable, Behaviour.DECAYING.stable, Behaviour.FAILED.decided
    (True, False, True, False)
    """

    SETTLED = "settled"
    DECAYING = "decaying"
    BOUNDED = "bounded"
    GROWING = "growing"
    DIVERGED = "diverged"
    FAILED = "failed"
    UNDECIDED = "undecided"

    @property
    def unstable(self) -> bool:
        return self in (Behaviour.GROWING, Behaviour.DIVERGED)

    @property
    def stable(self) -> bool:
        """Observed stable: settled, or decaying towards the Theorem's limit."""
        return self in (Behaviour.SETTLED, Behaviour.DECAYING)

    @property
    def decided(self) -> bool:
        """Whether the run says anything about the loop (a numerical failure or a missing quiet window does not)."""
        return self not in (Behaviour.FAILED, Behaviour.UNDECIDED)

    @property
    def severity(self) -> int:
        """Order for "the worst behaviour observed": settled < decaying < bounded < growing < diverged."""
        return {"failed": -1, "undecided": -1, "settled": 0, "decaying": 1, "bounded": 2, "growing": 3, "diverged": 4}[
            self.value
        ]


def _why(default: Any, reason: str) -> Any:
    return field(default=default, metadata={"reason": reason})


@dataclass(frozen=True, kw_only=True)
class ObservedCriteria:
    """Thresholds of the observed behaviour and of the synchronisation time (each with its reason).

    Examples
    --------
    >>> ObservedCriteria().growth, ObservedCriteria(settle_q=1e-4).settle_q
    (1.5, 0.0001)
    """

    sync_tol: float = _why(1e-2, "synchronised when |q_m - q_s| <= 0.01 rad (0.57 deg) on every joint, and staying so")
    settle_q: float = _why(
        1e-3, "settled: |q_m - q_s| <= 1e-3 rad at the end, two orders below the motion (~0.1-1 rad)"
    )
    settle_v: float = _why(1e-3, "settled: |dq| <= 1e-3 rad/s at the end")
    growth: float = _why(
        1.5,
        "growing: the envelope rises by > 50 % from one half of the quiet window to the next "
        "(decaying: it falls by more than this factor); a steady oscillation stays within, an "
        "exponential instability rises above within a few periods",
    )
    floor: float = _why(
        1e-6,
        "envelopes are compared as (B + floor)/(A + floor): below the integrator's atol (1e-6) differences are noise",
    )

    def __post_init__(self) -> None:
        from ..errors import InputError

        for name in ("sync_tol", "settle_q", "settle_v", "floor"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"criteria.{name}", v, "must be a finite number > 0")
        if not (math.isfinite(self.growth) and self.growth > 1.0):
            raise InputError("criteria.growth", self.growth, "must be a finite number > 1")

    def as_dict(self) -> dict:
        import dataclasses

        return {
            f.name: {"value": getattr(self, f.name), "reason": f.metadata.get("reason", "")}
            for f in dataclasses.fields(self)
        }


#: integrator failures that mean the loop's states ran away (the others are numerical)
DIVERGENCE_KINDS = ("blowup", "nonfinite")


#: the quiet window must be at least this fraction of the horizon
QUIET_FRACTION = 0.25


def force_end(scenario, force=None) -> float | None:
    """When the operator's force ends for good (s): 0 without a force, None if it never ends (step, ramp, sine).

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.spec.scenario import OperatorSpec
    >>> force_end(cd.scenario("A")), force_end(cd.scenario("A", operator=OperatorSpec(kind="step")))
    (8.0, None)
    """
    op = scenario.operator
    if op.kind == "none" or scenario.force_scale == 0.0 or (op.kind != "recorded" and op.amplitude == 0.0):
        return 0.0
    if op.kind == "pulse":
        return op.onset + op.duration
    if op.kind == "recorded":
        return float(force.times[-1]) if force is not None else None
    return None


def quiet_time(scenario, h_max: float, force=None) -> float | None:
    """Start of the quiet window: the force's end plus its echo ``h_max``; H/2 for a force that never ends;
    None when fewer than :data:`QUIET_FRACTION` of the horizon would remain (no verdict possible).

    Examples
    --------
    >>> import cac_design as cd
    >>> quiet_time(cd.scenario("A"), 1.2), quiet_time(cd.scenario("A", horizon=10.0), 1.2)   # pulse on [2, 8] s
    (9.2, None)
    """
    H = scenario.horizon
    end = force_end(scenario, force)
    if end is None:
        return 0.5 * H
    t_q = end + h_max
    return t_q if t_q <= (1.0 - QUIET_FRACTION) * H else None


def require_quiet_window(scenario, h_max: float, force=None) -> None:
    """Raise :class:`~cac_design.errors.InputError` (naming ``scenario.horizon``) if no verdict is possible.

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.errors import InputError
    >>> try:
    ...     require_quiet_window(cd.scenario("A", horizon=10.0), 1.2)    # the pulse ends at 8 s, its echo at 9.2 s
    ... except InputError as e:
    ...     print(e.field, "|", e.reason.split(", so ")[1])
    scenario.horizon | the horizon must be at least 12.27 s
    """
    if quiet_time(scenario, h_max, force) is None:
        from ..errors import InputError

        end = force_end(scenario, force) or 0.0
        need = (end + h_max) / (1.0 - QUIET_FRACTION)
        raise InputError(
            "scenario.horizon",
            scenario.horizon,
            f"leaves no quiet window to judge the loop: the operator's force ends at {end:g} s and its "
            f"echo arrives by {end + h_max:g} s, so the horizon must be at least {need:.4g} s",
        )


def _envelope(tf: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    m = (tf >= lo) & (tf <= hi)
    return float(np.max(y[m])) if m.any() else math.nan


def classify(
    t: np.ndarray,
    esync: np.ndarray,
    vel: np.ndarray,
    t_quiet: float | None,
    horizon: float,
    criteria: ObservedCriteria,
    *,
    ok: bool = True,
    failure: str | None = None,
) -> tuple[Behaviour, float, float, float]:
    """The observed behaviour from the synchronisation error ‖q_m − q_s‖∞ and the speed max_i ‖q̇_i‖∞ on ``t``.

    Returns (behaviour, growth, B_e, B_v): B_x is the envelope (maximum) of x over the second half of the quiet
    window [t_quiet, horizon], A_x over its first half, and growth = log max_x (B_x + floor)/(A_x + floor)
    (+∞ for a divergence, NaN for a numerical failure); ``t_quiet`` None means no quiet window (``undecided``).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 20.0, 2001)
    >>> osc = np.abs(np.sin(3 * t))
    >>> classify(t, 1e-2 * np.exp(0.3 * t) * osc, 0 * t, 6.0, 20.0, ObservedCriteria())[0].value
    'growing'
    >>> classify(t, 1e-2 * np.exp(-0.9 * t) * osc, 1e-3 * np.exp(-t), 6.0, 20.0, ObservedCriteria())[0].value
    'settled'
    >>> classify(t, 1e-1 * np.exp(-0.2 * t) * osc, 0 * t, 6.0, 20.0, ObservedCriteria())[0].value   # slower
    'decaying'
    >>> classify(t, 1e-2 * osc, 0 * t, 6.0, 20.0, ObservedCriteria())[0].value      # a steady oscillation
    'bounded'
    >>> classify(t, osc, osc, 6.0, 20.0, ObservedCriteria(), ok=False, failure="blowup")[0].value
    'diverged'
    """
    if not ok:
        if failure in DIVERGENCE_KINDS:
            return Behaviour.DIVERGED, math.inf, math.nan, math.nan
        return Behaviour.FAILED, math.nan, math.nan, math.nan
    if t_quiet is None:
        return Behaviour.UNDECIDED, math.nan, math.nan, math.nan
    cr = criteria
    mid = 0.5 * (t_quiet + horizon)
    a_e, b_e = _envelope(t, esync, t_quiet, mid), _envelope(t, esync, mid, horizon)
    a_v, b_v = _envelope(t, vel, t_quiet, mid), _envelope(t, vel, mid, horizon)
    f = cr.floor
    ratios = [(b + f) / (a + f) for a, b in ((a_e, b_e), (a_v, b_v))]
    growth = float(math.log(max(ratios)))
    growing = any(rt > cr.growth and b > tol for rt, b, tol in zip(ratios, (b_e, b_v), (cr.settle_q, cr.settle_v)))
    if b_e <= cr.settle_q and b_v <= cr.settle_v:
        return Behaviour.SETTLED, growth, b_e, b_v
    if growing:
        return Behaviour.GROWING, growth, b_e, b_v
    if all(b <= tol or rt < 1.0 / cr.growth for rt, b, tol in zip(ratios, (b_e, b_v), (cr.settle_q, cr.settle_v))):
        return Behaviour.DECAYING, growth, b_e, b_v
    return Behaviour.BOUNDED, growth, b_e, b_v


def history_values(hist, tau: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Components ``idx`` of a finished :class:`~cac_design.sim.history.DenseHistory` at the times ``tau``.

    The numbers of ``hist.evaluate(tau, idx)``, bit for bit (the same step lookup and continuous extension,
    :func:`~cac_design.sim.history.dense_eval`), gathering the few components first: twice as fast on long grids.

    Examples
    --------
    >>> import numpy as np, cac_design as cd
    >>> from cac_design.sim.run import resolve, build, integrate
    >>> h = integrate(build(resolve(cd.scenario("A", horizon=2.0)))).histories[0]
    >>> tau = np.linspace(-0.5, 2.0, 1001)
    >>> bool(np.array_equal(history_values(h, tau, np.array([0, 1])), h.evaluate(tau, np.array([0, 1]))))
    True
    """
    from ..sim.history import dense_eval

    tau = np.asarray(tau, float).ravel()
    idx = np.asarray(idx, int)
    n = hist.n
    val = np.empty((tau.size, idx.size))
    pre = tau <= 0.0
    if n == 0:
        pre[:] = True
    val[pre] = hist.x_rest[idx]
    post = ~pre
    if post.any():
        tq = tau[post]
        k = np.clip(np.searchsorted(hist.t[:n], tq, side="right") - 1, 0, n - 1)
        h = hist.h[k][:, None]
        s = (tq - hist.t[k])[:, None] / h
        c = hist.coef[:n][:, :, idx][k]
        val[post] = dense_eval(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s)
    return val


def torque_columns(built, sol) -> dict[str, float]:
    """The actuators' columns of a run's row: peak |τ| per side and per joint, the time at the effort limit.

    On the output grid (``output.dt``, as :func:`cac_design.simulate` reports them in ``summary.actuators``):
    ``peak_tau_m``, ``peak_tau_s`` (N m: max over the joints and over [0, t_final] of the commanded |τ_ij|) and
    ``peak_tau_m_j``, ``peak_tau_s_j`` per joint j.  With ``[actuators] saturate`` on, also ``sat_frac_m_j``,
    ``sat_frac_s_j`` (fraction of [0, t_final] during which joint j's command lies beyond its effort limit, so that
    the plant receives the limit: the trapezoid integral of the indicator |τ_ij| > effort_ij over t_final) and
    ``sat_frac_m``, ``sat_frac_s`` (the same for "some joint of the side is at its limit").  A run that stopped early
    reports them over the part it computed.  The commanded torque is the controller's law, eqs. (taum), (taus);
    saturated, the applied one is that command clipped at the limits (the Theorem does not cover that loop).

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.sim.run import resolve, build, integrate
    >>> b = build(resolve(cd.scenario("A", horizon=2.0)))
    >>> cols = torque_columns(b, integrate(b))
    >>> sorted(cols)[:3], cols["peak_tau_m"] == max(cols["peak_tau_m_1"], cols["peak_tau_m_2"])
    (['peak_tau_m', 'peak_tau_m_1', 'peak_tau_m_2'], True)
    """
    from ..sim.measure import actuator_report, commanded_torques, output_grid

    tg, _, Yb = output_grid(built, sol)
    taus = (commanded_torques(built, Yb[0]), commanded_torques(built, Yb[1]))
    act = actuator_report(built, tg, taus)
    out: dict[str, float] = {}
    span = float(tg[-1] - tg[0]) if tg.size > 1 else 0.0
    sat = built.resolved.scenario.actuators.saturate
    for (side, tag), tau, lim in zip((("master", "m"), ("slave", "s")), taus, built.resolved.effort):
        peaks = act["peak_torque"][side]
        out[f"peak_tau_{tag}"] = float(max(peaks))
        out.update({f"peak_tau_{tag}_{j + 1}": float(v) for j, v in enumerate(peaks)})
        if not sat:
            continue
        frac = [v / span if span > 0 else 0.0 for v in act["saturated_time"][side]]
        anyj = np.any(np.abs(tau) > np.asarray(lim)[None, :], axis=1).astype(float)
        out[f"sat_frac_{tag}"] = float(metrics.trapezoid(tg, anyj) / span) if span > 0 else 0.0
        out.update({f"sat_frac_{tag}_{j + 1}": float(v) for j, v in enumerate(frac)})
    return out


def run_measures(
    built, sol, criteria: ObservedCriteria | None = None, *, dt: float | None = None, torques: bool = True
) -> dict[str, Any]:
    """The measures of an integrated run (a flat dict: one table row) and its :class:`Behaviour`.

    Columns: ``status``, ``behaviour``, ``message``, ``t_final``, ``steps``; per joint ``Delta_p_i`` (the
    paper's Δ_J, position part) and ``robust_i`` (the relative L¹ tracking error, by the simulator's quadrature without its error estimate); ``rms_tracking`` (rad,
    RMS over [0, H] of ‖q_m(t − T_m) − q_s(t)‖); ``max_sync_error`` (max over t and joints of |q_m − q_s|);
    ``t_sync``; ``h_m_run``, ``d_m_run``, ``T_min_m_run`` (and ``_s_``: the delays' bounds on the horizon);
    ``t_conv_m``, ``t_conv_s`` (‖θ̃‖/‖θ‖ below ``output.convergence_threshold`` for good); ``theta_err_m``,
    ``theta_err_s`` (final relative errors); ``lmin_Pd_m``, ``lmin_Pd_s`` (λ_min of the data part P_d at the
    end; proposed controller); ``growth`` (log of the larger envelope ratio of the quiet window's halves; +inf
    when diverged); ``final_sync_error``, ``final_velocity``.  Integrals over a run that stopped early are NaN
    (they would cover a shorter horizon).  With ``torques`` (the default) the actuators' columns of
    :func:`torque_columns` follow: ``peak_tau_m``, ``peak_tau_s`` and per joint ``peak_tau_m_j``, ``peak_tau_s_j``
    (N m), and with ``[actuators] saturate`` on the fractions of time at the effort limit ``sat_frac_m(_j)``,
    ``sat_frac_s(_j)``.

    ``dt`` is the grid of the integrals and convergence times (default ``output.metrics_dt``, the grid of
    :func:`cac_design.sim.measure.measure`; searches, which only rank runs, pass a coarser one); the
    synchronisation error, the speed, ``t_sync`` and the behaviour are read on the output grid
    (``output.dt``, or ``dt`` if coarser).

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.sim.run import resolve, build, integrate
    >>> b = build(resolve(cd.scenario("A")))
    >>> row = run_measures(b, integrate(b))
    >>> dj = cd.simulate(cd.scenario("A")).summary["Delta_J"]["Delta_p"]     # the same numbers as simulate()
    >>> row["behaviour"], row["status"], row["Delta_p_1"] == dj[0]
    ('settled', 'ok', True)
    """
    from ..sim.run import failure_message

    cr = criteria or ObservedCriteria()
    r = built.resolved
    sc = r.scenario
    n = r.models[0].dof
    t_final = float(sol.t_final)
    H = sc.horizon
    ok = sol.status.value == "ok"
    kind = sol.failure[0] if sol.failure is not None else None
    # the same grid and formulas as cac_design.sim.measure
    tf = np.arange(0.0, t_final + 1e-12, sc.output.metrics_dt if dt is None else dt)
    if tf.size < 2:
        tf = np.array([0.0, max(t_final, 1e-12)])
    dp, rob, track, em, es = _tracking_measures(built, sol, tf, ok)
    tc, esync, vel = _sync_signals(built, sol, tf, t_final)
    thr = sc.output.convergence_threshold
    row: dict[str, Any] = {
        "status": sol.status.value,
        "message": failure_message(built, sol),
        "t_final": t_final,
        "steps": int(sol.stats["steps"]),
    }
    for tag, b in zip(("m", "s"), r.bounds):  # the delays' bounds measured on the horizon
        row[f"h_{tag}_run"], row[f"d_{tag}_run"], row[f"T_min_{tag}_run"] = float(b.h), float(b.d), float(b.t_min)
    nan = math.nan
    for i in range(n):
        row[f"Delta_p_{i + 1}"] = float(dp[i]) if ok else nan
        row[f"robust_{i + 1}"] = float(rob[i]) if ok else nan
    row["rms_tracking"] = track if ok else nan
    row["max_sync_error"] = float(np.max(esync))
    tsync = metrics.convergence_time(tc, esync, cr.sync_tol)
    tcm = metrics.convergence_time(tf, em, thr)
    tcs = metrics.convergence_time(tf, es, thr)
    row["t_sync"] = tsync if (ok and tsync is not None) else nan
    row["t_conv_m"] = tcm if (ok and tcm is not None) else nan
    row["t_conv_s"] = tcs if (ok and tcs is not None) else nan
    row["theta_err_m"] = float(em[-1])
    row["theta_err_s"] = float(es[-1])
    row["lmin_Pd_m"], row["lmin_Pd_s"] = _lmin_pd(built, sol, t_final) if r.controller.kind == "cac" else (nan, nan)
    # behaviour
    t_q = quiet_time(sc, max(b.h for b in r.bounds), r.force)
    beh, growth, b_e, b_v = classify(tc, esync, vel, t_q, H, cr, ok=ok, failure=kind)
    row["final_sync_error"] = b_e if ok else nan
    row["final_velocity"] = b_v if ok else nan
    row["growth"] = growth
    row["behaviour"] = beh.value
    if torques:
        row.update(torque_columns(built, sol))
    return row


def _tracking_measures(built, sol, tf: np.ndarray, ok: bool) -> tuple[Any, list[float], float, Any, Any]:
    """On the measures' grid ``tf``: Δ_p per joint, the robust measure per joint, the RMS tracking error and the
    relative parameter errors of both sides (as simulate computes them)."""
    r = built.resolved
    n = r.models[0].dof
    sl = built.slices
    offs = built.system.offsets()
    Tm, _ = r.delays
    qi = np.arange(n)
    h0, h1 = sol.histories
    th = np.arange(sl["th_m"].start, sl["th_m"].stop)
    ths = np.arange(sl["th_s"].start - offs[1], sl["th_s"].stop - offs[1])
    # the measures' grid: q_m(t − T_m), q_s and the estimates (Δ_p, R_p, convergence times as simulate computes them)
    qm_del = history_values(h0, tf - Tm.value(tf), qi)
    Xs = history_values(h1, tf, np.r_[qi, ths])
    thm = history_values(h0, tf, th)
    qs_f = Xs[:, :n]
    dp = metrics.trapezoid(tf, metrics.delta_p(qm_del, qs_f))
    if ok:  # the simulator's robust measure (event-located Gauss-Legendre), without its error estimate
        from ..sim.measure import LoopSignals, tracking_measures

        rob = [m.weighted for m in tracking_measures(LoopSignals(built, sol), full=False, refine=False)["position"]]
    else:
        rob = [math.nan] * n
    track = float(np.sqrt(metrics.trapezoid(tf, np.sum((qm_del - qs_f) ** 2, axis=1)) / max(tf[-1], 1e-300)))
    thm_true, ths_true = r.plant_theta
    em = metrics.parameter_error(thm, thm_true) / np.linalg.norm(thm_true)
    es = metrics.parameter_error(Xs[:, n:], ths_true) / np.linalg.norm(ths_true)
    return dp, rob, track, em, es


def _sync_signals(built, sol, tf: np.ndarray, t_final: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Synchronisation error and speed on the output grid (both blocks start with q, dq): ``(t, |e|, |dq|)``."""
    sc = built.resolved.scenario
    n = built.resolved.models[0].dof
    h0, h1 = sol.histories
    tc = np.arange(0.0, t_final + 1e-12, max(sc.output.dt, tf[1] - tf[0]))
    if tc.size < 2:
        tc = tf
    qdm = history_values(h0, tc, np.arange(2 * n))
    qds = history_values(h1, tc, np.arange(2 * n))
    esync = np.max(np.abs(qdm[:, :n] - qds[:, :n]), axis=1)
    vel = np.maximum(np.max(np.abs(qdm[:, n:]), axis=1), np.max(np.abs(qds[:, n:]), axis=1))
    return tc, esync, vel


def _lmin_pd(built, sol, t_final: float) -> tuple[float, float]:
    """λ_min of the data part P_d of P on each side at the end of the run (the excitation diagnostic)."""
    from ..sim.controllers import unpack_sym_np

    r, sl, offs = built.resolved, built.slices, built.system.offsets()
    h0, h1 = sol.histories
    xm = history_values(h0, np.array([t_final]), np.arange(h0.nx))[0]
    xs = history_values(h1, np.array([t_final]), np.arange(h1.nx))[0]
    pm, ps = r.models[0].n_params, r.models[1].n_params
    lm = float(np.linalg.eigvalsh(unpack_sym_np(xm[sl["Pd_m"]][None, :], pm)[0])[0])
    xs_pd = xs[sl["Pd_s"].start - offs[1] : sl["Pd_s"].stop - offs[1]]
    return lm, float(np.linalg.eigvalsh(unpack_sym_np(xs_pd[None, :], ps)[0])[0])


__all__ = [
    "Behaviour",
    "DIVERGENCE_KINDS",
    "ObservedCriteria",
    "QUIET_FRACTION",
    "classify",
    "force_end",
    "history_values",
    "quiet_time",
    "require_quiet_window",
    "run_measures",
    "torque_columns",
]

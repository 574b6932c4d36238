"""What one simulated run shows, as plain numbers: the evidence the paper's claims are judged on.

:func:`run_evidence` reads a run's dense histories directly (no trajectory tables), so that a sensitivity
study of hundreds of runs and the reproduction's own runs compute every verdict from the same numbers.
"""

from __future__ import annotations

import numpy as np

from ..analysis import metrics
from ..sim.measure import LoopSignals, excitation, tracking_measures

#: grid of the time-domain evidence (synchronisation and convergence times, maxima), s
EVIDENCE_DT = 1e-3
#: max_i |q_m^i(t) − q_s^i(t)| below this for good counts as synchronised (rad): the two curves of a joint-position
#: figure spanning about 1 rad are then within a line width of each other
SYNC_TOL = 0.01
#: ||θ̃||/||θ|| below this for good counts as converged: the estimates then lie within 5 % of the parameters'
#: scale, as close as a figure of θ̂ against θ (the paper's Figs. theta_m_free…) shows
CONV_TOL = 0.05


def settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float | None:
    """First time after which ``err`` stays below ``tol`` to the end (None if it is above at the end)."""
    bad = np.nonzero(~(np.asarray(err) < tol))[0]
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


#: step of the uniform grid on which the paper's Δ_J is evaluated by the trapezoidal rule, as in its Table (s)
GRID_DT = 1e-3


def grid_delta_j(sig: LoopSignals, t_end: float) -> dict:
    """The paper's Δ_J by the composite trapezoidal rule on the uniform :data:`GRID_DT` grid, per joint:
    ``position`` (Δ_p), ``force`` (Δ_f as printed, |F_m − F_s(t − T_s)|) and ``force_reflection``
    (|F_m + F_s(t − T_s)|); the force entries are None without a wall.  A grid-dependent number where Δ_J is
    not integrable (the report's grid-convergence table shows by how much)."""
    tf = np.arange(0.0, t_end + 1e-12, GRID_DT)
    u, qs = sig.positions(tf)
    out: dict = {
        "position": [float(x) for x in metrics.trapezoid(tf, metrics.delta_p(u, qs))],
        "force": None,
        "force_reflection": None,
    }
    if sig.wall:
        fm, fs = sig.forces(tf)
        out["force"] = [float(x) for x in metrics.trapezoid(tf, metrics.delta_f(fm, fs))]
        out["force_reflection"] = [float(x) for x in metrics.trapezoid(tf, metrics.ratio(fm + fs, fs))]
    return out


def _travel(t: np.ndarray, tips: dict, contact: float | None, release: float | None) -> dict | None:
    """Per side, the largest distance (m) of the tip from its position at the first contact, up to the release."""
    if contact is None or release is None or contact >= release:
        return None
    k0 = int(np.searchsorted(t, contact))
    k1 = int(np.searchsorted(t, release, side="right"))
    return {side: float(np.linalg.norm(p[k0:k1] - p[k0], axis=1).max()) for side, p in tips.items()}


def run_evidence(built, sol, *, excitation_final: bool = True, diagnostics: bool = False, refine: bool = True) -> dict:
    """The numbers a claim can rest on, for one integrated run (``built`` from :func:`~cac_design.sim.run.build`).

    Keys: ``status``; ``t_sync`` (first t after which max_i |q_m^i − q_s^i| < :data:`SYNC_TOL` for good) and
    ``sync_error_final``; ``t_conv`` and ``theta_err_final`` / ``theta_err_min`` per side (relative
    ||θ̃||/||θ||, :data:`CONV_TOL`); ``max_y_slave`` (highest tip position along the wall normal) and
    ``first_contact``, ``release`` (the operator's last force jump); ``robust`` — the weighted measures
    R = ∫|num| / ∫|den| of Δ_p, Δ_f (as printed) and Δ_f with force reflection, with their quadrature errors and
    whether the paper's Δ_J is integrable (:func:`~cac_design.sim.measure.tracking_measures`); for the proposed
    controller ``excitation`` (final λ_min(P), λ_min(P_d), Gram eigenvalues, decay s, bias; with
    ``excitation_final``) and, with ``diagnostics``, the time series of
    :func:`~cac_design.sim.measure.excitation` on the evidence grid.  ``refine=False`` skips the quadrature
    error estimates (a study of many runs; the errors of the same quadrature are shown on the nominal runs).
    """
    r = built.resolved
    ms = r.models[1]
    t_end = sol.t_final
    t = np.linspace(0.0, t_end, int(round(t_end / EVIDENCE_DT)) + 1)
    sl = built.slices
    off = built.system.offsets()[1]
    h0, h1 = sol.histories
    qm = h0.evaluate(t, np.arange(sl["q_m"].start, sl["q_m"].stop))
    qs = h1.evaluate(t, np.arange(sl["q_s"].start - off, sl["q_s"].stop - off))
    thm = h0.evaluate(t, np.arange(sl["th_m"].start, sl["th_m"].stop))
    ths = h1.evaluate(t, np.arange(sl["th_s"].start - off, sl["th_s"].stop - off))
    tm_true, ts_true = (np.asarray(x, float) for x in r.plant_theta)
    em = metrics.parameter_error(thm, tm_true) / np.linalg.norm(tm_true)
    es = metrics.parameter_error(ths, ts_true) / np.linalg.norm(ts_true)
    sync = np.abs(qm - qs).max(axis=1)
    sc = r.scenario
    normal = np.asarray(sc.environment.normal_vector(ms.task_dim), float)
    tip = np.asarray(ms.fk.map(t.size)(qs.T), float).reshape(-1, t.size).T
    force_jumps = [float(b) for b in r.force.breakpoints()]
    contacts = [float(tc) for tc, _b, on in sol.events if on]
    sig = LoopSignals(built, sol)
    tm = tracking_measures(sig, full=False, refine=refine)
    tip_m = np.asarray(r.models[0].fk.map(t.size)(qm.T), float).reshape(-1, t.size).T

    def robust(key):
        if tm[key] is None:
            return None
        return {
            "value": [m.weighted for m in tm[key]],
            "error": [m.weighted_error for m in tm[key]],
            "integrable": [m.integrable for m in tm[key]],
        }

    ev = {
        "status": sol.status.value,
        "t_end": float(t_end),
        "t_sync": settle_time(t, sync, SYNC_TOL),
        "sync_error_final": float(sync[-1]),
        "t_conv": {"m": settle_time(t, em, CONV_TOL), "s": settle_time(t, es, CONV_TOL)},
        "theta_err_final": {"m": float(em[-1]), "s": float(es[-1])},
        "theta_err_min": {"m": float(em.min()), "s": float(es.min())},
        "theta_err_mean": {"m": float(metrics.trapezoid(t, em) / t_end), "s": float(metrics.trapezoid(t, es) / t_end)},
        "max_y_slave": float((tip @ normal).max()),
        "wall": float(sc.environment.position) if r.wall else None,
        "first_contact": contacts[0] if contacts else None,
        "release": max(force_jumps) if force_jumps else None,
        "robust": {
            "position": robust("position"),
            "force": robust("force"),
            "force_reflection": robust("force_reflection"),
        },
        "grid": grid_delta_j(sig, t_end),
        "travel_after_contact": _travel(
            t, {"m": tip_m, "s": tip}, contacts[0] if contacts else None, max(force_jumps) if force_jumps else None
        ),
    }
    if r.controller.kind == "cac" and (excitation_final or diagnostics):
        exc = excitation(built, sol, t, series=diagnostics, check_grid=diagnostics)
        ev["excitation"] = {
            tag: {
                "lambda_min_P_final": float(e["lambda_min_P"][-1]),
                "lambda_min_Pd_final": float(e["lambda_min_Pd"][-1]),
                "gram_eigenvalues_final": [float(x) for x in e["gram"][-1]],
                "decay_final": float(e["decay"][-1]),
                "bias_final": float(e["bias"][-1]),
                "gram_rel_error": e["gram_rel_error"],
            }
            for tag, e in exc.items()
        }
        if diagnostics:
            ev["series"] = {"t": t, "theta_err": {"m": em, "s": es}, **exc}
    return ev

"""Stage 4 of a simulation: trajectories on uniform grids from the dense histories, the measures, the summary."""

from __future__ import annotations

import time

import numpy as np

from ..analysis import metrics
from ..spec.scenario import open_choices, to_dict
from .controllers import NORM_EPS, unpack_sym_np
from .inputs import InputAssembler
from .solver import Solution
from .summary import Convergence, FinalState, SimSummary, Timing, TrackingMeasures


class LoopHistory:
    """The whole loop's dense history (master block, then slave block) with the single-history interface."""

    def __init__(self, histories, offsets):
        self.blocks = histories
        self.offsets = offsets
        self.nx = sum(h.nx for h in histories)

    def query(self, tau, idx=None, *, deriv: bool = False):
        idx = np.arange(self.nx) if idx is None else np.asarray(idx, int)
        tau = np.asarray(tau, float).ravel()
        val = np.empty((tau.size, idx.size))
        der = np.empty((tau.size, idx.size)) if deriv else None
        for h, off in zip(self.blocks, self.offsets):
            m = (idx >= off) & (idx < off + h.nx)
            if m.any():
                v, d = h.query(tau, idx[m] - off, deriv=deriv)
                val[:, m] = v
                if deriv:
                    der[:, m] = d
        return val, der

    def evaluate(self, tgrid, idx=None):
        return self.query(tgrid, idx)[0]


_MAPS: dict = {}


def _mapped(fun, n):
    """``fun.map(n)``, built once per Function and length (building a map of a large kernel costs ~0.1 s)."""
    if n <= 1:
        return fun
    key = (id(fun), n)
    hit = _MAPS.get(key)
    if hit is None or hit[0] is not fun:
        if len(_MAPS) > 64:
            _MAPS.clear()
        hit = _MAPS[key] = (fun, fun.map(n))
    return hit[1]


def _outputs(built, b: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """The block's output vector (τ, F, gap, ξ) at each row of X, U."""
    blk = built.system.blocks[b]
    f = blk.lib.functions["out"]
    aux = np.zeros((blk.lib.meta["naux"], X.shape[0]))
    return np.asarray(_mapped(f, X.shape[0])(X.T, U.T, blk.par, aux)).T.reshape(X.shape[0], -1)


def _gap(built, b: int, X: np.ndarray) -> np.ndarray:
    blk = built.system.blocks[b]
    return np.asarray(_mapped(blk.lib.functions["event"], X.shape[0])(X.T, blk.par)).ravel()


def _lmi_check(built, bounds) -> dict:
    """The LMI of the Theorem or the Proposition at this run's measured h, d and its gains (closed form)."""
    try:
        from ..analysis import check_lmi, resolve_lmi_inputs

        r = built.resolved
        rl = resolve_lmi_inputs(r.scenario, models=r.models, controller=r.controller.kind, delay_bounds="horizon",
                                base_dir=r.base_dir)
        x = rl.inputs
        res = check_lmi(x, method="closed-form")
        out = {"form": x.form.value, "matrix": x.form.matrix, "status": res.status.value,
               "feasible": res.status.value == "feasible", "margin": res.margin,
               "h_m": x.h_m, "h_s": x.h_s, "d_m": x.d_m, "d_s": x.d_s, "rho_m": x.rho_m, "rho_s": x.rho_s,
               "delay_bounds": "maxima measured on [0, horizon] (this run's delays)"}
        if r.controller.kind == "baseline":
            out["note"] = "the LMI was derived for the proposed controller; for the baseline it is informative only"
        if r.scenario.plant.theta_master or r.scenario.plant.theta_slave:
            out["note_plant"] = "rho^M of the nominal models; the simulated plant's parameters differ"
        return out
    except Exception as exc:  # the analysis stage is optional for a simulation; report, never hide
        return {"status": "not-checked", "error": f"{type(exc).__name__}: {exc}"}


def measure(built, sol: Solution, *, setup_s: float = 0.0, t_start: float | None = None):
    """Trajectories, measures and summary of an integrated run (a :class:`~.run.SimResult`)."""
    from .run import SimResult, failure_message

    r = built.resolved
    sc = r.scenario
    mm, ms = r.models
    n, pm, ps = mm.dof, mm.n_params, ms.n_params
    ctl = r.controller
    system = built.system
    offs = system.offsets()
    hist = LoopHistory(sol.histories, offs)
    sl = built.slices
    inputs = InputAssembler(system, list(sol.histories))
    Tm, Ts = r.delays
    wall = r.wall
    t_final = sol.t_final
    # ---- outputs on a uniform grid from the dense history
    dt = sc.output.dt
    tg = np.arange(0.0, t_final + 1e-12, dt)
    if tg.size == 0 or tg[-1] < t_final - 1e-9:
        tg = np.append(tg, t_final)
    Xb = [h.evaluate(tg) for h in sol.histories]
    X = np.hstack(Xb)
    contact = (_gap(built, 1, Xb[1]) > 0).astype(float) if wall else np.zeros(tg.size)
    modes = [np.zeros(tg.size), contact]
    Yb = [_outputs(built, b, Xb[b], inputs.at(b, tg, modes=modes)[0]) for b in range(2)]
    cols = (["t"] + [f"qm{i+1}" for i in range(n)] + [f"dqm{i+1}" for i in range(n)] + [f"qs{i+1}" for i in range(n)]
            + [f"dqs{i+1}" for i in range(n)] + [f"taum{i+1}" for i in range(n)] + [f"taus{i+1}" for i in range(n)]
            + [f"Fm{i+1}" for i in range(n)] + [f"Fs{i+1}" for i in range(n)] + [f"thm{i+1}" for i in range(pm)]
            + [f"ths{i+1}" for i in range(ps)] + ["Tm", "Ts"])
    blocks = [tg[:, None], X[:, sl["q_m"]], X[:, sl["dq_m"]], X[:, sl["q_s"]], X[:, sl["dq_s"]],
              Yb[0][:, 0:n], Yb[1][:, 0:n], Yb[0][:, n:2 * n], Yb[1][:, n:2 * n],
              X[:, sl["th_m"]], X[:, sl["th_s"]], Tm.value(tg)[:, None], Ts.value(tg)[:, None]]
    extra_names = ["wall_gap", "contact"]
    extra = [Yb[1][:, 2 * n][:, None], contact[:, None]]
    lam = {}
    if ctl.kind == "cac":
        g_of = {"m": sc.cac.master, "s": sc.cac.slave}
        for b, (tag, p) in enumerate((("m", pm), ("s", ps))):
            g = g_of[tag]
            P0 = np.diag(np.broadcast_to(np.asarray(g.P0, float), (p,)))
            P = unpack_sym_np(X[:, sl[f"Pd_{tag}"]], p) + X[:, sl[f"s_{tag}"]][:, :, None] * P0
            lmin, lmax = metrics.eig_extremes(P)
            lam[tag] = (lmin, lmax)
            if sc.cac.norm == "spectral":
                mu = g.mu0 * (1 - g.kappa0 / lmin)
            else:
                mu = g.mu0 * (1 - g.kappa0 * np.linalg.norm(np.linalg.inv(P), axis=(1, 2)))
            extra_names += [f"lminP{tag}", f"lmaxP{tag}", f"mu{tag}", f"xi{tag}"]
            extra += [lmin[:, None], lmax[:, None], mu[:, None], Yb[b][:, 2 * n + 1][:, None]]
    data = np.hstack(blocks + extra)
    columns = tuple(cols + extra_names)
    # ---- measures on a fine grid
    tf = np.arange(0.0, t_final + 1e-12, sc.output.metrics_dt)
    if tf.size < 2:
        tf = np.array([0.0, max(t_final, 1e-12)])
    qm_idx = np.arange(n)  # q_m are the master block's first n states, q_s the slave's
    qm_del = sol.histories[0].evaluate(tf - Tm.value(tf), qm_idx)
    qs_f = sol.histories[1].evaluate(tf, qm_idx)
    dp = metrics.delta_p(qm_del, qs_f)
    if wall:  # forces on the metrics grid (only the wall makes Delta_f defined)
        Xm_f = sol.histories[0].evaluate(tf)
        Fm_f = _outputs(built, 0, Xm_f, inputs.at(0, tf, modes=[np.zeros(tf.size), None])[0])[:, n:2 * n]
        tau_s = tf - Ts.value(tf)
        Xd = sol.histories[1].evaluate(tau_s)
        cd = (_gap(built, 1, Xd) > 0).astype(float)
        Ud = inputs.at(1, np.maximum(tau_s, 0.0), modes=[None, cd])[0]
        Fs_del = _outputs(built, 1, Xd, Ud)[:, n:2 * n]
        Fs_del[tau_s <= 0] = 0.0
    else:
        Fm_f = np.zeros((tf.size, n))
        Fs_del = np.zeros((tf.size, n))
    df = metrics.delta_f(Fm_f, Fs_del)
    dfr = metrics.ratio(Fm_f + Fs_del, Fs_del)
    thm_true, ths_true = r.plant_theta
    thf_m = sol.histories[0].evaluate(tf, np.arange(sl["th_m"].start, sl["th_m"].stop))
    thf_s = sol.histories[1].evaluate(tf, np.arange(sl["th_s"].start - offs[1], sl["th_s"].stop - offs[1]))
    em = metrics.parameter_error(thf_m, thm_true) / np.linalg.norm(thm_true)
    es = metrics.parameter_error(thf_s, ths_true) / np.linalg.norm(ths_true)
    thr = sc.output.convergence_threshold
    xfin = X[-1]
    status = sol.status
    message = failure_message(built, sol)
    it = sc.integrator
    stats = dict(sol.stats)
    stats.update(rhs_evaluations=6 * stats["step_calls"], jacobian_evaluations=stats["step_calls"],
                 lu_factorizations=stats["step_calls"], newton_iterations=0,
                 note="RODAS4 is linearly implicit: one LU and six solves per step call, no Newton iteration")
    bm, bs = r.bounds
    t_int = sol.wall_time
    summary = SimSummary(
        lmi=_lmi_check(built, r.bounds),
        status=status.value,
        message=message,
        controller=ctl.kind,
        controller_label=ctl.label,
        scenario=to_dict(sc),
        derived=dict(r.derived),
        open_choices=open_choices(),
        models={"master": {"name": mm.name, "theta": list(map(float, thm_true)), "theta_names": list(mm.theta_names),
                           "backend": mm.backend},
                "slave": {"name": ms.name, "theta": list(map(float, ths_true)), "theta_names": list(ms.theta_names),
                          "backend": ms.backend}},
        delays={"master": bm.as_dict(), "slave": bs.as_dict(),
                "interpolation": "recorded traces: monotone cubic (PCHIP)",
                "history_before_t0": "robots at rest at q(0), dq = 0"},
        t_final=float(t_final),
        horizon=sc.horizon,
        Delta_J=TrackingMeasures(
            Delta_p=list(map(float, metrics.trapezoid(tf, dp))),
            Delta_f=list(map(float, metrics.trapezoid(tf, df))) if wall else None,
            Delta_f_reflection=list(map(float, metrics.trapezoid(tf, dfr))) if wall else None,
            robust_position=list(map(float, metrics.robust_tracking(tf, qm_del, qs_f))),
            quadrature=f"composite trapezoid on a uniform {sc.output.metrics_dt:g} s grid of the dense output",
            forces="joint torques F_m = J_m^T F_h, F_s = J_s^T F_e",
            notes=["Delta_p = 0 where q_m(t - T_m) = 0 (the paper's second branch misprints '!= 0')",
                   "Delta_p is not integrable across sign changes of q_m(t - T_m); robust_position = "
                   "int|q_m(t-T_m) - q_s| / int|q_m(t-T_m)| is finite",
                   "Delta_f_reflection uses |F_m + F_s(t-T_s)|: with both forces acting on the robots, "
                   "ideal force reflection is F_m = -F_s"]),
        final=FinalState(q_error=list(map(float, xfin[sl["q_m"]] - xfin[sl["q_s"]])),
                         qm=list(map(float, xfin[sl["q_m"]])), qs=list(map(float, xfin[sl["q_s"]])),
                         theta_hat_m=list(map(float, xfin[sl["th_m"]])), theta_hat_s=list(map(float, xfin[sl["th_s"]])),
                         theta_rel_error_m=float(em[-1]), theta_rel_error_s=float(es[-1])),
        convergence=Convergence(threshold=thr,
                                definition="first t after which ||theta~||/||theta|| stays below threshold",
                                t_master=metrics.convergence_time(tf, em, thr),
                                t_slave=metrics.convergence_time(tf, es, thr)),
        excitation=({tag: {"lambda_min_P_final": float(lam[tag][0][-1]), "lambda_max_P_final": float(lam[tag][1][-1]),
                           "lambda_min_P_min": float(lam[tag][0].min()), "lambda_max_P_max": float(lam[tag][1].max())}
                     for tag in lam} if lam else None),
        contact_events=[[float(t), "contact" if m else "release"] for t, b, m in sol.events],
        integrator={"method": it.method, "rtol": it.rtol, "atol": it.atol, "hmax": it.hmax, **stats, **built.info,
                    "engine": sol.backend, "breakpoints": list(system.breakpoints),
                    "delay_in_step": "fixed-point iteration on the step's own dense output",
                    "history": "each accepted step's RODAS4 continuous extension (order 3)",
                    "norm_Y_eta": f"sqrt(|Y^T eta|^2 + eps^2) - eps, eps = {NORM_EPS:g}",
                    "lambda_min_P": "in the engine: Householder tridiagonalisation + implicit QL (values), cyclic "
                                    "Jacobi (vector, p <= 12) or LAPACK dsyevr; derivative v v^T (analytic)",
                    "linear_algebra": "per side: Schur complement onto the core (q, dq, theta_hat, z), the P_d/s tail "
                                      "eliminated exactly, the forgetting factor's rank-one term by Sherman-Morrison",
                    "wall": "contact located as an event on the dense output (the step is retaken to end on it)"},
        timing=Timing(integration_s=t_int, setup_s=setup_s,
                      total_s=(time.perf_counter() - t_start) if t_start is not None else t_int,
                      real_time_factor=(t_final / t_int) if t_int > 0 else None),
    )
    return SimResult(status=status, message=message, t=tg, columns=columns, data=data, summary=summary,
                     loop_meta={"controller": ctl.kind, **({"variant": sc.cac.variant, "prediction": sc.cac.prediction,
                                                             "norm": sc.cac.norm} if ctl.kind == "cac" else {})},
                     states=X, state_names=built.state_names, history=hist, slices=dict(sl))

"""The library entry point: :func:`simulate` a scenario into a :class:`SimResult`."""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..analysis import metrics
from ..errors import InputError
from ..spec.scenario import Scenario, open_choices, to_dict
from . import rodas
from .compile import cached_library, compile_function, config_key
from .controllers import build_loop
from .engine import LoopInputs, SimStatus, integrate, propagated_breakpoints
from .history import DenseHistory
from .controllers import NORM_EPS
from .symlinalg import JACOBI_SWEEPS, unpack_sym_np

#: in-process caches (bounded, least recently used first out): step Functions and symbolic loops
_CACHE_SIZE = 16
_STEP_CACHE: OrderedDict = OrderedDict()
_LOOP_CACHE: OrderedDict = OrderedDict()


def _remember(cache: OrderedDict, key, value):
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)
    return value


@dataclass(frozen=True, kw_only=True, eq=False)
class SimResult:
    """A simulated run.

    Attributes
    ----------
    status
        :class:`SimStatus` (``OK`` or ``FAILED``; a failed run keeps what it computed).
    message
        Failure message naming the time and the signal ('' when OK).
    t
        Output grid (s), uniform with step ``output.dt`` up to the last computed time.
    columns
        Column names of ``data`` (the DESIGN.md trajectory columns, then extras).
    data
        Array (len(t), len(columns)).
    summary
        The JSON-ready summary (configuration, measured delay bounds, Δ_J, errors, statistics).
    """

    status: SimStatus
    message: str
    t: np.ndarray
    columns: tuple[str, ...]
    data: np.ndarray
    summary: dict
    loop_meta: dict = field(default_factory=dict)
    states: np.ndarray | None = None  # full loop state on ``t`` (columns ``state_names``)
    state_names: tuple[str, ...] = ()
    history: object = None  # the dense history (query delayed values at any time)
    slices: dict = field(default_factory=dict)  # state name -> slice into ``states``

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def columns_like(self, prefix: str) -> np.ndarray:
        idx = [i for i, c in enumerate(self.columns) if c.startswith(prefix) and c[len(prefix):].isdigit()]
        return self.data[:, idx]


def _models(sc: Scenario, models):
    if models is not None:
        return models
    from ..codegen import build_model

    return build_model(sc.master), build_model(sc.slave)


def _model_fingerprint(mf) -> str:
    """Everything of a robot model the generated step depends on (its Functions, serialised)."""
    return "|".join([mf.name, mf.cache_key, repr(list(mf.theta))] +
                    [mf.functions()[k].serialize() for k in mf.FUNCTION_NAMES])


def _source_fingerprint() -> str:
    here = Path(__file__).parent
    return hashlib.sha256(b"".join((here / f).read_bytes() for f in
                                   ("controllers.py", "rodas.py", "symlinalg.py"))).hexdigest()


def _step_function(sc: Scenario, loop, controller, master, slave, want_compile, cache_dir):
    spec = sc.cac if controller == "cac" else sc.baseline
    key = (master.name, master.cache_key, slave.name, slave.cache_key, controller, spec, sc.environment,
           want_compile, str(cache_dir))
    if key in _STEP_CACHE:
        _STEP_CACHE.move_to_end(key)
        return _STEP_CACHE[key]
    t0 = time.perf_counter()
    info = {"backend": "casadi-sx", "build_s": 0.0}
    fun = None
    if want_compile:
        ckey = config_key(_model_fingerprint(master), _model_fingerprint(slave), controller, repr(spec),
                          repr(sc.environment), _source_fingerprint())
        lib = cached_library("rodas4_step", ckey, cache_dir=cache_dir)
        if lib is not None:
            fun = ca.external("rodas4_step", str(lib))
            info = {"backend": "compiled-c", "library": str(lib), "key": ckey, "cached": True}
    if fun is None:
        fun = rodas.build_step(loop.x, loop.u, loop.xdot, aux=loop.aux, aux_expr=loop.aux_expr,
                               aux_jac=loop.aux_jac, extra_out=loop.outputs[4 * loop.n])
        if want_compile:
            try:
                fun, cinfo = compile_function(fun, cache_dir=cache_dir, key=ckey)
                info = {"backend": "compiled-c", **cinfo}
            except RuntimeError as exc:
                info = {"backend": "casadi-sx", "compile_error": str(exc)}
    info["build_s"] = time.perf_counter() - t0
    return _remember(_STEP_CACHE, key, (fun, info))


def _lmi_check(sc, ctl, bm, bs, master, slave, wall) -> dict:
    """The LMI of the Theorem (free motion) or the Proposition (wall) at this run's measured h, d and gains."""
    try:
        from ..analysis import LmiInputs, check_lmi

        g = sc.cac if ctl == "cac" else sc.baseline

        def k(v):
            return float(v) if not isinstance(v, tuple) else np.diag(np.broadcast_to(np.asarray(v, float), (master.dof,)))

        form = "proposition" if wall or sc.operator.kind != "none" else "theorem"
        x = LmiInputs(h_m=bm.h, h_s=bs.h, d_m=bm.d, d_s=bs.d, lam_m=g.master.lam, lam_s=g.slave.lam,
                      K_m=k(g.master.K), K_s=k(g.slave.K), rho_m=master.rho_max, rho_s=slave.rho_max, form=form)
        r = check_lmi(x, method="closed-form")
        return {"form": form, "status": r.status.value, "feasible": r.status.value == "feasible",
                "margin": r.margin, "h_m": bm.h, "h_s": bs.h, "d_m": bm.d, "d_s": bs.d,
                "rho_m": master.rho_max, "rho_s": slave.rho_max,
                "note": "the LMI was derived for the proposed controller; for the baseline it is informative only"}
    except Exception as exc:  # the analysis stage is optional for a simulation; report, never hide
        return {"status": "not-checked", "error": f"{type(exc).__name__}: {exc}"}


def simulate(scenario: Scenario, *, controller: str | None = None, variant: str | None = None,
             prediction: str | None = None, force_scale: float | None = None, models=None,
             compile: bool | None = None, cache_dir=None, progress=None, base_dir: Path | None = None) -> SimResult:
    """Simulate the delayed teleoperation loop of ``scenario``.

    Parameters
    ----------
    scenario
        A :class:`~cac_design.spec.scenario.Scenario` (e.g. ``PRESETS["A"]``).
    controller
        ``"cac"`` (proposed, eqs. (taum)-(update_lambda)) or ``"baseline"`` (reconstruction of
        Sarras et al. 2014); default ``scenario.controller``.
    variant, prediction, force_scale
        Override ``scenario.cac.variant`` (``"printed"``/``"exact"``), ``scenario.cac.prediction``
        (``"ideal"``/``"filtered"``) and ``scenario.force_scale``.
    models
        Optional ``(master, slave)`` :class:`~cac_design.codegen.ModelFunctions`; default
        ``build_model(scenario.master)``, ``build_model(scenario.slave)``.
    compile
        Compile the step to C (cached); default ``scenario.integrator.compile``.
    progress
        Optional callable ``progress(t)`` called during integration.

    Returns
    -------
    SimResult
        Never raises for a numerical failure: the result has status FAILED and a message.
    """
    sc = scenario
    repl = {}
    if controller is not None:
        repl["controller"] = controller
    if force_scale is not None:
        repl["force_scale"] = float(force_scale)
    cac_repl = {}
    if variant is not None:
        cac_repl["variant"] = variant
    if prediction is not None:
        cac_repl["prediction"] = prediction
    if cac_repl:
        repl["cac"] = dataclasses.replace(sc.cac, **cac_repl)
    if repl:
        sc = dataclasses.replace(sc, **repl)
    ctl = sc.controller
    t_wall0 = time.perf_counter()
    master, slave = _models(sc, models)
    n, pm, ps = master.dof, master.n_params, slave.n_params
    ini = sc.initial
    for key, v, m in (("initial.qm", ini.qm, n), ("initial.qs", ini.qs, n), ("initial.theta_hat_m", ini.theta_hat_m, pm),
                      ("initial.theta_hat_s", ini.theta_hat_s, ps)):
        if len(v) != m:
            raise InputError(key, list(v), f"needs {m} entries")
    Tm = sc.delay_master.profile(base_dir)
    Ts = sc.delay_slave.profile(base_dir)
    bm = Tm.check(sc.horizon, "delay_master")
    bs = Ts.check(sc.horizon, "delay_slave")
    force = sc.operator.profile(base_dir)
    if len(sc.operator.direction) != master.task_dim:
        raise InputError("operator.direction", list(sc.operator.direction), f"needs {master.task_dim} entries")
    wall = sc.environment.kind == "wall"
    axis = {"x": 0, "y": 1}[sc.environment.axis]
    lkey = (master.name, master.cache_key, slave.name, slave.cache_key, ctl,
            sc.cac if ctl == "cac" else sc.baseline, sc.environment, ini)
    if lkey not in _LOOP_CACHE:
        loop = build_loop(master, slave, controller=ctl, cac=sc.cac, baseline_master=sc.baseline.master,
                          baseline_slave=sc.baseline.slave, wall_position=sc.environment.position,
                          wall_stiffness=sc.environment.stiffness if wall else 0.0, wall_axis=axis,
                          q0_m=np.array(ini.qm), q0_s=np.array(ini.qs), th0_m=np.array(ini.theta_hat_m),
                          th0_s=np.array(ini.theta_hat_s))
        light = ca.Function("o_forces", [loop.x, loop.u], [loop.outputs[2 * n: 4 * n + 1]])  # Fm, Fs, gap
        keep = [i for i, nm in enumerate(loop.output_names) if nm not in ("mum", "mus")]  # μ: from LAPACK below
        full = ca.Function("o_full", [loop.x, loop.u], [loop.outputs[keep]])
        gap = ca.Function("gap", [loop.x], [loop.outputs[4 * n]])
        _remember(_LOOP_CACHE, lkey, (loop, light, full, gap))
    _LOOP_CACHE.move_to_end(lkey)
    loop, out_light, out_full, gap_fn = _LOOP_CACHE[lkey]
    want_compile = sc.integrator.compile if compile is None else compile
    t_build0 = time.perf_counter()
    if sc.integrator.method == "rodas4":
        step, binfo = _step_function(sc, loop, ctl, master, slave, want_compile, cache_dir)
    else:
        step, binfo = None, {"backend": "casadi-sx"}
    t_build = time.perf_counter() - t_build0
    hist = DenseHistory(loop.x0, tx=np.concatenate([loop.tx_m, loop.tx_s]))
    hist.tx_split = loop.tx_m.size
    inputs = LoopInputs(loop, hist, Tm, Ts, force, sc.operator.direction, sc.force_scale)
    bps = propagated_breakpoints(force.breakpoints(), Tm, Ts, sc.horizon)
    it = sc.integrator
    if it.method == "rodas4":
        res = integrate(step, loop, inputs, hist, t_end=sc.horizon, rtol=it.rtol, atol=it.atol, h0=it.h0,
                        hmax=it.hmax, max_steps=it.max_steps, breakpoints=bps, wall=wall, gap_fn=gap_fn,
                        progress=progress)
        status, message, stats, t_int, t_final = res.status, res.message, dict(res.stats), res.wall_time, res.t_final
        stats.update(rhs_evaluations=6 * stats["step_calls"], jacobian_evaluations=stats["step_calls"],
                     lu_factorizations=stats["step_calls"], newton_iterations=0,
                     note="RODAS4 is linearly implicit: one LU and six solves per step call, no Newton iteration")
        events = [list(e) for e in res.contact_events]
    else:
        from .reference import ScipyHistory, integrate_scipy

        hist = ScipyHistory(loop.x0)
        inputs = LoopInputs(loop, hist, Tm, Ts, force, sc.operator.direction, sc.force_scale)
        ok, message, stats, t_int = integrate_scipy(loop, inputs, hist, t_end=sc.horizon, rtol=it.rtol, atol=it.atol,
                                                    method="BDF" if it.method == "scipy-bdf" else "Radau",
                                                    wall=wall, max_step=it.hmax)
        status = SimStatus.OK if ok else SimStatus.FAILED
        t_final = hist.t_end
        events = []
    # ---- outputs on a uniform grid from the dense history
    dt = sc.output.dt
    tg = np.arange(0.0, t_final + 1e-12, dt)
    if tg.size == 0 or tg[-1] < t_final - 1e-9:
        tg = np.append(tg, t_final)
    X = hist.evaluate(tg)
    contact = (np.asarray(gap_fn.map(tg.size)(X.T)).ravel() > 0).astype(float) if wall else np.zeros(tg.size)
    U = inputs.grid(tg, contact)
    Y = np.asarray(out_full.map(tg.size)(X.T, U)).T
    sl = loop.slices
    cols = (["t"] + [f"qm{i+1}" for i in range(n)] + [f"dqm{i+1}" for i in range(n)] + [f"qs{i+1}" for i in range(n)]
            + [f"dqs{i+1}" for i in range(n)] + [f"taum{i+1}" for i in range(n)] + [f"taus{i+1}" for i in range(n)]
            + [f"Fm{i+1}" for i in range(n)] + [f"Fs{i+1}" for i in range(n)] + [f"thm{i+1}" for i in range(pm)]
            + [f"ths{i+1}" for i in range(ps)] + ["Tm", "Ts"])
    on = [nm for nm in loop.output_names if nm not in ("mum", "mus")]
    blocks = [tg[:, None], X[:, sl["q_m"]], X[:, sl["dq_m"]], X[:, sl["q_s"]], X[:, sl["dq_s"]],
              Y[:, on.index("taum1"):on.index("taum1") + n], Y[:, on.index("taus1"):on.index("taus1") + n],
              Y[:, on.index("Fm1"):on.index("Fm1") + n], Y[:, on.index("Fs1"):on.index("Fs1") + n],
              X[:, sl["th_m"]], X[:, sl["th_s"]], Tm.value(tg)[:, None], Ts.value(tg)[:, None]]
    extra_names = ["wall_gap", "contact"]
    extra = [Y[:, on.index("wall_gap")][:, None], contact[:, None]]
    lam = {}
    if ctl == "cac":
        for tag, p, g in (("m", pm, sc.cac.master), ("s", ps, sc.cac.slave)):
            P0 = np.diag(np.broadcast_to(np.asarray(g.P0, float), (p,)))
            Pd = unpack_sym_np(X[:, sl[f"Pd_{tag}"]], p)
            P = Pd + X[:, sl[f"s_{tag}"]][:, :, None] * P0
            lmin, lmax = metrics.eig_extremes(P)
            lam[tag] = (lmin, lmax)
            extra_names += [f"lminP{tag}", f"lmaxP{tag}", f"mu{tag}", f"xi{tag}"]
            if sc.cac.norm == "spectral":
                mu = g.mu0 * (1 - g.kappa0 / lmin)
            else:
                mu = g.mu0 * (1 - g.kappa0 * np.linalg.norm(np.linalg.inv(P), axis=(1, 2)))
            extra += [lmin[:, None], lmax[:, None], mu[:, None], Y[:, on.index(f"xi{tag}")][:, None]]
    data = np.hstack(blocks + extra)
    columns = tuple(cols + extra_names)
    # ---- measures on a fine grid
    tf = np.arange(0.0, t_final + 1e-12, sc.output.metrics_dt)
    if tf.size < 2:
        tf = np.array([0.0, max(t_final, 1e-12)])
    Xf = hist.evaluate(tf)
    qm_del = hist.query(tf - Tm.value(tf), loop.tx_m[:n], deriv=False)[0]
    qs_f = Xf[:, sl["q_s"]]
    dp = metrics.delta_p(qm_del, qs_f)
    if wall:  # forces on the metrics grid (only the wall makes Delta_f defined)
        cf = (np.asarray(gap_fn.map(tf.size)(Xf.T)).ravel() > 0).astype(float)
        Uf = inputs.grid(tf, cf)
        ofun = out_light.map(tf.size)
        Fm_f = np.asarray(ofun(Xf.T, Uf)).T[:, 0:n]
        tau_s = tf - Ts.value(tf)
        Xd = hist.evaluate(tau_s)
        cd = (np.asarray(gap_fn.map(tf.size)(Xd.T)).ravel() > 0).astype(float)
        Fs_del = np.asarray(ofun(Xd.T, inputs.grid(np.maximum(tau_s, 0.0), cd))).T[:, n:2 * n]
        Fs_del[tau_s <= 0] = 0.0
    else:
        Fm_f = np.zeros((tf.size, n))
        Fs_del = np.zeros((tf.size, n))
    df = metrics.delta_f(Fm_f, Fs_del)
    dfr = metrics.ratio(Fm_f + Fs_del, Fs_del)
    thm_true, ths_true = master.theta, slave.theta
    em = metrics.parameter_error(Xf[:, sl["th_m"]], thm_true) / np.linalg.norm(thm_true)
    es = metrics.parameter_error(Xf[:, sl["th_s"]], ths_true) / np.linalg.norm(ths_true)
    thr = sc.output.convergence_threshold
    xfin = Xf[-1]
    summary = {
        "lmi": _lmi_check(sc, ctl, bm, bs, master, slave, wall),
        "status": status.value,
        "message": message,
        "controller": ctl,
        "controller_label": ("proposed composite adaptive controller (eqs. taum-update_lambda)" if ctl == "cac" else
                             "baseline: RECONSTRUCTION of Sarras-Nuno-Basanez 2014 (see DESIGN.md), not the original code"),
        "scenario": to_dict(sc),
        "open_choices": open_choices(),
        "models": {"master": {"name": master.name, "theta": list(map(float, thm_true)),
                              "theta_names": list(master.theta_names), "backend": master.backend},
                   "slave": {"name": slave.name, "theta": list(map(float, ths_true)),
                             "theta_names": list(slave.theta_names), "backend": slave.backend}},
        "delays": {"master": bm.as_dict(), "slave": bs.as_dict(),
                   "interpolation": "recorded traces: monotone cubic (PCHIP)",
                   "history_before_t0": "robots at rest at q(0), dq = 0"},
        "t_final": float(t_final),
        "horizon": sc.horizon,
        "Delta_J": {"Delta_p": list(map(float, metrics.trapezoid(tf, dp))),
                    "Delta_f": list(map(float, metrics.trapezoid(tf, df))) if wall else None,
                    "Delta_f_reflection": list(map(float, metrics.trapezoid(tf, dfr))) if wall else None,
                    "robust_position": list(map(float, metrics.robust_tracking(tf, qm_del, qs_f))),
                    "quadrature": f"composite trapezoid on a uniform {sc.output.metrics_dt:g} s grid of the dense output",
                    "forces": "joint torques F_m = J_m^T F_h, F_s = J_s^T F_e",
                    "notes": ["Delta_p = 0 where q_m(t - T_m) = 0 (the paper's second branch misprints '!= 0')",
                              "Delta_p is not integrable across sign changes of q_m(t - T_m); robust_position = "
                              "int|q_m(t-T_m) - q_s| / int|q_m(t-T_m)| is finite",
                              "Delta_f_reflection uses |F_m + F_s(t-T_s)|: with both forces acting on the robots, "
                              "ideal force reflection is F_m = -F_s"]},
        "final": {"q_error": list(map(float, xfin[sl["q_m"]] - xfin[sl["q_s"]])),
                  "qm": list(map(float, xfin[sl["q_m"]])), "qs": list(map(float, xfin[sl["q_s"]])),
                  "theta_hat_m": list(map(float, xfin[sl["th_m"]])), "theta_hat_s": list(map(float, xfin[sl["th_s"]])),
                  "theta_rel_error_m": float(em[-1]), "theta_rel_error_s": float(es[-1])},
        "convergence": {"threshold": thr, "definition": "first t after which ||theta~||/||theta|| stays below threshold",
                        "t_master": metrics.convergence_time(tf, em, thr),
                        "t_slave": metrics.convergence_time(tf, es, thr)},
        "excitation": ({tag: {"lambda_min_P_final": float(lam[tag][0][-1]), "lambda_max_P_final": float(lam[tag][1][-1]),
                              "lambda_min_P_min": float(lam[tag][0].min()), "lambda_max_P_max": float(lam[tag][1].max())}
                        for tag in lam} if lam else None),
        "contact_events": events,
        "integrator": {"method": it.method, "rtol": it.rtol, "atol": it.atol, "hmax": it.hmax, **stats, **binfo,
                       "breakpoints": bps, "delay_in_step": "fixed-point iteration on the step's own dense output",
                       "history": "each accepted step's RODAS4 continuous extension (order 3)",
                       "norm_Y_eta": f"sqrt(|Y^T eta|^2 + eps^2) - eps, eps = {NORM_EPS:g}",
                       "lambda_min_P": f"cyclic Jacobi, {JACOBI_SWEEPS} sweeps; derivative v v^T (analytic)",
                       "wall": "contact located as an event on the dense output (the step is retaken to end on it)"},
        "timing": {"integration_s": t_int, "setup_s": t_build, "total_s": time.perf_counter() - t_wall0,
                   "real_time_factor": (t_final / t_int) if t_int > 0 else None},
    }
    return SimResult(status=status, message=message, t=tg, columns=columns, data=data, summary=summary,
                     loop_meta=dict(loop.meta), states=X, state_names=loop.state_names, history=hist,
                     slices=dict(loop.slices))

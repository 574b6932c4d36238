"""Reproduce the paper end to end: derivations, LMIs, delay margins, Scenarios A and B, claims.

:func:`reproduce` runs everything from nothing and returns the ``results`` dict that the
report shows — every number of the report comes from it, and it is written as
``results.json``.  The steps, in order:

1. derive both paper robots (documents under ``derivations/``; θ, bounds, errata);
2. measure h_i, d_i of the paper's delay profiles (Assumption 1);
3. the LMI of the Theorem and of the Proposition at the paper's operating point (K = 100 I,
   λ = 0.5, ρ^M from the derivation), by SDP and closed form, and the delay margins;
4. the simulations: Scenarios A and B with the proposed controller (law as printed, the
   exact variant, and in A the filtered prediction error) and with the baseline (Scenario B with the
   paper's 10 F_h, and with F_h);
5. the paper's Table of Δ_J side by side with ours, and each claim of the paper with a verdict.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .io import atomic_write_json, atomic_write_text

#: The paper's Table (Δ_J): proposed method and the baseline, Scenarios A and B.
PAPER_TABLE = {
    "cac": {"A": {"dp1": 3.0677, "dp2": 7.8993}, "B": {"dp1": 7.5566, "dp2": 80.3351, "df1": 16.3386, "df2": 20.9843}},
    "baseline": {"A": {"dp1": 32.9066, "dp2": 43.7317}, "B": {"dp1": 17.6223, "dp2": 31.7531, "df1": 20.9547, "df2": 25.8604}},
}

#: The paper's operating point for the LMI: K = 100 I, λ = 0.5 (Section 5.2).
PAPER_GAINS = {"k": 100.0, "lam": 0.5}

Progress = Callable[[str], None]


@dataclasses.dataclass(frozen=True, kw_only=True)
class Run:
    """One simulation of the reproduction."""

    id: str
    scenario: str  # "A" or "B"
    controller: str  # "cac" or "baseline"
    variant: str = "printed"  # composite law: "printed" or "exact"
    prediction: str = "ideal"  # prediction error from accelerations ("ideal") or the Remark's filter ("filtered")
    force_scale: float = 1.0
    label: str = ""


RUNS: tuple[Run, ...] = (
    Run(id="A-cac", scenario="A", controller="cac", label="proposed (law as printed), Scenario A"),
    Run(id="A-cac-exact", scenario="A", controller="cac", variant="exact", label="proposed (exact variant), Scenario A"),
    Run(id="A-cac-filtered", scenario="A", controller="cac", prediction="filtered",
        label="proposed (law as printed, filtered prediction error of the Remark), Scenario A"),
    Run(id="A-baseline", scenario="A", controller="baseline", label="baseline (reconstruction), Scenario A"),
    Run(id="B-cac", scenario="B", controller="cac", label="proposed (law as printed), Scenario B"),
    Run(id="B-cac-exact", scenario="B", controller="cac", variant="exact", label="proposed (exact variant), Scenario B"),
    Run(id="B-baseline-10Fh", scenario="B", controller="baseline", force_scale=10.0,
        label="baseline (reconstruction), Scenario B, 10 F_h as in the paper"),
    Run(id="B-baseline", scenario="B", controller="baseline", label="baseline (reconstruction), Scenario B, F_h (like for like)"),
)


def _derivations(out: Path, progress: Progress) -> dict:
    from .reporting.derivation import json_payload, latex, markdown
    from .symbolic.certify import certify
    from .symbolic.model import derive
    from .symbolic.paper import paper_errata

    res = {}
    for robot in ("paper-master", "paper-slave"):
        progress(f"deriving {robot}")
        model = derive(robot)
        cert = certify(model)
        errata = paper_errata(model)
        payload = json_payload(model, cert, errata)
        d = out / "derivations"
        cmd = f"cac-design derive {robot}"
        atomic_write_text(d / f"{robot}.md", markdown(model, cert, errata, cmd))
        atomic_write_text(d / f"{robot}.tex", latex(model, cert, errata, cmd))
        atomic_write_json(d / f"{robot}.json", payload)
        res[robot] = {
            "theta_names": payload["theta"]["names"],
            "theta_expressions": payload["theta"]["expressions"],
            "theta": payload["theta"]["values"],
            "bounds": payload["bounds"],
            "certificates": {c["name"]: c["holds"] for c in payload["certificates"]},
            "errata": payload["errata"],
        }
    return res


def _delays(horizon: float) -> dict:
    from .sim import delays

    out = {}
    for key, prof in (("master", delays.paper_master()), ("slave", delays.paper_slave())):
        out[key] = prof.bounds(horizon).as_dict()
    return out


def _lmi(derivs: dict, delay_bounds: dict, progress: Progress) -> dict:
    from .analysis import LmiInputs, check_lmi, delay_margin

    # the Theorem needs bounds valid for all t >= 0: the sinusoid sums' sup, not the max over the horizon
    h_m, d_m = delay_bounds["master"]["h_global_bound"], delay_bounds["master"]["d"]
    h_s, d_s = delay_bounds["slave"]["h_global_bound"], delay_bounds["slave"]["d"]
    rho_m = derivs["paper-master"]["bounds"]["rho_max"]
    rho_s = derivs["paper-slave"]["bounds"]["rho_max"]
    out = {}
    for form in ("theorem", "proposition"):
        progress(f"LMI of the {form}")
        inp = LmiInputs(h_m=h_m, h_s=h_s, d_m=d_m, d_s=d_s, lam_m=PAPER_GAINS["lam"], lam_s=PAPER_GAINS["lam"],
                        K_m=PAPER_GAINS["k"], K_s=PAPER_GAINS["k"], rho_m=rho_m, rho_s=rho_s, form=form, dof=2)
        res = check_lmi(inp, method="both")
        equal = delay_margin(inp, ratio=None, method="both")
        along = delay_margin(inp, ratio=h_s / h_m, method="both")
        out[form] = {"result": res.as_dict(), "delay_margin_equal": equal.as_dict(), "delay_margin_paper_ratio": along.as_dict()}
    return out


def reproduce(out_dir: str | Path, *, progress: Progress | None = None, runs: tuple[Run, ...] = RUNS,
              compile_pdf: bool = True) -> dict:
    """Run the whole reproduction into ``out_dir`` (which the caller has checked/created).

    Returns the results dict (also written to ``out_dir/results.json``); ``cac-design reproduce --out DIR``
    is this call plus the output-directory checks.  It derives both robots, checks the LMIs and their delay
    margins, and runs the simulations of :data:`RUNS` (about a minute).

    Examples
    --------
    >>> from cac_design.reproduce import RUNS
    >>> [r.id for r in RUNS][:4]
    ['A-cac', 'A-cac-exact', 'A-cac-filtered', 'A-baseline']
    """
    from .reporting import paper_report
    from .spec.scenario import get_scenario

    out = Path(out_dir)
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    results: dict = {"paper_table": PAPER_TABLE, "gains": PAPER_GAINS}
    results["derivations"] = _derivations(out, say)
    horizon = get_scenario("A").horizon
    results["delays"] = _delays(horizon)
    results["lmi"] = _lmi(results["derivations"], results["delays"], say)
    results["runs"], trajs = _simulations(out, runs, say)
    results["table"] = _table(results["runs"])
    results["sim_method"], results["definitions"] = _method_notes(results["runs"])
    results["claims"] = _claims(results)
    results["settings"] = _settings()
    results["errata"] = _errata(results)
    say("figures")
    results["figures"] = paper_report.figures(out, results, trajs)
    say("report")
    paper_report.write(out, results, compile_pdf=compile_pdf)
    atomic_write_json(out / "results.json", _jsonable(results))
    say(f"done in {time.perf_counter() - t0:.1f} s")
    return results


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


#: Tolerances of the claim verdicts (stated in the report next to each verdict).
SYNC_TOL = 0.01  # rad: |q_m - q_s| below this for good counts as synchronised
CONV_TOL = 0.05  # relative parameter error below this for good counts as converged


#: integrator statistics carried into the results (no wall times or cache paths: results are reproducible)
_INTEGRATOR_KEYS = ("method", "rtol", "atol", "hmax", "steps", "rejected", "step_calls", "backend")


def _settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float | None:
    """First time after which ``err`` stays below ``tol`` (None if it never settles)."""
    bad = np.nonzero(err >= tol)[0]
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


def _run_metrics(result, run: Run, models) -> tuple[dict, dict]:
    """Per-run numbers for the report (from the dense output grid of ``result``) and plot arrays."""
    master, slave = models
    t = result.t
    qm, qs = result.columns_like("qm"), result.columns_like("qs")
    thm, ths = result.columns_like("thm"), result.columns_like("ths")
    err_m = np.linalg.norm(thm - master.theta, axis=1) / np.linalg.norm(master.theta)
    err_s = np.linalg.norm(ths - slave.theta, axis=1) / np.linalg.norm(slave.theta)
    sync = np.abs(qm - qs).max(axis=1)
    pm = np.asarray(master.fk.map(t.size)(qm.T)).T
    ps = np.asarray(slave.fk.map(t.size)(qs.T)).T
    s = result.summary
    dj = s.get("Delta_J", {})
    exc = s.get("excitation", {})
    f_y = result.columns_like("Fm")
    metrics = {
        "id": run.id, "label": run.label, "scenario": run.scenario, "controller": run.controller, "variant": run.variant,
        "force_scale": run.force_scale, "prediction": run.prediction, "status": s.get("status", "failed"), "message": s.get("message", ""),
        "delta_J": {"dp": dj.get("Delta_p"), "df": dj.get("Delta_f"), "robust_position": dj.get("robust_position"),
                    "quadrature": dj.get("quadrature"), "forces": dj.get("forces"), "notes": dj.get("notes")},
        "robust": {f"q{i + 1}": v for i, v in enumerate(dj.get("robust_position") or [])},
        "t_sync": _settle_time(t, sync, SYNC_TOL),
        "theta_err_final": {"m": float(err_m[-1]), "s": float(err_s[-1])},
        "theta_err_min": {"m": float(err_m.min()), "s": float(err_s.min())},
        "t_conv": {"m": _settle_time(t, err_m, CONV_TOL), "s": _settle_time(t, err_s, CONV_TOL)},
        "max_y_slave": float(ps[:, 1].max()),
        "max_y_master": float(pm[:, 1].max()),
        "lambda_min_P_final": {k: v.get("lambda_min_P_final") for k, v in exc.items()} if exc else {},
        "lambda_max_P_final": {k: v.get("lambda_max_P_final") for k, v in exc.items()} if exc else {},
        "final_q_error": s.get("final", {}).get("q_error"),
        "integrator": {k: s.get("integrator", {}).get(k) for k in _INTEGRATOR_KEYS},
        "dir": f"runs/{run.id}",
    }
    it = metrics["integrator"]
    metrics["integrator_summary"] = f"{it.get('method', '?')} rtol {it.get('rtol', '?')}, {it.get('steps', '?')} steps"
    traj = {"t": t, "pm_x": pm[:, 0], "pm_y": pm[:, 1], "ps_x": ps[:, 0], "ps_y": ps[:, 1], "Tm": result.column("Tm"),
            "Ts": result.column("Ts"), "Fm_norm": np.linalg.norm(f_y, axis=1)}
    for name in result.columns:
        if name[:2] in ("qm", "qs", "th") or name.startswith("lminP"):
            traj[name] = result.column(name)
    return metrics, traj


#: the reproduction integrates tighter than the simulator's default (rtol 1e-4, chosen for q to 1e-6): the Table's
#: Delta_p of the baseline converges only as 1.8e-3 relative at 1e-4 and 4e-5 at 1e-6 (tests/bench_sim.py accuracy)
REPRO_RTOL = 1e-6


def _simulations(out: Path, runs, say) -> tuple[dict, dict]:
    import dataclasses

    from .codegen import build_model
    from .sim import simulate, write_outputs
    from .spec.scenario import IntegratorSpec, get_scenario

    models = (build_model("paper-master"), build_model("paper-slave"))
    res, trajs = {}, {}
    for k, run in enumerate(runs, 1):
        say(f"simulation {k}/{len(runs)}: {run.label}")
        sc = get_scenario(run.scenario)
        sc = dataclasses.replace(sc, integrator=IntegratorSpec(rtol=REPRO_RTOL, atol=REPRO_RTOL * 1e-2))
        cac = run.controller == "cac"
        result = simulate(sc, controller=run.controller, variant=run.variant if cac else None,
                          prediction=run.prediction if cac else None, force_scale=run.force_scale, models=models)
        write_outputs(result, out / "runs" / run.id, force=True, figures=False)
        res[run.id], trajs[run.id] = _run_metrics(result, run, models)
        if k == 1:
            op = sc.operator.profile()
            tt = np.linspace(0.0, sc.horizon, 4001)
            trajs[run.id]["F_h_y"] = np.asarray(op.scalar(tt), dtype=float) * run.force_scale
    return res, trajs


def _table(runs: dict) -> dict:
    """The paper's Table side by side with ours (ratio = ours / paper)."""
    def cells(run_id, ctrl, scen):
        r = runs.get(run_id)
        out = {}
        for key in ("dp1", "dp2", "df1", "df2"):
            paper = PAPER_TABLE[ctrl][scen].get(key)
            vals = None if r is None else r["delta_J"]["dp" if key.startswith("dp") else "df"]
            ours = None if vals is None else float(vals[int(key[-1]) - 1])
            if paper is None and ours is None:
                continue
            out[key] = {"paper": paper, "ours": ours, "ratio": None if (paper is None or ours is None) else ours / paper}
        return out

    first = next(iter(runs.values()), {})
    dj = first.get("delta_J", {})
    return {
        "cac": {"A": cells("A-cac", "cac", "A"), "B": cells("B-cac", "cac", "B")},
        "cac_exact": {"A": cells("A-cac-exact", "cac", "A"), "B": cells("B-cac-exact", "cac", "B")},
        "baseline": {"A": cells("A-baseline", "baseline", "A"), "B": cells("B-baseline-10Fh", "baseline", "B")},
        "baseline_Fh": {"B": cells("B-baseline", "baseline", "B")},
        "method": (f"Delta_J = integral over the horizon of the paper's Delta_p, Delta_f (Section 4) with the delays; "
                   f"quadrature: {dj.get('quadrature')}; forces: {dj.get('forces')}."),
    }


def _t(x: float | None) -> str:
    return "never" if x is None else f"t = {x:.3g} s"


def _method_notes(runs: dict) -> tuple[str, str]:
    it = next(iter(runs.values()))["integrator"]
    method = (f"Integrator: {it['method']} (6-stage L-stable Rosenbrock, order 4, exact Jacobian from CasADi kernels "
              f"compiled once per structure, structured linear algebra in the compiled engine; backend {it['backend']}), "
              f"rtol {it['rtol']:g}, atol {it['atol']:g}, hmax {it['hmax']:g} s; "
              "delayed signals from each accepted step's own dense output (robots at rest at q(0) before t = 0); "
              "force jumps and their arrivals through each channel are breakpoints; wall contact located as an event. "
              "Accuracy (tests/test_sim_loop.py, tests/bench_sim.py): tightening rtol 10x changes final states and Delta_J "
              "by < 1e-4 relative; SciPy BDF with a dense history agrees to 1e-6.")
    defs = (f"Sync time: first t after which max_i |q_m^i(t) - q_s^i(t)| < {SYNC_TOL} rad for good. "
            f"Convergence time: first t after which ||theta~(t)|| / ||theta|| < {CONV_TOL} for good ('–': never). "
            "Robust measure: integral |q_m(t - T_m) - q_s| dt / integral |q_m(t - T_m)| dt per joint (does not explode near "
            "q_m = 0, unlike the paper's Delta_p). lambda_min(P) at the kappa_0 = 0.1 floor means that direction was never "
            "excited: the composite term's convergence guarantee needs excitation that the paper's 'no PE needed' understates.")
    return method, defs


def _verdict(ok: bool | None) -> str:
    return "not evaluated" if ok is None else ("reproduced" if ok else "not reproduced")


def _claims(results: dict) -> list[dict]:
    runs, lmi, tab = results["runs"], results["lmi"], results["table"]
    out = []
    th, pr = lmi["theorem"]["result"], lmi["proposition"]["result"]
    out.append({"claim": "The LMIs are feasible at the paper's settings (K = 100 I, lambda = 0.5, delays of Section 5)",
                "verdict": _verdict(th["feasible"] and pr["feasible"]),
                "evidence": f"Theorem margin t* = {th['margin']:.6g}, Proposition t* = {pr['margin']:.6g} "
                            f"(closed form; SDP {th['margin_sdp']:.6g} / {pr['margin_sdp']:.6g}, certificates verified: "
                            f"{th['certificate']['verified']} / {pr['certificate']['verified']})"})
    a = runs["A-cac"]
    ts = a["t_sync"]
    out.append({"claim": "Scenario A: master and slave synchronise around t = 10 s",
                "verdict": _verdict(ts is not None and ts <= 13.0),
                "evidence": f"max_i |q_m^i - q_s^i| stays below {SYNC_TOL} rad from {_t(ts)} "
                            "(criterion: by t = 13 s)"})
    tcm = a["t_conv"]["m"]
    out.append({"claim": "Scenario A: the master's estimates converge to the true values after t = 2 s (force onset)",
                "verdict": _verdict(tcm is not None),
                "evidence": f"law as printed: ||theta~_m||/||theta_m|| = {a['theta_err_final']['m']:.3g} at the end, stays below "
                            f"{CONV_TOL} from {_t(tcm)}; exact variant: {runs['A-cac-exact']['theta_err_final']['m']:.3g} "
                            f"(from {_t(runs['A-cac-exact']['t_conv']['m'])}); filtered prediction error: "
                            f"{runs['A-cac-filtered']['theta_err_final']['m']:.3g} (from {_t(runs['A-cac-filtered']['t_conv']['m'])})"})
    tcs = a["t_conv"]["s"]
    out.append({"claim": "Scenario A: the slave's estimates converge to the true values",
                "verdict": _verdict(tcs is not None),
                "evidence": f"law as printed: ||theta~_s||/||theta_s|| = {a['theta_err_final']['s']:.3g} at the end (below {CONV_TOL} "
                            f"from: {_t(tcs)}); exact variant: {runs['A-cac-exact']['theta_err_final']['s']:.3g} "
                            f"(from: {_t(runs['A-cac-exact']['t_conv']['s'])})"})
    b = runs["A-baseline"]
    out.append({"claim": "Scenario A: the baseline's estimates do not converge",
                "verdict": _verdict(b["t_conv"]["m"] is None and b["t_conv"]["s"] is None),
                "evidence": f"baseline final relative errors: master {b['theta_err_final']['m']:.3g}, slave {b['theta_err_final']['s']:.3g}"})
    bf = runs["B-baseline"]
    out.append({"claim": "Scenario B: the baseline driven with F_h does not reach the wall at y = 0.6 m",
                "verdict": _verdict(bf["max_y_slave"] < 0.6),
                "evidence": f"max slave end-effector y = {bf['max_y_slave']:.4f} m with F_h; with 10 F_h "
                            f"{runs['B-baseline-10Fh']['max_y_slave']:.4f} m; proposed with F_h {runs['B-cac']['max_y_slave']:.4f} m"})
    comps = []
    smaller = True
    for scen in ("A", "B"):
        for key, cell in tab["cac"][scen].items():
            base = tab["baseline"][scen].get(key)
            if base is None or cell["ours"] is None or base["ours"] is None:
                continue
            if cell["ours"] == 0 and base["ours"] == 0:
                comps.append(f"{scen} {key}: 0 for both (no contact force)")
                continue
            comps.append(f"{scen} {key}: {cell['ours']:.4g} vs {base['ours']:.4g}")
            smaller &= cell["ours"] < base["ours"]
    out.append({"claim": "The proposed method's Delta_J is smaller than the baseline's (Table)",
                "verdict": _verdict(smaller) if comps else "not evaluated",
                "evidence": "proposed vs baseline (B: baseline with 10 F_h as in the paper): " + "; ".join(comps)})
    pa = tab["cac"]["B"].get("dp2", {}).get("paper")
    pb = tab["baseline"]["B"].get("dp2", {}).get("paper")
    out.append({"claim": "(the paper's own Table) proposed Delta_p^2 < baseline Delta_p^2 in Scenario B",
                "verdict": "contradicted by the paper's own numbers" if (pa and pb and pa > pb) else "consistent",
                "evidence": f"the Table prints {pa} (proposed) against {pb} (baseline, driven with 10 F_h)"})
    return out


def _settings() -> dict:
    from .spec.scenario import open_choices

    out = open_choices()
    out["integrator.rtol"] = {"value": REPRO_RTOL, "reason": "the reproduction's tolerance (atol = rtol/100), tighter "
                              "than the simulator's default: the Table's Delta_p of the baseline converges only as "
                              "1.8e-3 relative at rtol 1e-4 and 4e-5 at 1e-6 against rtol 1e-10 (tests/bench_sim.py "
                              "accuracy)"}
    out["integrator.atol"] = {"value": REPRO_RTOL * 1e-2, "reason": "rtol/100"}
    return out


def _errata(results: dict) -> list[dict]:
    """All errata: the derivation's (printed model), the LMI section's, the simulator's, the report's."""
    from .analysis import ERRATA as LMI_ERRATA

    out = []
    seen = set()
    for robot in ("paper-master", "paper-slave"):
        for e in results["derivations"][robot]["errata"]:
            if e["item"] in seen:
                continue
            seen.add(e["item"])
            out.append({"item": f"model: {e['item']}", "text": f"printed {e['printed']}; derived {e['corrected']} ({e['note']})"})
    for text in LMI_ERRATA:
        out.append({"item": "stability analysis", "text": text})
    try:
        from .sim import ERRATA as SIM_ERRATA
    except ImportError:
        SIM_ERRATA = ()
    for text in SIM_ERRATA:
        out.append({"item": "controller / measures", "text": text})
    out += [{"item": "delay bounds", "text": "the paper gives T_m, T_s but not h_i, d_i; from the profiles: h_m = 0.6, "
             "h_s = 1.2 (sup over t), d_m = 0.9, d_s = 0.95 (max |dT/dt|, at t = 0)"},
            {"item": "Table, Scenario B", "text": "the printed Delta_p^2 (80.34 proposed vs 31.75 baseline) contradicts the text's "
             "claim that the proposed method tracks better, and the baseline in B is driven with 10 F_h"},
            {"item": "not given", "text": "force amplitude, onset and duration; Gamma_i, delta_i, alpha_i, mu_i0, kappa_i0, P_i0; "
             "the filter pole; g; the horizon; the history before t = 0; the integrator and step (see the settings table)"}]
    return out

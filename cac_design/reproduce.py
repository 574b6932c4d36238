"""Reproduce the paper end to end: derivations, LMIs, delay margins, Scenarios A and B, claims, sensitivity.

:func:`reproduce` runs everything from nothing and returns the ``results`` dict that the report shows —
every number of the report comes from it, and it is written as ``results.json``.  The steps, in order:

1. derive both paper robots (documents under ``derivations/``; θ, bounds, errata);
2. measure h_i, d_i of the paper's delay profiles (Assumption 1);
3. the LMI of the Theorem and of the Proposition at the paper's operating point (K = 100 I, λ = 0.5, ρ^M
   from the derivation), by SDP and closed form, and the delay margins;
4. the simulations of :data:`RUNS` at the settings :data:`~cac_design.reproduction.runs.NOMINAL` (chosen
   from the paper's text, with their reasons), their evidence, the paper's Δ_J analysed for integrability
   and convergence, and the same runs at rtol/10 (how many digits the evidence has);
5. each claim of the paper judged by its criterion (:mod:`cac_design.reproduction.claims`);
6. the sensitivity study of every verdict over the settings the paper leaves open
   (:mod:`cac_design.reproduction.sensitivity`);
7. figures, the report (Markdown, LaTeX, PDF where pdflatex exists) and ``results.json``.

Wall times go to ``timings.json`` only: every other file regenerates byte for byte.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .io import atomic_write_json, atomic_write_text
from .reproduction.runs import NOMINAL, REASONS, REPRO_RTOL, RUNS, Run

if TYPE_CHECKING:
    from .codegen import ModelFunctions
    from .sim.run import SimResult

__all__ = ["reproduce", "RUNS", "Run", "REPRO_RTOL", "PAPER_TABLE", "PAPER_GAINS"]

#: The paper's Table (Δ_J): proposed method and the baseline, Scenarios A and B.
PAPER_TABLE = {
    "cac": {"A": {"dp1": 3.0677, "dp2": 7.8993}, "B": {"dp1": 7.5566, "dp2": 80.3351, "df1": 16.3386, "df2": 20.9843}},
    "baseline": {
        "A": {"dp1": 32.9066, "dp2": 43.7317},
        "B": {"dp1": 17.6223, "dp2": 31.7531, "df1": 20.9547, "df2": 25.8604},
    },
}

#: The paper's operating point for the LMI: K = 100 I, λ = 0.5 (Section 5.2).
PAPER_GAINS = {"k": 100.0, "lam": 0.5}

#: worker processes of the sensitivity study where the caller does not say (results do not depend on it)
DEFAULT_WORKERS = 1

Progress = Callable[[str], None]


def _derivations(out: Path, progress: Progress) -> dict:
    from .reporting.derivation import json_payload, latex, markdown
    from .spec.robot import PRESETS
    from .symbolic.certify import certify
    from .symbolic.model import derive
    from .symbolic.paper import paper_errata

    res = {}
    for robot in ("paper-master", "paper-slave"):
        progress(f"deriving {robot}")
        model = derive(PRESETS[robot])  # the planar preset itself (what load_robot returns for its name)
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
    from .spec import delays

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
        inp = LmiInputs(
            h_m=h_m,
            h_s=h_s,
            d_m=d_m,
            d_s=d_s,
            lam_m=PAPER_GAINS["lam"],
            lam_s=PAPER_GAINS["lam"],
            K_m=PAPER_GAINS["k"],
            K_s=PAPER_GAINS["k"],
            rho_m=rho_m,
            rho_s=rho_s,
            form=form,
            dof=2,
        )
        res = check_lmi(inp, method="both")
        equal = delay_margin(inp, ratio=None, method="both")
        along = delay_margin(inp, ratio=h_s / h_m, method="both")
        out[form] = {
            "result": res.as_dict(),
            "delay_margin_equal": equal.as_dict(),
            "delay_margin_paper_ratio": along.as_dict(),
        }
    return out


def reproduce(
    out_dir: str | Path,
    *,
    progress: Progress | None = None,
    runs: tuple[Run, ...] = RUNS,
    compile_pdf: bool = True,
    workers: int = DEFAULT_WORKERS,
    study: bool = True,
) -> dict:
    """Run the whole reproduction into ``out_dir`` (which the caller has checked/created).

    Returns the results dict (also written to ``out_dir/results.json``); ``cac-design reproduce --out DIR``
    is this call plus the output-directory checks.  It derives both robots, checks the LMIs and their delay
    margins, runs the simulations of :data:`RUNS`, judges every claim, and (``study``) runs the sensitivity
    study on ``workers`` processes (the numbers do not depend on ``workers``; with more than one, a script that
    calls this needs the ``if __name__ == "__main__":`` guard of :mod:`multiprocessing`).  Wall times are
    written to ``timings.json`` and nowhere else.

    Examples
    --------
    >>> from cac_design.reproduce import RUNS
    >>> [r.id for r in RUNS][:4]
    ['A-cac', 'A-cac-exact', 'A-cac-filtered', 'A-cac-exact-filtered']
    """
    from .reporting import paper_report
    from .reporting.latex import have_pdflatex

    out = Path(out_dir)
    say = progress or (lambda _msg: None)
    clock: dict[str, float | dict] = {}  # seconds per stage; "runs": the seconds of each run
    t_start = time.perf_counter()

    def lap(name: str, since: float) -> float:
        now = time.perf_counter()
        clock[name] = now - since
        return now

    t = t_start
    results: dict = {"paper_table": PAPER_TABLE, "gains": PAPER_GAINS}
    results["derivations"] = _derivations(out, say)
    t = lap("derivations_s", t)
    horizon = _horizon()
    results["delays"] = _delays(horizon)
    results["lmi"] = _lmi(results["derivations"], results["delays"], say)
    t = lap("lmi_s", t)
    results["runs"], trajs, evidence, results["delta_j"], clock["runs"] = _simulations(out, runs, say)
    t = lap("simulations_s", t)
    results["tolerance"] = _tolerance_check(runs, evidence, say)
    t = lap("tolerance_check_s", t)
    results["table"] = _table(results["runs"], results["delta_j"])
    results["delta_j_cases"] = [list(c) for c in DELTA_J_CASES if c[0] in results["delta_j"]]
    from .reproduction.sensitivity import AXES, run_study

    if study and all(rid in evidence for ax in AXES for rid in ax.runs):
        results["sensitivity"] = run_study(evidence, workers=workers, progress=say)
        t = lap("sensitivity_s", t)
    results["claims"] = _claims(results, evidence)
    results["diagnostics"] = _diagnostics(results, evidence)
    results["sim_method"], results["definitions"] = _method_notes(results["runs"])
    results["settings"] = _settings()
    results["errata"] = _errata(results)
    pdf = ("compiled" if have_pdflatex() else "pdflatex not found") if compile_pdf else "not requested (--no-pdf)"
    results["report"] = {"pdf": pdf, "lacks": _lacks(pdf)}
    say("figures")
    results["figures"] = paper_report.figures(out, results, trajs)
    t = lap("figures_s", t)
    say("report")
    # the report is rendered from what results.json holds (key-sorted JSON), not from the dicts in their insertion
    # order: rendering again from results.json then gives the same bytes (tests/test_report_render.py), and a table
    # that lists a dict's entries lists them in the same order either way
    record = json.loads(json.dumps(_jsonable(results), sort_keys=True))
    paper_report.write(out, record, compile_pdf=compile_pdf and pdf == "compiled")
    lap("report_s", t)
    atomic_write_json(out / "results.json", record)
    clock["total_s"] = time.perf_counter() - t_start
    atomic_write_json(
        out / "timings.json",
        {"note": "wall times of this reproduction (the only file that differs between two runs)", **clock},
    )
    say(f"done in {clock['total_s']:.1f} s")
    return results


def _horizon() -> float:
    from .reproduction.runs import scenario_for

    return scenario_for(RUNS[0]).horizon


def _lacks(pdf: str) -> list[str]:
    """What the report cannot give, said in the report itself."""
    out = []
    if pdf != "compiled":
        out.append(
            f"report.pdf and report-page1.png were not written ({pdf}); report.tex is complete and compiles "
            "with pdflatex"
        )
    out += [
        "the paper's figures are not available (its source has empty \\includegraphics): the criteria are "
        "read from its text",
        "the baseline is a reconstruction of Sarras et al. (2014), not its authors' code",
        "the paper's Delta_J is not a finite number for these runs (not integrable): no ratio to the paper's "
        "Table can be quoted; the Table's claims are judged on its 1 ms grid value and on the weighted measures",
    ]
    return out


def _jsonable(obj: Any) -> Any:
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


#: the cases whose Δ_J is analysed in full (truncations, trapezoid on finer grids) and shown: (run, measure, joint,
#: label); every other run gets integrability, singularities and the weighted measures
DELTA_J_CASES = (
    ("A-cac", "position", 0, "A, proposed, Delta_p^1"),
    ("A-cac", "position", 1, "A, proposed, Delta_p^2"),
    ("A-baseline", "position", 0, "A, baseline, Delta_p^1"),
    ("A-baseline", "position", 1, "A, baseline, Delta_p^2"),
    ("B-cac", "position", 0, "B, proposed, Delta_p^1"),
    ("B-cac", "position", 1, "B, proposed, Delta_p^2"),
    ("B-baseline-10Fh", "position", 0, "B, baseline 10 F_h, Delta_p^1"),
    ("B-baseline-10Fh", "position", 1, "B, baseline 10 F_h, Delta_p^2"),
    ("B-cac", "force", 0, "B, proposed, Delta_f^1"),
    ("B-cac", "force", 1, "B, proposed, Delta_f^2"),
    ("B-baseline-10Fh", "force", 0, "B, baseline 10 F_h, Delta_f^1"),
    ("B-baseline-10Fh", "force", 1, "B, baseline 10 F_h, Delta_f^2"),
)

#: integrator statistics carried into the results (no wall times or cache paths: results are reproducible)
_INTEGRATOR_KEYS = ("method", "rtol", "atol", "hmax", "steps", "rejected", "step_calls", "backend")
#: summary keys that hold wall times (kept out of runs/<id>/summary.json, written to timings.json)
_WALL_TIME_KEYS = ("timing",)


def _deterministic(result: SimResult) -> SimResult:
    """The run with its summary's JSON form stripped of wall times (``timing``, ``integrator.build_s``)."""
    d = json.loads(json.dumps(result.summary.to_dict()))
    for k in _WALL_TIME_KEYS:
        d.pop(k, None)
    d.get("integrator", {}).pop("build_s", None)
    return dataclasses.replace(result, summary=result.summary.with_record(d))


def _run_metrics(result: SimResult, run: Run, ev: dict) -> tuple[dict, dict]:
    """Per-run numbers for the report (the evidence, Δ_J on the 1 ms grid, statistics) and plot arrays."""
    master, slave = _models()
    t = result.t
    qm, qs = result.columns_like("qm"), result.columns_like("qs")
    pm = np.asarray(master.fk.map(t.size)(qm.T)).T
    ps = np.asarray(slave.fk.map(t.size)(qs.T)).T
    s = result.summary
    dj = s.get("Delta_J", {})
    exc = ev.get("excitation") or {}
    metrics = {
        "id": run.id,
        "label": run.label,
        "scenario": run.scenario,
        "controller": run.controller,
        "variant": run.variant,
        "force_scale": run.force_scale,
        "prediction": run.prediction,
        "status": s.get("status", "failed"),
        "message": s.get("message", ""),
        "delta_J": {
            "dp": dj.get("Delta_p"),
            "df": dj.get("Delta_f"),
            "df_reflection": dj.get("Delta_f_reflection"),
            "quadrature": dj.get("quadrature"),
            "forces": dj.get("forces"),
        },
        "robust": ev["robust"],
        **{
            k: ev[k]
            for k in (
                "t_sync",
                "sync_error_final",
                "t_conv",
                "theta_err_final",
                "theta_err_min",
                "theta_err_mean",
                "max_y_slave",
                "wall",
                "first_contact",
                "release",
                "grid",
                "travel_after_contact",
            )
        },
        "excitation": exc,
        "lambda_min_P_final": {k: v["lambda_min_P_final"] for k, v in exc.items()},
        "final_q_error": s.get("final", {}).get("q_error"),
        "integrator": {k: s.get("integrator", {}).get(k) for k in _INTEGRATOR_KEYS},
        "dir": f"runs/{run.id}",
    }
    if run.scenario == "B":
        metrics["wall_force_L2"] = _wall_force_l2(result, run)
    it = metrics["integrator"]
    metrics["integrator_summary"] = f"{it.get('method', '?')} rtol {it.get('rtol', '?')}, {it.get('steps', '?')} steps"
    f_y = result.columns_like("Fm")
    traj = {
        "t": t,
        "pm_x": pm[:, 0],
        "pm_y": pm[:, 1],
        "ps_x": ps[:, 0],
        "ps_y": ps[:, 1],
        "Tm": result.column("Tm"),
        "Ts": result.column("Ts"),
        "Fm_norm": np.linalg.norm(f_y, axis=1),
    }
    for name in result.columns:
        if name[:2] in ("qm", "qs", "th") or name.startswith(("lminP", "gram", "decay", "bias")):
            traj[name] = result.column(name)
    return metrics, traj


#: the tails over which the F_e in L2 check of the Proposition integrates F_e^2 (from these times to the end, s)
FE_TAILS = (8.0, 10.0, 15.0)


def _wall_force_l2(result: SimResult, run: Run) -> dict:
    """The Proposition's hypothesis F_e in L2, checked on the run: int F_e^2 dt over the run and over its tails, the
    last time in contact and F_e at the end (F_e = k (y - c) while the tip is beyond the wall; 5 ms output grid)."""
    from .reproduction.runs import scenario_for

    k = scenario_for(run).environment.stiffness
    t = result.t
    fe = k * np.maximum(result.column("wall_gap"), 0.0)
    sq = fe**2
    on = np.nonzero(fe > 0)[0]

    def integral(t0: float) -> float:
        m = t >= t0
        return float(np.trapezoid(sq[m], t[m])) if m.sum() > 1 else 0.0

    return {
        "int_Fe2": integral(0.0),
        "tails": {f"{t0:g}": integral(t0) for t0 in FE_TAILS},
        "last_contact": float(t[on[-1]]) if on.size else None,
        "Fe_final": float(fe[-1]),
        "Fe_max": float(fe.max()),
        "grid": "5 ms output grid, trapezoid",
    }


def _models() -> tuple[ModelFunctions, ModelFunctions]:
    from .reproduction.sensitivity import _models as models

    return models()


def _simulations(out: Path, runs: Sequence[Run], say: Callable[[str], None]) -> tuple[dict, dict, dict, dict, dict]:
    """The runs at the nominal settings: their outputs under ``runs/<id>/``, metrics, plot arrays, evidence,
    the full Δ_J analysis, and their wall times."""
    from .reporting.run_files import write_outputs
    from .reproduction.runs import scenario_for
    from .reproduction.sensitivity import simulate_evidence
    from .sim.measure import LoopSignals, measure, tracking_measures

    res, trajs, evidence, analyses, timing = {}, {}, {}, {}, {}
    for k, run in enumerate(runs, 1):
        say(f"simulation {k}/{len(runs)}: {run.label}")
        ev, built, sol = simulate_evidence(run.id, NOMINAL, keep=True, diagnostics=True)
        result = measure(built, sol)
        series = ev.pop("series", None)
        an = tracking_measures(LoopSignals(built, sol), full=any(c[0] == run.id for c in DELTA_J_CASES))
        analyses[run.id] = {key: None if v is None else [m.as_dict() for m in v] for key, v in an.items()}
        write_outputs(_deterministic(result), out / "runs" / run.id, force=True, figures=False)
        timing[run.id] = dict(result.summary["timing"])
        res[run.id], trajs[run.id] = _run_metrics(result, run, ev)
        if series is not None:
            trajs[run.id]["series"] = series
        evidence[run.id] = ev
        if k == 1:
            sc = scenario_for(run)
            tt = np.linspace(0.0, sc.horizon, 4001)
            trajs[run.id]["F_h_y"] = np.asarray(sc.operator.profile().scalar(tt), dtype=float) * run.force_scale
    return res, trajs, evidence, analyses, timing


#: the tolerance check integrates again at rtol / TOLERANCE_FACTOR
TOLERANCE_FACTOR = 10.0


def _rel(a: ArrayLike | None, b: ArrayLike | None) -> float | None:
    if a is None or b is None:
        return None if (a is None) == (b is None) else float("inf")
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _worst(w: float, v: float | None) -> float:
    """The larger of ``w`` and ``v``; a missing ``v`` (both runs without the value) does not count."""
    return w if v is None else max(w, v)


def _tolerance_check(runs: Sequence[Run], evidence: dict, say: Callable[[str], None]) -> dict:
    """How much the evidence moves when the integrator's tolerance is tightened 10×: its converged digits."""
    from .reproduction.sensitivity import simulate_evidence

    say(f"tolerance check: the runs again at rtol {REPRO_RTOL / TOLERANCE_FACTOR:g}")
    per_run, worst = {}, {"robust": 0.0, "theta_err_final": 0.0, "t_sync_s": 0.0, "t_conv_s": 0.0, "max_y_slave": 0.0}
    for run in runs:
        fine = simulate_evidence(run.id, NOMINAL, rtol=REPRO_RTOL / TOLERANCE_FACTOR, excitation_final=False)
        ev = evidence[run.id]
        d: dict[str, float | None] = {}
        for key in ("position", "force", "force_reflection"):
            a, b = ev["robust"][key], fine["robust"][key]
            if a is not None and b is not None and None not in a["value"] and None not in b["value"]:
                rel = _rel(a["value"], b["value"])
                d[f"robust_{key}"] = rel
                worst["robust"] = _worst(worst["robust"], rel)
        theta_m, theta_s = (_rel(ev["theta_err_final"][s], fine["theta_err_final"][s]) for s in ("m", "s"))
        theta = None if theta_m is None or theta_s is None else max(theta_m, theta_s)
        y_slave = _rel(ev["max_y_slave"], fine["max_y_slave"])
        d["theta_err_final"], d["max_y_slave"] = theta, y_slave
        for key, get in (("t_sync_s", lambda e: e["t_sync"]), ("t_conv_s", lambda e: e["t_conv"]["m"])):
            a, b = get(ev), get(fine)
            diff = None if (a is None or b is None) else abs(a - b)
            d[key] = diff
            if diff is not None:
                worst[key] = max(worst[key], diff)
        worst["theta_err_final"] = _worst(worst["theta_err_final"], theta)
        worst["max_y_slave"] = _worst(worst["max_y_slave"], y_slave)
        per_run[run.id] = d
    return {
        "rtol": REPRO_RTOL,
        "rtol_check": REPRO_RTOL / TOLERANCE_FACTOR,
        "runs": per_run,
        "worst": worst,
        "digits_robust": significant_digits(worst["robust"]),
        "note": "relative changes (times: absolute, s) of the evidence between rtol 1e-6 and 1e-7; the times are "
        "read on the 1 ms evidence grid",
    }


def significant_digits(rel_change: float | None, *, most: int = 4) -> int:
    """Significant digits a number has converged to, given its relative change under refinement.

    Examples
    --------
    >>> significant_digits(3e-6), significant_digits(2e-3), significant_digits(0.3)
    (4, 2, 1)
    """
    if rel_change is None or rel_change <= 0:
        return most
    return int(min(most, max(1, np.floor(-np.log10(2.0 * rel_change)))))


def _table(runs: dict, analyses: dict) -> dict:
    """The paper's Table beside ours: the 1 ms trapezoid (what a grid gives), whether Δ_J is integrable at all,
    and the weighted measure R; a ratio to the paper only where Δ_J is integrable."""

    def cells(run_id: str, ctrl: str, scen: str) -> dict:
        r = runs.get(run_id)
        an = analyses.get(run_id, {})
        out = {}
        for key in ("dp1", "dp2", "df1", "df2", "dfr1", "dfr2"):
            paper = PAPER_TABLE[ctrl][scen].get(key)
            kind = {"dp": "position", "df": "force", "dfr": "force_reflection"}[key[:-1]]
            j = int(key[-1]) - 1
            trap = (
                None
                if r is None
                else r["delta_J"]["dp" if kind == "position" else ("df" if kind == "force" else "df_reflection")]
            )
            a = (an.get(kind) or [None, None])[j] if an else None
            if paper is None and (trap is None or a is None):
                continue
            integrable = None if a is None else a["integrable"]
            value = None if a is None else a["value"]
            out[key] = {
                "paper": paper,
                "ours": None if trap is None else float(trap[j]),
                "integrable": integrable,
                "value": value,
                "weighted": None if a is None else a["weighted"],
                "ratio": None if (paper is None or not integrable or value is None) else value / paper,
            }
        return out

    return {
        "cac": {"A": cells("A-cac", "cac", "A"), "B": cells("B-cac", "cac", "B")},
        "cac_exact": {"A": cells("A-cac-exact", "cac", "A"), "B": cells("B-cac-exact", "cac", "B")},
        "baseline": {"A": cells("A-baseline", "baseline", "A"), "B": cells("B-baseline-10Fh", "baseline", "B")},
        "baseline_Fh": {"B": cells("B-baseline", "baseline", "B")},
        "method": (
            "'1 ms grid': the paper's Delta_J by the composite trapezoidal rule on a uniform 1 ms grid of the dense "
            "output (a grid-dependent number where Delta_J is not integrable); 'integrable': whether the "
            "integral exists (event-located quadrature, see the convergence table); R: the weighted measure "
            "int |num| dt (where den is not 0) / int |den| dt; forces: joint torques F_m = J_m^T F_h, F_s = J_s^T F_e."
        ),
    }


def _t(x: float | None) -> str:
    return "never" if x is None else f"t = {x:.3g} s"


def _method_notes(runs: dict) -> tuple[str, str]:
    from .analysis.quadrature import GAUSS_NODES
    from .reproduction.evidence import CONV_TOL, EVIDENCE_DT, SYNC_TOL
    from .sim.measure import MEASURE_STEP

    it = next(iter(runs.values()))["integrator"]
    method = (
        f"Integrator: {it['method']} (6-stage L-stable Rosenbrock, order 4, exact Jacobian from CasADi kernels "
        f"compiled once per structure, structured linear algebra in the compiled engine; backend {it['backend']}), "
        f"rtol {it['rtol']:g}, atol {it['atol']:g}, hmax {it['hmax']:g} s; "
        "delayed signals from each accepted step's own dense output (robots at rest at q(0) before t = 0); "
        "force jumps and their arrivals through each channel are breakpoints; wall contact located as an event. "
        f"Evidence (times, errors, maxima) on a uniform {EVIDENCE_DT * 1e3:g} ms grid of the dense output; the "
        f"weighted measures and Delta_J by {GAUSS_NODES}-point Gauss-Legendre on panels of at most "
        f"{MEASURE_STEP * 1e3:g} ms that end on every located zero of numerator and denominator, on the force "
        "jumps and (graded geometrically) towards every singularity; quadrature errors from halving every panel. "
        f"Every run is repeated at rtol {REPRO_RTOL / TOLERANCE_FACTOR:g}: the tolerance check gives the digits "
        "the evidence has."
    )
    defs = (
        f"Sync time: first t after which max_i |q_m^i(t) - q_s^i(t)| < {SYNC_TOL} rad for good. "
        f"Convergence time: first t after which ||theta~(t)|| / ||theta|| < {CONV_TOL} for good ('never': not by "
        "the end). Weighted measures: R_p^i = int |q_m^i(t - T_m) - q_s^i| dt (where q_m^i(t - T_m) is not 0) / "
        "int |q_m^i(t - T_m)| dt "
        "and R_f^i likewise with F_m^i + F_s^i(t - T_s) over F_s^i(t - T_s): the |den|-weighted time averages of "
        "Delta_p and Delta_f (force reflection), finite where the paper's Delta_J is not. lambda_min(P) ends at "
        "kappa_0 on both sides: there mu = 0 and forgetting stops - it is not a measure of excitation; the Gram "
        "matrix int Y_o^T Y_o dt (no forgetting) and lambda_min(P_d) are."
    )
    return method, defs


def _yes(flag: object) -> str:
    return "yes" if flag else "no"


def _lmi_claim(results: dict) -> dict:
    lmi = results["lmi"]
    th, pr = lmi["theorem"]["result"], lmi["proposition"]["result"]
    ok = bool(th["feasible"] and pr["feasible"])
    return {
        "kind": "claim",
        "chosen_from": [],
        "id": "lmi",
        "claim": "The LMIs are feasible at the paper's settings (K = 100 I, lambda = 0.5, delays of Section 5)",
        "quote": "with K_m = K_s = 100 I, lambda_m = lambda_s = 0.5 (5.2)",
        "criterion": "Pi < 0 and Xi < 0 for some R_m, R_s > 0 (closed form and SDP with a verified certificate)",
        "verdict": "reproduced" if ok else "not reproduced",
        "evidence": f"Theorem margin t* = {th['margin']:.6g}, Proposition t* = {pr['margin']:.6g} (closed form; SDP "
        f"{th['margin_sdp']:.4g} / {pr['margin_sdp']:.4g} to its tolerance {th['tolerance']:g}, "
        f"certificates verified: {_yes(th['certificate']['verified'])} / {_yes(pr['certificate']['verified'])})",
        "sensitivity": "independent of the open settings (Gamma_i, mu_i0, the filter pole and the force do not "
        "enter Pi or Xi)",
        "robust": True,
        "depends_on": [],
    }


def _claims(results: dict, evidence: dict) -> list[dict]:
    """Every claim with its verdict at the nominal settings and its sensitivity to the open ones."""
    from .reproduction.claims import CLAIMS

    sens = (results.get("sensitivity") or {}).get("claims", {})
    out = [_lmi_claim(results)]
    for c in CLAIMS:
        v, txt = c.judge(evidence)
        cl = sens.get(c.id)
        out.append(
            {
                "id": c.id,
                "claim": c.text,
                "quote": c.quote,
                "criterion": c.criterion,
                "verdict": v.value,
                "evidence": txt,
                "sensitivity": cl["summary"] if cl else "not studied",
                "robust": cl["robust"] if cl else None,
                "depends_on": cl["depends_on"] if cl else [],
                "kind": c.kind,
                "chosen_from": list(c.chosen_from),
            }
        )
    tab = results["paper_table"]
    pa, pb = tab["cac"]["B"]["dp2"], tab["baseline"]["B"]["dp2"]
    out.append(
        {
            "kind": "claim",
            "chosen_from": [],
            "id": "table_self",
            "claim": "(the paper's own Table) proposed Delta_p^2 < baseline Delta_p^2 in Scenario B",
            "quote": "our method still has advantage (5.3)",
            "criterion": "the printed numbers themselves",
            "verdict": "contradicted by the paper's own numbers" if pa > pb else "consistent",
            "evidence": f"the Table prints {pa} (proposed) against {pb} (baseline, driven with 10 F_h)",
            "sensitivity": "printed numbers",
            "robust": True,
            "depends_on": [],
        }
    )
    return out


def _diagnostics(results: dict, evidence: dict) -> dict:
    """Why each side converges or not: the numbers of the report's explanation."""
    out: dict = {}
    for rid in ("A-cac", "A-cac-exact", "B-cac"):
        ev = evidence.get(rid)
        if ev and ev.get("excitation"):
            out[rid] = {
                "theta_err_final": ev["theta_err_final"],
                "t_conv": ev["t_conv"],
                **{
                    f"{k}_{tag}": e[k]
                    for tag, e in ev["excitation"].items()
                    for k in (
                        "lambda_min_P_final",
                        "lambda_min_Pd_final",
                        "gram_eigenvalues_final",
                        "decay_final",
                        "bias_final",
                        "gram_rel_error",
                    )
                },
            }
    pts = (results.get("sensitivity") or {}).get("points", {}).get("gains")
    if pts:
        rows = []
        for p in pts:
            g, mu0 = p["values"]
            row = {"gamma": g, "mu0": mu0}
            for rid, tag in (("A-cac", "printed"), ("A-cac-exact", "exact")):
                e = p["evidence"][rid]
                row[tag] = {
                    "err_s": e["theta_err_final"]["s"],
                    "err_m": e["theta_err_final"]["m"],
                    "t_conv_s": e["t_conv"]["s"],
                    "t_conv_m": e["t_conv"]["m"],
                    "bias_s": (e.get("bias_final") or {}).get("s"),
                    "lambda_min_Pd_s": (e.get("lambda_min_Pd_final") or {}).get("s"),
                }
            rows.append(row)
        out["gains"] = rows
        pr = [r["printed"] for r in rows]
        out["printed_slave_error_range"] = [min(r["err_s"] for r in pr), max(r["err_s"] for r in pr)]
        # the estimates settle on the bias once the adaptation has had time to (Gamma_i >= I within 20 s)
        out["printed_bias_mismatch"] = max(
            abs(p["printed"]["err_s"] - p["printed"]["bias_s"]) / p["printed"]["err_s"]
            for p in rows
            if p["printed"]["bias_s"] is not None and p["gamma"] >= 1.0
        )
        out["printed_bias_mismatch_all"] = max(
            abs(r["err_s"] - r["bias_s"]) / r["err_s"] for r in pr if r["bias_s"] is not None
        )
        ex = [r for r in rows if r["exact"]["t_conv_s"] is not None]
        out["exact_slave_converges_at"] = [
            [r["gamma"], r["mu0"], r["exact"]["t_conv_s"], r["exact"]["err_s"]] for r in ex
        ]
    return out


def _settings() -> dict:
    """Every open setting: the scenario defaults, overridden where the reproduction chooses its own."""
    from .reproduction.evidence import CONV_TOL, EVIDENCE_DT, SYNC_TOL
    from .reproduction.sensitivity import (
        DELTAS,
        FILTER_POLES,
        FORCE_AMPLITUDES,
        FORCE_DURATIONS,
        GAMMAS,
        HORIZONS,
        KAPPA0S,
        MU0S,
        P0S,
    )
    from .sim.measure import MEASURE_STEP
    from .spec.scenario import open_choices

    # the paper's runs model no actuator: the optional [actuators] section (off by default) is not one of its settings
    out = {k: v for k, v in open_choices().items() if not k.startswith("actuators.")}
    n = NOMINAL

    def rng(vals: Sequence[float], unit: str = "") -> str:
        return f"studied over {min(vals):g}-{max(vals):g}{(' ' + unit) if unit else ''}"

    def put(key: str, value: object, reason: str, studied: str | None = None) -> None:
        out[key] = {"value": value, "reason": reason + (f" ({studied})" if studied else "")}

    put("operator.amplitude", n.amplitude, REASONS["operator.amplitude"], rng(FORCE_AMPLITUDES, "N"))
    put("operator.onset", n.onset, REASONS["operator.onset"])
    put("operator.duration", n.duration, REASONS["operator.duration"], rng(FORCE_DURATIONS, "s"))
    for side in ("master", "slave"):
        put(f"cac.{side}.Gamma", n.gamma, REASONS["cac.Gamma"], rng(GAMMAS) + ", both sides alike")
        put(f"cac.{side}.mu0", n.mu0, REASONS["cac.mu0"], rng(MU0S, "1/s") + ", both sides alike")
        put(f"baseline.{side}.Gamma", n.gamma_baseline, REASONS["baseline.Gamma"], rng(GAMMAS) + ", both sides alike")
        put(f"cac.{side}.delta", n.delta, REASONS["cac.delta"], rng(DELTAS) + ", both sides alike")
        put(f"cac.{side}.kappa0", n.kappa0, REASONS["cac.kappa0"], rng(KAPPA0S) + " with P0, both sides alike")
        put(f"cac.{side}.P0", n.p0, REASONS["cac.P0"], rng(P0S) + " with kappa0, both sides alike")
    put("horizon", n.horizon, REASONS["horizon"], rng(HORIZONS, "s"))
    put("cac.filter_pole", n.filter_pole, REASONS["cac.filter_pole"], rng(FILTER_POLES, "1/s"))
    put(
        "integrator.rtol",
        REPRO_RTOL,
        "the reproduction's tolerance (atol = rtol/100), tighter than the simulator's "
        "default; every run is repeated at rtol/10 and the evidence's change is reported (the tolerance check)",
    )
    put("integrator.atol", REPRO_RTOL * 1e-2, "rtol/100")
    put("evidence.dt", EVIDENCE_DT, "grid of the time-domain evidence (sync and convergence times, maxima)")
    put(
        "measures.step",
        MEASURE_STEP,
        "panels of the event-located quadrature of Delta_J and the weighted measures "
        "(every zero is located and ends a panel; errors from halving every panel)",
    )
    put("criteria.sync_tol", SYNC_TOL, "synchronised: max_i |q_m^i - q_s^i| below this for good (rad)")
    put("criteria.conv_tol", CONV_TOL, "converged: ||theta~||/||theta|| below this for good")
    return out


#: slips in the paper's text beyond its model and its measures (found by re-deriving its proof and notation)
PAPER_TEXT_ERRATA: tuple[tuple[str, str], ...] = (
    (
        "notation",
        "'lambda_min(M) and lambda_max(M) denote the maximum and the minimum eigenvalue': the two are "
        "swapped (lambda_min is the minimum)",
    ),
    (
        "proof of the Theorem, Claim 1",
        "in the derivative of theta~_i, -Gamma_i(Y_i^T eta_i + (xi_i + delta_i) P_i "
        "theta~_i), the paper's source types P_i as the two letters P and i (the subscript is lost); P_i of "
        "eq. (update_P) is meant",
    ),
    (
        "proof of the Theorem, Claim 2",
        "the derivative of the Lyapunov function of Claim 2 drops a factor 2: the "
        "time derivative of theta~^T Gamma^-1 theta~ is twice theta~^T Gamma^-1 times the derivative of theta~",
    ),
    (
        "proof of the Theorem, Claim 2",
        "'if ||theta_i|| >= 1/alpha_i' (and '||theta|| >= sqrt(2)/alpha'): the bound "
        "is on the estimation error, ||theta~_i|| >= 1/alpha_i",
    ),
    (
        "simulation setup, C_i",
        "the printed C entries write sin(q_{2_i}), dq_{1_i}, dq_{2_i}: the indices are swapped "
        "against q_{i_2}, dq_{i_1}, dq_{i_2} everywhere else (the entries are right once read so)",
    ),
    (
        "simulation setup, F_h",
        "the text calls the operator force 'a step signal', the caption of Fig. fhy_free 'the "
        "rectangle human input force'; Scenario B's description (contact while pushing, then release) needs the "
        "rectangle, which is simulated",
    ),
)


#: how each erratum of the analysis and simulator lists (cac_design.analysis.ERRATA, cac_design.sim.ERRATA) is
#: classed: (a phrase that identifies it, "error" of the paper or "note" of this reproduction, replacement text or
#: None).  An erratum that matches no phrase is a note (and a test lists the unmatched).
ERRATA_CLASSES: tuple[tuple[str, str, str | None], ...] = (
    ("eq. (dotV)", "error", None),
    (
        "reuses the label eq:LMI_PI",
        "error",
        "Proposition: a label clash in the paper's source - the LMI Xi carries the label eq:LMI_PI of the Theorem's Pi "
        "(here it is called eq. (LMI_XI)); Xi itself is consistent: it is Pi with the nu-terms doubled (2 nu_m, 2 nu_s), "
        "as V_bar = 2 V_1 + V_2 + V_3 + 2 V_4 (eq. (barV)) gives.",
    ),
    ("called positive definite matrices", "error", None),
    ("depends on K_i only through", "note", None),
    ("splits into two", "note", None),
    ("Jensen step", "error", None),
    ("reuses the symbol of the adaptive", "error", None),
    ("integrating eq. (dbarV)", "error", None),
    ("z(0) = 0 with P(0) = P0", "error", None),
    ("the matrix norm in mu", "error", None),
    (
        "has no upper bound",
        "note",
        "With mu = 0 (lambda_min(P) at kappa_0) forgetting stops, and P grows without bound in the excited directions "
        "(lambda_max(P) reaches 1e3 or more in 20 s): the composite term makes the adaptation stiff.",
    ),
    ("is not a measure of excitation", "note", None),
    ("stop at the bias", "note", None),
    ("lies outside the Theorem's hypotheses", "note", None),
    ("the second branch should read", "error", None),
    ("Delta_f is not integrable either", "error", None),
    ("Delta_f mixes joint indices", "error", None),
    ("is not differentiable at", "note", None),
    ("reuses the symbol alpha", "error", None),
    ("is not restated in the paper", "note", None),
)


def _classed(text: str) -> tuple[str, str]:
    for phrase, kind, repl in ERRATA_CLASSES:
        if phrase in text:
            return kind, repl or text
    return "note", text


#: errata of the paper not in the lists above (found by re-reading its definitions and proofs)
MISSED_ERRATA: tuple[tuple[str, str], ...] = (
    (
        "Section 4, delayed Delta_p",
        "the delayed Delta_p^i = |q_m^i(t - T_m) - q_s^i| / q_m^i(t - T_m) has no "
        "absolute value in its denominator (the undelayed one and Delta_f have one): as printed Delta_p is negative "
        "wherever q_m^i(t - T_m) < 0 (Delta_J integrates |Delta_p|, so the Table is unaffected; the measures here use "
        "|q_m^i(t - T_m)|)",
    ),
    (
        "proof of the Theorem, Claim 1",
        "the step 'theta~_i_dot in L_inf' needs P_i bounded above (theta~_i_dot "
        "contains (xi_i + delta_i) P_i theta~_i), which the law does not ensure: P_i has no upper bound once mu_i = 0 "
        "(see the note on lambda_max(P))",
    ),
    (
        "eqs. (predictionerror_m)-(predictionerror_s)",
        "e_io = y_i - Y_io theta_hat_i needs y_i = tau_i + F_i, i.e. "
        "the measured operator and environment forces, and Y_io needs the acceleration q_ddot_i: the paper never says "
        "they are measured. This reproduction uses them from the model ('ideal', the scenario's cac.prediction), and "
        "the Remark's filtered law (which needs no q_ddot) beside it",
    ),
    (
        "Proposition",
        "it assumes F_h, F_e in L_2 and L_inf, while the wall force F_e = k (y - 0.6) depends on the "
        "state, so the hypothesis cannot be checked before the run; checked on Scenario B's run below",
    ),
    (
        "Section 5.3, the baseline in Scenario B",
        "the claim that the baseline with F_h cannot drive the slave to the "
        "wall at y = 0.6 m (Scenario B) cites the figure captioned 'Scenario A: ... by using the method in [Sarras]' "
        "(the paper's Fig. noparaconverge_pos_y_free)",
    ),
    (
        "the Remark, e_iw",
        "delta is both the adaptation gain delta_i of eq. (updatelaw_m) and the pole of the filter "
        "e_iw = alpha int_0^t exp(-delta (t - v)) e_io(v) dv",
    ),
    (
        "after eq. (update_lambda)",
        "kappa_i0 is called 'the lower bound of the norm of P_i': it is a lower bound of "
        "lambda_min(P_i) (P_i >= kappa_i0 I), not of a norm",
    ),
    (
        "simulation setup, the wall",
        "the interaction force 10,000 (y - 0.6) N has no sign or direction: the wall is "
        "taken to push the slave back, F_e = -10,000 (y - 0.6) e_y for y > 0.6 m",
    ),
)


def _fe_check(results: dict) -> str | None:
    w = (results.get("runs", {}).get("B-cac") or {}).get("wall_force_L2")
    if not w:
        return None
    tails = ", ".join(f"from {k} s {v:.3g}" for k, v in w["tails"].items())
    last = "never in contact" if w["last_contact"] is None else f"last in contact at {w['last_contact']:.3g} s"
    return (
        f"Scenario B, proposed controller: int F_e^2 dt over the 20 s run = {w['int_Fe2']:.4g} N^2 s, its tails "
        f"{tails} N^2 s; {last}, F_e = {w['Fe_final']:.3g} N at the end (largest {w['Fe_max']:.4g} N). "
        + (
            "The slave leaves the wall after the release: F_e vanishes for good, so F_e is in L_2."
            if w["Fe_final"] == 0.0
            else "The slave still presses on the wall at the end: F_e decays and its tail integrals fall, as F_e in "
            "L_2 needs, but a finite run cannot show that the integral over [0, inf) is finite."
        )
    )


def _errata(results: dict) -> list[dict]:
    """All errata with their class ("error" of the paper or "note"): the derivation's (printed model; the printed
    regression identity merged into the theta_2 entry it follows from), the LMI section's, the text's, the
    simulator's, the ones found on re-reading, and the report's."""
    from .analysis import ERRATA as LMI_ERRATA
    from .sim import ERRATA as SIM_ERRATA

    out = []
    seen = set()
    for robot in ("paper-master", "paper-slave"):
        for e in results["derivations"][robot]["errata"]:
            if e["item"] in seen:
                continue
            seen.add(e["item"])
            if e["item"].endswith("(printed)"):  # the consequence of the theta_2 erratum: merged into it
                continue
            kind = "note" if e["printed"] == "not printed" else "error"
            out.append(
                {
                    "item": f"model: {e['item']}",
                    "class": kind,
                    "text": f"printed {e['printed']}; derived {e['corrected']} ({e['note']})",
                }
            )
    for text in LMI_ERRATA:
        kind, text = _classed(text)
        out.append({"item": "stability analysis", "class": kind, "text": text})
    for item, text in PAPER_TEXT_ERRATA:
        out.append({"item": item, "class": "error", "text": text})
    for text in SIM_ERRATA:
        kind, text = _classed(text)
        out.append({"item": "controller / measures", "class": kind, "text": text})
    for item, text in MISSED_ERRATA:
        if item == "Proposition":
            text += ": " + (_fe_check(results) or "not checked (no Scenario B run)")
        out.append({"item": item, "class": "error", "text": text})
    dm, ds = results["delays"]["master"], results["delays"]["slave"]
    out += [
        {
            "item": "delay bounds",
            "class": "note",
            "text": (
                f"the paper gives T_m, T_s but not h_i, d_i. h_m = {dm['h_global_bound']:.3g} s and h_s = "
                f"{ds['h_global_bound']:.3g} s are bounds (the sums of the amplitudes); the suprema of the printed "
                f"T_m, T_s are {dm['h']:.4g} s and {ds['h']:.4g} s (both are periodic, with periods 2 pi s and 4 pi s "
                f"inside the 20 s run, so their maxima over the run are their suprema); d_m = {dm['d']:.3g}, d_s = "
                f"{ds['d']:.3g} (max |dT/dt|, at t = 0). The LMIs use the bounds"
            ),
        },
        {
            "item": "Table, Scenario B",
            "class": "error",
            "text": "the printed Delta_p^2 (80.34 proposed vs 31.75 "
            "baseline) contradicts the text's claim that the proposed method tracks better, and the baseline in B "
            "is driven with 10 F_h",
        },
        {
            "item": "not given",
            "class": "note",
            "text": "force amplitude, onset and duration; Gamma_i, delta_i, "
            "alpha_i, mu_i0, kappa_i0, P_i0; the filter pole; g; the horizon; the history before t = 0; the "
            "integrator and step (see the settings table and the sensitivity study)",
        },
    ]
    return out

"""Reports of a gain design: the designed scenario, the record of every evaluation, a report with figures.

``write_design(out, result)`` writes

- ``scenario.toml`` — the designed scenario (``cac-design simulate --config`` replays it; ``cac-design lmi
  --scenario scenario.toml --check`` certifies it);
- ``design.json`` — free gains and bounds, each objective term and constraint before and after, the LMI
  certificate of the SDP re-verification, the ensemble, the worst case at the design, every evaluation;
- ``evaluations.jsonl`` — every evaluation, one JSON line each (what ``--resume`` reads);
- ``report.md``/``report.tex`` and ``design.png``/``.pdf`` (before/after: tracking error, torque against the
  limits, parameter errors, and the force reflection where a wall acts);
- with ``fronts`` (``cac-design design --pareto``), per front ``pareto_A_B.csv``/``.json`` and its figure
  (:mod:`.design_pareto`), each front also a section of the report: its table and its figure.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..io import atomic_write_json, atomic_write_text, write_output_set
from .batch_report import _clean
from .tables import fmt

FILES = ("scenario.toml", "design.json", "evaluations.jsonl", "report.md", "report.tex", "design.png", "design.pdf")


def _summary(rec: dict[str, Any]) -> dict[str, Any]:
    keys = ("gains", "lmi_margin", "terms", "objective", "f", "feasible", "violation", "peak_torque")
    out = {k: rec.get(k) for k in keys}
    out["members"] = {
        r["member"]: {
            k: r.get(k)
            for k in (
                "position",
                "rms_tracking",
                "motion",
                "force",
                "parameter",
                "effort",
                "peak_torque",
                "saturated_time",
                "behaviour",
            )
        }
        for r in rec.get("runs", [])
    }
    return out


def design_json(result) -> dict[str, Any]:
    """The JSON record of a design (see the module docstring)."""
    prob = result.problem
    return _clean(
        {
            "version": __version__,
            "success": result.success,
            "message": result.message,
            "scenario": result.initial.name,
            "free": result.space.as_dict(),
            "weights": prob.weights.as_dict(),
            "reference_terms": prob.reference,
            "constraints": {
                "lmi": prob.lmi.as_dict(),
                "effort": {side: [float(v) for v in lim] for side, lim in zip(("master", "slave"), prob.limits)},
            },
            "before": _summary(result.before),
            "after": _summary(result.after),
            "certificate": result.certificate,
            "worst_case": result.worst_case,
            "ensemble": result.meta.get("members"),
            "meta": {k: v for k, v in result.meta.items() if k != "members"},
            "evaluations": list(result.evaluations),
        }
    )


def evaluations_jsonl(result) -> str:
    return "".join(json.dumps(_clean(r), sort_keys=True) + "\n" for r in result.evaluations)


def load_evaluations(path: str | Path) -> list[dict[str, Any]]:
    """The records of an ``evaluations.jsonl`` (to resume a design)."""
    from ..errors import InputError
    from ..io import read_text_input

    out = []
    for k, line in enumerate(read_text_input(path, "resume", what="evaluations file").splitlines()):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError("resume", str(path), f"line {k + 1} is not JSON ({exc.msg})") from None
        if not isinstance(rec, dict) or "u" not in rec or "f" not in rec:
            raise InputError("resume", str(path), f"line {k + 1} is not an evaluation record")
        if rec["f"] is None:
            rec["f"] = float("inf")
        out.append(rec)
    return out


def _rows(result) -> list[list[Any]]:
    b = result.before
    a = result.after or {
        "gains": {g: float("nan") for g in result.space.names},
        "lmi_margin": float("nan"),
        "peak_torque": {"master": [], "slave": []},
        "terms": {},
    }
    rows = [[g, fmt(result.before["gains"][g], 4), fmt(a["gains"][g], 4)] for g in result.space.names]
    labels = {
        "position": "robust tracking ∫|q_m(t − T_m) − q_s| / ∫|q_m(t − T_m)| (ensemble mean)",
        "rms_tracking": "RMS of q_s(t) − q_m(t − T_m(t)) (rad, ensemble mean; reported, not weighted)",
        "motion": "RMS of q_m(t) (rad, ensemble mean; reported)",
        "force": "force reflection (robust, ensemble mean)",
        "parameter": "mean ‖θ̃‖/‖θ‖",
        "effort": "RMS of τ/τ̄",
    }
    for k, lab in labels.items():
        vb, va = b.get("terms", {}).get(k), a.get("terms", {}).get(k)
        if vb is not None and np.isfinite(vb):
            rows.append([lab, fmt(vb, 4), fmt(va, 4)])
    rows.append(["LMI margin t* (closed form, ≤ −margin)", fmt(b["lmi_margin"], 4), fmt(a["lmi_margin"], 4)])
    for side in ("master", "slave"):
        if "peak_torque" not in b:
            continue
        rows.append(
            [
                f"peak |τ| {side} (N m, all members)",
                ", ".join(fmt(v, 4) for v in b["peak_torque"][side]),
                ", ".join(fmt(v, 4) for v in a["peak_torque"][side]),
            ]
        )
    return rows


def design_doc(result, figures: bool = True, fronts: tuple = ()):
    """The design report as a :class:`~.doc.Doc` (with a section per Pareto front in ``fronts``)."""
    from .doc import Doc

    prob, lmi = result.problem, result.problem.lmi.as_dict()
    doc = Doc(title=f"Gain design: scenario {result.initial.name}")
    doc.text(
        f"Generated by cac-design design (cac-design {__version__}). CMA-ES over {result.space.dim} free gains "
        f"(log scaling), {len(result.evaluations)} evaluations, each simulated on {len(prob.members)} admissible "
        f"delay profiles ({', '.join(m.name for m in prob.members)}). Hard constraints: the LMI of the "
        f"{'Proposition' if lmi['form'] == 'proposition' else 'Theorem'} at h_m = {lmi['h_m']:g} s, "
        f"h_s = {lmi['h_s']:g} s, d_m = {lmi['d_m']:g}, d_s = {lmi['d_s']:g} with margin "
        f"λ_max ≤ −{lmi['margin']:g} (closed form), and peak |τ_ij| ≤ the effort limits in every run "
        f"(master {', '.join(fmt(v, 3) for v in prob.limits[0])} N m, slave "
        f"{', '.join(fmt(v, 3) for v in prob.limits[1])} N m). The simulated torque is not saturated."
    )
    cert = result.certificate
    doc.text(
        f"SDP re-verification at the designed gains: {cert.get('status')} (margin {fmt(cert.get('margin'), 4)})."
        + (f" {result.message}" if result.message else "")
    )
    doc.table(
        ["quantity", "initial", "designed"],
        _rows(result),
        caption="Free gains, objective terms and "
        "constraints before and after (design.json has every member's numbers).",
        align="lrr",
    )
    wc = result.worst_case
    if wc:
        m = wc["measures"]
        doc.text(
            f"Worst case searched again at the designed gains: RMS tracking {fmt(m['rms_tracking'], 4)} rad, "
            f"peak |τ| master {', '.join(fmt(v, 4) for v in m['peak_torque']['master'])}, slave "
            f"{', '.join(fmt(v, 4) for v in m['peak_torque']['slave'])} N m ({wc['behaviour']})."
        )
    if figures:
        doc.figure(
            "design",
            "Initial (dashed) and designed (solid) gains at the scenario's delays: tracking error "
            "q_s(t) − q_m(t − T_m(t)), torques against the limits (dotted), relative parameter "
            "errors" + (", force reflection F_m + F_s(t − T_s)" if prob.wall else "") + ".",
        )
    for front in fronts:
        _front_section(doc, front, figures)
    return doc


def _front_section(doc, front, figures: bool) -> None:
    """One Pareto front: what it holds, its table (axes, certificate, gains) and its figure."""
    from .design_pareto import front_stem

    axes = " against ".join(front.axes)
    c = front.counts
    doc.section(f"Pareto front: {axes}", level=2)
    doc.text(
        f"The non-dominated set of the feasible evaluations over {axes}: {c['front']} of {c['feasible']} "
        f"feasible evaluations ({c['records']} recorded; infeasible ones — LMI, effort limits, failed runs — "
        "are not on it). Each point's LMI margin t* is the closed form's, the delay scale s* the factor on the "
        "design's delay bounds that its gains certify; no point was simulated again."
    )
    head, rows = front.table()
    doc.table(
        head,
        [[fmt(v, 4) if isinstance(v, float) else ("" if v is None else v) for v in r] for r in rows],
        caption=f"Pareto front {axes} (also {front_stem(front.axes)}.csv).",
        align="l" * len(head),
    )
    if figures and len(front.axes) == 2:
        doc.figure(
            front_stem(front.axes),
            f"Feasible evaluations (grey), the front {axes} (connected), the "
            "initial and the designed gains (marked where they lie on the front).",
        )


def plot_design(result, base: Path) -> list[Path]:
    """Before/after figure at the scenario's own delays."""
    from ..sim.run import simulate
    from .style import figure_style, new_figure, save_figure

    runs = [simulate(result.initial), simulate(result.scenario)]
    rows = 4 if result.problem.wall else 3
    with figure_style():
        fig, ax = new_figure("page", nrows=rows, ncols=1, aspect=0.3)
        for run, ls, lab in zip(runs, ("--", "-"), ("initial", "designed")):
            t = run.t
            Tm = run.column("Tm")
            n = run.columns_like("qm").shape[1]
            for i in range(n):
                qmd = np.interp(t - Tm, t, run.column(f"qm{i + 1}"), left=run.column(f"qm{i + 1}")[0])
                ax[0, 0].plot(t, run.column(f"qs{i + 1}") - qmd, ls, lw=0.8, label=f"{lab} joint {i + 1}")
                ax[1, 0].plot(t, run.column(f"taum{i + 1}"), ls, lw=0.8)
                ax[1, 0].plot(t, run.column(f"taus{i + 1}"), ls, lw=0.8)
            models: dict[str, Any] = run.summary.to_dict()["models"]
            th = [
                np.linalg.norm(run.columns_like(f"th{s}") - np.asarray(models[k]["theta"]), axis=1)
                / np.linalg.norm(models[k]["theta"])
                for s, k in (("m", "master"), ("s", "slave"))
            ]
            ax[2, 0].plot(t, th[0], ls, lw=0.8, label=f"{lab} master")
            ax[2, 0].plot(t, th[1], ls, lw=0.8, label=f"{lab} slave")
            if rows == 4:
                for i in range(n):
                    fs = np.interp(t - run.column("Ts"), t, run.column(f"Fs{i + 1}"), left=0.0)
                    ax[3, 0].plot(t, run.column(f"Fm{i + 1}") + fs, ls, lw=0.8)
        for lim in np.unique(np.concatenate(result.problem.limits)):
            ax[1, 0].axhline(lim, ls=":", color="k", lw=0.6)
            ax[1, 0].axhline(-lim, ls=":", color="k", lw=0.6)
        ax[0, 0].set_ylabel(r"$q_s - q_m(t - T_m)$ (rad)")
        ax[1, 0].set_ylabel("torque (N m)")
        ax[2, 0].set_ylabel("param. error (1)")
        if rows == 4:
            ax[3, 0].set_ylabel(r"$F_m + F_s(t - T_s)$ (N m)")
        ax[-1, 0].set_xlabel("t (s)")
        ax[0, 0].legend(fontsize=6, ncol=2)
        ax[2, 0].legend(fontsize=6, ncol=2)
        return save_figure(fig, base)


def write_design(
    out: str | Path, result, *, force: bool = False, figures: bool = True, fronts: tuple = ()
) -> list[Path]:
    """Write the design's files (and those of ``fronts``) into ``out``; refuses to overwrite unless ``force``."""
    from .design_pareto import pareto_names

    names = (*FILES, *pareto_names([f.axes for f in fronts], figures))
    return write_output_set(out, names, force, lambda d: design_files(d, result, figures=figures, fronts=fronts))


def design_files(outp: Path, result, *, figures: bool = True, fronts: tuple = ()) -> list[Path]:
    from ..spec.scenario import scenario_to_toml

    sc = dataclasses.replace(
        result.scenario,
        name=f"{result.initial.name}-designed",
        description=f"{result.initial.description} (gains designed by cac-design design)",
    )
    paths = [
        atomic_write_text(outp / "scenario.toml", scenario_to_toml(sc)),
        atomic_write_json(outp / "design.json", design_json(result)),
        atomic_write_text(outp / "evaluations.jsonl", evaluations_jsonl(result)),
    ]
    if figures:
        paths += plot_design(result, outp / "design")
    if fronts:
        from .design_pareto import pareto_files

        paths += pareto_files(outp, result, fronts, figures=figures)
    doc = design_doc(result, figures=figures, fronts=fronts)
    paths += [
        atomic_write_text(outp / "report.md", doc.render_markdown()),
        atomic_write_text(outp / "report.tex", doc.render_latex()),
    ]
    return paths


__all__ = ["FILES", "design_doc", "design_json", "load_evaluations", "write_design"]

"""Reports of a worst-case delay search: the recorded traces, scenarios that replay them, the evaluations, a report.

``write_worst_case(out, result)`` writes

- ``delay_master.csv``, ``delay_slave.csv`` — the worst profile as recorded traces (t, T), in the box;
- ``scenario.toml`` — the design with these traces as its delays: ``cac-design simulate --config
  scenario.toml`` replays the worst case (the report's "recorded" column);
- ``scenario_harmonic.toml`` — the same profile in its exact parametric form (sums of sinusoids);
- ``evaluations.csv`` — every evaluation of the search; ``worst.json`` — the whole record;
- ``report.md``/``report.tex`` and ``worst.png``/``.pdf`` (the delays and the synchronisation error).
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..io import atomic_write_json, atomic_write_text, write_output_set
from .batch_report import _cell, _clean
from .tables import fmt

FILES = (
    "delay_master.csv",
    "delay_slave.csv",
    "scenario.toml",
    "scenario_harmonic.toml",
    "evaluations.csv",
    "worst.json",
    "report.md",
    "report.tex",
    "worst.png",
    "worst.pdf",
)
EVAL_COLUMNS = (
    "phase",
    "score",
    "behaviour",
    "status",
    "growth",
    "rms_tracking",
    "max_sync_error",
    "final_sync_error",
    "final_velocity",
    "h_m_run",
    "d_m_run",
    "T_min_m_run",
    "h_s_run",
    "d_s_run",
    "T_min_s_run",
    "steps",
    "message",
)


def evaluations_csv(result) -> str:
    """Every evaluation: its phase, score, behaviour, measures, measured bounds and point z."""
    dim = len(result.evaluations[0]["z"]) if result.evaluations else 0
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("index",) + EVAL_COLUMNS + tuple(f"z{k + 1}" for k in range(dim)))
    for k, r in enumerate(result.evaluations):
        w.writerow([k] + [_cell(r.get(c)) for c in EVAL_COLUMNS] + [repr(float(x)) for x in r["z"]])
    return buf.getvalue()


def _profile_dict(T: Any) -> dict[str, Any]:
    return {
        "offset": T.offset,
        "amplitudes": list(T.amplitudes),
        "frequencies": list(T.frequencies),
        "phases": list(T.phases),
    }


def worst_json(result) -> dict[str, Any]:
    counts: dict[str, int] = {}
    for r in result.evaluations:
        counts[r["behaviour"]] = counts.get(r["behaviour"], 0) + 1
    return _clean(
        {
            "version": __version__,
            "scenario": result.scenario.name,
            "boxes": {tag: dataclasses.asdict(b) for tag, b in zip(("master", "slave"), result.boxes)},
            "settings": dataclasses.asdict(result.settings),
            "criteria": result.criteria.as_dict(),
            "lmi": result.lmi,
            "behaviour": result.behaviour,
            "behaviour_counts": counts,
            "best": dict(result.best),
            "profile": {
                "master": _profile_dict(result.profiles[0]),
                "slave": _profile_dict(result.profiles[1]),
                "form": "T(t) = offset + sum_k a_k sin(w_k t + phi_k)",
            },
            "recorded": {
                "files": ["delay_master.csv", "delay_slave.csv"],
                "trace_dt": result.meta.get("trace_dt"),
                "bounds": {
                    tag: T.bounds(result.scenario.horizon).as_dict()
                    for tag, T in zip(("master", "slave"), result.recorded)
                },
            },
            "replay": result.replay,
            "harmonic": result.harmonic,
            "nominal": result.nominal,
            "meta": result.meta,
        }
    )


def plot_worst(result, base: str | Path, worst_run: Any, nominal_run: Any) -> list[Path]:
    """Two panels: the worst delays (and the scenario's) against the box; the synchronisation error of both."""
    from .style import COLORS, LINESTYLES, axis_label, figure_style, new_figure, save_figure

    H = result.scenario.horizon
    t = np.linspace(0.0, H, 4001)
    with figure_style():
        fig, axes = new_figure("page", nrows=2, ncols=1, aspect=0.42)
        ax = axes[0, 0]
        for T, box, side, name in zip(result.recorded, result.boxes, ("master", "slave"), ("T_m", "T_s")):
            ax.plot(t, T.value(t), color=COLORS[side], ls=LINESTYLES["master"], label=f"worst ${name[0]}_{name[2]}$")
            ax.axhline(box.h, color=COLORS[side], lw=0.6, ls=":")
        tn = nominal_run.t
        ax.plot(tn, nominal_run.column("Tm"), color=COLORS["master"], ls="--", lw=0.7, label="scenario $T_m$")
        ax.plot(tn, nominal_run.column("Ts"), color=COLORS["slave"], ls="--", lw=0.7, label="scenario $T_s$")
        ax.set_ylabel(axis_label("delay", "s"))
        ax.legend(loc="upper right", ncol=2)
        ax = axes[1, 0]
        low = np.inf
        for run, color, label in (
            (worst_run, COLORS["baseline"], "worst delays"),
            (nominal_run, COLORS["proposed"], "scenario's delays"),
        ):
            e = np.max(np.abs(run.columns_like("qm") - run.columns_like("qs")), axis=1)
            ax.semilogy(run.t, np.maximum(e, 1e-12), color=color, label=label)
            late = e[(run.t > 1.0) & (e > 0)]
            low = min(low, float(late.min()) if late.size else np.inf)
        if np.isfinite(low):
            ax.set_ylim(bottom=low / 3.0)  # the start from rest (error 0) does not squash the plot
        ax.set_xlabel(axis_label("$t$", "s"))
        ax.set_ylabel(axis_label(r"$\max_i |q_m^i - q_s^i|$", "rad"))
        ax.legend(loc="upper right")
        return save_figure(fig, base)


def worst_doc(result, figures: bool = True):
    """The worst-case report as a :class:`~.doc.Doc`."""
    from .doc import Doc

    doc = Doc(title=f"Worst-case delays: scenario {result.scenario.name}")
    _search_setting(doc, result)
    doc.section("Result")
    _result_table(doc, result)
    prow = []
    for side, T in zip(("master → slave", "slave → master"), result.profiles):
        terms = (
            ", ".join(
                f"{fmt(a, 4)} sin({fmt(w, 4)} t + {fmt(p, 4)})"
                for a, w, p in zip(T.amplitudes, T.frequencies, T.phases)
            )
            or "none"
        )
        prow.append([side, fmt(T.offset, 6), terms])
    doc.table(
        ["channel", "offset (s)", "terms a sin(ω t + φ)"],
        prow,
        caption="The worst profile in closed form (scenario_harmonic.toml).",
        align="llL{9cm}",
    )
    counts: dict[str, int] = {}
    for r in result.evaluations:
        counts[r["behaviour"]] = counts.get(r["behaviour"], 0) + 1
    doc.table(
        ["behaviour", "evaluations"],
        sorted(counts.items()),
        caption="Behaviour over all evaluations (evaluations.csv).",
        align="lr",
    )
    if figures:
        doc.figure(
            "worst",
            "Top: the worst delays found (solid) and the scenario's (dashed) with the bounds h_i "
            "(dotted). Bottom: the synchronisation error under both.",
        )
    return doc


#: what the search maximised, by objective
_OBJECTIVES = {
    "growth": "the growth of the loop (log of the envelope ratio of the quiet window's halves; +∞ when it diverges)",
    "tracking": "the RMS tracking error ‖q_m(t − T_m) − q_s(t)‖ over the horizon",
}


def _search_setting(doc, result) -> None:
    """The opening paragraphs: the box, the search and its settings, the LMI's verdict for the box."""
    st, (bm, bs) = result.settings, result.boxes
    doc.text(
        f"Generated by cac-design batch worst-case (cac-design {__version__}). The search maximised "
        f"{_OBJECTIVES[st.objective]} over delay profiles admissible in the box T_m ≤ {bm.h:g} s, |Ṫ_m| ≤ {bm.d:g}, "
        f"T_s ≤ {bs.h:g} s, |Ṫ_s| ≤ {bs.d:g} (floor {bm.floor:g} s): sums of {st.harmonics} sinusoid(s) per "
        f"channel with frequencies in [{st.band[0]:g}, {st.band[1]:g}] rad/s, {st.restarts} random restarts "
        f"(the constant delays T_i = h_i among them), then {st.local_starts} local search(es) of {st.local} "
        f"steps ((1+1) evolution strategy), seed {st.seed}; {len(result.evaluations)} evaluations in all."
    )
    lmi = result.lmi
    doc.text(
        f"The LMI of the {'Proposition' if lmi['form'] == 'proposition' else 'Theorem'} for this box at the "
        f"design's gains: {'certified' if lmi['feasible'] else 'not certified'} (closed form, margin "
        f"{fmt(lmi['margin'], 4)}). Worst behaviour observed: {result.behaviour}."
    )


#: the rows of the result table: (key of a run's summary, label, unit)
_RESULT_ROWS = [
    ("behaviour", "behaviour", ""),
    ("score", "objective", ""),
    ("growth", "growth", ""),
    ("rms_tracking", "e_rms", "rad"),
    ("max_sync_error", "max |q_m − q_s|", "rad"),
    ("final_sync_error", "|q_m − q_s| at the end", "rad"),
    ("final_velocity", "|dq| at the end", "rad/s"),
    ("t_sync", "t_sync", "s"),
    ("h_m_run", "max T_m", "s"),
    ("d_m_run", "max |Ṫ_m|", ""),
    ("h_s_run", "max T_s", "s"),
    ("d_s_run", "max |Ṫ_s|", ""),
    ("steps", "integrator steps", ""),
]


def _result_table(doc, result) -> None:
    """The scenario's own delays beside the worst profile, exact and as the recorded trace."""
    from ..study.search import score

    runs = (result.nominal, result.harmonic, result.replay)
    rows = []
    for k, label, unit in _RESULT_ROWS:
        vals = [score(r, result.settings.objective) if k == "score" else r.get(k) for r in runs]
        rows.append([label, unit or "–", *vals])
    doc.table(
        ["quantity", "unit", "scenario's delays", "worst (sinusoids)", "worst (recorded trace)"],
        rows,
        caption="The scenario's own delays beside the worst profile found, in its exact form and as the saved trace.",
        align="llrrr",
        notes="The last column is what cac-design simulate --config scenario.toml reproduces (the trace "
        "sampled every " + fmt(result.meta.get("trace_dt"), 3) + " s, PCHIP-interpolated, fitted into the "
        "box by its exact bounds).",
    )


def write_worst_case(out: str | Path, result, *, force: bool = False, figures: bool = True) -> list[Path]:
    """Write the worst case's files into ``out`` (refuses to overwrite existing ones unless ``force``).

    Examples
    --------
    >>> import tempfile, cac_design as cd
    >>> from cac_design.study import worst_case_delays
    >>> from cac_design.study.search import SearchSettings
    >>> wc = worst_case_delays(cd.scenario("A"), settings=SearchSettings(restarts=1, local=0))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sorted(p.name for p in write_worst_case(d, wc, figures=False))[:4]
    ['delay_master.csv', 'delay_slave.csv', 'evaluations.csv', 'report.md']
    """
    return write_output_set(out, FILES, force, lambda d: worst_case_files(d, result, figures=figures))


def worst_case_files(outp: Path, result, *, figures: bool = True) -> list[Path]:
    """The files of :func:`write_worst_case`, written into ``outp`` without collision checks (an output set's
    stage)."""
    from ..spec.scenario import scenario_to_toml
    from ..study.batch import export_files
    from ..study.plan import RunRecipe

    rec = RunRecipe(run=0, point=0, sample=0, scenario=result.recorded_scenario, traces=result.traces())
    paths = export_files(rec, outp, base_dir=result.base_dir)
    harm = RunRecipe(run=0, point=0, sample=0, scenario=result.harmonic_scenario)
    sc_h = _absolute_robots(harm.scenario, result.base_dir)
    paths.append(atomic_write_text(outp / "scenario_harmonic.toml", scenario_to_toml(sc_h)))
    paths.append(atomic_write_text(outp / "evaluations.csv", evaluations_csv(result)))
    paths.append(atomic_write_json(outp / "worst.json", worst_json(result)))
    if figures:
        from ..sim.run import simulate

        worst_run = simulate(outp / "scenario.toml")
        nominal_run = simulate(result.scenario, base_dir=result.base_dir)
        paths += plot_worst(result, outp / "worst", worst_run, nominal_run)
    doc = worst_doc(result, figures=figures)
    paths += [
        atomic_write_text(outp / "report.md", doc.render_markdown()),
        atomic_write_text(outp / "report.tex", doc.render_latex()),
    ]
    return paths


def _absolute_robots(sc: Any, base_dir: str | None) -> Any:
    if base_dir is None:
        return sc
    repl = {}
    for key in ("master", "slave"):
        ref = getattr(sc, key)
        if isinstance(ref, str) and not Path(ref).is_absolute() and (Path(base_dir) / ref).is_file():
            repl[key] = str((Path(base_dir) / ref).resolve())
    return dataclasses.replace(sc, **repl) if repl else sc


__all__ = ["FILES", "evaluations_csv", "plot_worst", "worst_case_files", "worst_doc", "worst_json", "write_worst_case"]

"""Reports of a Monte-Carlo batch: the runs table (CSV), a JSON record, Markdown and LaTeX, figures.

``write_batch(out, result)`` writes ``runs.csv`` (one row per run, the table of
:class:`~cac_design.study.batch.BatchResult`), ``batch.json`` (the specification, the statistics per grid
point, how it was computed), ``report.md``/``report.tex`` (one :class:`~.doc.Doc`), and the figures
``measures.png``/``.pdf`` (distributions) and, for a gain grid, ``grid.png``/``.pdf``.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..io import atomic_write_json, atomic_write_text, write_output_set
from .tables import fmt

FILES = ("runs.csv", "batch.json", "report.md", "report.tex", "measures.png", "measures.pdf", "grid.png", "grid.pdf")

#: measure → (running-text name, unit, what it is)
MEASURES: dict[str, tuple[str, str, str]] = {
    "Delta_p": ("Δ_J", "s", "the paper's position measure ∫ Δ_p dt, eq. (Delta_p), per joint"),
    "robust": ("R_p", "", "∫|q_m(t − T_m) − q_s| dt / ∫|q_m(t − T_m)| dt, per joint"),
    "rms_tracking": ("e_rms", "rad", "RMS over the horizon of ‖q_m(t − T_m) − q_s(t)‖"),
    "max_sync_error": ("max |q_m − q_s|", "rad", "largest synchronisation error, over time and joints"),
    "t_sync": ("t_sync", "s", "time after which |q_m − q_s| stays below the synchronisation tolerance"),
    "t_conv_m": ("t_conv (master)", "s", "time after which ‖θ̃_m‖/‖θ_m‖ stays below the convergence threshold"),
    "t_conv_s": ("t_conv (slave)", "s", "the same for the slave"),
    "theta_err_m": ("‖θ̃_m‖/‖θ_m‖", "", "final relative parameter error, master"),
    "theta_err_s": ("‖θ̃_s‖/‖θ_s‖", "", "final relative parameter error, slave"),
    "lmin_Pd_m": ("λ_min(P_d) (master)", "", "excitation collected: λ_min of the data part of P_m at the end"),
    "lmin_Pd_s": ("λ_min(P_d) (slave)", "", "the same for the slave"),
    "growth": ("growth", "", "log of the envelope ratio of the quiet window's halves (< 0: decaying)"),
}


def _cell(v: Any) -> str:
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, float):
        return repr(v)
    if v is None:
        return ""
    return str(v)


def batch_csv(result) -> str:
    """The runs table as CSV text (NaN as ``nan``, booleans as ``true``/``false``); the same on every executor."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(result.columns)
    for row in result.rows:
        w.writerow([_cell(row.get(c)) for c in result.columns])
    return buf.getvalue()


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return _clean(x.item())
    return x


def batch_json(result) -> dict[str, Any]:
    """The JSON record: specification, statistics per grid point, the boxes, columns, how it was computed."""
    plan = result.plan
    boxes = (
        None
        if plan.boxes is None
        else {tag: {"h": b.h, "d": b.d, "floor": b.floor} for tag, b in zip(("master", "slave"), plan.boxes)}
    )
    return _clean(
        {
            "spec": result.spec.as_dict(),
            "boxes": boxes,
            "statistics": result.statistics(),
            "columns": list(result.columns),
            "meta": result.meta,
            "version": __version__,
            "perturbed": {k: list(s.names) for k, s in plan.samplers.items()},
        }
    )


# ------------------------------------------------------------------------------------------------
# figures


def plot_measures(result, base: str | Path) -> list[Path]:
    """Distributions over the runs that reached the horizon: tracking, synchronisation and convergence times,
    the largest synchronisation error (one panel each; joints or sides overlaid)."""
    from matplotlib.ticker import MaxNLocator

    from .style import COLORS, PARAMETER_COLORS, axis_label, figure_style, new_figure, save_figure

    ok = result.column("status") == "ok"
    n = result.joints()
    panels = [
        (
            [f"robust_{i + 1}" for i in range(n)],
            [f"joint {i + 1}" for i in range(n)],
            axis_label(r"$R_p$", ""),
            PARAMETER_COLORS,
        ),
        (["t_sync"], [r"$t_\mathrm{sync}$"], axis_label(r"$t_\mathrm{sync}$", "s"), (COLORS["slave"],)),
        (
            ["t_conv_m", "t_conv_s"],
            ["master", "slave"],
            axis_label(r"$t_\mathrm{conv}$", "s"),
            (COLORS["master"], COLORS["slave"]),
        ),
        (
            ["max_sync_error"],
            [r"$\max|q_m - q_s|$"],
            axis_label(r"$\max_{t,i}|q_m^i - q_s^i|$", "rad"),
            (COLORS["proposed"],),
        ),
    ]
    with figure_style():
        fig, axes = new_figure("page", nrows=2, ncols=2)
        for ax, (cols, labels, xlabel, colors) in zip(axes.ravel(), panels):
            data = [result.column(c)[ok] for c in cols if c in result.columns]
            data = [x[np.isfinite(x)] for x in data]
            allv = np.concatenate(data) if data else np.zeros(0)
            if allv.size == 0:
                ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
            else:
                lo, hi = float(allv.min()), float(allv.max())
                bins = np.linspace(lo, hi if hi > lo else lo + 1.0, 21)
                for x, lab, c in zip(data, labels, colors):
                    ax.hist(x, bins=bins, histtype="step", color=c, label=f"{lab} (n = {x.size})")
                ax.legend(loc="best")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("runs")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        return save_figure(fig, base)


def plot_grid(result, base: str | Path, measure: str = "rms_tracking") -> list[Path]:
    """Box plots of a measure per grid point (the gains on the horizontal axis)."""
    from .style import COLORS, axis_label, figure_style, new_figure, save_figure

    pts = result.column("point")
    ok = result.column("status") == "ok"
    y = result.column(measure)
    data, labels = [], []
    for g, gains in enumerate(result.plan.points):
        x = y[(pts == g) & ok]
        data.append(x[np.isfinite(x)])
        labels.append(", ".join(f"{k}={fmt(v, 4)}" for k, v in gains.items()))
    name, unit, _ = MEASURES.get(measure, (measure, "", ""))
    with figure_style():
        fig, axes = new_figure("page", aspect=0.5)
        ax = axes[0, 0]
        ax.boxplot([d if d.size else [np.nan] for d in data], medianprops={"color": COLORS["proposed"]})
        ax.set_xticks(
            range(1, len(labels) + 1),
            labels,
            rotation=30 if len(labels) > 4 else 0,
            ha="right" if len(labels) > 4 else "center",
        )
        from .prose import to_mathtext

        ax.set_ylabel(axis_label(to_mathtext(name), unit))
        ax.set_xlabel("gains")
        return save_figure(fig, base)


# ------------------------------------------------------------------------------------------------
# the document


def _variation_rows(result) -> list[list[Any]]:
    spec, plan = result.spec, result.plan
    rows: list[list[Any]] = [
        [
            "scenario",
            f"{spec.scenario.name} (controller {spec.scenario.controller}, horizon {spec.scenario.horizon:g} s)",
        ],
        ["runs", f"{spec.runs} per grid point × {spec.n_points} point(s) = {spec.n_runs}"],
        ["seed", f"{spec.seed}: run i draws from default_rng([seed, i, aspect])"],
    ]
    dv = spec.delays
    if dv is None or dv.kind == "scenario":
        rows.append(["delays", "the scenario's in every run"])
    else:
        bm, bs = plan.boxes
        how = (
            f"{dv.harmonics} sinusoids per channel, frequencies log-uniform in [{dv.band[0]:g}, {dv.band[1]:g}] "
            "rad/s, random phases, weights, amplitude and level"
            if dv.kind == "smooth"
            else f"random windows of {', '.join(Path(t).name for t in dv.traces)}, mirror-tiled, scaled into the "
            "box where they leave it"
        )
        rows.append(
            [
                "delays",
                f"{how}; box T_m ≤ {bm.h:g} s, |Ṫ_m| ≤ {bm.d:g}; T_s ≤ {bs.h:g} s, "
                f"|Ṫ_s| ≤ {bs.d:g}; floor {bm.floor:g} s",
            ]
        )
    pv = spec.parameters
    if pv is None:
        rows.append(["model error", "none (the plant is the model)"])
    else:
        what = "; ".join(f"{k}: {', '.join(s.names)}" for k, s in plan.samplers.items())
        rows.append(["model error", f"±{100 * pv.spread:g} % uniform, independently ({pv.mode} mode: {what})"])
    fv = spec.force
    if fv is None:
        rows.append(["operator force", f"the scenario's ({spec.scenario.operator.kind})"])
    else:
        parts = [
            f"{k} {f'U({v[0]:g}, {v[1]:g})' if isinstance(v, tuple) else fmt(v)}"
            for k in ("amplitude", "onset", "duration", "frequency", "phase", "rise_time")
            if (v := getattr(fv, k)) is not None
        ]
        rows.append(
            [
                "operator force",
                f"{fv.kind or spec.scenario.operator.kind}: " + (", ".join(parts) or "the scenario's settings"),
            ]
        )
    rows.append(
        [
            "gain grid",
            "; ".join(f"{n} ∈ {{{', '.join(fmt(v, 4) for v in vals)}}}" for n, vals in spec.gains)
            or "none (the scenario's gains)",
        ]
    )
    cr = spec.criteria
    rows.append(
        [
            "observed behaviour",
            f"settled: |q_m − q_s| ≤ {cr.settle_q:g} rad and |dq| ≤ {cr.settle_v:g} rad/s "
            f"in the second half of the quiet window (after the force and its echo); growing: the envelope rises "
            f"by a factor > {cr.growth:g} from its first half to its second",
        ]
    )
    ex = result.meta
    rows.append(
        [
            "computed on",
            f"{ex.get('executor')} ({ex.get('workers')} worker(s)"
            + (f", {ex.get('scheduler')}" if ex.get("scheduler") else "")
            + ")",
        ]
    )
    return rows


def batch_doc(result, figures: bool = True):
    """The batch report as a :class:`~.doc.Doc`."""
    from .doc import Doc

    spec = result.spec
    stats = result.statistics()
    doc = Doc(title=f"Monte-Carlo batch: scenario {spec.scenario.name}, {spec.n_runs} runs")
    doc.text(
        f"Generated by cac-design batch runs (cac-design {__version__}). Every run is a complete scenario "
        "drawn before any run is integrated; the table runs.csv holds one row per run, and any run can be "
        "replayed with cac-design simulate (cac-design batch replay)."
    )
    doc.section("Variations")
    doc.table(["aspect", "how"], _variation_rows(result), caption="What varies from run to run.", align="lL{11cm}")
    _outcomes(doc, stats)
    doc.section("Measures")
    for s in stats:
        if len(stats) > 1:
            doc.section(
                f"Grid point {s['point']}: " + (", ".join(f"{k} = {fmt(v, 4)}" for k, v in s["gains"].items())), level=2
            )
        _measures_table(doc, s)
    doc.section("Definitions")
    doc.items([f"{label} ({unit or 'dimensionless'}): {what}." for label, unit, what in MEASURES.values()])
    if figures:
        doc.figure(
            "measures",
            "Distributions over the runs that reached the horizon: the robust tracking measure "
            "R_p per joint, the synchronisation time, the parameter convergence times and the "
            "largest synchronisation error.",
        )
        if spec.n_points > 1:
            doc.figure(
                "grid",
                "The RMS tracking error e_rms per grid point (box: quartiles; whiskers: 1.5 inter-quartile ranges).",
            )
    return doc


#: the outcome table's columns: grid point and its runs, the behaviours observed, the fraction stable, the LMI
_OUTCOME_HEADS = [
    "point",
    "gains",
    "runs",
    "settled",
    "decaying",
    "bounded",
    "growing",
    "diverged",
    "no verdict",
    "stable",
    "LMI",
]


def _outcome_row(s: dict) -> list[Any]:
    b = s["behaviour"]
    gains = ", ".join(f"{k} = {fmt(v, 4)}" for k, v in s["gains"].items()) or "scenario"
    lmi = s["lmi_box"]
    return [
        s["point"],
        gains,
        s["runs"],
        b["settled"],
        b["decaying"],
        b["bounded"],
        b["growing"],
        b["diverged"],
        b["failed"] + b["undecided"],
        f"{100 * s['fraction_stable']:.1f} %",
        f"{'yes' if lmi['lmi_feasible'] else 'no'} ({fmt(lmi['lmi_margin'], 3)})",
    ]


def _outcomes(doc, stats: list[dict]) -> None:
    """The section of the observed behaviour per grid point."""
    doc.section("Outcomes")
    doc.table(
        _OUTCOME_HEADS,
        [_outcome_row(s) for s in stats],
        caption="Observed behaviour of the runs per grid point.",
        align="rlrrrrrrrrl",
        groups=[("", 3), ("observed behaviour (runs)", 6), ("", 2)],
        size="footnotesize",
        notes="stable = the fraction that settled or was decaying; no verdict = failed numerically, raised an "
        "error, or undecided (no quiet window after the force); LMI = certified for every delay in the "
        "box (h_i, d_i) at the point's gains (closed form; its margin t* in brackets).",
    )


def _measures_table(doc, s: dict) -> None:
    """The distribution of each measure at one grid point (a measure per joint is labelled with its joint)."""
    mrows = []
    for name, d in s["measures"].items():
        base = (
            name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1].isdigit() and name.rsplit("_", 1)[0] in MEASURES else name
        )
        label, unit, _ = MEASURES.get(base, (name, "", ""))
        if base != name:
            label = f"{label}, joint {name.rsplit('_', 1)[1]}"
        mrows.append([label, unit or "–", f"{d['n']}/{d['of']}", d["median"], d["q05"], d["q95"], d["min"], d["max"]])
    doc.table(
        ["measure", "unit", "n", "median", "5 %", "95 %", "min", "max"],
        mrows,
        caption=f"Distribution of the measures over the runs that reached the horizon (point {s['point']}).",
        align="llrrrrrr",
        notes="n counts the runs with a finite value (a time is missing when the threshold is never reached for good).",
    )


def write_batch(out: str | Path, result, *, force: bool = False, figures: bool = True) -> list[Path]:
    """Write the batch's files into ``out`` (refuses to overwrite existing ones unless ``force``).

    Examples
    --------
    >>> import tempfile, cac_design as cd
    >>> from cac_design.study import run_batch
    >>> res = run_batch(cd.scenario("A"), runs=2)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sorted(p.name for p in write_batch(d, res, figures=False))
    ['batch.json', 'report.md', 'report.tex', 'runs.csv']
    """
    return write_output_set(out, FILES, force, lambda d: batch_files(d, result, figures=figures))


def batch_files(outp: Path, result, *, figures: bool = True) -> list[Path]:
    """The files of :func:`write_batch`, written into ``outp`` without collision checks (an output set's stage)."""
    paths = [
        atomic_write_text(outp / "runs.csv", batch_csv(result)),
        atomic_write_json(outp / "batch.json", batch_json(result)),
    ]
    if figures:
        paths += plot_measures(result, outp / "measures")
        if result.spec.n_points > 1:
            paths += plot_grid(result, outp / "grid")
    doc = batch_doc(result, figures=figures)
    paths += [
        atomic_write_text(outp / "report.md", doc.render_markdown()),
        atomic_write_text(outp / "report.tex", doc.render_latex()),
    ]
    return paths


__all__ = [
    "FILES",
    "MEASURES",
    "batch_csv",
    "batch_doc",
    "batch_json",
    "plot_grid",
    "plot_measures",
    "write_batch",
    "batch_files",
]

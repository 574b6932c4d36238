"""Reports of a certified-versus-observed map: ``map.csv``, ``map.json``, the map figure, Markdown and LaTeX.

The figure shades the region the LMI certifies (the closed form on a fine grid, its boundary margin = 0
drawn as a curve) and marks every grid point with the behaviour observed under the worst delays found
there: filled markers where the point's own search found it, open ones where it is inherited from a
dominated point (a witness profile admissible for the larger box).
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

FILES = ("map.csv", "map.json", "map.png", "map.pdf", "report.md", "report.tex")
CSV_COLUMNS = (
    "index",
    "h_m",
    "h_s",
    "d_m",
    "d_s",
    "lmi_feasible",
    "lmi_margin",
    "own_behaviour",
    "behaviour",
    "witness",
    "category",
    "best_score",
    "evaluations",
    "failed_evaluations",
)
#: marker and colour per observed behaviour
MARKERS = {
    "settled": ("o", "#009E73"),
    "decaying": ("D", "#56B4E9"),
    "bounded": ("s", "#7F7F7F"),
    "growing": ("^", "#E69F00"),
    "diverged": ("X", "#D55E00"),
    "failed": ("P", "#000000"),
    "undecided": ("P", "#000000"),
}
_AXIS_TEXT = {"h": "h_m = h_s", "hm": "h_m", "hs": "h_s", "d": "d_m = d_s", "dm": "d_m", "ds": "d_s"}
_AXIS_UNIT = {"h": "s", "hm": "s", "hs": "s", "d": "", "dm": "", "ds": ""}


def map_csv(m) -> str:
    """One row per grid point (C order of the axes)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for p in m.points:
        w.writerow([_cell(p[c]) for c in CSV_COLUMNS])
    return buf.getvalue()


def map_json(m) -> dict[str, Any]:
    return _clean(
        {
            "version": __version__,
            "scenario": m.scenario.name,
            "axes": {n: list(v) for n, v in m.axes},
            "shape": list(m.shape),
            "fixed": m.meta.get("fixed"),
            "settings": dataclasses.asdict(m.settings),
            "criteria": m.criteria.as_dict(),
            "lmi_inputs": m.lmi_inputs.as_dict(),
            "counts": m.counts(),
            "conservatism": m.conservatism(),
            "points": list(m.points),
            "meta": m.meta,
        }
    )


def _fine_margin(m, n: int = 201) -> tuple[list[np.ndarray], np.ndarray]:
    """The closed-form LMI margin on a fine grid over the map's axes (for the certified region)."""
    from ..analysis.sweep import run_sweep

    x = dataclasses.replace(m.lmi_inputs, **m.meta["fixed"])
    fine = []
    for name, vals in m.axes:
        lo, hi = min(vals), max(vals)
        if name.startswith("d"):
            hi = min(hi, 1.0 - 1e-9)
        fine.append(np.linspace(lo, hi, n) if hi > lo else np.array([lo]))
    sw = run_sweep(x, [(name, f) for (name, _), f in zip(m.axes, fine)], method="closed-form")
    return fine, sw.columns["margin_closed_form"].reshape(sw.shape)


def plot_map(m, base: str | Path) -> list[Path]:
    """The map figure (two axes: the plane; one axis: margin and best score against it)."""
    from .prose import to_mathtext
    from .style import COLORS, axis_label, figure_style, new_figure, save_figure

    fine, margin = _fine_margin(m)
    names = [n for n, _ in m.axes]
    with figure_style():
        if len(names) == 2:
            fig, axes = new_figure("column", aspect=0.9)
            ax = axes[0, 0]
            X, Y = np.meshgrid(fine[0], fine[1], indexing="ij")
            ax.contourf(X, Y, (margin < 0).astype(float), levels=[0.5, 1.5], colors=[COLORS["proposed"]], alpha=0.18)
            if np.any(margin < 0) and np.any(margin >= 0):
                ax.contour(X, Y, margin, levels=[0.0], colors=[COLORS["proposed"]], linewidths=1.0)
            vx, vy = m.column("i_" + names[0]), m.column("i_" + names[1])
            xs = np.asarray(m.axes[0][1])[vx.astype(int)]
            ys = np.asarray(m.axes[1][1])[vy.astype(int)]
            beh, own = m.column("behaviour"), m.column("own_behaviour")
            for b, (mk, col) in MARKERS.items():
                for inherited in (False, True):
                    sel = (beh == b) & ((own != beh) if inherited else (own == beh))
                    if np.any(sel):
                        ax.scatter(
                            xs[sel],
                            ys[sel],
                            marker=mk,
                            s=14,
                            linewidths=0.8,
                            facecolors="none" if inherited else col,
                            edgecolors=col,
                            label=b + (" (inherited)" if inherited else ""),
                        )
            for setlim, v in ((ax.set_xlim, m.axes[0][1]), (ax.set_ylim, m.axes[1][1])):
                lo, hi = min(v), max(v)
                pad = 0.04 * (hi - lo) if hi > lo else 0.05 * max(abs(lo), 1.0)
                setlim(lo - pad, hi + pad)  # markers on the grid's edges stay whole
            ax.set_xlabel(axis_label(to_mathtext(_AXIS_TEXT[names[0]]), _AXIS_UNIT[names[0]]))
            ax.set_ylabel(axis_label(to_mathtext(_AXIS_TEXT[names[1]]), _AXIS_UNIT[names[1]]))
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=6)
            ax.set_title("shaded: certified by the LMI", fontsize=7)
        else:
            fig, axes = new_figure("column", nrows=2, ncols=1, aspect=0.45, sharex=True)
            ax = axes[0, 0]
            ax.plot(fine[0], margin, color=COLORS["proposed"])
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_ylabel(axis_label("LMI margin", ""))
            ax = axes[1, 0]
            xs = np.asarray(m.axes[0][1])
            sc = m.column("best_score")
            beh = m.column("behaviour")
            for b, (mk, col) in MARKERS.items():
                sel = beh == b
                if np.any(sel):
                    ax.scatter(
                        xs[sel], np.where(np.isfinite(sc[sel]), sc[sel], np.nan), marker=mk, color=col, s=14, label=b
                    )
            ax.set_ylabel(axis_label("worst score", ""))
            ax.set_xlabel(axis_label(to_mathtext(_AXIS_TEXT[names[0]]), _AXIS_UNIT[names[0]]))
            ax.legend(loc="best", fontsize=6)
        return save_figure(fig, base)


def map_doc(m, figures: bool = True):
    """The map's report as a :class:`~.doc.Doc`."""
    from .doc import Doc

    doc = Doc(title=f"Certified versus observed: scenario {m.scenario.name}")
    _map_setting(doc, m)
    doc.section("Verdicts")
    counts = m.counts()
    n = len(m.points)
    doc.table(
        ["category", "points", "%"],
        [[c, k, fmt(100.0 * k / n, 4)] for c, k in counts.items()],
        caption="Points by the LMI's verdict and the observed behaviour.",
        align="lrr",
        notes="stable = settled by the horizon (|q_m − q_s| and |dq| below their tolerances) or decaying "
        "(the envelopes falling by the growth factor); bounded = still moving, neither decaying nor "
        "growing; unstable = growing or diverged. A counterexample (certified, yet unstable) would "
        "contradict the Theorem.",
    )
    _conservatism(doc, m)
    if figures:
        doc.figure(
            "map",
            "The LMI's certified region (shaded, boundary: margin = 0) and the behaviour observed "
            "under the worst delays found at every grid point (open markers: inherited from a smaller "
            "box).",
            width="natural",
        )
    cr = m.criteria
    doc.section("Criteria")
    doc.items(
        [
            f"settled: |q_m − q_s| ≤ {cr.settle_q:g} rad and |dq| ≤ {cr.settle_v:g} rad/s in the second half of "
            "the quiet window (after the operator's force and its echo)",
            f"growing: the envelope of |q_m − q_s| or |dq| rises by a factor > {cr.growth:g} from the first half "
            "of the quiet window to the second; decaying: both fall by more than that factor",
            "diverged: the integrator stopped on a blow-up or a non-finite state; failed: it stopped for a "
            "numerical reason (no verdict)",
        ]
    )
    return doc


#: the delay parameters each axis name sweeps
_SWEPT = {
    "h": ("h_m", "h_s"),
    "hm": ("h_m",),
    "hs": ("h_s",),
    "d": ("d_m", "d_s"),
    "dm": ("d_m",),
    "ds": ("d_s",),
}


def _map_setting(doc, m) -> None:
    """The opening paragraphs: the grid, what stays fixed, the gains, and how each point was searched."""
    st = m.settings
    fixed = m.meta.get("fixed", {})
    swept = {f for n, _ in m.axes for f in _SWEPT[n]}
    fixed_txt = ", ".join(f"{k} = {fmt(v, 4)}" for k, v in fixed.items() if k not in swept) or "none"
    x = m.lmi_inputs
    doc.text(
        f"Generated by cac-design batch map (cac-design {__version__}). Grid: "
        + "; ".join(f"{_AXIS_TEXT[n]} from {fmt(min(v), 4)} to {fmt(max(v), 4)} ({len(v)} values)" for n, v in m.axes)
        + f"; fixed: {fixed_txt}. Gains λ_m = {fmt(x.lam_m, 4)}, λ_s = {fmt(x.lam_s, 4)}, k_m = {fmt(x.k_m, 4)}, "
        f"k_s = {fmt(x.k_s, 4)}; ρ_m^M = {fmt(x.rho_m, 4)}, ρ_s^M = {fmt(x.rho_s, 4)} "
        f"({'Proposition, Ξ' if x.form.value == 'proposition' else 'Theorem, Π'})."
    )
    doc.text(
        f"At every point the LMI was checked in closed form (exact) and the admissible delays of the box were "
        f"searched for the worst behaviour: the constant delays T_i = h_i, {st.restarts - 1} random sums of "
        f"{st.harmonics} sinusoid(s) per channel (frequencies in [{st.band[0]:g}, {st.band[1]:g}] rad/s), then "
        f"{st.local_starts} local search(es) of {st.local} steps maximising the {st.objective}; a search stops "
        f"at the first instability. {m.meta.get('evaluations')} simulations in all. An instability found in a "
        "box is inherited by every larger box of the grid (its profile is admissible there)."
    )


def _conservatism(doc, m) -> None:
    """The table of the certificate against the observed behaviour along the first axis (where there is one)."""
    cons = m.conservatism()
    if not cons:
        return
    names = [n for n, _ in m.axes]
    other = [nm for nm, _ in m.axes[1:]]
    heads = [_AXIS_TEXT[o] for o in other] + [
        f"largest certified {_AXIS_TEXT[names[0]]}",
        "stable up to",
        "settled up to",
        "first unstable",
    ]
    rows = [
        [c[o] for o in other] + [c["certified_up_to"], c["stable_up_to"], c["settled_up_to"], c["first_unstable"]]
        for c in cons
    ]
    doc.table(
        heads,
        rows,
        caption=f"Conservatism along {_AXIS_TEXT[names[0]]}: the certificate against the observed behaviour.",
        align="r" * len(heads),
        notes="— : none on the grid. 'stable up to' ('settled up to') is the largest value up to which "
        "every point of the line was observed stable (settled).",
    )


def write_stability_map(out: str | Path, m, *, force: bool = False, figures: bool = True) -> list[Path]:
    """Write the map's files into ``out`` (refuses to overwrite existing ones unless ``force``).

    Examples
    --------
    >>> import tempfile, cac_design as cd
    >>> from cac_design.study import stability_map
    >>> from cac_design.study.search import SearchSettings
    >>> m = stability_map(cd.scenario("A"), [("h", (0.5, 2.0))], settings=SearchSettings(restarts=1, local=0))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sorted(p.name for p in write_stability_map(d, m, figures=False))
    ['map.csv', 'map.json', 'report.md', 'report.tex']
    """
    return write_output_set(out, FILES, force, lambda d: stability_map_files(d, m, figures=figures))


def stability_map_files(outp: Path, m, *, figures: bool = True) -> list[Path]:
    """The files of :func:`write_stability_map`, written into ``outp`` without collision checks (an output
    set's stage)."""
    paths = [atomic_write_text(outp / "map.csv", map_csv(m)), atomic_write_json(outp / "map.json", map_json(m))]
    if figures:
        paths += plot_map(m, outp / "map")
    doc = map_doc(m, figures=figures)
    paths += [
        atomic_write_text(outp / "report.md", doc.render_markdown()),
        atomic_write_text(outp / "report.tex", doc.render_latex()),
    ]
    return paths


__all__ = ["FILES", "map_csv", "map_doc", "map_json", "plot_map", "stability_map_files", "write_stability_map"]

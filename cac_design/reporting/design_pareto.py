"""Files of a design's Pareto fronts: per front ``pareto_A_B.csv``, ``pareto_A_B.json`` and a figure.

The fronts are :class:`cac_design.design.pareto.ParetoFront` objects (the non-dominated feasible evaluations
of the design over two axes); the figure shows every feasible evaluation, the front, the initial gains and
the designed ones.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..io import atomic_write_json, atomic_write_text, write_output_set


def front_stem(axes: Sequence[str]) -> str:
    """``pareto_position_effort`` for the axes (position, effort)."""
    return "pareto_" + "_".join(axes)


def pareto_names(pairs: Sequence[Sequence[str]], figures: bool = True) -> list[str]:
    """The files :func:`write_pareto` writes for the fronts ``pairs``."""
    exts = ("csv", "json") + (("png", "pdf") if figures else ())
    return [f"{front_stem(p)}.{e}" for p in pairs for e in exts if e in ("csv", "json") or len(p) == 2]


def front_csv(front: Any) -> str:
    head, rows = front.table()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in rows:
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in r])
    return buf.getvalue()


def plot_front(front: Any, result: Any, base: Path) -> list[Path]:
    """Every feasible evaluation (grey), the front (connected), the initial (square) and designed (star) gains."""
    import numpy as np

    from ..design.pareto import AXES
    from .style import figure_style, new_figure, save_figure

    a, b = front.axes
    with figure_style():
        fig, ax = new_figure("column")
        x = ax[0, 0]
        V = np.asarray(front.evaluated, float)
        if V.size:
            x.scatter(V[:, 0], V[:, 1], s=8, color="0.7", label=f"feasible evaluations ({V.shape[0]})")
        P = np.array([[p[a], p[b]] for p in front.points], float).reshape(-1, 2)
        x.plot(P[:, 0], P[:, 1], "o-", ms=4, lw=1.0, label=f"non-dominated ({P.shape[0]})")
        marks = ((result.before, "s", "initial gains"), (result.after, "*", "designed gains"))
        for rec, m, lab in marks:
            pt = [p for p in front.points if p["evaluation"] == _index(result, rec)]
            if pt:
                x.plot([pt[0][a]], [pt[0][b]], m, ms=9, mfc="none", color="k", label=f"{lab} (on the front)")
        x.set_xlabel(
            f"{a} ({AXES[a][1].split(' (')[0]}, {'lower' if AXES[a][0] > 0 else 'higher'} is better)", fontsize=7
        )
        x.set_ylabel(f"{b} ({'lower' if AXES[b][0] > 0 else 'higher'} is better)", fontsize=7)
        x.legend(fontsize=6)
        return save_figure(fig, base)


def _index(result: Any, rec: Any) -> int | None:
    if rec is result.before:
        return -1
    for i, r in enumerate(result.evaluations):
        if r is rec:
            return i
    return None


def pareto_files(outp: Path, result: Any, fronts: Sequence[Any], *, figures: bool = True) -> list[Path]:
    paths = []
    for f in fronts:
        stem = front_stem(f.axes)
        paths.append(atomic_write_text(outp / f"{stem}.csv", front_csv(f)))
        paths.append(atomic_write_json(outp / f"{stem}.json", f.as_dict()))
        if figures and len(f.axes) == 2:
            paths += plot_front(f, result, outp / stem)
    return paths


def write_pareto(
    out: str | Path, result: Any, fronts: Sequence[Any], *, force: bool = False, figures: bool = True
) -> list[Path]:
    """Write the fronts' tables and figures into ``out`` (refuses to overwrite them unless ``force``)."""
    names = pareto_names([f.axes for f in fronts], figures)
    return write_output_set(out, names, force, lambda d: pareto_files(d, result, fronts, figures=figures))


__all__ = ["front_csv", "front_stem", "pareto_names", "plot_front", "write_pareto"]

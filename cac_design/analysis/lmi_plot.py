"""Feasibility maps of the LMI margin over two swept axes (matplotlib, Agg), with the paper's operating point."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import atomic_write_bytes
from .sweep import SweepResult

#: the paper's value on each axis (None: the two channels differ there, nothing to mark)
PAPER_AXIS_VALUE = {
    "hm": 0.6,
    "hs": 1.2,
    "dm": 0.9,
    "ds": 0.95,
    "k": 100.0,
    "km": 100.0,
    "ks": 100.0,
    "lam": 0.5,
    "lam_m": 0.5,
    "lam_s": 0.5,
    "h": None,
    "d": None,
    "rho_m": None,
    "rho_s": None,
}
_COLUMN_OF = {
    "h": "h_m",
    "hm": "h_m",
    "hs": "h_s",
    "d": "d_m",
    "dm": "d_m",
    "ds": "d_s",
    "k": "k_m",
    "km": "k_m",
    "ks": "k_s",
    "lam": "lam_m",
    "lam_m": "lam_m",
    "lam_s": "lam_s",
    "rho_m": "rho_m",
    "rho_s": "rho_s",
}
AXIS_LABEL = {
    "h": r"$h_m = h_s$",
    "hm": r"$h_m$",
    "hs": r"$h_s$",
    "d": r"$d_m = d_s$",
    "dm": r"$d_m$",
    "ds": r"$d_s$",
    "k": r"$k_m = k_s$",
    "km": r"$k_m$",
    "ks": r"$k_s$",
    "lam": r"$\lambda_m = \lambda_s$",
    "lam_m": r"$\lambda_m$",
    "lam_s": r"$\lambda_s$",
    "rho_m": r"$\rho_m^M$",
    "rho_s": r"$\rho_s^M$",
}


def map_field(result: SweepResult, x_axis: str, y_axis: str | None) -> tuple[np.ndarray, list[str]]:
    """Margin reduced to the plotted axes: the worst case (maximum) over every other swept axis."""
    names = [n for n, _ in result.axes]
    keep = [names.index(x_axis)] + ([names.index(y_axis)] if y_axis else [])
    field = result.margin().reshape(result.shape)
    others = tuple(i for i in range(len(names)) if i not in keep)
    if others:
        field = np.nanmax(field, axis=others)
    kept_sorted = sorted(keep)
    if keep != kept_sorted:
        field = field.T
    return field, [n for i, n in enumerate(names) if i in others]


def plot_map(
    result: SweepResult, out_base: str | Path, x_axis: str | None = None, y_axis: str | None = None, title: str = ""
) -> list[Path]:
    """Write ``out_base``.png and .pdf: filled contours of the margin, the margin = 0 curve, the paper point.

    With one swept axis the figure is the margin against it.  Returns the written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    names = [n for n, _ in result.axes]
    vals = dict(result.axes)
    x_axis = x_axis or names[0]
    if y_axis is None and len(names) > 1:
        y_axis = next(n for n in names if n != x_axis)
    field, reduced = map_field(result, x_axis, y_axis)
    src = {"closed-form": "closed form", "sdp": "SDP (Clarabel)", "both": "closed form, SDP-certified at every point"}[
        result.method
    ]
    fig, ax = plt.subplots(figsize=(6.0, 4.4), constrained_layout=True)

    def inside(axis: str, v: float | None) -> bool:
        # mark the paper's value only inside the swept range (never stretch the axes)
        return v is not None and float(np.min(vals[axis])) <= v <= float(np.max(vals[axis]))

    px = PAPER_AXIS_VALUE.get(x_axis)
    px = px if inside(x_axis, px) else None
    if y_axis is None or len(vals[y_axis]) < 2 or len(vals[x_axis]) < 2:
        ax.plot(vals[x_axis], field if y_axis is None else field.ravel(), "-o", ms=2.5, color="C0")
        ax.axhline(0.0, color="k", lw=1.2, label="margin = 0")
        ax.set_ylabel(r"margin $t^* = \min_R \lambda_{\max}(\Pi)$")
        if px is not None:
            ax.axvline(px, color="C3", ls="--", lw=1, label="paper operating point")
        ax.legend(loc="best", fontsize=8)
    else:
        X, Y = np.meshgrid(vals[x_axis], vals[y_axis], indexing="ij")
        finite = field[np.isfinite(field)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (-1.0, 1.0)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(lo, -1e-9), vmax=max(hi, 1e-9))
        lo_, hi_ = min(lo, -1e-9), max(hi, 1e-9)  # as many colour levels on each side of 0
        levels = np.concatenate([np.linspace(lo_, 0.0, 21)[:-1], np.linspace(0.0, hi_, 21)])
        cs = ax.contourf(X, Y, field, levels=levels, cmap="RdBu_r", norm=norm, extend="neither")
        fig.colorbar(cs, ax=ax, label=r"margin $t^*$ (< 0: feasible)")
        if lo < 0.0 < hi:
            ax.contour(X, Y, field, levels=[0.0], colors="k", linewidths=1.6)
        bad = np.isin(result.columns["status"], ["check_failed", "solver_failed", "inaccurate"])
        if bad.any():  # points without a trustworthy verdict, shown where they are
            cx = result.columns[_COLUMN_OF[x_axis]][bad]
            cy = result.columns[_COLUMN_OF[y_axis]][bad]
            ax.plot(cx, cy, "x", color="m", ms=5, ls="none", label=f"no verdict ({int(bad.sum())} points)")
            ax.legend(loc="best", fontsize=8)
        py = PAPER_AXIS_VALUE.get(y_axis)
        py = py if inside(y_axis, py) else None
        if px is not None and py is not None:
            ax.plot([px], [py], marker="*", ms=13, color="gold", mec="k", ls="none", label="paper operating point")
            ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(AXIS_LABEL.get(y_axis, y_axis))
    ax.set_xlabel(AXIS_LABEL.get(x_axis, x_axis))
    sub = f"{result.form}; margin by {src}\nblack: margin = 0 (boundary of the feasible region)"
    if reduced:
        sub += f"\nworst case (max margin) over {', '.join(reduced)}"
    ax.set_title((title + "\n" if title else "") + sub, fontsize=8)
    paths = []
    for ext in ("png", "pdf"):
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=150)
        paths.append(atomic_write_bytes(f"{out_base}.{ext}", buf.getvalue()))
    plt.close(fig)
    return paths

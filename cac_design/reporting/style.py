"""The figure style shared by every plot: two-column sizes, Computer Modern, one colour per role.

All figure writers draw inside :func:`figure_style` (a :func:`matplotlib.rc_context`), size
figures with :func:`new_figure` and save them with :func:`save_figure`, so that

- a ``"column"`` figure is :data:`COLUMN_WIDTH` wide (one column of a two-column journal) and a
  ``"page"`` figure :data:`PAGE_WIDTH` (the text width of the toolkit's documents), both saved at
  that size (no tight bounding box), with 8 pt text;
- text is Computer Modern (matplotlib's ``cmr10`` and the ``cm`` mathtext set: no TeX install
  needed), matching the LaTeX documents;
- the master is always :data:`COLORS` ``["master"]`` (solid), the slave ``["slave"]`` (dashed), the
  proposed controller ``["proposed"]`` and the baseline ``["baseline"]``; the composite law's
  variants share the proposed colour and differ by line style (:data:`VARIANT_LINESTYLES`);
- every axis carries a unit (:func:`axis_label`);
- PNG and PDF files are byte-for-byte reproducible (no dates or versions in their metadata).

Adopting the style elsewhere is one line: ``with figure_style(): ...`` around the plotting code
(or ``matplotlib.rcParams.update(RC)``).
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence
from pathlib import Path

from cycler import cycler

#: width of one column of a two-column journal page (inches; IEEE and Elsevier: 3.5 in)
COLUMN_WIDTH = 3.5
#: width of a full-page figure: the text width of the toolkit's documents (inches), see
#: :data:`cac_design.reporting.latex.TEXT_WIDTH_IN`
PAGE_WIDTH = 6.5
#: default height / width ratio of a panel
ASPECT = 0.62
#: font size of labels (pt); ticks and legends are one point smaller
FONT_SIZE = 8

#: one colour per role, the same in every figure and animation (Okabe–Ito, colour-blind safe)
COLORS: dict[str, str] = {
    "master": "#0072B2",  # blue
    "slave": "#D55E00",  # vermillion
    "reference": "#7F7F7F",  # the slave's delayed reference q_m(t - T_m), ghosted
    "proposed": "#009E73",  # bluish green
    "baseline": "#E69F00",  # orange
    "wall": "#4D4D4D",
    "operator_force": "#CC79A7",  # F_h, reddish purple
    "contact_force": "#000000",  # F_e, black
    "true_value": "#000000",
}
#: line style per side (master solid, slave dashed, delayed reference dotted)
LINESTYLES: dict[str, str] = {"master": "-", "slave": "--", "reference": ":"}
#: line style per variant of the composite law (the colour stays the proposed controller's)
VARIANT_LINESTYLES: dict[str, str] = {"printed": "-", "exact": "--", "filtered": "-."}
#: colours of the entries of a parameter vector θ₁, θ₂, … (Tol's muted scheme)
PARAMETER_COLORS: tuple[str, ...] = (
    "#332288",
    "#44AA99",
    "#CC6677",
    "#DDCC77",
    "#88CCEE",
    "#117733",
    "#882255",
    "#999933",
    "#AA4499",
)

#: the rcParams of :func:`figure_style`
RC: dict[str, object] = {
    "font.family": "serif",
    "font.serif": ["cmr10", "Computer Modern Roman", "DejaVu Serif"],
    "mathtext.fontset": "cm",
    "axes.formatter.use_mathtext": True,  # cmr10 has no minus sign: tick labels go through mathtext
    "axes.unicode_minus": False,
    "font.size": FONT_SIZE,
    "axes.labelsize": FONT_SIZE,
    "axes.titlesize": FONT_SIZE,
    "figure.titlesize": FONT_SIZE,
    "legend.fontsize": FONT_SIZE - 1,
    "xtick.labelsize": FONT_SIZE - 1,
    "ytick.labelsize": FONT_SIZE - 1,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.0,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.35,
    "legend.frameon": False,
    "legend.handlelength": 2.2,
    "axes.prop_cycle": cycler(color=list(PARAMETER_COLORS)),
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "figure.constrained_layout.use": True,
    "figure.constrained_layout.h_pad": 0.02,
    "figure.constrained_layout.w_pad": 0.02,
    "pdf.fonttype": 42,
    "pdf.compression": 6,
    "svg.hashsalt": "cac-design",
}


#: the quick variant for previews (``cac-design simulate``'s PNGs): the same look, fixed margins instead of the
#: constrained-layout solver (which measures every text several times: ~0.5 s for a run's seven figures), a
#: screen resolution, and tick labels as plain text (mathtext parses each one: ~0.3 s for seven figures)
QUICK_RC: dict[str, object] = {
    "figure.constrained_layout.use": False,
    "savefig.dpi": 110,
    "axes.formatter.use_mathtext": False,
}


def _fixed_margins(fig) -> None:
    """Margins in inches (room for tick labels, an axis label and a suptitle) for figures drawn without layout."""
    w, h = fig.get_size_inches()
    titled = any(ax.get_title() for ax in fig.axes if ax.get_visible())
    top = (0.3 if fig._suptitle is not None else 0.1) + (0.18 if titled else 0.0)
    fig.subplots_adjust(
        left=min(0.4, 0.62 / w),
        right=1 - 0.08 / w,
        bottom=min(0.4, 0.42 / h),
        top=max(0.55, 1 - top / h),
        wspace=0.5,
        hspace=0.55,
    )


@contextlib.contextmanager
def figure_style(quick: bool = False) -> Iterator[None]:
    """Context in which matplotlib draws in the toolkit's style (Agg backend, :data:`RC`; ``quick``: :data:`QUICK_RC`
    on top, for previews).

    Library code never prints: fontTools' warnings about the embedded fonts' (fixed, reproducible)
    timestamps are silenced while the context is open.
    """
    import logging
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    ft = logging.getLogger("fontTools")
    level = ft.level
    ft.setLevel(logging.ERROR)
    try:
        # matplotlib's stubs type the keys as a Literal of its rcParams names; RC's are plain str
        rc = {**RC, **(QUICK_RC if quick else {})}
        with matplotlib.rc_context(rc), warnings.catch_warnings():  # type: ignore[arg-type]
            # quick previews print tick labels with an ASCII hyphen instead of mathtext's minus (a third of
            # their drawing time); matplotlib warns that cmr10 then lacks the minus glyph, which is the point
            warnings.filterwarnings("ignore", message="cmr10 font should ideally be used with mathtext")
            yield
    finally:
        ft.setLevel(level)


def figure_size(
    width: str | float = "column", *, rows: int = 1, aspect: float = ASPECT, height: float | None = None
) -> tuple[float, float]:
    """(width, height) in inches: ``"column"``, ``"page"`` or a number; ``rows`` panels of ``aspect``.

    For a ``"page"`` figure the aspect refers to half the width (a panel beside another), so that
    page and column panels have the same shape.
    """
    if isinstance(width, str):
        if width not in ("column", "page"):
            from ..errors import InputError

            raise InputError("width", width, "must be 'column', 'page' or a number of inches")
        w = COLUMN_WIDTH if width == "column" else PAGE_WIDTH
    else:
        w = float(width)
    panel_w = COLUMN_WIDTH if width == "page" else w
    h = height if height is not None else rows * panel_w * aspect
    return w, h


def new_figure(
    width: str | float = "column",
    *,
    nrows: int = 1,
    ncols: int = 1,
    aspect: float = ASPECT,
    height: float | None = None,
    **kw,
):
    """``plt.subplots`` at a two-column size (call inside :func:`figure_style`); returns (fig, axes)."""
    import matplotlib.pyplot as plt

    kw.setdefault("squeeze", False)
    fig, axes = plt.subplots(nrows, ncols, figsize=figure_size(width, rows=nrows, aspect=aspect, height=height), **kw)
    fig._cac_quick = not plt.rcParams["figure.constrained_layout.use"]
    return fig, axes


def axis_label(quantity: str, unit: str) -> str:
    """An axis label with its unit: ``axis_label(r"$q_{m1}$", "rad")`` → ``$q_{m1}$ (rad)``.

    ``unit=""`` marks a dimensionless quantity: ``(dimensionless)``.
    """
    return f"{quantity} ({unit_mathtext(unit) if unit else 'dimensionless'})"


def unit_mathtext(unit: str) -> str:
    """A plain-text unit (``"rad/s²"``, ``"N m"``, ``"1/s"``) in upright mathtext."""
    u = unit.replace("²", "^2").replace("³", "^3")
    u = u.replace(" ", r"\,")
    return rf"$\mathrm{{{u}}}$"


def save_figure(fig, base: str | Path, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``base.png`` / ``base.pdf`` (atomic, reproducible metadata) and close it."""
    import matplotlib.pyplot as plt

    from ..io import atomic_write_bytes

    meta = {
        "png": {"Software": None},
        "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
        "svg": {"Date": None, "Creator": None},
    }
    if getattr(fig, "_cac_quick", False):
        _fixed_margins(fig)
    paths = []
    for ext in formats:
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, metadata=meta.get(ext))
        paths.append(atomic_write_bytes(Path(f"{base}.{ext}"), buf.getvalue()))
    plt.close(fig)
    return paths

"""Reporting: documents (LaTeX and Markdown from one source) in the paper's notation, figures, animations.

Public API (imported lazily, so that importing this package loads neither matplotlib nor SymPy):

- :func:`animate` — an animation (GIF, MP4) of a simulated run; :func:`scene_from_result`,
  :func:`render_frame` for stills;
- :func:`figure_style`, :func:`new_figure`, :func:`save_figure`, :data:`COLORS` — the figure style;
- :func:`to_latex`, :func:`to_unicode`, :func:`to_mathtext` — running text typeset in the notation;
- :func:`column_symbol`, :data:`SYMBOLS` — the notation (toolkit name → LaTeX, Unicode, unit, label);
- :func:`compile_latex`, :func:`layout_problems` — compile a document and read its log for layout faults.
"""

from __future__ import annotations

from .._lazy import attach as _attach

_LAZY = {
    "animate": "animation",
    "scene_from_result": "animation",
    "scene_from_trajectory": "animation",
    "render_frame": "animation",
    "render_animation": "animation",
    "ArmScene": "animation",
    "figure_style": "style",
    "new_figure": "style",
    "save_figure": "style",
    "axis_label": "style",
    "COLORS": "style",
    "RC": "style",
    "to_latex": "prose",
    "to_unicode": "prose",
    "to_mathtext": "prose",
    "column_symbol": "notation",
    "SYMBOLS": "notation",
    "compile_latex": "latex",
    "layout_problems": "latex",
}

__getattr__, __dir__, __all__ = _attach(__name__, {name: f".{mod}" for name, mod in _LAZY.items()})
del _attach

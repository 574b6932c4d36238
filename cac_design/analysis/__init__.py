"""Analysis: the LMIs of the Theorem and Proposition, delay margins and sweeps (and tracking metrics).

Public API (imported lazily, so that importing this package loads neither cvxpy nor matplotlib):

- :class:`LmiInputs`, :class:`Form` — data of Π, eq. (LMI_PI), or Ξ (Proposition);
- :func:`check_lmi` → :class:`LmiResult` (:class:`LmiStatus`, :class:`Method`) — one point;
- :func:`delay_margin` → :class:`DelayMargin` — the largest delay bound at given gains;
- :func:`margin_closed_form`, :func:`feasible_closed_form` — the exact, vectorised solution;
- :func:`run_sweep`, :func:`parse_axis` — grids of points;
- :data:`ERRATA` — what the paper's stability section gets wrong.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "LmiInputs": "lmi_inputs", "Form": "lmi_inputs", "ERRATA": "lmi_inputs", "PAPER_POINT": "lmi_inputs",
    "PAPER_RHO_MAX": "lmi_inputs", "build_pi": "lmi_inputs",
    "check_lmi": "lmi", "LmiResult": "lmi", "LmiStatus": "lmi", "Method": "lmi",
    "Certificate": "certificate", "certify": "certificate",
    "margin_closed_form": "closed_form", "feasible_closed_form": "closed_form",
    "delay_margin_closed_form": "closed_form",
    "delay_margin": "margin", "DelayMargin": "margin",
    "run_sweep": "sweep", "parse_axis": "sweep", "SweepResult": "sweep",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

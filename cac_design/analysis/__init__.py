"""Analysis: the LMIs of the Theorem and Proposition, delay margins and sweeps (and tracking metrics).

Public API (imported lazily, so that importing this package loads neither cvxpy nor matplotlib):

- :class:`LmiInputs`, :class:`Form` — data of Π, eq. (LMI_PI), or Ξ (Proposition);
- :func:`lmi_inputs_for` → :class:`LmiInputs`, :func:`resolve_lmi_inputs` → :class:`ResolvedLmiInputs` — the
  inputs of a scenario and/or robots (ρ^M and n from the models, gains and delay bounds from the scenario),
  explicit values overriding them;
- :func:`check_lmi` → :class:`LmiResult` (:class:`LmiStatus`, :class:`Method`) — one point, with its numpy
  :class:`Certificate`; :func:`certify_lmi` checks any candidate R; :func:`lmi_record` is the JSON record;
- :func:`delay_margin` → :class:`DelayMargin` — the largest delay bound at given gains;
- :func:`margin_closed_form`, :func:`feasible_closed_form`, :func:`delay_margin_closed_form` — the exact,
  vectorised solution;
- :func:`run_sweep` → :class:`SweepResult`, :func:`parse_axis` — grids of points;
- :data:`ERRATA` — what the paper's stability section gets wrong.

Every function raises :class:`~cac_design.errors.InputError` naming the offending argument or field.
"""

from __future__ import annotations

from .._lazy import attach as _attach

_LAZY = {
    "LmiInputs": "lmi_inputs",
    "Form": "lmi_inputs",
    "ERRATA": "lmi_inputs",
    "PAPER_POINT": "lmi_inputs",
    "PAPER_RHO_MAX": "lmi_inputs",
    "build_pi": "lmi_inputs",
    "lmi_inputs_for": "resolve",
    "resolve_lmi_inputs": "resolve",
    "ResolvedLmiInputs": "resolve",
    "check_lmi": "lmi",
    "LmiResult": "lmi",
    "LmiStatus": "lmi",
    "Method": "lmi",
    "lmi_record": "lmi",
    "Certificate": "certificate",
    "certify_lmi": "certificate",
    "margin_closed_form": "closed_form",
    "feasible_closed_form": "closed_form",
    "delay_margin_closed_form": "closed_form",
    "delay_margin": "margin",
    "DelayMargin": "margin",
    "run_sweep": "sweep",
    "parse_axis": "sweep",
    "SweepResult": "sweep",
}

__getattr__, __dir__, __all__ = _attach(__name__, {name: f".{mod}" for name, mod in _LAZY.items()})
del _attach

"""Gain design: the proposed controller's gains tuned through the delayed loop, certified, within the limits.

:func:`design_gains` (CMA-ES over the free gains of :class:`GainSpace`, each candidate simulated on an ensemble
of admissible delays, the LMI a hard constraint in closed form, the effort limits in every run) returns a
:class:`DesignResult`.  Modules: :mod:`.space` (free gains), :mod:`.constraints` (LMI, effort),
:mod:`.ensemble` (delay profiles, one run's measures), :mod:`.objective` (terms, score),
:mod:`.optimizer` (the CMA-ES adapter), :mod:`.run` (the whole design), :mod:`.pareto` (the fronts of its
evaluations over the reported terms).
"""

from __future__ import annotations

from .._lazy import attach as _attach

_FACE = {
    "design_gains": ("cac_design.design.run", "design_gains"),
    "DesignResult": ("cac_design.design.run", "DesignResult"),
    "GainSpace": ("cac_design.design.space", "GainSpace"),
    "Weights": ("cac_design.design.objective", "Weights"),
    "Budget": ("cac_design.design.optimizer", "Budget"),
    "pareto_front": ("cac_design.design.pareto", "pareto_front"),
    "ParetoFront": ("cac_design.design.pareto", "ParetoFront"),
}

__getattr__, __dir__, __all__ = _attach(__name__, {name: f"{mod}:{attr}" for name, (mod, attr) in _FACE.items()})
del _attach

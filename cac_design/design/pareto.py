"""The Pareto front of a design: the non-dominated evaluations over two (or more) of the reported terms.

A design's CMA-ES minimises one weighted sum, but every candidate it simulated is recorded with each term
alone (:mod:`.objective`).  :func:`pareto_front` reads those records (all of them, and the initial gains),
keeps the feasible ones (the LMI margin, the effort limits in every member, no failed run: a point that
breaks a hard constraint is no design), and returns those that no other feasible evaluation dominates on
the chosen axes: b dominates a when b is no worse on every axis and better on one.  Nothing is simulated
again: the front is of the evaluations made, so a larger budget fills it in.

Axes (each with its sense; the front minimises ``position`` and ``effort``, maximises ``delay_scale``):

- ``position``, ``rms_tracking``, ``force``, ``parameter``, ``effort``: the ensemble means of the objective's
  terms (:func:`~.objective.terms_of`), lower is better;
- ``delay_scale``: s*, the certified delay scale (the LMI holds at (s h_m, s h_s) for every s < s*, in closed
  form, :meth:`~.constraints.LmiConstraint.delay_scale`), higher is better;
- ``lmi_margin``: t* = min_R λ_max of the LMI matrix at the design delay bounds (closed form, exact), lower
  (more negative) is better.

The default pairs (:data:`DEFAULT_PAIRS`) are tracking against effort (``position``–``effort``: what the
actuators pay for tracking) and tracking against the certified delay bound (``position``–``delay_scale``: the
issue's "front of certified delay margin against tracking").

Examples
--------
>>> import numpy as np
>>> non_dominated(np.array([[1.0, 3.0], [2.0, 2.0], [2.0, 4.0], [3.0, 1.0], [3.0, 1.0]])).tolist()
[True, True, False, True, True]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError

#: the axes a front may use: name -> (sense: +1 minimised, -1 maximised; description)
AXES: dict[str, tuple[int, str]] = {
    "position": (1, "robust tracking measure of position (ensemble mean, relative)"),
    "rms_tracking": (1, "RMS of q_s(t) - q_m(t - T_m(t)) (rad, ensemble mean)"),
    "force": (1, "robust force-reflection measure (ensemble mean, relative; where a wall acts)"),
    "parameter": (1, "time average of the relative parameter errors (ensemble mean)"),
    "effort": (1, "RMS of tau_ij / effort limit_ij (ensemble mean)"),
    "delay_scale": (-1, "certified delay scale s*: the LMI holds at (s h_m, s h_s) for s < s* (closed form)"),
    "lmi_margin": (1, "t* = min_R lambda_max of the LMI matrix at the design delay bounds (closed form)"),
}
#: the fronts ``cac-design design --pareto`` writes by default
DEFAULT_PAIRS: tuple[tuple[str, str], ...] = (("position", "effort"), ("position", "delay_scale"))


def non_dominated(values: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``values`` (to be minimised column-wise) that no other row dominates.

    Row b dominates row a when b ≤ a in every column and b < a in one; equal rows do not dominate each other.
    """
    v = np.asarray(values, float)
    if v.ndim != 2:
        raise ValueError("values must be a 2-D array")
    keep = np.ones(v.shape[0], bool)
    for i in range(v.shape[0]):
        le = np.all(v <= v[i], axis=1)
        lt = np.any(v < v[i], axis=1)
        keep[i] = not np.any(le & lt)
    return keep


def parse_pairs(text: str | None) -> tuple[tuple[str, ...], ...]:
    """``"position:effort,position:delay_scale"`` → the fronts' axes (None or ``""``: :data:`DEFAULT_PAIRS`).

    Examples
    --------
    >>> parse_pairs("position:effort"), parse_pairs(None) == DEFAULT_PAIRS
    ((('position', 'effort'),), True)
    """
    if not text:
        return DEFAULT_PAIRS
    out = []
    for item in text.split(","):
        axes = tuple(a.strip() for a in item.split(":"))
        check_axes(axes)
        out.append(axes)
    return tuple(out)


def check_axes(axes: Sequence[str]) -> None:
    """Refuse (:class:`~cac_design.errors.InputError` naming ``pareto``) unknown, repeated or too few axes."""
    if len(axes) < 2 or len(set(axes)) != len(axes):
        raise InputError("pareto", ":".join(axes), "needs two or more different axes, e.g. position:effort")
    for a in axes:
        if a not in AXES:
            raise InputError("pareto", a, f"unknown axis (one of {', '.join(AXES)})")


@dataclass(frozen=True, kw_only=True)
class ParetoFront:
    """The non-dominated feasible evaluations over ``axes``.

    ``points``: one dict per point (sorted by the first axis): ``evaluation`` (index in the design's
    evaluations, -1 for the initial gains), ``generation``, ``gains``, each axis's value, ``lmi_margin`` (t*,
    closed form), ``delay_scale`` and the certified ``h_m``, ``h_s`` (s* times the design bounds) and, if
    verified, the SDP's ``sdp_status`` and ``sdp_margin``.  ``evaluated``: every feasible evaluation's axis
    values (for the figure), ``counts``: records read, feasible, on the front.
    """

    axes: tuple[str, ...]
    points: tuple[dict[str, Any], ...]
    evaluated: np.ndarray
    counts: dict[str, int]
    senses: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "axes": list(self.axes),
            "senses": self.senses,
            "definitions": {a: AXES[a][1] for a in self.axes},
            "counts": self.counts,
            "dominance": "b dominates a when b is no worse on every axis and better on one; feasible "
            "evaluations only (LMI margin, effort limits, no failed run)",
            "points": list(self.points),
        }

    def table(self) -> tuple[list[str], list[list[Any]]]:
        """The front as a table: header and rows (gains as columns)."""
        gains = list(self.points[0]["gains"]) if self.points else []
        extra = [
            c
            for c in ("lmi_margin", "delay_scale", "h_m", "h_s", "sdp_status", "sdp_margin")
            if c not in self.axes and (not self.points or c in self.points[0])
        ]
        head = ["evaluation", "generation", *self.axes, *extra, *gains]
        rows = [
            [p.get(c) for c in ("evaluation", "generation", *self.axes, *extra)] + [p["gains"][g] for g in gains]
            for p in self.points
        ]
        return head, rows


def _value(rec: dict[str, Any], axis: str, scale: float) -> float:
    if axis == "delay_scale":
        return scale
    if axis == "lmi_margin":
        return float(rec.get("lmi_margin", math.nan))
    return float(rec.get("terms", {}).get(axis, math.nan))


def pareto_front(result: Any, axes: Sequence[str] = DEFAULT_PAIRS[0], *, verify: bool = False) -> ParetoFront:
    """The non-dominated feasible evaluations of a design over ``axes`` (see the module docstring).

    Parameters
    ----------
    result
        A :class:`~.run.DesignResult` (its ``before`` record and every one of its ``evaluations``).
    axes
        Two or more names of :data:`AXES`.
    verify
        Also re-verify each front point's LMI by the SDP (:func:`cac_design.analysis.check_lmi`).

    Raises
    ------
    cac_design.errors.InputError
        Naming ``pareto``: an unknown axis, or one no feasible evaluation defines (``force`` without a wall).
    """
    axes = tuple(axes)
    check_axes(axes)
    prob = result.problem
    recs = [(-1, result.before)] + list(enumerate(result.evaluations))
    rows, vals = [], []
    for idx, rec in recs:
        if not rec.get("feasible") or "u" not in rec:
            continue
        sc = prob.candidate(rec["u"])
        s = float(rec["delay_scale"]) if "delay_scale" in rec else prob.lmi.delay_scale(sc)
        v = [_value(rec, a, s) for a in axes]
        if not all(math.isfinite(x) for x in v):
            continue
        rows.append((idx, rec, s))
        vals.append(v)
    if recs and not vals and any(r.get("feasible") for _, r in recs):
        raise InputError("pareto", ":".join(axes), "no feasible evaluation defines these axes (force needs a wall)")
    V = np.asarray(vals, float).reshape(len(vals), len(axes))
    sense = np.array([AXES[a][0] for a in axes], float)
    keep = non_dominated(V * sense) if len(vals) else np.zeros(0, bool)
    base = prob.lmi.base
    pts = []
    for (idx, rec, s), vrow, k in zip(rows, V, keep):
        if not k:
            continue
        p: dict[str, Any] = {
            "evaluation": idx,
            "generation": rec.get("generation", -1),
            **{a: float(x) for a, x in zip(axes, vrow)},
            "lmi_margin": float(rec["lmi_margin"]),
            "delay_scale": s,
            "h_m": s * float(base.h_m),
            "h_s": s * float(base.h_s),
            "gains": {
                g: (float(x) if np.ndim(x) == 0 else [float(y) for y in np.ravel(x)]) for g, x in rec["gains"].items()
            },
        }
        if verify:
            p.update(_sdp(prob, prob.candidate(rec["u"])))
        pts.append(p)
    pts.sort(key=lambda p: (p[axes[0]] * AXES[axes[0]][0], p["evaluation"]))
    return ParetoFront(
        axes=axes,
        points=tuple(pts),
        evaluated=V,
        counts={"records": len(recs), "feasible": len(vals), "front": len(pts)},
        senses={a: "min" if AXES[a][0] > 0 else "max" for a in axes},
    )


def _sdp(prob: Any, sc: Any) -> dict[str, Any]:
    from ..analysis import check_lmi

    res = check_lmi(prob.lmi.inputs(sc), "sdp")
    return {"sdp_status": res.status.value, "sdp_margin": None if res.margin is None else float(res.margin)}


__all__ = ["AXES", "DEFAULT_PAIRS", "ParetoFront", "check_axes", "non_dominated", "pareto_front", "parse_pairs"]

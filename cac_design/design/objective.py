"""The design objective: a pure function of a design vector (and the ensemble's seed) on a fixed problem.

J(u) = Σ_k w_k · T_k(u) / T_k(u₀), the terms T_k averaged over the ensemble's members and normalised by
their values at the initial gains u₀ (so the weights are relative and J(u₀) = Σ w_k):

- ``position``: the robust tracking measure ∫|q_m(t − T_m) − q_s| dt / ∫|q_m(t − T_m)| dt (mean over joints; the
  summary's ``robust_position``).  Relative, so that a master that hardly moves under the operator's force
  (a very stiff master makes the absolute error small) does not pass for good tracking; the absolute RMS of
  q_s(t) − q_m(t − T_m(t)) (``rms_tracking``) and the master's motion (``motion``) are reported beside it;
- ``force`` (only where a wall acts): the robust force-reflection measure ∫|F_m + F_s(t − T_s)| / ∫|F_s(t − T_s)|
  (mean over joints; Δ_f's weighted form, :func:`cac_design.sim.measure.tracking_measures`);
- ``parameter``: the time average of the relative parameter errors ‖θ̃_i‖/‖θ_i‖ (both sides);
- ``effort``: the RMS of τ_ij/τ̄_ij over time and joints.

With a tracking budget (``h_target``) the objective is instead −s*, s* the certified delay scale (the LMI holds
at (s h_m, s h_s) for every s < s*, in closed form), and the position term ≤ the budget is one more constraint.

Constraints (:mod:`.constraints`) make a candidate infeasible: the closed-form LMI margin (checked first; an
infeasible candidate is not simulated), the effort limits in every member, a failed run, and (with a wall)
a member in which the slave never touches the wall though it did with the initial gains (its force measure is
then undefined); members without contact at the initial gains leave the force term out.  An infeasible
candidate scores ``PENALTY`` + its violation, so that every feasible one ranks before it and the infeasible
ones rank by how far they are from feasibility.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import Scenario
from ..study.worker import RunContext
from .constraints import LmiConstraint, effort_violation
from .ensemble import Member, member_measures
from .space import GainSpace

TERMS = ("position", "force", "parameter", "effort")
#: score of an infeasible candidate, above any feasible one (the terms are normalised to about 1)
PENALTY = 1.0e3
#: violation counted for a run that failed or diverged
FAILED_VIOLATION = 10.0


@dataclass(frozen=True, kw_only=True)
class Weights:
    """Weights of the objective's terms (relative: each term is normalised by its value at the initial gains)."""

    position: float = 1.0
    force: float = 1.0
    parameter: float = 0.1
    effort: float = 0.01

    def __post_init__(self) -> None:
        for k in TERMS:
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"weights.{k}", v, "must be a finite number >= 0")

    def as_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in TERMS}


@dataclass(frozen=True, kw_only=True)
class Problem:
    """Everything an evaluation needs (picklable: it travels to Dask workers)."""

    scenario: Scenario
    space: GainSpace
    members: tuple[Member, ...]
    lmi: LmiConstraint
    limits: tuple[Any, Any]
    weights: Weights = field(default_factory=Weights)
    reference: dict[str, float] = field(default_factory=dict)
    ctx: RunContext = field(default_factory=RunContext)
    wall: bool = False
    contact_members: tuple[str, ...] | None = None  # members in which the initial gains touch the wall
    tracking_budget: float | None = None  # set: maximise the certified delay bound with position <= this budget

    def candidate(self, u: Sequence[float]) -> Scenario:
        return self.space.apply(self.scenario, u)


def terms_of(runs: list[dict[str, Any]], wall: bool) -> dict[str, float]:
    """The ensemble means of the terms (``force`` only with a wall)."""
    out = {
        "position": float(np.mean([r["position"] for r in runs])),
        "rms_tracking": float(np.mean([r["rms_tracking"] for r in runs])),
        "motion": float(np.mean([r["motion"] for r in runs])),
        "parameter": float(np.mean([r["parameter"] for r in runs])),
        "effort": float(np.mean([r["effort"] for r in runs])),
    }
    forces = [r["force"] for r in runs if math.isfinite(float(r["force"]))]
    out["force"] = float(np.mean(forces)) if (wall and forces) else math.nan
    return out


def total(terms: dict[str, float], weights: Weights, reference: dict[str, float]) -> float:
    """Σ_k w_k T_k / T_k(u₀) over the terms that are defined."""
    s = 0.0
    for k in TERMS:
        w, v = getattr(weights, k), terms.get(k, math.nan)
        if w == 0 or not math.isfinite(v) and k == "force":
            continue
        ref = reference.get(k, 1.0) or 1.0
        s += w * v / ref
    return float(s)


def peaks_over(runs: list[dict[str, Any]]) -> dict[str, list[float]]:
    """The largest peak torque per joint over the members."""
    return {
        side: [float(v) for v in np.max([r["peak_torque"][side] for r in runs], axis=0)] for side in ("master", "slave")
    }


def evaluate(problem: Problem, u: Sequence[float]) -> dict[str, Any]:
    """One candidate: gains, LMI margin, the members' measures, terms, violation and score ``f``."""
    u = [float(x) for x in u]
    sc = problem.candidate(u)
    rec: dict[str, Any] = {"u": u, "gains": dict(zip(problem.space.names, problem.space.values(u)))}
    t_star = problem.lmi.value(sc)
    rec["lmi_margin"] = t_star
    v_lmi = problem.lmi.violation(t_star)
    if v_lmi > 0:  # not simulated: the certificate fails already
        rec.update(feasible=False, violation={"lmi": v_lmi}, f=PENALTY * (2.0 + v_lmi), runs=[], terms={})
        return rec
    runs: list[dict[str, Any]] = [dict(member_measures(m.on(sc), problem.ctx), member=m.name) for m in problem.members]
    failed = sum(1 for r in runs if r["status"] != "ok" or not math.isfinite(float(r["rms_tracking"])))
    rec["runs"] = runs
    if failed:
        rec.update(
            feasible=False, violation={"failed_runs": failed}, f=PENALTY * (1.0 + FAILED_VIOLATION * failed), terms={}
        )
        return rec
    lost = (
        sum(1 for r in runs if not math.isfinite(float(r["force"])) and r["member"] in (problem.contact_members or ()))
        if problem.wall
        else 0
    )
    if lost:  # the slave never reached the wall where the initial gains did: the force measure is undefined
        rec.update(feasible=False, violation={"no_contact": lost}, f=PENALTY * (1.0 + lost), terms={})
        return rec
    peaks = peaks_over(runs)
    v_eff = effort_violation(peaks, problem.limits)
    rec["peak_torque"] = peaks
    rec["terms"] = terms_of(runs, problem.wall)
    rec["objective"] = total(rec["terms"], problem.weights, problem.reference)
    viol = {"effort": v_eff} if v_eff > 0 else {}
    if problem.tracking_budget is not None:  # maximise the certified delay scale s* at a tracking budget
        rec["delay_scale"] = problem.lmi.delay_scale(sc)
        over = rec["terms"]["position"] / problem.tracking_budget - 1.0
        if over > 0:
            viol["tracking_budget"] = over
        rec["objective"] = -rec["delay_scale"]
    rec["feasible"] = not viol
    rec["violation"] = viol
    rec["f"] = rec["objective"] if not viol else PENALTY * (1.0 + sum(viol.values()))
    return rec


def evaluate_many(problem: Problem, us: list[Sequence[float]]) -> list[dict[str, Any]]:
    """Evaluate candidates in order (one task of an executor)."""
    return [evaluate(problem, u) for u in us]


__all__ = [
    "FAILED_VIOLATION",
    "PENALTY",
    "Problem",
    "TERMS",
    "Weights",
    "evaluate",
    "evaluate_many",
    "peaks_over",
    "terms_of",
    "total",
]

"""Gain design end to end: :func:`design_gains` → :class:`DesignResult` (the designed Scenario and every evaluation).

Steps: resolve the scenario and its robots; the delay boxes (the scenario's own bounds unless given) and the
LMI constraint at them; the effort limits; the worst-case delays of the initial gains (joined to the
ensemble); the initial gains evaluated (the reference of the objective's terms); CMA-ES over the free gains,
a population per generation on the executor; the best feasible candidate; at it, the worst case searched
again and reported, and the LMI re-verified by the SDP with its certificate.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..executors import DaskExecutor, SerialExecutor, chunks
from ..spec.scenario import ActuatorSpec, Scenario
from ..study.profiles import DelayBox
from ..study.search import SearchSettings, delay_spec
from ..study.worker import RunContext
from ..study.writers import write_result
from .constraints import LMI_MARGIN, effort_limits, lmi_constraint
from .ensemble import Member, make_ensemble
from .objective import Problem, Weights, evaluate, evaluate_many, total
from .optimizer import Budget, cma_minimise
from .space import DEFAULT_FREE, GainSpace

if TYPE_CHECKING:
    from ..sim.resolve import ResolvedRun
    from .pareto import ParetoFront

#: the worst-case search of the design (before the optimisation and again at its result): tracking, 8 restarts,
#: one local search of 8 steps (the study's default of 16 + 2 x 32 costs more than the whole optimisation)
WORST_CASE = SearchSettings(objective="tracking", restarts=8, local=8, local_starts=1)


@dataclass(frozen=True, kw_only=True, eq=False)
class DesignResult:
    """A gain design: the designed scenario, before/after evaluations, the certificate and every evaluation.

    Attributes
    ----------
    success, message
        Whether a feasible design was found (``message`` says why not).
    scenario, initial
        The designed scenario (gains replaced, effort limits in ``[actuators]``, saturation off) and the start.
    before, after
        The evaluations (:func:`~.objective.evaluate` records) of the initial and the designed gains.
    worst_case
        At the designed gains: the worst delays found again, with their measures (``None`` if not searched).
    certificate
        The SDP re-verification of the LMI at the design's delay bounds (:func:`cac_design.analysis.check_lmi`).
    evaluations
        Every candidate's record, in order.
    """

    success: bool
    message: str
    scenario: Scenario
    initial: Scenario
    space: GainSpace
    problem: Problem
    before: dict[str, Any]
    after: dict[str, Any]
    worst_case: dict[str, Any] | None
    certificate: dict[str, Any]
    evaluations: tuple[dict[str, Any], ...]
    meta: dict = field(default_factory=dict)

    def write(self, out: str | Path, *, force: bool = False, figures: bool = True) -> list[Path]:
        """scenario.toml, design.json, evaluations.jsonl, report.md/.tex and figures.

        The writing is the reporting layer's (``cac_design.reporting.design_report.write_design``), found through
        the registry of :mod:`cac_design.study.writers` that the reporting layer fills on import (the package
        face loads it); this module knows nothing of reporting.
        """
        return write_result("design", out, self, force=force, figures=figures)

    def pareto(self, axes: Sequence[str] = ("position", "effort"), *, verify: bool = False) -> ParetoFront:
        """The non-dominated feasible evaluations over ``axes`` (:func:`~.pareto.pareto_front`), e.g.
        ``("position", "effort")`` or ``("position", "delay_scale")``."""
        from .pareto import pareto_front

        return pareto_front(self, axes, verify=verify)


def _boxes(
    base: ResolvedRun, h_m: float | None, h_s: float | None, d_m: float | None, d_s: float | None
) -> tuple[DelayBox, DelayBox]:
    from ..study.worstcase import boxes_for

    return boxes_for(base.scenario, base.bounds, h_m=h_m, h_s=h_s, d_m=d_m, d_s=d_s)


def _worst_member(
    sc: Scenario, boxes: tuple[DelayBox, DelayBox], settings: SearchSettings, ctx: RunContext, executor: Any
) -> tuple[Member, dict[str, Any]]:
    from ..study.worstcase import worst_case_delays

    b = boxes
    wc = worst_case_delays(
        sc,
        h_m=b[0].h,
        h_s=b[1].h,
        d_m=b[0].d,
        d_s=b[1].d,
        settings=settings,
        criteria=ctx.criteria,
        executor=executor,
        base_dir=ctx.base_dir,
        compile=ctx.compile,
        cache_dir=ctx.cache_dir,
    )
    Tm, Ts = wc.profiles
    info = {
        "rms_tracking": wc.harmonic.get("rms_tracking"),
        "behaviour": wc.behaviour,
        "evaluations": len(wc.evaluations),
    }
    return Member(name="worst", delay_master=delay_spec(Tm), delay_slave=delay_spec(Ts)), info


def fingerprint(problem: Problem, budget: Budget) -> str:
    """Identifies a design problem and budget: the records of another one are never reused by ``resume``."""
    import hashlib
    import json

    from ..spec.scenario import scenario_to_toml

    text = json.dumps(
        [
            scenario_to_toml(problem.scenario),
            problem.space.as_dict(),
            problem.lmi.as_dict(),
            [dataclasses.asdict(m) for m in problem.members],
            [list(map(float, v)) for v in problem.limits],
            problem.weights.as_dict(),
            dataclasses.asdict(budget),
            problem.tracking_budget,
        ],
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _matching(resume: Sequence[dict[str, Any]], fp: str) -> list[dict[str, Any]]:
    recs = [r for r in resume if r.get("problem", fp) == fp]
    if resume and not recs:
        raise InputError(
            "resume",
            f"{len(resume)} records",
            "were written for another design problem (scenario, "
            "free gains, limits, ensemble, weights or budget differ)",
        )
    return recs


def _certificate(problem: Problem, sc: Scenario) -> dict[str, Any]:
    from ..analysis import check_lmi

    x = problem.lmi.inputs(sc)
    res = check_lmi(x, "both")
    cert = getattr(res, "certificate", None)
    return {
        "status": res.status.value,
        "feasible": res.status.value == "feasible",
        "margin": None if res.margin is None else float(res.margin),
        "closed_form_margin": problem.lmi.value(sc),
        "R_m": None if res.R_m is None else np.asarray(res.R_m).tolist(),
        "R_s": None if res.R_s is None else np.asarray(res.R_s).tolist(),
        "certificate": None
        if cert is None
        else {
            k: (float(v) if isinstance(v, (float, np.floating)) else v)
            for k, v in dataclasses.asdict(cert).items()
            if not isinstance(v, np.ndarray)
        },
        "inputs": x.as_dict(),
    }


def design_gains(
    scenario: Scenario,
    *,
    free: Sequence[str] = DEFAULT_FREE,
    per_joint: bool = False,
    bounds: dict[str, tuple[float, float]] | None = None,
    max_torque: Any = None,
    weights: Weights | None = None,
    budget: Budget | None = None,
    random_profiles: int = 2,
    worst_case: SearchSettings | None = WORST_CASE,
    params: Any = None,
    h_target: float | None = None,
    margin: float = LMI_MARGIN,
    h_m: float | None = None,
    h_s: float | None = None,
    d_m: float | None = None,
    d_s: float | None = None,
    executor: SerialExecutor | DaskExecutor | None = None,
    resume: Sequence[dict[str, Any]] = (),
    progress: Callable[[int], None] | None = None,
    on_generation: Callable[[list[dict[str, Any]]], None] | None = None,
    base_dir: str | None = None,
    compile: bool | None = None,
    cache_dir: str | None = None,
    objective: Callable[[Problem, Sequence[float]], dict[str, Any]] | None = None,
) -> DesignResult:
    """Choose the proposed controller's gains by CMA-ES through the delayed loop, certified and within limits.

    Parameters
    ----------
    scenario
        The scenario to design for (robots, force, wall, horizon; its delays are the nominal member).
    free, per_joint, bounds
        The free gains (:meth:`~.space.GainSpace.of`): default K_i, λ_i, Γ_i = γ_i I, μ_i0 on both sides.
    max_torque
        Effort limits: a number, (master, slave), or per joint; default the scenario's ``[actuators]`` or the
        robots' own (URDF/DH ``effort``).
    weights, budget
        The objective's weights (:class:`~.objective.Weights`) and the optimiser's :class:`~.optimizer.Budget`.
    random_profiles, worst_case
        The ensemble: random smooth profiles per candidate; the worst-case search's settings (``None``: none).
    h_target
        A tracking budget (the position term, the robust relative measure averaged over the ensemble): maximise
        the certified delay bound s* (h_m, h_s) at it instead of the weighted objective.
    params
        Model error (:class:`~cac_design.study.spec.ParameterVariation`, or its spread): the random members'
        true robots drawn as ``batch --params`` draws them.
    margin, h_m, h_s, d_m, d_s
        The LMI margin (t* ≤ −margin) and the design delay bounds (default: the scenario's delays' bounds).
    executor, resume, progress, on_generation
        Where populations run; the records of an earlier run to resume from; progress callbacks.
    objective
        Replace :func:`~.objective.evaluate` (a pure function of the problem and a design vector returning a
        record with ``f`` and ``feasible``): for tests with a known optimum.

    Returns
    -------
    DesignResult

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.design import Budget
    >>> from cac_design.spec.scenario import OperatorSpec
    >>> sc = cd.scenario("A", horizon=5.0, operator=OperatorSpec(onset=0.5, duration=1.0))
    >>> res = cd.design_gains(sc, free=["K"], max_torque=(80.0, 40.0), budget=Budget(popsize=3, generations=1),
    ...                       random_profiles=0, worst_case=None)
    >>> res.success, res.after["feasible"], res.certificate["status"], res.space.names
    (True, True, 'feasible', ('K_m', 'K_s'))
    """
    from ..sim.resolve import resolve

    t0 = time.perf_counter()
    bud = budget or Budget()
    params = _checked(h_target, params)
    base = resolve(scenario, base_dir=Path(base_dir) if base_dir else None)
    n = base.models[0].dof
    boxes = _boxes(base, h_m, h_s, d_m, d_s)
    sc0, limits = _within_limits(scenario, max_torque, base.effort, n)
    space = GainSpace.of(free, dof=n, per_joint=per_joint, bounds=bounds, initial=sc0)
    ctx = RunContext(base_dir=base_dir, compile=compile, cache_dir=cache_dir)
    lmi = lmi_constraint(sc0, base.models, boxes, margin, base_dir)
    ex = executor or SerialExecutor()
    opened = isinstance(ex, DaskExecutor) and ex._client is None
    if opened:
        ex.__enter__()
    try:
        worst, wc_info = (None, None) if worst_case is None else _worst_member(sc0, boxes, worst_case, ctx, ex)
        members = make_ensemble(
            sc0,
            boxes,
            random=random_profiles,
            seed=bud.seed,
            worst=worst,
            params=params,
            models=base.models,
            base_dir=base_dir,
        )
        prob = Problem(
            scenario=sc0,
            space=space,
            members=members,
            lmi=lmi,
            limits=(limits[0], limits[1]),
            weights=weights or Weights(),
            ctx=ctx,
            wall=base.wall,
            tracking_budget=h_target,
        )
        prob, before, records = _optimise(prob, bud, ex, objective, resume, progress, on_generation)
        result = _finish(prob, sc0, before, records, worst_case, boxes, ctx, ex, objective is None)
    finally:
        if opened:
            ex.__exit__(None, None, None)
    result.meta.update(_run_meta(t0, bud, ex, boxes, wc_info, members))
    return result


def _run_meta(t0: float, bud: Budget, ex: Any, boxes: Any, wc_info: Any, members: Any) -> dict[str, Any]:
    """The design's ``meta``: timing, budget, executor, delay boxes, the initial worst case, the members."""
    return dict(
        timing_s=time.perf_counter() - t0,
        budget=dataclasses.asdict(bud),
        executor=ex.describe(),
        boxes=[dataclasses.asdict(b) for b in boxes],
        worst_case_initial=wc_info,
        members=[
            {
                "name": m.name,
                "delay_master": dataclasses.asdict(m.delay_master),
                "delay_slave": dataclasses.asdict(m.delay_slave),
            }
            for m in members
        ],
    )


def _checked(h_target: float | None, params: Any) -> Any:
    """``params`` as a :class:`~cac_design.study.spec.ParameterVariation` (or None); a bad ``h_target`` refused."""
    if h_target is not None and not (isinstance(h_target, (int, float)) and 0 < h_target < math.inf):
        raise InputError("h_target", h_target, "must be a positive number (a budget of the robust tracking measure)")
    if params is not None and not hasattr(params, "spread"):
        from ..study.spec import ParameterVariation

        params = ParameterVariation(spread=params)
    return params


def _within_limits(scenario: Scenario, max_torque: Any, effort: Any, n: int) -> tuple[Scenario, Any]:
    """The scenario with the effort limits as (unsaturated) actuators, and the limits (master, slave)."""
    limits = effort_limits(max_torque, effort, n)  # effort: the scenario's [actuators], else the robots'
    sc0 = dataclasses.replace(
        scenario,
        actuators=ActuatorSpec(
            saturate=False, effort_master=tuple(map(float, limits[0])), effort_slave=tuple(map(float, limits[1]))
        ),
    )
    return sc0, limits


def _optimise(
    prob: Problem,
    bud: Budget,
    ex: Any,
    objective: Callable[[Problem, Sequence[float]], dict[str, Any]] | None,
    resume: Sequence[dict[str, Any]],
    progress: Callable[[int], None] | None,
    on_generation: Callable[[list[dict[str, Any]]], None] | None,
) -> tuple[Problem, dict[str, Any], list[dict[str, Any]]]:
    """CMA-ES from the initial gains: ``(problem with its reference, the initial evaluation, every record)``."""
    fp = fingerprint(prob, bud)
    resume = _matching(resume, fp)
    u0 = [float(v) for v in prob.space.unit(prob.space.read(prob.scenario))]
    prob, before = _initial(prob, u0, objective or evaluate)

    def batch(pts: list[list[float]]) -> list[dict[str, Any]]:
        if objective is not None:
            return [objective(prob, p) for p in pts]
        parts = chunks(len(pts), ex.workers, per_worker=1, largest=8)
        res = ex.map(evaluate_many, [(prob, [pts[i] for i in c]) for c in parts])
        return [r for part in res for r in part]

    records = cma_minimise(batch, u0, bud, resume=resume, progress=progress, on_generation=on_generation)
    for r in records:
        r["problem"] = fp
    return prob, before, records


def _initial(
    prob: Problem, u0: list[float], fn: Callable[[Problem, Sequence[float]], dict[str, Any]]
) -> tuple[Problem, dict[str, Any]]:
    """The initial gains evaluated; the problem with their terms as the reference (J(u0) = Σ w_k) and the members
    in which they touch the wall."""
    before = fn(prob, u0)
    if before.get("terms"):
        touched = tuple(r["member"] for r in before["runs"] if math.isfinite(float(r["force"])))
        prob = dataclasses.replace(
            prob,
            reference={k: v for k, v in before["terms"].items() if math.isfinite(v)},
            contact_members=touched if prob.wall else None,
        )
        if prob.tracking_budget is None:
            before["objective"] = total(before["terms"], prob.weights, prob.reference)
            if before.get("feasible"):
                before["f"] = before["objective"]
    return prob, before


def _finish(
    prob: Problem,
    sc0: Scenario,
    before: dict[str, Any],
    records: list[dict[str, Any]],
    worst_case: SearchSettings | None,
    boxes: tuple[DelayBox, DelayBox],
    ctx: RunContext,
    ex: Any,
    simulate: bool,
) -> DesignResult:
    """The best feasible record (the initial gains if none beats them), its worst case and its certificate."""
    feas = [r for r in records if r.get("feasible")]
    best = min(feas, key=lambda r: r["f"]) if feas else None
    if best is None or (before.get("feasible") and before["f"] <= best["f"]):
        best = before if before.get("feasible") else best
    if best is None:
        return DesignResult(
            success=False,
            message="no feasible candidate (see the evaluations' violations)",
            scenario=sc0,
            initial=sc0,
            space=prob.space,
            problem=prob,
            before=before,
            after={},
            worst_case=None,
            certificate={},
            evaluations=tuple(records),
        )
    sc = prob.candidate(best["u"])
    wc = None
    if simulate and worst_case is not None:
        member, info = _worst_member(sc, boxes, worst_case, ctx, ex)
        from .ensemble import member_measures

        wc = {
            **info,
            "measures": member_measures(member.on(sc), ctx),
            "delay_master": dataclasses.asdict(member.delay_master),
            "delay_slave": dataclasses.asdict(member.delay_slave),
        }
    cert = _certificate(prob, sc)
    ok = bool(cert["feasible"])
    msg = "" if ok else f"the SDP does not confirm the closed-form certificate ({cert['status']})"
    if best is before:
        msg = msg or "no candidate improved on the initial gains"
    return DesignResult(
        success=ok,
        message=msg,
        scenario=sc,
        initial=sc0,
        space=prob.space,
        problem=prob,
        before=before,
        after=best,
        worst_case=wc,
        certificate=cert,
        evaluations=tuple(records),
    )


__all__ = ["DesignResult", "design_gains"]

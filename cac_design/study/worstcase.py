"""Worst-case delays: the admissible delay profile that maximises the tracking error or drives the loop unstable.

:func:`worst_case_delays` searches the harmonic family of :mod:`.profiles` inside the box
floor ≤ T_i ≤ h_i, |Ṫ_i| ≤ d_i of each channel (random restarts, then local searches from the best:
:mod:`.search`), and returns the profile found — also as a recorded trace (sampled, PCHIP, fitted into
the box by its exact bounds) with the scenario that replays it, re-simulated exactly as
``cac-design simulate`` will.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..executors import DaskExecutor, Progress, SerialExecutor, chunks
from ..spec.scenario import DelaySpec, Scenario

if TYPE_CHECKING:
    from ..spec.delays import DelayBounds
from .measures import ObservedCriteria, require_quiet_window
from .plan import RunRecipe, trace_file
from .profiles import DelayBox, default_bounds, fit_trace
from .search import (
    Design,
    SearchSettings,
    best_of,
    built_for,
    distinct_best,
    evaluate_many,
    is_unstable,
    local_search,
    restart_points,
    with_delays,
    worst_behaviour,
)
from .worker import RunContext, simulate_recipe
from .writers import write_result

#: sampling step of the saved trace (s): PCHIP of the profile sampled every 2 ms reproduces its measures to
#: ~1e-6 relative (the rate at the samples is the profile's own to O(dt²); the trace is fitted into the box)
TRACE_DT = 0.002


@dataclass(frozen=True, kw_only=True, eq=False)
class WorstCaseResult:
    """The worst delays found for a design.

    Attributes
    ----------
    best
        The evaluation of the best profile (its measures, ``score``, ``behaviour``, point ``z``).
    profiles
        The best (T_m, T_s) as :class:`~cac_design.spec.delays.SinusoidDelay` (exact, parametric).
    recorded
        The same profiles as recorded traces (:class:`~cac_design.spec.delays.RecordedDelay`), in the box.
    recorded_scenario
        The scenario with ``delay_master.csv``/``delay_slave.csv`` as its delays: what :meth:`write` saves.
    replay
        The measures of ``recorded_scenario`` (full grid): what ``cac-design simulate`` reproduces.
    harmonic
        The measures of the parametric profile on the full grid.
    nominal
        The measures of the scenario's own delays (for comparison).
    evaluations
        Every evaluation of the search, in order (restarts, then each local search).
    lmi
        The LMI's verdict for the boxes at the design's gains (closed form).

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study.search import SearchSettings
    >>> wc = worst_case_delays(cd.scenario("A"), settings=SearchSettings(restarts=2, local=0))
    >>> wc.behaviour, wc.lmi["feasible"], [T.kind for T in wc.recorded]
    ('settled', True, ['recorded', 'recorded'])
    """

    scenario: Scenario
    boxes: tuple[DelayBox, DelayBox]
    settings: SearchSettings
    criteria: ObservedCriteria
    best: dict[str, Any]
    profiles: tuple[Any, Any]
    recorded: tuple[Any, Any]
    recorded_scenario: Scenario
    replay: dict[str, Any]
    harmonic: dict[str, Any]
    nominal: dict[str, Any]
    evaluations: tuple[dict[str, Any], ...]
    lmi: dict[str, Any]
    meta: dict = field(default_factory=dict)
    base_dir: str | None = None

    @property
    def behaviour(self) -> str:
        """The worst behaviour seen over the whole search."""
        return worst_behaviour(list(self.evaluations))

    @property
    def harmonic_scenario(self) -> Scenario:
        """The scenario with the parametric (sinusoid) profiles: replays ``harmonic`` exactly."""
        return with_delays(self.scenario, *self.profiles)

    def traces(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
        return {key: (T.times, T.values) for key, T in zip(("delay_master", "delay_slave"), self.recorded)}

    def write(self, out: str | Path, *, force: bool = False, figures: bool = True) -> list[Path]:
        """Write the traces, the scenarios, the evaluations, the report and figures.

        The writing is the reporting layer's (``cac_design.reporting.worstcase_report.write_worst_case``), found
        through the registry of :mod:`.writers` that the reporting layer fills on import (the package face loads
        it); this module knows nothing of reporting.
        """
        return write_result("worst_case", out, self, force=force, figures=figures)


def boxes_for(
    scenario: Scenario,
    base_bounds: tuple[DelayBounds, DelayBounds],
    *,
    h_m: float | None,
    h_s: float | None,
    d_m: float | None,
    d_s: float | None,
    floor: float = 0.0,
) -> tuple[DelayBox, DelayBox]:
    """The channels' boxes: given values, else the scenario's delays' bounds (:func:`~.profiles.default_bounds`)."""
    out = []
    for tag, b, h, d in (("m", base_bounds[0], h_m, d_m), ("s", base_bounds[1], h_s, d_s)):
        h0, d0 = default_bounds(b)
        try:
            out.append(DelayBox(h=h if h is not None else h0, d=d if d is not None else d0, floor=floor))
        except InputError as e:
            raise InputError(f"{e.field}_{tag}" if e.field in ("h", "d") else e.field, e.value, e.reason) from None
    return out[0], out[1]


def lmi_for_boxes(
    scenario: Scenario, models: Any, boxes: tuple[DelayBox, DelayBox], base_dir: Any = None, inputs: Any = None
) -> dict[str, Any]:
    """The closed-form LMI verdict for delays in the boxes at the scenario's gains."""
    from ..analysis import check_lmi, lmi_inputs_for

    x = inputs if inputs is not None else lmi_inputs_for(scenario, models=models, base_dir=base_dir)
    x = dataclasses.replace(x, h_m=boxes[0].h, h_s=boxes[1].h, d_m=boxes[0].d, d_s=boxes[1].d)
    res = check_lmi(x, "closed-form")
    return {
        "status": res.status.value,
        "feasible": res.status.value == "feasible",
        "margin": float(res.margin),
        "form": x.form.value,
        "matrix": x.form.matrix,
    }


def sample_profile(T: Any, box: DelayBox, horizon: float, dt: float = TRACE_DT, source: str = "") -> Any:
    """A profile sampled every ``dt`` on [0, horizon] as a recorded trace, fitted into ``box``."""
    n = int(np.ceil(horizon / dt - 1e-9))
    t = np.linspace(0.0, n * dt, n + 1)
    prof, _, _ = fit_trace(t, T.value(t), box, horizon, source=source)
    return prof


def worst_case_delays(
    scenario: Scenario,
    *,
    h_m: float | None = None,
    h_s: float | None = None,
    d_m: float | None = None,
    d_s: float | None = None,
    floor: float = 0.0,
    settings: SearchSettings | None = None,
    criteria: ObservedCriteria | None = None,
    executor: SerialExecutor | DaskExecutor | None = None,
    progress: Progress = None,
    base_dir: str | None = None,
    compile: bool | None = None,
    cache_dir: str | None = None,
    trace_dt: float = TRACE_DT,
) -> WorstCaseResult:
    """Search the admissible delays of a design for the one that maximises the objective.

    Parameters
    ----------
    scenario
        The design: robots, gains, model error, force, horizon (its own delays serve as the comparison).
    h_m, h_s, d_m, d_s, floor
        The box of each channel (default: the scenario's delays' bounds on its horizon).
    settings
        :class:`~cac_design.study.search.SearchSettings` (objective, restarts, local steps, family, seed).
    criteria
        Thresholds of the observed behaviour.
    executor
        Where the evaluations run (default :class:`~cac_design.executors.SerialExecutor`): the
        restarts in parallel, then the local searches in parallel.
    progress
        Called with the number of evaluations just finished.
    trace_dt
        Sampling step of the saved trace (s).

    Returns
    -------
    WorstCaseResult

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study import worst_case_delays
    >>> from cac_design.study.search import SearchSettings
    >>> wc = worst_case_delays(cd.scenario("A", horizon=12.5), settings=SearchSettings(restarts=3, local=2))
    >>> len(wc.evaluations), wc.best["score"] >= max(e["score"] for e in wc.evaluations)
    (7, True)
    >>> wc.recorded_scenario.delay_master.kind, wc.replay["status"]
    ('recorded', 'ok')
    """
    from ..sim.resolve import resolve

    t0 = time.perf_counter()
    st = settings or SearchSettings()
    cr = criteria or ObservedCriteria()
    if not (isinstance(trace_dt, (int, float)) and 0 < trace_dt <= scenario.horizon / 10):
        raise InputError("trace_dt", trace_dt, "must lie in (0, horizon/10]")
    from ..limits import check_samples

    check_samples("trace_dt", trace_dt, scenario.horizon, trace_dt, "trace samples")
    bdir = Path(base_dir) if base_dir else None
    base = resolve(scenario, base_dir=bdir)
    boxes = boxes_for(scenario, base.bounds, h_m=h_m, h_s=h_s, d_m=d_m, d_s=d_s, floor=floor)
    require_quiet_window(base.scenario, max(b.h for b in boxes), base.force)
    ctx = RunContext(base_dir=base_dir, compile=compile, cache_dir=cache_dir, criteria=cr)
    design = Design(
        scenario=scenario, boxes=boxes, harmonics=st.harmonics, band=st.band, objective=st.objective, criteria=cr
    )
    built_for(design, ctx)  # build here once, before any worker needs the kernels
    lmi = lmi_for_boxes(scenario, base.models, boxes, base_dir)
    ex = executor or SerialExecutor()
    opened = isinstance(ex, DaskExecutor) and ex._client is None
    if opened:
        ex.__enter__()
    try:
        rows = _search(design, ctx, st, ex, progress)
        desc = ex.describe()
    finally:
        if opened:
            ex.__exit__(None, None, None)
    best = rows[best_of(rows)]
    Tm, Ts = design.profiles(best["z"])
    rec, rec_sc, replay = _recorded(scenario, boxes, Tm, Ts, trace_dt, ctx)
    harmonic = simulate_recipe(RunRecipe(run=0, point=0, sample=0, scenario=with_delays(scenario, Tm, Ts)), ctx)
    nominal = simulate_recipe(RunRecipe(run=0, point=0, sample=0, scenario=scenario), ctx)
    meta = {"timing_s": {"total": time.perf_counter() - t0}, **desc, "evaluations": len(rows), "trace_dt": trace_dt}
    return WorstCaseResult(
        scenario=scenario,
        boxes=boxes,
        settings=st,
        criteria=cr,
        best=best,
        profiles=(Tm, Ts),
        recorded=rec,
        recorded_scenario=rec_sc,
        replay=replay,
        harmonic=harmonic,
        nominal=nominal,
        evaluations=tuple(rows),
        lmi=lmi,
        meta=meta,
        base_dir=base_dir,
    )


def _search(design: Design, ctx: RunContext, st: SearchSettings, ex: Any, progress: Progress) -> list[dict[str, Any]]:
    """Every evaluation of the search: the random restarts, then (unless one is already unstable and the search
    stops there) the local searches from the distinct best ones."""
    zs = restart_points(design, st, 0)
    parts = chunks(len(zs), ex.workers, per_worker=2, largest=8)
    res = ex.map(
        evaluate_many,
        [(design, ctx, [zs[i] for i in c]) for c in parts],
        weights=[len(c) for c in parts],
        progress=progress,
    )
    rows = [dict(r, phase="restart") for part in res for r in part]
    if not (st.stop_on_unstable and any(is_unstable(r) for r in rows)) and st.local > 0 and st.local_starts > 0:
        starts = distinct_best(rows, st.local_starts)
        res = ex.map(
            local_search,
            [(design, ctx, rows[k], st.local, [st.seed, 0, 1, j], st.stop_on_unstable) for j, k in enumerate(starts)],
            weights=[st.local] * len(starts),
            progress=progress,
        )
        rows += [dict(r, phase=f"local {j + 1}") for j, part in enumerate(res) for r in part]
    return rows


def _recorded(scenario: Scenario, boxes: Any, Tm: Any, Ts: Any, trace_dt: float, ctx: RunContext) -> tuple:
    """The worst profiles sampled as recorded traces, the scenario that replays them, and its replay."""
    H = scenario.horizon
    rec = (
        sample_profile(Tm, boxes[0], H, trace_dt, trace_file("delay_master")),
        sample_profile(Ts, boxes[1], H, trace_dt, trace_file("delay_slave")),
    )
    rec_sc = dataclasses.replace(
        scenario,
        delay_master=DelaySpec(kind="recorded", file=trace_file("delay_master")),
        delay_slave=DelaySpec(kind="recorded", file=trace_file("delay_slave")),
    )
    traces = {key: (T.times, T.values) for key, T in zip(("delay_master", "delay_slave"), rec)}
    replay = simulate_recipe(RunRecipe(run=0, point=0, sample=0, scenario=rec_sc, traces=traces), ctx)
    return rec, rec_sc, replay


__all__ = ["TRACE_DT", "WorstCaseResult", "boxes_for", "lmi_for_boxes", "sample_profile", "worst_case_delays"]

"""The search for bad delays: a design, its admissible delay profiles, their evaluation, restarts and local steps.

A :class:`Design` fixes everything but the delays (the scenario: robots, gains, model, force) and the box
of each channel.  A point z of the unit cube [0, 1]^(dim_m + dim_s) is one admissible pair of profiles
(:class:`~.profiles.HarmonicFamily`, master's coordinates first); :func:`evaluate` simulates it.  The
search maximises an objective:

- ``"growth"`` (default): log of the larger envelope ratio between the two halves of the quiet window
  (:mod:`.measures`), +∞ for a divergence: the profile that drives the loop furthest towards instability;
- ``"tracking"``: the RMS over the horizon of ‖q_m(t − T_m) − q_s(t)‖ (rad), +∞ for a divergence.

A run that fails numerically ranks lowest.  Local optimisation is a (1+1) evolution strategy with the
one-fifth success rule (Rechenberg 1973; Auger & Hansen, "Theory of evolution strategies", 2011): one
simulation per step and an exact budget, robust to the non-smooth, occasionally infinite objective;
its steps reflect at the cube's faces.  Every random choice is drawn from ``default_rng`` seeded by the
search's seed and the point's index, so a search gives the same profile on every executor.

Only the delays change between evaluations, so a run is the design's built system with new delay
signals and breakpoints (:func:`rebind`), exactly what :func:`cac_design.sim.run.build` makes of the
scenario with those delays: a profile found replays bit for bit with ``cac-design simulate``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import DelaySpec, Scenario
from .measures import Behaviour, ObservedCriteria, run_measures
from .profiles import OMEGA_BAND, DelayBox, HarmonicFamily
from .worker import RunContext

OBJECTIVES = ("growth", "tracking")
#: initial and limiting step sizes of the evolution strategy (fractions of the unit cube's edge)
SIGMA0, SIGMA_MIN, SIGMA_MAX = 0.15, 1e-3, 0.5
#: the one-fifth rule: × exp(1/3) on success, × exp(−1/12) on failure (stationary at a success rate of 1/5)
SIGMA_UP, SIGMA_DOWN = math.exp(1.0 / 3.0), math.exp(-1.0 / 12.0)


@dataclass(frozen=True, kw_only=True)
class SearchSettings:
    """How hard to search: random restarts, local steps, the profile family and the objective.

    Parameters
    ----------
    objective
        ``"growth"`` or ``"tracking"`` (see the module docstring).
    restarts
        Random points evaluated first (the constant delays T_i ≡ h_i are always among them).
    local
        Steps of each local search.
    local_starts
        Local searches, from the best distinct restarts.
    harmonics, band
        The profile family: sinusoids per channel, their frequency band (rad/s).
    seed
        Seed of every random choice.
    stop_on_unstable
        Stop as soon as a run grows or diverges (a witness of instability is found).

    Examples
    --------
    >>> SearchSettings().restarts, SearchSettings(objective="tracking").objective
    (16, 'tracking')
    """

    objective: str = "growth"
    restarts: int = 16
    local: int = 32
    local_starts: int = 2
    harmonics: int = 2
    band: tuple[float, float] = OMEGA_BAND
    seed: int = 0
    stop_on_unstable: bool = True

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise InputError("objective", self.objective, f"must be one of {', '.join(OBJECTIVES)}")
        for name, lo in (("restarts", 1), ("local", 0), ("local_starts", 0), ("harmonics", 1), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(name, v, f"must be an integer >= {lo}")
        from ..limits import MAX_HARMONICS, MAX_RUNS, check_count

        check_count("harmonics", self.harmonics, MAX_HARMONICS, "sinusoids", minimum=1)
        for name in ("restarts", "local", "local_starts"):
            check_count(name, getattr(self, name), MAX_RUNS, "runs")
        if self.restarts + self.local_starts * self.local > MAX_RUNS:
            raise InputError(
                "restarts",
                self.restarts,
                f"restarts + local_starts x local = "
                f"{self.restarts + self.local_starts * self.local} runs (limit {MAX_RUNS})",
            )
        lo_b, hi_b = self.band
        if not (0 < lo_b <= hi_b and math.isfinite(hi_b)):
            raise InputError("band", list(self.band), "must be 0 < low <= high (rad/s)")


@dataclass(frozen=True, kw_only=True)
class Design:
    """What a search holds fixed: the scenario (all but its delays), the channels' boxes, the family, the judge."""

    scenario: Scenario
    boxes: tuple[DelayBox, DelayBox]
    harmonics: int = 2
    band: tuple[float, float] = OMEGA_BAND
    objective: str = "growth"
    criteria: ObservedCriteria = field(default_factory=ObservedCriteria)
    dt: float | None = None  # the measures' grid (default: the scenario's output.dt)

    @property
    def families(self) -> tuple[HarmonicFamily, HarmonicFamily]:
        H = self.scenario.horizon
        return tuple(
            HarmonicFamily(box=b, horizon=H, harmonics=self.harmonics, band=self.band)  # type: ignore
            for b in self.boxes
        )

    @property
    def dim(self) -> int:
        return sum(f.dim for f in self.families)

    def profiles(self, z) -> tuple[Any, Any]:
        fm, fs = self.families
        z = np.asarray(z, float)
        return fm.profile(z[: fm.dim]), fs.profile(z[fm.dim :])

    def key(self, ctx: RunContext) -> str:
        """Identifies the built system a worker may reuse (the scenario without its delays, and the context)."""
        from ..spec.scenario import scenario_to_toml

        sc = dataclasses.replace(
            self.scenario, delay_master=DelaySpec(kind="constant"), delay_slave=DelaySpec(kind="constant")
        )
        text = scenario_to_toml(sc) + repr((ctx.base_dir, ctx.compile, ctx.cache_dir))
        return hashlib.sha256(text.encode()).hexdigest()


def delay_spec(prof: Any) -> DelaySpec:
    """The scenario entry that replays a harmonic profile exactly."""
    if not prof.amplitudes:
        return DelaySpec(kind="constant", value=prof.offset)
    return DelaySpec(
        kind="sinusoids",
        offset=prof.offset,
        amplitudes=prof.amplitudes,
        frequencies=prof.frequencies,
        phases=prof.phases,
    )


def with_delays(sc: Scenario, Tm: Any, Ts: Any) -> Scenario:
    return dataclasses.replace(sc, delay_master=delay_spec(Tm), delay_slave=delay_spec(Ts))


_BUILT: dict[str, Any] = {}


def built_for(design: Design, ctx: RunContext) -> Any:
    """The design's built system (kernels and numbers), once per process."""
    key = design.key(ctx)
    hit = _BUILT.get(key)
    if hit is None:
        from .plan import RunRecipe
        from .worker import build_recipe, resolve_recipe

        if len(_BUILT) > 32:
            _BUILT.clear()
        hit = _BUILT[key] = build_recipe(
            resolve_recipe(RunRecipe(run=0, point=0, sample=0, scenario=design.scenario), ctx), ctx
        )
    return hit


def rebind(built: Any, Tm: Any, Ts: Any) -> Any:
    """``built`` with the delays Tm, Ts: new signals and breakpoints, everything else shared.

    The result is what :func:`cac_design.sim.run.build` gives for the same scenario with these delays (the
    blocks' numbers do not depend on the delays).
    """
    from ..sim.run import propagated_breakpoints

    r = built.resolved
    H = r.scenario.horizon
    res = dataclasses.replace(
        r,
        scenario=with_delays(r.scenario, Tm, Ts),
        delays=(Tm, Ts),
        bounds=(Tm.check(H, "delay_master"), Ts.check(H, "delay_slave")),
    )
    system = dataclasses.replace(
        built.system,
        signals=(Tm.signal(), Ts.signal(), r.force.signal()),
        breakpoints=tuple(propagated_breakpoints(r.force.breakpoints(), Tm, Ts, H)),
    )
    return dataclasses.replace(built, resolved=res, system=system)


def score(row: dict[str, Any], objective: str) -> float:
    """The value maximised: the objective's column, +∞ for a divergence, −∞ for a numerical failure."""
    beh = row.get("behaviour")
    if beh == Behaviour.DIVERGED.value:
        return math.inf
    if beh is None or not Behaviour(beh).decided:
        return -math.inf
    v = row.get("growth" if objective == "growth" else "rms_tracking", math.nan)
    return float(v) if math.isfinite(v) else -math.inf


def evaluate(design: Design, ctx: RunContext, z) -> dict[str, Any]:
    """Simulate the profiles of z; the row of :func:`~.measures.run_measures` plus ``score`` and the profiles."""
    from ..sim.run import integrate

    Tm, Ts = design.profiles(z)
    row: dict[str, Any] = {}
    try:
        b = rebind(built_for(design, ctx), Tm, Ts)
        sol = integrate(b, cache_dir=ctx.cache_dir)
        row.update(
            run_measures(
                b,
                sol,
                design.criteria,
                dt=design.dt if design.dt is not None else design.scenario.output.dt,
                torques=False,
            )
        )
    except Exception as exc:  # an evaluation is an outcome, never the search's end
        row.update(status="error", behaviour=Behaviour.FAILED.value, message=f"{type(exc).__name__}: {exc}")
    row["score"] = score(row, design.objective)
    row["z"] = [float(x) for x in np.asarray(z, float)]
    return row


def evaluate_many(design: Design, ctx: RunContext, zs: list) -> list[dict[str, Any]]:
    """Evaluate points in order (one task of an executor)."""
    return [evaluate(design, ctx, z) for z in zs]


def is_unstable(row: dict[str, Any]) -> bool:
    return Behaviour(row["behaviour"]).unstable


def restart_points(design: Design, settings: SearchSettings, stream: int) -> list[np.ndarray]:
    """The restarts: the constant delays T_i ≡ h_i first, then uniform points of the cube."""
    fm, fs = design.families
    rng = np.random.default_rng([settings.seed, stream, 0])
    pts = [np.r_[fm.constant_top(), fs.constant_top()]]
    pts += [rng.uniform(0.0, 1.0, design.dim) for _ in range(settings.restarts - 1)]
    return pts


def local_search(
    design: Design, ctx: RunContext, start: dict[str, Any], budget: int, seed: list[int], stop_on_unstable: bool = True
) -> list[dict[str, Any]]:
    """A (1+1)-ES from ``start`` (an evaluated row): ``budget`` evaluations, returned in order."""
    rng = np.random.default_rng(seed)
    x = np.asarray(start["z"], float)
    fx = start["score"]
    sigma = SIGMA0
    out = []
    for _ in range(budget):
        y = x + sigma * rng.standard_normal(x.size)
        y = np.abs(y)  # reflect at 0 and 1
        y = 1.0 - np.abs(1.0 - np.mod(y, 2.0))
        row = evaluate(design, ctx, y)
        out.append(row)
        if row["score"] >= fx:
            x, fx = y, row["score"]
            sigma = min(SIGMA_MAX, sigma * SIGMA_UP)
        else:
            sigma = max(SIGMA_MIN, sigma * SIGMA_DOWN)
        if stop_on_unstable and is_unstable(row):
            break
    return out


def best_of(rows: list[dict[str, Any]]) -> int:
    """Index of the highest score (the first among equals)."""
    s = [r["score"] for r in rows]
    return int(max(range(len(s)), key=lambda k: (s[k], -k)))


def worst_behaviour(rows: list[dict[str, Any]]) -> str:
    """The most severe behaviour among the evaluations (numerical failures only if nothing else)."""
    bs = [Behaviour(r["behaviour"]) for r in rows]
    return max(bs, key=lambda b: b.severity).value


def search_sequential(design: Design, ctx: RunContext, settings: SearchSettings, stream: int) -> list[dict[str, Any]]:
    """Restarts then local searches, all in this process (one grid point of a map); every evaluation, in order."""
    rows: list[dict[str, Any]] = []
    for z in restart_points(design, settings, stream):
        rows.append(evaluate(design, ctx, z))
        if settings.stop_on_unstable and is_unstable(rows[-1]):
            return rows
    starts = distinct_best(rows, settings.local_starts)
    for j, k in enumerate(starts):
        rows += local_search(
            design, ctx, rows[k], settings.local, [settings.seed, stream, 1, j], settings.stop_on_unstable
        )
        if settings.stop_on_unstable and is_unstable(rows[-1]):
            break
    return rows


def distinct_best(rows: list[dict[str, Any]], m: int) -> list[int]:
    """Indices of the m best rows with distinct points."""
    order = sorted(range(len(rows)), key=lambda k: (-rows[k]["score"], k))
    out: list[int] = []
    seen: list[np.ndarray] = []
    for k in order:
        z = np.asarray(rows[k]["z"])
        if any(np.array_equal(z, s) for s in seen):
            continue
        out.append(k)
        seen.append(z)
        if len(out) == m:
            break
    return out


__all__ = [
    "Design",
    "OBJECTIVES",
    "SearchSettings",
    "best_of",
    "built_for",
    "delay_spec",
    "evaluate",
    "evaluate_many",
    "local_search",
    "rebind",
    "restart_points",
    "score",
    "search_sequential",
    "with_delays",
    "worst_behaviour",
]

"""The worker side of a study: simulate recipes, one process-local preparation per robot pair.

Everything here runs where the runs are computed (this process, or a Dask worker).  The models of a
robot pair are built once per process (:func:`models_for`, from the code cache: a worker compiles at
most once, and a worker that shares the cache with the caller compiles nothing); every run then resolves
its scenario against them (no rebuild: gains, θ, delays and forces are run-time numbers), builds its
system from the cached kernels, integrates and measures.  A run never raises: a numerical failure is
its ``status``/``behaviour``, an unexpected exception its ``error``.
"""

from __future__ import annotations

import dataclasses
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .measures import ObservedCriteria, run_measures
from .plan import CHANNELS, RunRecipe

_MODELS: dict[tuple, tuple] = {}
_LIBRARIES: dict[tuple, tuple] = {}


@dataclass(frozen=True, kw_only=True)
class RunContext:
    """What every run of a study shares: where files are, how to build, how to judge."""

    base_dir: str | None = None
    compile: bool | None = None
    cache_dir: str | None = None
    criteria: ObservedCriteria = dataclasses.field(default_factory=ObservedCriteria)
    measures: str = "light"


def models_for(scenario: Any, base_dir: str | None) -> tuple:
    """The (master, slave) models of a scenario's robots, built once per process."""
    key = (repr(scenario.master), repr(scenario.slave), base_dir)
    hit = _MODELS.get(key)
    if hit is None:
        from ..sim.resolve import resolve

        hit = _MODELS[key] = resolve(_placeholder(scenario), base_dir=Path(base_dir) if base_dir else None).models
    return hit


def _placeholder(sc: Any) -> Any:
    """The scenario with recorded channels replaced by constants (their data travel with the recipe)."""
    from ..spec.scenario import DelaySpec

    repl = {key: DelaySpec(kind="constant", value=0.0) for key, _ in CHANNELS if getattr(sc, key).kind == "recorded"}
    return dataclasses.replace(sc, **repl) if repl else sc


def resolve_recipe(recipe: RunRecipe, ctx: RunContext) -> Any:
    """The :class:`~cac_design.sim.resolve.ResolvedRun` of a recipe (its traces in memory, as files would give)."""
    from ..sim.resolve import resolve
    from ..spec.delays import RecordedDelay

    sc = recipe.scenario
    base = Path(ctx.base_dir) if ctx.base_dir else None
    r = resolve(_placeholder(sc), models=models_for(sc, ctx.base_dir), base_dir=base)
    if not recipe.traces:
        return r
    profiles, bounds = list(r.delays), list(r.bounds)
    for k, (key, _) in enumerate(CHANNELS):
        if key in recipe.traces:
            t, v = recipe.traces[key]
            prof = RecordedDelay(times=t, values=v, source=getattr(sc, key).file)
            bounds[k] = prof.check(sc.horizon, key)
            profiles[k] = prof
    scen = dataclasses.replace(r.scenario, delay_master=sc.delay_master, delay_slave=sc.delay_slave)
    return dataclasses.replace(r, scenario=scen, delays=tuple(profiles), bounds=(bounds[0], bounds[1]))


def build_recipe(resolved: Any, ctx: RunContext) -> Any:
    """:func:`cac_design.sim.run.build`, reusing the kernels this process loaded for the same structure."""
    from ..sim.run import build

    sc, (mm, ms), ctl = resolved.scenario, resolved.models, resolved.controller
    key = (
        ctl.structure(mm),
        ctl.structure(ms),
        ctx.compile,
        ctx.cache_dir,
        sc.integrator.method,
        sc.integrator.compile,
    )
    built = build(resolved, compile=ctx.compile, cache_dir=ctx.cache_dir, libraries=_LIBRARIES.get(key))
    _LIBRARIES.setdefault(key, built.libraries)
    return built


def simulate_recipe(recipe: RunRecipe, ctx: RunContext) -> dict[str, Any]:
    """Simulate one recipe and return its table row (``info`` columns first, then the measures)."""
    from ..sim.run import integrate

    row = dict(recipe.info)
    try:
        built = build_recipe(resolve_recipe(recipe, ctx), ctx)
        sol = integrate(built, cache_dir=ctx.cache_dir)
        row.update(run_measures(built, sol, ctx.criteria))
        if ctx.measures == "full":
            from ..sim.measure import measure

            dj = measure(built, sol).summary["Delta_J"]
            for name in ("Delta_f", "Delta_f_reflection"):
                for i, v in enumerate(dj[name] or ()):
                    row[f"{name}_{i + 1}"] = float(v) if row["status"] == "ok" else float("nan")
    except Exception as exc:  # recorded as the run's outcome: a batch never dies of one run
        row.update(
            status="error",
            behaviour="failed",
            message=f"{type(exc).__name__}: {exc} ({traceback.extract_tb(exc.__traceback__)[-1].name})",
        )
    return row


def simulate_chunk(recipes: list[RunRecipe], ctx: RunContext) -> list[dict[str, Any]]:
    """Simulate recipes in order (one task of an executor)."""
    return [simulate_recipe(r, ctx) for r in recipes]


__all__ = ["RunContext", "build_recipe", "models_for", "resolve_recipe", "simulate_chunk", "simulate_recipe"]

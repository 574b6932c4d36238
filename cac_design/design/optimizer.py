"""The optimiser adapter: CMA-ES (``cma``) over the unit cube of the free gains, batched on an executor.

Why CMA-ES: the objective is a simulation of a delayed nonlinear loop (no gradient, some noise from events
and step control), the dimension is small (4–20 gains), and the constraints are handled by ranking
(infeasible candidates score above every feasible one).  CMA-ES is the standard derivative-free method for
this regime, invariant to monotone transformations of the objective (it uses ranks only, so the penalty's
size does not matter), and its ask/tell interface evaluates one population per generation as one batch on
the existing executor (serial or Dask: the same numbers, each candidate is a pure function of its vector).
Seeded, ``cma`` draws the same populations every time, which makes a run resumable from its evaluations:
the recorded populations are asked again and told their recorded scores without simulating.  (Optuna's
TPE is sequential by design and nevergrad brings many optimisers the design does not need.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError


@dataclass(frozen=True, kw_only=True)
class Budget:
    """How long the optimiser runs: ``generations`` populations of ``popsize`` candidates, from step ``sigma0``."""

    popsize: int = 8
    generations: int = 12
    sigma0: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        for name, lo in (("popsize", 2), ("generations", 1), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(f"budget.{name}", v, f"must be an integer >= {lo}")
        if not (isinstance(self.sigma0, (int, float)) and 0 < self.sigma0 <= 1):
            raise InputError("budget.sigma0", self.sigma0, "must lie in (0, 1]")

    @property
    def evaluations(self) -> int:
        return self.popsize * self.generations


def cma_minimise(
    batch: Callable[[list[list[float]]], list[dict[str, Any]]],
    x0: Sequence[float],
    budget: Budget,
    *,
    resume: Sequence[dict[str, Any]] = (),
    progress: Callable[[int], None] | None = None,
    on_generation: Callable[[list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """Minimise ``f`` (each record's ``"f"``) over [0, 1]^d with CMA-ES; returns every record, in order.

    ``batch`` evaluates a population (a list of points) and returns one record per point, each with ``"u"``
    and ``"f"``.  ``resume``: records of an earlier run with the same problem and budget; the populations
    they cover are told without evaluating (checked: the asked points must equal the recorded ones).
    """
    import cma

    d = len(x0)
    x0 = [min(max(float(v), 0.0), 1.0) for v in x0]
    if d == 1:  # cma needs d >= 2: a dummy coordinate that the objective ignores
        x0 = x0 + [0.5]
    opts = {
        "seed": budget.seed + 1,
        "popsize": budget.popsize,
        "bounds": [0.0, 1.0],
        "verbose": -9,
        "maxiter": budget.generations,
        "tolfun": 0.0,
        "tolx": 1e-9,
        "tolflatfitness": budget.generations,
    }
    es = cma.CMAEvolutionStrategy(x0, budget.sigma0, opts)
    records: list[dict[str, Any]] = []
    old = list(resume)
    for gen in range(budget.generations):
        if es.stop() and gen > 0:
            break
        pop = [list(map(float, p)) for p in es.ask()]
        pts = [p[:d] for p in pop]
        got = old[: len(pts)]
        if len(got) == len(pts) and all(np.allclose(g["u"], p, rtol=0, atol=1e-12) for g, p in zip(got, pts)):
            recs, old = got, old[len(pts) :]
        else:
            old = []
            recs = batch(pts)
        for r in recs:
            r["generation"] = gen
        es.tell(pop, [float(r["f"]) if math.isfinite(r["f"]) else 1e300 for r in recs])
        records += recs
        if progress is not None:
            progress(len(recs))
        if on_generation is not None:
            on_generation(recs)
    return records


__all__ = ["Budget", "cma_minimise"]

"""Certified versus observed: over an (h, d) grid, the LMI's verdict beside the behaviour under the worst delays found.

At every point of the grid (the delay bounds h_i, d_i of one or both channels; the others the scenario's),
:func:`stability_map` checks the LMI of the Theorem/Proposition at the scenario's gains (closed form,
exact) and searches the admissible delays of that box for the worst behaviour (:mod:`.search`: the
constant delays T_i ≡ h_i, random restarts, a local search; it stops at the first instability).

A profile admissible for a box is admissible for every larger box, so an instability found at (h, d) is
a witness for every grid point that dominates it (all swept bounds ≥): the map's observed behaviour at a
point is the worst one found at the point or any point it dominates (``witness`` names where).  The LMI is
monotone in the same sense, so the certified region is "below-left" too; a certified point with an
observed instability would contradict the Theorem (or the simulation) and is reported as a
``counterexample``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..executors import DaskExecutor, Progress, SerialExecutor
from ..spec.scenario import Scenario
from .measures import Behaviour, ObservedCriteria, require_quiet_window
from .profiles import DelayBox, default_bounds
from .search import Design, SearchSettings, best_of, built_for, search_sequential, worst_behaviour
from .worker import RunContext
from .writers import write_result

#: map axis → the box fields it sets (``h`` sets both channels' h, like ``lmi --sweep h=...``)
MAP_AXES: dict[str, tuple[str, ...]] = {
    "h": ("h_m", "h_s"),
    "hm": ("h_m",),
    "hs": ("h_s",),
    "d": ("d_m", "d_s"),
    "dm": ("d_m",),
    "ds": ("d_s",),
}
#: the map's default search: fewer restarts and local steps than one worst-case search (a grid has many points)
MAP_SETTINGS = SearchSettings(restarts=8, local=24, local_starts=1, harmonics=1)
#: verdict of a point, from the LMI and the observed behaviour
CATEGORIES = (
    "certified, stable",
    "certified, bounded",
    "counterexample",
    "stable beyond the certificate",
    "bounded, not certified",
    "unstable, not certified",
    "failed",
)


def parse_map_axis(spec: str) -> tuple[str, tuple[float, ...]]:
    """Parse ``NAME=start:stop:num`` or ``NAME=v1,v2,...`` with NAME in h, hm, hs, d, dm, ds.

    Examples
    --------
    >>> parse_map_axis("h=0.25:1.0:4")
    ('h', (0.25, 0.5, 0.75, 1.0))
    """
    from ..analysis.sweep import parse_axis

    name, sep, _ = spec.partition("=")
    if name.strip().lower() not in MAP_AXES:
        raise InputError(
            "axis", spec, f"expected NAME=start:stop:num or NAME=v1,v2,... with NAME in {', '.join(MAP_AXES)}"
        )
    try:
        name, values = parse_axis(spec)
    except InputError as e:
        raise InputError("axis", spec, e.reason) from None
    return name, tuple(float(v) for v in values)


def category(lmi_feasible: bool, behaviour: str) -> str:
    """The map's verdict of a point (see :data:`CATEGORIES`)."""
    b = Behaviour(behaviour)
    if not b.decided:
        return "failed"
    if lmi_feasible:
        return "counterexample" if b.unstable else ("certified, stable" if b.stable else "certified, bounded")
    if b.unstable:
        return "unstable, not certified"
    return "stable beyond the certificate" if b.stable else "bounded, not certified"


@dataclass(frozen=True, kw_only=True, eq=False)
class StabilityMap:
    """A certified-versus-observed map: one record per grid point, in C order of ``shape`` over ``axes``.

    Each point has its box (``h_m``, ``h_s``, ``d_m``, ``d_s``), the LMI's ``lmi_feasible`` and
    ``lmi_margin``, the behaviour found by its own search (``own_behaviour``, ``best_score``,
    ``evaluations``) and the map's ``behaviour`` with its ``witness`` (the point whose search found it),
    and ``category``.

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study.search import SearchSettings
    >>> m = stability_map(cd.scenario("A"), [("h", (0.5,)), ("d", (0.2, 0.9))],
    ...                   settings=SearchSettings(restarts=1, local=0, harmonics=1))
    >>> m.shape, m.counts()["certified, stable"], m.conservatism()[0]["certified_up_to"]
    ((1, 2), 2, 0.5)
    """

    scenario: Scenario
    axes: tuple[tuple[str, tuple[float, ...]], ...]
    shape: tuple[int, ...]
    points: tuple[dict[str, Any], ...]
    settings: SearchSettings
    criteria: ObservedCriteria
    lmi_inputs: Any
    meta: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        vals = [p[name] for p in self.points]
        if all(isinstance(v, (int, float, bool, np.floating, np.integer)) for v in vals):
            return np.asarray(vals, float)
        return np.asarray(vals, dtype=object)

    def counts(self) -> dict[str, int]:
        """Points per category (every category listed)."""
        cats = [p["category"] for p in self.points]
        return {c: cats.count(c) for c in CATEGORIES}

    def conservatism(self) -> list[dict[str, Any]]:
        """Along the first axis, for each value of the others: the largest certified value, the largest values up to
        which every point was observed stable (settled or decaying) and settled, the smallest observed unstable."""
        a0 = self.axes[0][1]
        grid = np.arange(len(self.points)).reshape(self.shape)
        out = []
        for idx in np.ndindex(*self.shape[1:]):
            line = [self.points[int(k)] for k in grid[(slice(None),) + idx]]
            cert = [v for v, p in zip(a0, line) if p["lmi_feasible"]]

            def up_to(ok: Callable[[Behaviour], bool], line: list[dict[str, Any]] = line) -> float | None:
                last = None
                for v, p in zip(a0, line):
                    if not ok(Behaviour(p["behaviour"])):
                        break
                    last = float(v)
                return last

            unstable = [v for v, p in zip(a0, line) if Behaviour(p["behaviour"]).unstable]
            rec: dict[str, Any] = {name: float(vals[i]) for (name, vals), i in zip(self.axes[1:], idx)}
            rec.update(
                certified_up_to=max(cert) if cert else None,
                stable_up_to=up_to(lambda b: b.stable),
                settled_up_to=up_to(lambda b: b is Behaviour.SETTLED),
                first_unstable=min(unstable) if unstable else None,
            )
            out.append(rec)
        return out

    def write(self, out: str | Path, *, force: bool = False, figures: bool = True) -> list[Path]:
        """Write ``map.csv``, ``map.json``, the figure and the report.

        The writing is the reporting layer's (``cac_design.reporting.stabmap_report.write_stability_map``), found
        through the registry of :mod:`.writers` that the reporting layer fills on import (the package face loads
        it); this module knows nothing of reporting.
        """
        return write_result("stability_map", out, self, force=force, figures=figures)


def search_point(design: Design, ctx: RunContext, settings: SearchSettings, stream: int) -> dict[str, Any]:
    """One grid point's search (a task): the summary of its evaluations."""
    t0 = time.perf_counter()
    rows = search_sequential(design, ctx, settings, stream)
    best = rows[best_of(rows)]
    beh = worst_behaviour(rows)
    first_bad = next((r for r in rows if Behaviour(r["behaviour"]).unstable), None)
    keep = (
        "score",
        "behaviour",
        "status",
        "growth",
        "rms_tracking",
        "final_sync_error",
        "final_velocity",
        "h_m_run",
        "d_m_run",
        "h_s_run",
        "d_s_run",
        "z",
        "message",
    )
    return {
        "own_behaviour": beh,
        "evaluations": len(rows),
        "best": {k: best.get(k) for k in keep},
        "witness_profile": None if first_bad is None else {k: first_bad.get(k) for k in keep},
        "failed_evaluations": sum(r["behaviour"] == Behaviour.FAILED.value for r in rows),
        "wall_s": time.perf_counter() - t0,
    }


def stability_map(
    scenario: Scenario,
    axes: list[tuple[str, tuple[float, ...]]] | tuple,
    *,
    settings: SearchSettings | None = None,
    criteria: ObservedCriteria | None = None,
    executor: SerialExecutor | DaskExecutor | None = None,
    progress: Progress = None,
    floor: float = 0.0,
    base_dir: str | None = None,
    compile: bool | None = None,
    cache_dir: str | None = None,
) -> StabilityMap:
    """The certified-versus-observed map of a design over an (h, d) grid.

    Parameters
    ----------
    scenario
        The design (robots, gains, model, force, horizon).
    axes
        One or two ``(name, values)`` pairs from :func:`parse_map_axis` (names h, hm, hs, d, dm, ds); the
        bounds not swept are the scenario's delays' bounds on its horizon.
    settings
        The search at each point (default :data:`MAP_SETTINGS`; its ``seed`` seeds every point's search).
    executor
        Where the points' searches run (one task per point).
    progress
        Called with the number of points just finished.

    Returns
    -------
    StabilityMap

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study import stability_map
    >>> from cac_design.study.search import SearchSettings
    >>> m = stability_map(cd.scenario("A", horizon=15.0), [("h", (0.5, 3.0))],
    ...                   settings=SearchSettings(restarts=2, local=1, local_starts=1, harmonics=1))
    >>> [bool(v) for v in m.column("lmi_feasible")], m.shape
    ([True, False], (2,))
    """
    from ..analysis import lmi_inputs_for
    from ..sim.resolve import resolve

    t0 = time.perf_counter()
    st = settings or MAP_SETTINGS
    cr = criteria or ObservedCriteria()
    axes = _check_axes(axes)
    bdir = Path(base_dir) if base_dir else None
    base = resolve(scenario, base_dir=bdir)
    (hm, dm), (hs, ds) = (default_bounds(b) for b in base.bounds)
    fixed = {"h_m": hm, "h_s": hs, "d_m": dm, "d_s": ds}
    shape = tuple(len(v) for _, v in axes)
    boxes_vals = _grid(axes, shape, fixed, st.restarts + st.local_starts * st.local)
    require_quiet_window(base.scenario, max(max(v["h_m"], v["h_s"]) for v in boxes_vals), base.force)
    designs = []
    for k, v in enumerate(boxes_vals):
        try:
            boxes = (DelayBox(h=v["h_m"], d=v["d_m"], floor=floor), DelayBox(h=v["h_s"], d=v["d_s"], floor=floor))
        except InputError as e:
            raise InputError("axis", v, f"grid point {k}: {e.field}: {e.reason}") from None
        designs.append(
            Design(
                scenario=scenario,
                boxes=boxes,
                harmonics=st.harmonics,
                band=st.band,
                objective=st.objective,
                criteria=cr,
            )
        )
    ctx = RunContext(base_dir=base_dir, compile=compile, cache_dir=cache_dir, criteria=cr)
    built_for(designs[0], ctx)  # build here once, before any worker needs the kernels
    x0 = lmi_inputs_for(scenario, models=base.models, base_dir=bdir)
    from ..analysis import check_lmi

    lmis = []
    for v in boxes_vals:
        res = check_lmi(dataclasses.replace(x0, **v), "closed-form")
        lmis.append((res.status.value == "feasible", float(res.margin)))
    found, desc = _search(executor, [(d, ctx, st, k) for k, d in enumerate(designs)], progress)
    points = _propagate(axes, shape, boxes_vals, lmis, found)
    meta = {
        "timing_s": {"total": time.perf_counter() - t0},
        **desc,
        "evaluations": int(sum(p["evaluations"] for p in points)),
        "fixed": fixed,
        "floor": floor,
    }
    return StabilityMap(
        scenario=scenario,
        axes=axes,
        shape=shape,
        points=tuple(points),
        settings=st,
        criteria=cr,
        lmi_inputs=x0,
        meta=meta,
    )


def _check_axes(axes: Any) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """One or two known axes with values, no field set by two of them."""
    axes = tuple((str(n), tuple(float(v) for v in vals)) for n, vals in axes)
    if not 1 <= len(axes) <= 2:
        raise InputError("axis", [n for n, _ in axes], "a map has one or two axes")
    seen: dict[str, str] = {}
    for name, vals in axes:
        if name not in MAP_AXES:
            raise InputError("axis", name, f"unknown axis (allowed: {', '.join(MAP_AXES)})")
        if not vals:
            raise InputError("axis", name, "has no values")
        for f_ in MAP_AXES[name]:
            if f_ in seen:
                raise InputError("axis", name, f"sets {f_}, already set by '{seen[f_]}'")
            seen[f_] = name
    return axes


def _grid(axes: Any, shape: tuple[int, ...], fixed: dict[str, float], per_point: int) -> list[dict[str, float]]:
    """The (h_m, h_s, d_m, d_s) of every grid point, row-major; refused beyond the run limit before allocation."""
    from ..limits import MAX_RUNS

    if math.prod(shape) * per_point > MAX_RUNS:  # Python integers, before any grid is allocated
        raise InputError(
            "axis",
            list(shape),
            f"{math.prod(shape)} points x {per_point} runs each is beyond the limit of {MAX_RUNS} runs",
        )
    mesh = np.meshgrid(*[np.asarray(v) for _, v in axes], indexing="ij")
    boxes_vals = []
    for k in range(int(np.prod(shape))):
        vals = dict(fixed)
        for (name, _), m in zip(axes, mesh):
            for f_ in MAP_AXES[name]:
                vals[f_] = float(m.ravel()[k])
        boxes_vals.append(vals)
    return boxes_vals


def _search(executor: Any, tasks: list, progress: Progress) -> tuple[list, dict[str, Any]]:
    """The worst-case search at every point on the executor (a Dask one opened here if it is not yet)."""
    ex = executor or SerialExecutor()
    opened = isinstance(ex, DaskExecutor) and ex._client is None
    if opened:
        ex.__enter__()
    try:
        return ex.map(search_point, tasks, progress=progress), ex.describe()
    finally:
        if opened:
            ex.__exit__(None, None, None)


def _propagate(
    axes: tuple[tuple[str, tuple[float, ...]], ...],
    shape: tuple[int, ...],
    boxes_vals: list[dict[str, float]],
    lmis: list[tuple[bool, float]],
    found: list[dict[str, Any]],
) -> list[dict[str, Any]]:
    """Each point's observed behaviour: the worst found at it or at any point it dominates."""
    n = len(boxes_vals)
    idx = np.array(list(np.ndindex(*shape))).reshape(n, len(shape))
    sev = np.array([Behaviour(f["own_behaviour"]).severity for f in found])
    points = []
    for k in range(n):
        dom = np.flatnonzero(np.all(idx <= idx[k], axis=1) & (sev >= Behaviour.GROWING.severity))
        witness = k
        if dom.size:  # only an instability carries over to the larger boxes
            w = int(dom[np.lexsort((dom, -sev[dom]))[0]])  # the most severe, then the lowest index
            if sev[w] > sev[k]:
                witness = w
        beh = found[witness]["own_behaviour"]
        feas, margin = lmis[k]
        rec = {
            "index": k,
            **{f"i_{name}": int(i) for (name, _), i in zip(axes, idx[k])},
            **boxes_vals[k],
            "lmi_feasible": feas,
            "lmi_margin": margin,
            "own_behaviour": found[k]["own_behaviour"],
            "behaviour": beh,
            "witness": witness,
            "category": category(feas, beh),
            "best_score": found[k]["best"]["score"],
            "evaluations": found[k]["evaluations"],
            "failed_evaluations": found[k]["failed_evaluations"],
            "best": found[k]["best"],
            "witness_profile": found[witness]["witness_profile"],
        }
        points.append(rec)
    return points


__all__ = [
    "CATEGORIES",
    "MAP_AXES",
    "MAP_SETTINGS",
    "StabilityMap",
    "category",
    "parse_map_axis",
    "search_point",
    "stability_map",
]

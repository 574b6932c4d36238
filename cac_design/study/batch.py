"""Monte-Carlo batches: :func:`run_batch` draws N variations of a scenario, computes them, tabulates the measures.

::

    spec = BatchSpec(scenario=cd.scenario("A"), runs=256, seed=1,
                     delays=DelayVariation(),                  # random smooth delays in the scenario's (h_i, d_i)
                     parameters=ParameterVariation(spread=0.2))   # ±20 % masses
    res = run_batch(spec, executor=DaskExecutor(workers=2))
    res.column("robust_1"), res.statistics()[0]["measures"]["t_sync"]["median"]

Every run is the scenario :func:`run_scenario` returns, so :func:`export_run` writes files that
``cac-design simulate --config`` replays to the same numbers.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..executors import DaskExecutor, Progress, SerialExecutor, chunks
from ..spec.scenario import Scenario
from .measures import Behaviour
from .plan import Plan, RunRecipe, make_plan
from .spec import BatchSpec
from .worker import RunContext, simulate_chunk

#: the measures summarised by :meth:`BatchResult.statistics` (per joint ones get their joint index appended)
STAT_MEASURES = (
    "Delta_p",
    "robust",
    "rms_tracking",
    "max_sync_error",
    "t_sync",
    "t_conv_m",
    "t_conv_s",
    "theta_err_m",
    "theta_err_s",
    "lmin_Pd_m",
    "lmin_Pd_s",
    "growth",
    "peak_tau_m",
    "peak_tau_s",
    "sat_frac_m",
    "sat_frac_s",
)
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


@dataclass(frozen=True, kw_only=True, eq=False)
class BatchResult:
    """A computed batch: one row per run (in run order), the plan it came from, how it was computed.

    ``columns`` are the table's names in order; :meth:`column` returns one as an array (floats; text
    columns as objects).  Timing lives in ``meta`` only, so the table is the same on every executor.

    Examples
    --------
    >>> import cac_design as cd
    >>> res = run_batch(cd.scenario("A"), runs=3, seed=5)
    >>> res.columns[:5], res.column("behaviour").tolist()
    (('run', 'point', 'sample', 'status', 'behaviour'), ['settled', 'settled', 'settled'])
    >>> st = res.statistics()[0]
    >>> st["fraction_stable"], st["measures"]["t_sync"]["n"]
    (1.0, 3)
    """

    spec: BatchSpec
    plan: Plan
    rows: tuple[dict[str, Any], ...]
    columns: tuple[str, ...]
    meta: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        vals = [row.get(name, math.nan) for row in self.rows]
        if all(isinstance(v, (int, float, bool, np.floating, np.integer)) for v in vals):
            return np.asarray(vals, float)
        return np.asarray(vals, dtype=object)

    def joints(self) -> int:
        return sum(1 for c in self.columns if c.startswith("Delta_p_"))

    def statistics(self) -> list[dict[str, Any]]:
        """Per grid point: its gains, run counts by status and behaviour, the fraction stable, the measures' quantiles.

        Quantiles are over the runs that reached the horizon (status ``ok``); ``fraction_stable`` is the
        fraction of all runs observed stable (settled or decaying), ``fraction_settled`` of those that settled,
        ``fraction_unstable`` of those that grew or diverged.
        """
        pts = np.asarray([r["point"] for r in self.rows])
        out = []
        status = self.column("status")
        beh = self.column("behaviour")
        for g, gains in enumerate(self.plan.points):
            m = pts == g
            n = int(m.sum())
            ok = m & (status == "ok")
            counts = {b.value: int(np.sum(m & (beh == b.value))) for b in Behaviour}
            stats: dict[str, Any] = {}
            for base in STAT_MEASURES:
                names = [
                    c for c in self.columns if c == base or (c.startswith(base + "_") and c[len(base) + 1 :].isdigit())
                ]
                for name in names:
                    x = self.column(name)[ok]
                    x = x[np.isfinite(x)]
                    stats[name] = _describe(x, int(ok.sum()))
            out.append(
                {
                    "point": g,
                    "gains": dict(gains),
                    "runs": n,
                    "ok": int(ok.sum()),
                    "status": {s: int(np.sum(m & (status == s))) for s in sorted(set(status[m]))},
                    "behaviour": counts,
                    "fraction_stable": (counts["settled"] + counts["decaying"]) / n if n else math.nan,
                    "fraction_settled": counts["settled"] / n if n else math.nan,
                    "fraction_unstable": (counts["growing"] + counts["diverged"]) / n if n else math.nan,
                    "lmi_box": self.plan.point_lmi[g],
                    "measures": stats,
                }
            )
        return out

    def scenario_of(self, run: int) -> Scenario:
        """The scenario of run ``run`` (its recorded channels name ``delay_master.csv``/``delay_slave.csv``)."""
        return self.plan.recipes[run].scenario

    def export_run(self, run: int, out: str | Path, *, force: bool = False) -> list[Path]:
        """Write run ``run`` as ``scenario.toml`` (+ its recorded traces) that ``cac-design simulate`` replays."""
        return export_run(self.plan.recipes[run], out, base_dir=self.spec.base_dir, force=force)


def _describe(x: np.ndarray, n_ok: int) -> dict[str, Any]:
    if x.size == 0:
        return {
            "n": 0,
            "of": n_ok,
            "mean": None,
            "min": None,
            "max": None,
            **{f"q{int(round(q * 100)):02d}": None for q in QUANTILES},
            "median": None,
        }
    qs = np.quantile(x, QUANTILES)
    d = {"n": int(x.size), "of": n_ok, "mean": float(np.mean(x)), "min": float(np.min(x)), "max": float(np.max(x))}
    d.update({f"q{int(round(q * 100)):02d}": float(v) for q, v in zip(QUANTILES, qs)})
    d["median"] = d["q50"]
    return d


#: the table's columns in this order first (the rest follow in order of appearance)
LEAD_COLUMNS = ("run", "point", "sample", "status", "behaviour", "lmi_feasible", "lmi_margin")


def _columns(rows: list[dict[str, Any]]) -> tuple[str, ...]:
    seen: dict[str, None] = dict.fromkeys(LEAD_COLUMNS)
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    msg = seen.pop("message", None)
    cols = [c for c in seen if any(c in r for r in rows)]
    if msg is None:
        cols.append("message")
    return tuple(cols)


def run_batch(
    spec: BatchSpec | Any = None,
    *,
    executor: SerialExecutor | DaskExecutor | None = None,
    progress: Progress = None,
    **fields: Any,
) -> BatchResult:
    """Compute a Monte-Carlo batch.

    Parameters
    ----------
    spec
        A :class:`~cac_design.study.spec.BatchSpec`, or a scenario (then ``fields`` are the spec's other
        fields: ``runs=256, parameters=ParameterVariation(), ...``).
    executor
        :class:`~cac_design.executors.SerialExecutor` (default), or a
        :class:`~cac_design.executors.DaskExecutor` (opened here if it is not open yet).
    progress
        Optional callable, called with the number of runs just finished.

    Returns
    -------
    BatchResult
        One row per run; runs that fail or diverge are rows too (``status``, ``behaviour``, ``message``).

    Raises
    ------
    cac_design.errors.InputError
        For bad input, naming the field, before any run.

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study import run_batch, ParameterVariation
    >>> res = run_batch(cd.scenario("A", horizon=8.0), runs=4, seed=3, parameters=ParameterVariation(spread=0.2))
    >>> len(res.rows), sorted(set(res.column("status")))
    (4, ['ok'])
    >>> bool(np.all(res.column("h_m_run") <= 0.6)), bool(np.all(res.column("d_s_run") <= 0.95))
    (True, True)
    """
    if not isinstance(spec, BatchSpec):
        spec = BatchSpec(scenario=spec, **fields) if spec is not None else BatchSpec(**fields)
    elif fields:
        spec = replace(spec, **fields)
    t0 = time.perf_counter()
    plan = make_plan(spec)
    t_plan = time.perf_counter() - t0
    ctx = RunContext(
        base_dir=spec.base_dir,
        compile=spec.compile,
        cache_dir=spec.cache_dir,
        criteria=spec.criteria,
        measures=spec.measures,
    )
    ex = executor or SerialExecutor()
    t1 = time.perf_counter()
    prepare(plan.recipes[0], ctx)  # build (or load) the kernels here once, before any worker needs them
    t_build = time.perf_counter() - t1
    opened = isinstance(ex, DaskExecutor) and ex._client is None
    t2 = time.perf_counter()
    if opened:
        ex.__enter__()
    try:
        t_start = time.perf_counter() - t2
        parts = chunks(len(plan.recipes), ex.workers)
        tasks = [([plan.recipes[i] for i in c], ctx) for c in parts]
        t3 = time.perf_counter()
        results = ex.map(simulate_chunk, tasks, weights=[len(c) for c in parts], progress=progress)
        t_runs = time.perf_counter() - t3
        desc = ex.describe()
    finally:
        if opened:
            ex.__exit__(None, None, None)
    rows = [row for part in results for row in part]
    meta = {
        "timing_s": {
            "plan": t_plan,
            "build": t_build,
            "executor_start": t_start,
            "runs": t_runs,
            "total": time.perf_counter() - t0,
        },
        **desc,
        "chunks": len(parts),
        "note": "timings vary from run to run; the table does not",
    }
    return BatchResult(spec=spec, plan=plan, rows=tuple(rows), columns=_columns(rows), meta=meta)


def prepare(recipe: RunRecipe, ctx: RunContext) -> dict[str, Any]:
    """Build (or load from the cache) what a run of this structure needs: the models and the kernels.

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study.plan import make_plan
    >>> info = prepare(make_plan(BatchSpec(scenario=cd.scenario("A"), runs=1)).recipes[0], RunContext())
    >>> info["shared_kernels"]          # the paper's master and slave share one kinematic structure
    True
    """
    from ..sim.run import build
    from .worker import resolve_recipe

    b = build(resolve_recipe(recipe, ctx), compile=ctx.compile, cache_dir=ctx.cache_dir)
    return dict(b.info)


# ------------------------------------------------------------------------------------------------
# replay


def run_scenario(spec: BatchSpec, run: int) -> Scenario:
    """The complete scenario of run ``run`` of ``spec`` (drawn again: the same for the same spec and seed).

    Examples
    --------
    >>> import cac_design as cd
    >>> spec = BatchSpec(scenario=cd.scenario("A"), runs=4, seed=2)
    >>> sc = run_scenario(spec, 3)
    >>> sc.name, sc.delay_master.kind, sc == run_scenario(spec, 3)
    ('A-run00003', 'sinusoids', True)
    """
    plan = make_plan(spec)
    if not 0 <= run < len(plan.recipes):
        raise InputError("run", run, f"must lie in [0, {len(plan.recipes) - 1}]")
    return plan.recipes[run].scenario


def export_run(recipe: RunRecipe, out: str | Path, *, base_dir: str | None = None, force: bool = False) -> list[Path]:
    """Write ``scenario.toml`` and the run's recorded traces into ``out``; ``simulate --config`` replays the run.

    Robots named by relative files are written as absolute paths (the scenario must find them from ``out``).
    Refuses (:class:`~cac_design.errors.InputError` naming ``out``) to overwrite files unless ``force``.

    Examples
    --------
    >>> import tempfile, cac_design as cd
    >>> from cac_design.study.plan import make_plan
    >>> plan = make_plan(BatchSpec(scenario=cd.scenario("A"), runs=2, seed=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     paths = export_run(plan.recipes[1], d)
    ...     replayed = cd.load_scenario(paths[-1])
    >>> [p.name for p in paths], replayed == plan.recipes[1].scenario
    (['scenario.toml'], True)
    """
    from ..io import write_output_set

    return write_output_set(out, export_names(recipe), force, lambda d: export_files(recipe, d, base_dir=base_dir))


def export_names(recipe: Any) -> list[str]:
    """The files :func:`export_run` writes for ``recipe``."""
    return ["scenario.toml"] + [getattr(recipe.scenario, k).file for k in recipe.traces]


def export_files(recipe: Any, outp: Path, *, base_dir: str | None = None) -> list[Path]:
    """The files of :func:`export_run`, written into ``outp`` without collision checks (an output set's stage)."""
    import dataclasses

    from ..io import atomic_write_text
    from ..spec.scenario import scenario_to_toml

    outp = Path(outp)
    sc = recipe.scenario
    if base_dir is not None:
        repl: dict[str, Any] = {}
        for key in ("master", "slave"):
            ref = getattr(sc, key)
            if isinstance(ref, str) and not Path(ref).is_absolute() and (Path(base_dir) / ref).is_file():
                repl[key] = str((Path(base_dir) / ref).resolve())
        if repl:
            sc = dataclasses.replace(sc, **repl)
    paths = []
    for key, (t, v) in recipe.traces.items():
        text = "t,T\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, v))
        paths.append(atomic_write_text(outp / getattr(sc, key).file, text))
    paths.append(atomic_write_text(outp / "scenario.toml", scenario_to_toml(sc)))
    return paths


__all__ = [
    "BatchResult",
    "QUANTILES",
    "STAT_MEASURES",
    "export_files",
    "export_names",
    "export_run",
    "prepare",
    "run_batch",
    "run_scenario",
]

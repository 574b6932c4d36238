"""How each verdict depends on the settings the paper leaves open: a study over stated ranges.

The study has four axes (:data:`AXES`): the operator force (amplitude × duration, a 2-D map), the proposed
controller's gains (Γ_i × μ_i0, both sides alike), the Remark's filter pole, and the baseline's Γ_i.  At
each point of an axis the runs that the axis changes are simulated again (the other runs keep their
nominal evidence) and every claim of :mod:`.claims` is judged anew.  A claim is *robust* on an axis when
its verdict is the same at every point of it, else it *depends* on that setting, and the points where it
holds are listed.

Every number of a point is a run-time input of the simulator (kernels compiled once per structure), so the
study compiles nothing; it runs on a process pool (``workers``), and each task is a deterministic function
of its inputs, so the results are identical to a serial run.
"""

from __future__ import annotations

import dataclasses
import itertools
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from .claims import CLAIMS, Verdict
from .runs import NOMINAL, RUNS_BY_ID, Settings

#: amplitudes of F_h (N): from a quarter of the nominal to the force at which the baseline reaches the wall
FORCE_AMPLITUDES = (25.0, 50.0, 75.0, 100.0, 150.0, 200.0, 300.0, 400.0)
#: durations of the rectangle (s), from 2 s: release between 4 s and 14 s of the 20 s run
FORCE_DURATIONS = (2.0, 4.0, 6.0, 8.0, 10.0, 12.0)
#: Γ_i = γ I (both sides), three decades around the nominal I
GAMMAS = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
#: μ_i0 (1/s): memories of 10 s to 0.1 s
MU0S = (0.1, 0.3, 1.0, 3.0, 10.0)
#: the Remark's filter pole a (1/s): from a quarter to four times the nominal 20 1/s
FILTER_POLES = (5.0, 10.0, 20.0, 40.0, 80.0)
#: κ_i0 and P_i0 = p0 I (both sides alike): the printed law's bias scales with P_0/κ_0 (λ_min(P_0) >= κ_0 throughout)
KAPPA0S = (0.01, 0.1, 0.5)
P0S = (0.5, 1.0, 10.0)
#: δ_i of eq. (updatelaw_m), two decades around the nominal 1
DELTAS = (0.1, 0.3, 1.0, 3.0, 10.0)
#: the horizon (s): half and twice the nominal 20 s
HORIZONS = (10.0, 20.0, 40.0)
#: the runs of the law as printed and the exact variant that stands in for each (the "variant" column)
EXACT_FOR = {"A-cac": "A-cac-exact", "B-cac": "B-cac-exact", "A-cac-filtered": "A-cac-exact-filtered"}


@dataclass(frozen=True, kw_only=True)
class Axis:
    """One direction of the study: the settings it varies, their grid, and the runs it changes."""

    key: str
    label: str
    params: tuple[str, ...]
    units: tuple[str, ...]
    grid: tuple[tuple[float, ...], ...]
    runs: tuple[str, ...]

    def settings(self, values: tuple[float, ...]) -> Settings:
        return dataclasses.replace(NOMINAL, **dict(zip(self.params, values)))

    def nominal(self) -> tuple[float, ...]:
        return tuple(getattr(NOMINAL, p) for p in self.params)

    def as_dict(self) -> dict:
        return {
            "key": self.key,
            "label": self.label,
            "params": list(self.params),
            "units": list(self.units),
            "grid": [list(v) for v in self.grid],
            "runs": list(self.runs),
            "nominal": list(self.nominal()),
        }


AXES: tuple[Axis, ...] = (
    Axis(
        key="force",
        label="operator force: amplitude × duration",
        params=("amplitude", "duration"),
        units=("N", "s"),
        grid=tuple(itertools.product(FORCE_AMPLITUDES, FORCE_DURATIONS)),
        runs=(
            "A-cac",
            "A-cac-filtered",
            "A-cac-exact-filtered",
            "A-baseline",
            "B-cac",
            "B-baseline",
            "B-baseline-10Fh",
        ),
    ),
    Axis(
        key="gains",
        label="proposed controller: Gamma_i × mu_i0",
        params=("gamma", "mu0"),
        units=("", "1/s"),
        grid=tuple(itertools.product(GAMMAS, MU0S)),
        runs=("A-cac", "A-cac-exact", "A-cac-filtered", "A-cac-exact-filtered", "B-cac"),
    ),
    Axis(
        key="filter_pole",
        label="filter pole a of the Remark",
        params=("filter_pole",),
        units=("1/s",),
        grid=tuple((a,) for a in FILTER_POLES),
        runs=("A-cac-filtered", "A-cac-exact-filtered"),
    ),
    Axis(
        key="baseline_gamma",
        label="baseline: Gamma_i",
        params=("gamma_baseline",),
        units=("",),
        grid=tuple((g,) for g in GAMMAS),
        runs=("A-baseline", "B-baseline", "B-baseline-10Fh"),
    ),
    Axis(
        key="kappa0_p0",
        label="proposed controller: kappa_i0 × P_i0",
        params=("kappa0", "p0"),
        units=("", ""),
        grid=tuple(itertools.product(KAPPA0S, P0S)),
        runs=("A-cac", "A-cac-exact"),
    ),
    Axis(
        key="delta",
        label="proposed controller: delta_i",
        params=("delta",),
        units=("",),
        grid=tuple((d,) for d in DELTAS),
        runs=("A-cac", "A-cac-exact"),
    ),
    Axis(
        key="horizon",
        label="horizon",
        params=("horizon",),
        units=("s",),
        grid=tuple((h,) for h in HORIZONS),
        runs=("A-cac", "A-cac-exact", "A-baseline", "B-cac", "B-baseline-10Fh"),
    ),
)
AXES_BY_KEY = {a.key: a for a in AXES}


def claim_axes(claim) -> tuple[str, ...]:
    """The axes whose runs a claim reads (the open settings its verdict can depend on)."""
    return tuple(a.key for a in AXES if set(a.runs) & set(claim.runs))


# ----------------------------------------------------------------------------------------------- tasks

_MODELS = None


def _models():
    global _MODELS
    if _MODELS is None:
        from ..codegen import build_model

        _MODELS = (build_model("paper-master"), build_model("paper-slave"))
    return _MODELS


def simulate_evidence(run_id: str, settings: Settings, *, keep: bool = False, rtol: float | None = None, **kw):
    """Resolve, build (kernels from the cache), integrate and read the evidence of one run at ``settings``.

    Returns the evidence dict (:func:`~.evidence.run_evidence`, with its keywords ``kw``), or
    ``(evidence, built, solution)`` with ``keep`` (for the reproduction's own runs, which also write their
    trajectories).  ``rtol`` overrides the reproduction's tolerance (the tolerance check).
    """
    from ..sim.run import build, integrate, resolve
    from .evidence import run_evidence
    from .runs import scenario_for

    run = RUNS_BY_ID[run_id]
    sc = scenario_for(run, settings) if rtol is None else scenario_for(run, settings, rtol=rtol)
    built = build(resolve(sc, models=_models()))
    sol = integrate(built)
    ev = run_evidence(built, sol, **kw)
    return (ev, built, sol) if keep else ev


def _task(args: tuple[str, dict, bool]) -> dict:
    run_id, values, exc = args
    return simulate_evidence(run_id, Settings(**values), excitation_final=exc, refine=False)


def _map(tasks: list[tuple[str, Settings, bool]], workers: int) -> list[dict]:
    """Evidence of every task, in task order (serial or on a process pool: same results)."""
    items = [(rid, dataclasses.asdict(s), exc) for rid, s, exc in tasks]
    if workers <= 1 or len(items) < 2:
        return [_task(x) for x in items]
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        return list(pool.map(_task, items, chunksize=max(1, len(items) // (8 * workers))))


# ---------------------------------------------------------------------------------------------- the study

#: evidence kept per run and point in results.json (the rest is recomputable)
_COMPACT = (
    "status",
    "t_sync",
    "t_conv",
    "theta_err_final",
    "theta_err_mean",
    "max_y_slave",
    "first_contact",
    "release",
    "sync_error_final",
    "grid",
    "travel_after_contact",
)


def _compact(ev: dict) -> dict:
    out = {k: ev.get(k) for k in _COMPACT}
    out["robust"] = {k: (None if v is None else v["value"]) for k, v in ev.get("robust", {}).items()}
    if "excitation" in ev:
        for key in ("lambda_min_Pd_final", "bias_final", "decay_final"):
            out[key] = {t: e[key] for t, e in ev["excitation"].items()}
    return out


def run_study(nominal: dict[str, dict], *, axes: tuple[Axis, ...] = AXES, workers: int = 1, progress=None) -> dict:
    """The sensitivity study around the nominal evidence ``nominal`` (run id → evidence at :data:`NOMINAL`).

    Returns ``{"axes": [...], "points": {axis: [{"values", "verdicts", "evidence"}]}, "claims": {...}}``; the
    nominal point of each axis reuses ``nominal`` (the reproduction's own runs) instead of simulating it again.
    """
    say = progress or (lambda _m: None)
    tasks, where = [], []
    for ax in axes:
        for values in ax.grid:
            if values == ax.nominal():
                continue
            s = ax.settings(values)
            for rid in ax.runs:
                where.append((ax.key, values, rid))
                tasks.append((rid, s, ax.key == "gains"))
    say(f"sensitivity study: {len(tasks)} simulations on {workers} process(es)")
    results = _map(tasks, workers)
    found = {(k, v, r): ev for (k, v, r), ev in zip(where, results)}
    points: dict[str, list] = {}
    for ax in axes:
        rows = []
        for values in ax.grid:
            ev = dict(nominal)
            if values != ax.nominal():
                ev.update({rid: found[(ax.key, values, rid)] for rid in ax.runs})
            verdicts = {c.id: c.judge(ev)[0].value for c in CLAIMS if c.id and set(c.runs) & set(ax.runs)}
            rows.append(
                {"values": list(values), "verdicts": verdicts, "evidence": {rid: _compact(ev[rid]) for rid in ax.runs}}
            )
        points[ax.key] = rows
    return {
        "axes": [a.as_dict() for a in axes],
        "points": points,
        "claims": classify(points, axes),
        "variant": variant_verdicts(nominal),
    }


def variant_verdicts(nominal: dict[str, dict]) -> dict[str, str]:
    """Every claim judged with the exact variant's runs standing in for the law as printed (:data:`EXACT_FOR`,
    nominal settings): which verdicts the z(0) = 0 erratum decides."""
    ev = dict(nominal)
    ev.update({printed: nominal[exact] for printed, exact in EXACT_FOR.items() if exact in nominal})
    return {c.id: c.judge(ev)[0].value for c in CLAIMS}


def _fmt_values(ax: Axis, values) -> str:
    return ", ".join(
        f"{p.replace('_', ' ')} {v:g}{(' ' + u) if u else ''}" for p, v, u in zip(ax.params, values, ax.units)
    )


def classify(points: dict, axes: tuple[Axis, ...] = AXES) -> dict:
    """Per claim and axis: robust (one verdict on the whole axis) or depends (with where it holds)."""
    out = {}
    for c in CLAIMS:
        per_axis: dict[str, dict[str, Any]] = {}
        for ax in axes:
            if ax.key not in points or not (set(c.runs) & set(ax.runs)):
                continue
            rows = points[ax.key]
            verdicts = [r["verdicts"][c.id] for r in rows]
            distinct = sorted(set(verdicts))
            holds = [r["values"] for r in rows if r["verdicts"][c.id] == Verdict.REPRODUCED.value]
            per_axis[ax.key] = {
                "robust": len(distinct) == 1,
                "verdict": distinct[0] if len(distinct) == 1 else None,
                "counts": {v: verdicts.count(v) for v in distinct},
                "holds_at": holds,
                "summary": (
                    f"{distinct[0]} at all {len(rows)} points"
                    if len(distinct) == 1
                    else f"reproduced at {len(holds)} of {len(rows)} points"
                    + (f" ({'; '.join(_fmt_values(ax, v) for v in holds)})" if 0 < len(holds) <= 4 else "")
                ),
            }
        robust = all(v["robust"] for v in per_axis.values())
        depends = [k for k, v in per_axis.items() if not v["robust"]]
        out[c.id] = {
            "robust": robust,
            "depends_on": depends,
            "axes": per_axis,
            "summary": f"robust: {per_axis[next(iter(per_axis))]['verdict']} over every studied setting"
            if robust and per_axis
            else "depends on "
            + "; ".join(
                f"{AXES_BY_KEY[k].label} (reproduced at {len(per_axis[k]['holds_at'])} of "
                f"{sum(per_axis[k]['counts'].values())} points)"
                for k in depends
            ),
        }
    return out

"""Sweeps of the LMI margin over grids of h_i, d_i, k_i, λ_i, ρ_i^M: closed form (vectorised) and/or SDP (on Dask)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..limits import MAX_AXIS_POINTS, MAX_MAGNITUDE, MAX_SDP_SWEEP_POINTS, MAX_SWEEP_POINTS, MIN_POSITIVE
from .closed_form import CF_TOL, delay_margin_closed_form, margin_closed_form
from .lmi_inputs import Form, LmiInputs, nu_term

#: sweep axis name → the input columns it sets (``h`` sets both channels, like ``--h``).
AXES: dict[str, tuple[str, ...]] = {
    "h": ("h_m", "h_s"),
    "hm": ("h_m",),
    "hs": ("h_s",),
    "d": ("d_m", "d_s"),
    "dm": ("d_m",),
    "ds": ("d_s",),
    "k": ("k_m", "k_s"),
    "km": ("k_m",),
    "ks": ("k_s",),
    "lam": ("lam_m", "lam_s"),
    "lam_m": ("lam_m",),
    "lam_s": ("lam_s",),
    "rho_m": ("rho_m",),
    "rho_s": ("rho_s",),
}
_ALIASES = {"lam-m": "lam_m", "lamm": "lam_m", "lam-s": "lam_s", "lams": "lam_s", "rho-m": "rho_m", "rho-s": "rho_s"}
#: the columns that define a point, in CSV order
POINT_COLUMNS = ("h_m", "h_s", "d_m", "d_s", "lam_m", "lam_s", "k_m", "k_s", "rho_m", "rho_s")
MAX_POINTS = MAX_SWEEP_POINTS  # the former name


def _parse_float(spec: str, tok: str, field: str = "sweep") -> float:
    try:
        v = float(tok)
    except ValueError:
        raise InputError(field, spec, f"{tok!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(field, spec, f"{tok!r} is not finite")
    return v


def parse_values(grid: str, spec: str, field: str = "sweep") -> np.ndarray:
    """The values of an axis: ``start:stop:num`` (inclusive linspace) or ``v1,v2,...``; never eval.

    ``spec`` (the whole ``NAME=...`` text) and ``field`` go into the :class:`InputError`; the count is checked
    against :data:`~cac_design.limits.MAX_AXIS_POINTS` before anything of that size is allocated.  Shared by
    LMI sweep axes (:func:`parse_axis`) and gain grids (:func:`cac_design.study.spec.parse_grid`).

    Examples
    --------
    >>> parse_values("0.25:1.0:4", "hm=0.25:1.0:4").tolist(), parse_values(" 1, 2 ", "k=1,2").tolist()
    ([0.25, 0.5, 0.75, 1.0], [1.0, 2.0])
    """
    grid = grid.strip()
    if ":" in grid:
        parts = grid.split(":")
        if len(parts) != 3:
            raise InputError(field, spec, "a range is start:stop:num")
        start, stop = _parse_float(spec, parts[0], field), _parse_float(spec, parts[1], field)
        num_text = parts[2].strip()
        if not num_text.isdigit() or len(num_text) > 12:
            if len(num_text) > 12 and num_text.isdigit():
                raise InputError(field, spec, f"num is beyond the limit of {MAX_AXIS_POINTS} values per axis")
            raise InputError(field, spec, f"num {parts[2]!r} is not an integer")
        num = int(num_text)
        if num < 1:
            raise InputError(field, spec, "num must be >= 1")
        if num > MAX_AXIS_POINTS:  # before anything of that size is allocated
            raise InputError(field, spec, f"num {num} is beyond the limit of {MAX_AXIS_POINTS} values per axis")
        return np.linspace(start, stop, num)
    toks = [t for t in grid.split(",") if t.strip()]
    if not toks:
        raise InputError(field, spec, "no values")
    if len(toks) > MAX_AXIS_POINTS:
        raise InputError(field, spec, f"{len(toks)} values are beyond the limit of {MAX_AXIS_POINTS} per axis")
    return np.array([_parse_float(spec, t.strip(), field) for t in toks])


def parse_axis(spec: str) -> tuple[str, np.ndarray]:
    """Parse ``NAME=start:stop:num`` (inclusive linspace) or ``NAME=v1,v2,...`` (no eval of any kind).

    Raises
    ------
    InputError
        Naming ``sweep`` (the CLI's ``--sweep``) and the offending spec.

    Examples
    --------
    >>> name, values = parse_axis("hm=0.25:1.0:4")
    >>> name, values.tolist()
    ('hm', [0.25, 0.5, 0.75, 1.0])
    >>> parse_axis("lam-m=0.5,1")[0]
    'lam_m'
    """
    name, sep, grid = spec.partition("=")
    name = _ALIASES.get(name.strip().lower(), name.strip().lower())
    if not sep or name not in AXES:
        raise InputError(
            "sweep", spec, f"expected NAME=start:stop:num or NAME=v1,v2,... with NAME in {', '.join(AXES)}"
        )
    values = parse_values(grid, spec)
    return name, values


def _check_axis(name: str, values: np.ndarray) -> None:
    field_ = f"sweep axis {name}"
    bad = None
    if name in ("d", "dm", "ds"):
        bad = values[(values < 0) | (values >= 1)]
        reason = "must lie in [0, 1) (Assumption 1)"
    else:
        bad = values[values <= 0]
        reason = "must be > 0"
        if not bad.size:
            bad = values[(values < MIN_POSITIVE) | (values > MAX_MAGNITUDE)]
            reason = f"must lie in [{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}] (limit)"
    if bad.size:
        raise InputError(field_, float(bad[0]), reason)


@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """A sweep: ``columns`` holds one array per quantity, points in C order of ``shape`` over ``axes``."""

    axes: tuple[tuple[str, np.ndarray], ...]
    shape: tuple[int, ...]
    method: str
    form: str
    columns: dict[str, np.ndarray]
    base: dict
    meta: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape))

    def margin(self) -> np.ndarray:
        """The margin used for maps: closed form when computed, else the SDP's."""
        key = "margin_closed_form" if "margin_closed_form" in self.columns else "margin_sdp"
        return self.columns[key]

    def counts(self) -> dict[str, int]:
        vals, cnt = np.unique(self.columns["status"], return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, cnt)}


def _grid(
    base: LmiInputs, axes: Sequence[tuple[str, np.ndarray]], limit: int = MAX_SWEEP_POINTS, what: str = ""
) -> tuple[dict[str, np.ndarray], tuple[int, ...]]:
    seen: dict[str, str] = {}
    for name, values in axes:
        if name not in AXES:
            raise InputError(f"sweep axis {name}", name, f"unknown axis (allowed: {', '.join(AXES)})")
        _check_axis(name, values)
        for col in AXES[name]:
            if col in seen:
                raise InputError(f"sweep axis {name}", name, f"sets {col}, already swept by '{seen[col]}'")
            seen[col] = name
    shape = tuple(len(v) for _, v in axes)
    n = math.prod(shape)  # Python integers: no overflow, checked before the grid is allocated
    if n > limit:
        raise InputError("sweep", n, f"too many points (limit {limit}{what})")
    mesh = np.meshgrid(*[v for _, v in axes], indexing="ij") if axes else []
    scalars = {
        "h_m": base.h_m,
        "h_s": base.h_s,
        "d_m": base.d_m,
        "d_s": base.d_s,
        "lam_m": base.lam_m,
        "lam_s": base.lam_s,
        "k_m": base.k_m,
        "k_s": base.k_s,
        "rho_m": base.rho_m,
        "rho_s": base.rho_s,
    }
    cols = {c: np.full(n, v, dtype=float) for c, v in scalars.items()}
    for (name, _), m in zip(axes, mesh):
        for col in AXES[name]:
            cols[col] = m.ravel().astype(float)
    return cols, shape


#: SDP points per task: the sweep is cut into the same chunks whatever computes it (see :func:`_sdp_rows`)
CHUNK_MAX = 250
#: smallest SDP sweep worth a Dask LocalCluster (~3 s to start; a warm SDP solve takes ~2 ms): smaller sweeps
#: run in this process, with the same chunks and so the same numbers
PARALLEL_MIN_POINTS = 2000


def _chunk_size(n: int) -> int:
    """Points per task: a function of the sweep's size only (never of the number of workers)."""
    return max(1, min(CHUNK_MAX, -(-n // 64)))


def _sdp_rows(rows: np.ndarray, dof: int, form: str) -> tuple[int, list[tuple[Any, ...]]]:
    """Solve one chunk of points.

    Clarabel reuses the solver it set up for the first solve of a process (cvxpy's warm start keeps its
    equilibration), so a point's SDP margin depends on that first point at the 1e-8 level.  Each chunk starts
    from a fresh solver, so the chunk's numbers depend on the chunk alone: a sweep gives the same numbers in
    this process and on any number of Dask workers.
    """
    from .lmi import check_lmi  # worker side
    from .sdp import get_sdp

    cache = getattr(get_sdp(dof).problem, "_solver_cache", None)  # compiled once per process, then re-solved
    if isinstance(cache, dict):
        cache.clear()
    out = []
    for r in rows:
        kw = dict(zip(POINT_COLUMNS, (float(v) for v in r)))
        kw["K_m"], kw["K_s"] = kw.pop("k_m"), kw.pop("k_s")  # K_i = k_i I
        res = check_lmi(LmiInputs(**kw, form=Form(form), dof=dof), "sdp")
        c = res.certificate
        out.append(
            (
                res.status.value,
                np.nan if res.margin is None else res.margin,
                np.nan if c is None else c.max_eig,
                bool(c is not None and c.verified),
                np.nan if c is None or c.dual_bound is None else c.dual_bound,
            )
        )
    return len(rows), out


def _run_sdp(
    cols: dict[str, np.ndarray],
    dof: int,
    form: str,
    jobs: int,
    progress: Callable[[int], None] | None,
    scheduler: str | None = None,
) -> dict[str, np.ndarray]:
    n = len(cols["h_m"])
    table = np.column_stack([cols[c] for c in POINT_COLUMNS])
    chunk = _chunk_size(n)
    tasks = [(table[i : i + chunk], dof, form) for i in range(0, n, chunk)]
    results: list = []
    parallel = scheduler is not None or (jobs > 1 and n >= PARALLEL_MIN_POINTS)
    if not parallel:
        for task in tasks:
            k, out = _sdp_rows(*task)
            results.extend(out)
            if progress:
                progress(k)
    else:
        from ..executors import DaskExecutor

        with DaskExecutor(workers=jobs, scheduler=scheduler) as ex:
            for _, out in ex.map(_sdp_rows, tasks, weights=[len(t[0]) for t in tasks], progress=progress):
                results.extend(out)
    status, margin, max_eig, verified, dual = zip(*results) if results else ((),) * 5
    return {
        "status_sdp": np.array(status, dtype=object),
        "margin_sdp": np.array(margin, dtype=float),
        "max_eig": np.array(max_eig, dtype=float),
        "verified": np.array(verified, dtype=bool),
        "dual_bound": np.array(dual, dtype=float),
    }


def run_sweep(
    base: LmiInputs,
    axes: Sequence[tuple[str, np.ndarray]],
    method: str = "both",
    jobs: int = 2,
    progress: Callable[[int], None] | None = None,
    scheduler: str | None = None,
) -> SweepResult:
    """Evaluate the margin of Π (or Ξ, by ``base.form``) over the Cartesian product of ``axes``.

    Parameters
    ----------
    base
        The point whose values are used for every quantity not swept.
    axes
        ``(name, values)`` pairs from :func:`parse_axis`; names in :data:`AXES`.  K_i = k_i I.
    method
        ``"closed-form"`` (exact, vectorised), ``"sdp"`` (one Clarabel solve per point, numpy-certified) or
        ``"both"`` (closed form everywhere, SDP certification everywhere; the point's status is the SDP's,
        or ``check_failed`` when the two margins differ by more than the SDP tolerance).  The closed-form
        paths also give ``h_max_equal``, the largest h_m = h_s at the point's gains and d_i.
    jobs
        Worker processes of a Dask LocalCluster for the SDP path of sweeps of at least
        :data:`PARALLEL_MIN_POINTS` points (smaller ones are faster in this process); the problem is compiled
        once per process.  The numbers do not depend on ``jobs``.
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``) for the SDP path, instead of a LocalCluster.
    progress
        Called with the number of points just finished (the CLI passes a tqdm ``update``).

    Returns
    -------
    SweepResult

    Raises
    ------
    cac_design.errors.InputError
        Naming ``sweep axis NAME`` for a value outside its range or an axis swept twice, ``method`` for an
        unknown method.

    Examples
    --------
    >>> from cac_design.analysis import LmiInputs
    >>> base = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5,
    ...                  rho_m=0.8941923316101117, rho_s=1.6694596963407133)
    >>> sw = run_sweep(base, [parse_axis("h=0.5,0.9,1.1")], method="closed-form")
    >>> sw.columns["status"].tolist()
    ['feasible', 'feasible', 'infeasible']
    >>> sw.counts()
    {'feasible': 2, 'infeasible': 1}
    """
    from .lmi import LmiStatus

    if method not in ("closed-form", "sdp", "both"):
        raise InputError("method", method, "must be 'sdp', 'closed-form' or 'both'")
    if method == "closed-form":
        cols, shape = _grid(base, axes)
    else:
        cols, shape = _grid(
            base, axes, MAX_SDP_SWEEP_POINTS, f" with the SDP; the closed form takes up to {MAX_SWEEP_POINTS}"
        )
    c = base.form.nu_factor
    cols["nu_m"] = nu_term(cols["lam_s"], cols["rho_s"], cols["d_m"], cols["k_s"], c)
    cols["nu_s"] = nu_term(cols["lam_m"], cols["rho_m"], cols["d_s"], cols["k_m"], c)
    cols["alpha_m"] = 1.0 / cols["lam_m"] - cols["nu_m"]
    cols["alpha_s"] = 1.0 / cols["lam_s"] - cols["nu_s"]
    meta: dict = {"eps_R": None}
    if method in ("closed-form", "both"):
        t, r_m, r_s, face = margin_closed_form(cols["h_m"], cols["h_s"], cols["alpha_m"], cols["alpha_s"])
        cols.update(
            margin_closed_form=t,
            r_m=r_m,
            r_s=r_s,
            on_eps_face=face,
            h_max_equal=delay_margin_closed_form(cols["alpha_m"], cols["alpha_s"], 1.0),
        )
        st = np.where(
            t < -CF_TOL,
            LmiStatus.FEASIBLE.value,
            np.where(t > CF_TOL, LmiStatus.INFEASIBLE.value, LmiStatus.BOUNDARY.value),
        )
        st = np.where(_condition_infeasible(cols), LmiStatus.INFEASIBLE.value, st)  # robust at any scale
        cols["status_closed_form"] = st.astype(object)
        if method == "closed-form" and progress:
            progress(len(t))
    if method in ("sdp", "both"):
        from .sdp import SDP_TOL, SOLVER_NAME, SOLVER_TOL

        cols.update(_run_sdp(cols, base.dof, base.form.value, jobs, progress, scheduler))
        meta.update(solver=SOLVER_NAME, solver_tol=SOLVER_TOL, sdp_tol=SDP_TOL, jobs=jobs)
        if scheduler is not None:
            meta["scheduler"] = scheduler
        status = cols["status_sdp"].copy()
        if method == "both":  # as check_lmi(..., "both"): an infeasible point is a verdict at any scale
            tol = SDP_TOL * (1.0 + np.abs(cols["margin_closed_form"]))
            bad = ~(np.abs(cols["margin_sdp"] - cols["margin_closed_form"]) <= tol)
            cf_inf = cols["status_closed_form"] == LmiStatus.INFEASIBLE.value
            trouble = np.isin(
                status, [LmiStatus.SOLVER_FAILED.value, LmiStatus.INACCURATE.value, LmiStatus.CHECK_FAILED.value]
            )
            both_inf = cf_inf & (status == LmiStatus.INFEASIBLE.value)
            status[bad & ~both_inf] = LmiStatus.CHECK_FAILED.value
            status[cf_inf & trouble] = LmiStatus.INFEASIBLE.value
        cols["status"] = status
    else:
        cols["status"] = cols["status_closed_form"]
    from .closed_form import EPS_R

    meta.update(eps_R=EPS_R, cf_tol=CF_TOL)
    cols["feasible"] = cols["status"] == LmiStatus.FEASIBLE.value
    return SweepResult(
        axes=tuple((n, np.asarray(v)) for n, v in axes),
        shape=shape,
        method=method,
        form=base.form.value,
        columns=cols,
        base=base.as_dict(),
        meta=meta,
    )


def _condition_infeasible(cols: dict[str, np.ndarray]) -> np.ndarray:
    """Vectorised :func:`cac_design.analysis.lmi.condition_infeasible`: infeasible by α_i ≤ 0 or by the exact
    condition h_m + h_s ≥ √α_m √α_s with a clear relative gap."""
    from .lmi import CONDITION_RTOL

    a_m, a_s = cols["alpha_m"], cols["alpha_s"]
    with np.errstate(invalid="ignore"):
        G = np.sqrt(np.maximum(a_m, 0.0)) * np.sqrt(np.maximum(a_s, 0.0))
    return (a_m <= 0) | (a_s <= 0) | (cols["h_m"] + cols["h_s"] >= G * (1.0 + CONDITION_RTOL))


def iter_points(result: SweepResult) -> Iterator[dict[str, Any]]:
    """Yield dicts, one per point (for CSV/JSON writers)."""
    keys = list(result.columns)
    for i in range(result.n_points):
        yield {k: result.columns[k][i] for k in keys}


__all__ = ["AXES", "PARALLEL_MIN_POINTS", "POINT_COLUMNS", "SweepResult", "iter_points", "parse_axis", "run_sweep"]

"""Bounds of a built model as a stage of their own: ρ^m, ρ^M (property P1) and c (P3), on demand, per quantity.

:func:`~cac_design.codegen.build_model` derives and compiles a model and certifies nothing expensive.  A consumer
asks for the bounds it uses — the LMI only ρ^M (through ν_i), the simulator and the studies none — with
:func:`certify_bounds` or the model's own :meth:`~cac_design.codegen.ModelFunctions.bound`.  Each quantity is
computed once and kept:

1. in the process (memo of the model object);
2. in the on-disk cache beside the model, under its own key (:func:`bound_key`: the model's key, the quantity,
   the mode, the effort and the time cap, the source of the bounds code); an entry holds the :class:`Bound`
   with the seconds it took and the package version;
3. for the built-in arms, in the certificates shipped with the package (``data/bounds/ROBOT.json``, written by
   ``python tests/regen_bounds.py``), used when the robot's canonical spec is the one they were computed for.

Modes: ``"guaranteed"`` (the branch and bound of :mod:`~cac_design.symbolic.certify` and
:mod:`~cac_design.symbolic.spatial_bounds`; a bound that does not close is reported as sampled and not guaranteed),
``"sampled"`` (the extremes over random states of the joint ranges, from the model's CasADi Functions: a value
attained, not a bound, in well under a second), ``"none"`` (nothing computed; the value is nan).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..symbolic.bound import Bound
from . import cache as cc

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

    from ..symbolic.model import DerivedModel
    from ..symbolic.spatial_model import SpatialModel
    from .functions import ModelFunctions

    Derived = DerivedModel | SpatialModel

QUANTITIES = ("rho_min", "rho_max", "c")
MODES = ("guaranteed", "sampled", "none")
RECHECKS = ("spot", "full")
#: leaves of a shipped partition whose box test a spot re-check runs again (:func:`verify_shipped`)
SPOT_LEAVES = 16
_FORMAT = 1  # bump when a bound entry's layout or meaning changes

#: package sources a bound depends on beyond its model (the search, its enclosures and its settings: the package
#: ``symbolic/spatial_bounds`` holds ``settings.py``, so a changed default changes every key)
BOUND_SOURCES = (
    "symbolic/certify.py",
    "symbolic/spatial_certify.py",
    "symbolic/spatial_bounds",
    "symbolic/arc_hull.py",
    "symbolic/trig_poly.py",
    "symbolic/tensor_norm.py",
    "symbolic/intervals.py",
    "codegen/bounds.py",
)
#: random states of the sampled mode (and its seed): the extremes of λ(M) and of ‖C(q, x)‖ over them
SAMPLED_STATES = 4_000
SAMPLED_SEED = 3

__all__ = [
    "MODES",
    "QUANTITIES",
    "RECHECKS",
    "bound_key",
    "certify_bounds",
    "search_bound",
    "shipped_bounds",
    "shipped_dir",
    "spec_digest",
    "verify_shipped",
]


def spec_digest(canonical: dict) -> str:
    """SHA-256 of a canonical spec (the identity a shipped certificate is bound to)."""
    return hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()


def bound_key(model_key: str, quantity: str, mode: str, budget: int | None, time_limit: float | None) -> str:
    """Cache key of one bound of the model whose (``sx``) cache key is ``model_key``."""
    return cc.entry_key("bound", model_key, quantity, mode, budget, time_limit, _FORMAT, cc.source_hash(*BOUND_SOURCES))


def _check(
    which: Iterable[str] | str | None,
    mode: str,
    budget: int | None,
    time_limit: float | None,
    workers: int | None = None,
) -> tuple[str, ...]:
    if which is None:
        which = QUANTITIES
    elif isinstance(which, str):
        which = (which,)
    which = tuple(which)
    for q in which:
        if q not in QUANTITIES:
            raise InputError("which", q, f"must be one of {', '.join(QUANTITIES)}")
    if mode not in MODES:
        raise InputError("bounds", mode, f"must be one of {', '.join(MODES)}")
    if budget is not None and (not isinstance(budget, int) or isinstance(budget, bool) or budget < 1):
        raise InputError("budget", budget, "must be a positive whole number of boxes")
    if time_limit is not None and not (
        isinstance(time_limit, int | float) and math.isfinite(time_limit) and time_limit > 0
    ):
        raise InputError("time_limit", time_limit, "must be a positive number of seconds")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 256):
        raise InputError("workers", workers, "must be a whole number of processes from 1 to 256")
    return which


def certify_bounds(
    mf: ModelFunctions,
    which: Iterable[str] | str | None = None,
    *,
    mode: str = "guaranteed",
    budget: int | None = None,
    time_limit: float | None = None,
    workers: int | None = None,
    derived: Derived | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    search: bool = True,
    recheck: str = "spot",
) -> dict[str, Bound]:
    """The bounds ``which`` (default all of :data:`QUANTITIES`) of the built model ``mf``.

    Parameters
    ----------
    mf
        A :class:`~cac_design.codegen.ModelFunctions` from :func:`~cac_design.codegen.build_model`.
    which
        ``"rho_min"`` (λ_min(M(q)) ≥ ρ^m), ``"rho_max"`` (λ_max(M(q)) ≤ ρ^M), ``"c"`` (‖C(q, x)y‖ ≤ c‖x‖‖y‖), or
        several of them.
    mode
        ``"guaranteed"``, ``"sampled"`` or ``"none"`` (module docstring).
    budget, time_limit
        Effort of a guaranteed bound of a spatial arm: boxes (default: the search's own, ``eigen_budget`` and
        ``coriolis_budget`` of ``cac_design.symbolic.spatial_bounds.SETTINGS`` capped by their work counts) and a
        wall-clock cap in seconds per bound (a bound it stops is the best guaranteed value so far, or sampled and not
        guaranteed).
    workers
        Processes that evaluate a spatial search's boxes (default: serial); the numbers are the same either way, so
        the cache does not key on it.
    derived
        The symbolic model of ``mf``'s spec if the caller has it (saves deriving it again).
    cache_dir, use_cache
        As for :func:`~cac_design.codegen.build_model`.
    search
        ``False``: only what is at hand (computed in this process, in the cache, shipped, or a planar chain's bound,
        which takes a second); a spatial bound that would need its search is returned as not computed (nan) and
        not remembered, so a later request with ``search=True`` runs it.
    recheck
        How a shipped certificate is verified before it is used (:func:`verify_shipped`): ``"spot"`` (default: the
        leaves of its partition cover the ranges, its value follows from them, and the :data:`SPOT_LEAVES` leaves
        nearest to failing pass their box tests again), ``"full"`` (every leaf's test again: a proof).  Both
        verdicts are cached (once per machine); a cached full verdict serves a spot request.

    Returns
    -------
    dict
        quantity → :class:`~cac_design.symbolic.certify.Bound`, in the order asked.

    Examples
    --------
    >>> from cac_design.codegen import build_model, certify_bounds
    >>> b = certify_bounds(build_model("paper-master"), "rho_max")
    >>> round(b["rho_max"].value, 6), b["rho_max"].exact
    (0.894192, True)
    """
    which = _check(which, mode, budget, time_limit, workers)
    if recheck not in RECHECKS:
        raise InputError("recheck", recheck, f"must be one of {', '.join(RECHECKS)}")
    out: dict[str, Bound] = {}
    for q in which:
        memo = (q, mode, budget, time_limit) + (("recheck-full",) if recheck == "full" else ())
        hit = mf.bound_memo.get(memo)
        if hit is None and mode == "guaranteed" and budget is None and recheck != "full":
            hit = mf.bound_memo.get((q, mode, None, None))  # an uncapped bound serves a capped request
        if hit is None:
            hit = _one(mf, q, mode, budget, time_limit, derived, cache_dir, use_cache, workers, search, recheck)
            if hit is None:  # not at hand and no search asked for
                out[q] = Bound(
                    value=float("nan"),
                    exact=False,
                    guaranteed=False,
                    method=f"not computed yet (its search runs on request: cac-design derive {mf.name}, "
                    "cac-design lmi, or ModelFunctions.bound)",
                )
                continue
            mf.bound_memo[memo] = hit
        out[q] = hit
    return out


def _one(
    mf: ModelFunctions,
    q: str,
    mode: str,
    budget: int | None,
    time_limit: float | None,
    derived: Derived | None,
    cache_dir: str | os.PathLike | None,
    use_cache: bool,
    workers: int | None = None,
    search: bool = True,
    recheck: str = "spot",
) -> Bound | None:
    if mode == "none":
        return Bound(value=float("nan"), exact=False, guaranteed=False, method="not computed (bounds: none)")
    if mode == "sampled":
        return sampled_bound(mf, q)
    shipped = shipped_bounds(mf.meta.get("spec")) if budget is None else None
    if shipped is not None and q in shipped and _consistent(mf, q, shipped[q]):
        how = _verify(
            mf,
            q,
            shipped[q],
            recheck=recheck,
            derived=derived,
            cache_dir=cache_dir,
            use_cache=use_cache,
            workers=workers,
        )
        if how is not None:
            return dataclasses.replace(shipped[q], method=f"{shipped[q].method}; verified at load: {how}")
    if mf.spec is None:
        raise InputError("model", mf.name, "has no robot spec to certify its bounds from")
    from .build import cache_key

    key = bound_key(cache_key(mf.spec, "sx"), q, mode, budget, time_limit)
    if (
        not search
        and mf.meta.get("kind") == "spatial"
        and not (use_cache and cc.verify(cc.cache_root(cache_dir) / "bounds" / key, key=key))
    ):
        return None
    holder: dict[str, Bound] = {}

    def build(tmp: Path) -> None:
        b = search_bound(mf, q, budget, time_limit, derived, workers)
        holder["b"] = b
        (tmp / "bound.json").write_text(json.dumps(_to_json(b, q), indent=1, sort_keys=True) + "\n", encoding="utf-8")

    def load(path: Path) -> Bound:
        return (
            holder["b"] if "b" in holder else _from_json(json.loads((path / "bound.json").read_text(encoding="utf-8")))
        )

    b, _, _ = cc.get_or_load(
        "bounds",
        key,
        build,
        load,
        what=f"the bound {q} of {mf.name} ({mf.dof} joints)",
        cache_dir=cache_dir,
        use_cache=use_cache,
    )
    return b


_DERIVED: dict[str, Derived] = {}
#: derived models kept in a process for the bound searches: a pair's two (a derived spatial model holds large
#: recursions, so not more)
DERIVED_KEPT = 2


def remember_derived(key: str, model: Derived) -> None:
    """Keep ``model``, the derivation of the model entry ``key``, for this process's bound searches: what
    :func:`~.build.build_model` just derived is not derived again when a bound is first asked for."""
    _DERIVED.pop(key, None)
    _DERIVED[key] = model
    while len(_DERIVED) > DERIVED_KEPT:
        _DERIVED.pop(next(iter(_DERIVED)))


def _derived(mf: ModelFunctions, derived: Derived | None) -> Derived:
    if derived is not None:
        return derived
    model = _DERIVED.get(mf.cache_key)
    if model is None:
        from ..symbolic.model import derive

        if mf.spec is None:
            raise InputError("model", mf.name, "has no robot spec to derive its bounds from")
        model = derive(mf.spec)
        remember_derived(mf.cache_key, model)
    return model


def search_bound(
    mf: ModelFunctions,
    q: str,
    budget: int | None = None,
    time_limit: float | None = None,
    derived: Derived | None = None,
    workers: int | None = None,
) -> Bound:
    """The guaranteed bound ``q`` of the built model ``mf`` by the search of the symbolic layer, with no cache and
    no shipped certificate (planar: ``cac_design.symbolic.certify``, spatial: the branch and bound of
    ``cac_design.symbolic.spatial_bounds`` with its default settings); what :func:`certify_bounds` runs, and caches,
    when nothing is at hand."""
    from ..symbolic.spatial_model import SpatialModel

    model = _derived(mf, derived)
    if isinstance(model, SpatialModel):
        from ..symbolic.spatial_certify import spatial_bound

        return spatial_bound(model, q, budget=budget, time_limit=time_limit, workers=workers)
    from ..symbolic.certify import coriolis_bound, inertia_bounds

    if q == "c":
        return coriolis_bound(model)
    lo, hi = inertia_bounds(model)
    mf.bound_memo[("rho_max" if q == "rho_min" else "rho_min", "guaranteed", budget, time_limit)] = (
        hi if q == "rho_min" else lo
    )  # one search gives both
    return lo if q == "rho_min" else hi


def _to_json(b: Bound, q: str) -> dict:
    from .._version import __version__

    return {"quantity": q, **dataclasses.asdict(b), "version": __version__}


def _from_json(d: dict) -> Bound:
    return Bound(
        value=float(d["value"]),
        exact=bool(d["exact"]),
        method=str(d["method"]),
        attained=None if d.get("attained") is None else float(d["attained"]),
        guaranteed=bool(d["guaranteed"]),
        proof=d.get("proof"),
    )


def _ranges(mf: ModelFunctions) -> np.ndarray:
    lim = np.array(mf.joint_limits, dtype=float)
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    return np.stack([lo, np.maximum(hi, lo)], axis=1)


def sampled_bound(mf: ModelFunctions, q: str, *, states: int = SAMPLED_STATES, seed: int = SAMPLED_SEED) -> Bound:
    """The extreme of ``q`` over random states of the joint ranges: a value attained, *not* a guaranteed bound.

    ρ^m, ρ^M: the extreme eigenvalues of M(q); c: the largest σ_max(C(q, x)) over unit x (a few power steps from
    random x at each state), a lower estimate of the tight constant of P3.
    """
    rng = np.random.default_rng(seed)
    R = _ranges(mf)
    n = mf.dof
    Q = rng.uniform(R[:, 0], R[:, 1], (states, n))
    if q in ("rho_min", "rho_max"):
        Ms = np.asarray(mf.M.map(states)(Q.T)).reshape(n, n, states, order="F").transpose(2, 0, 1)
        lam = np.linalg.eigvalsh(0.5 * (Ms + Ms.transpose(0, 2, 1)))
        v = float(lam[:, 0].min()) if q == "rho_min" else float(lam[:, -1].max())
        what = "lambda_min" if q == "rho_min" else "lambda_max"
        return Bound(
            value=v,
            exact=False,
            guaranteed=False,
            attained=v,
            method=f"sampled, NOT guaranteed: extreme {what}(M(q)) over {states} random states of the joint "
            f"ranges (seed {seed})",
        )
    cmap = mf.C.map(states)
    # C(q, x) is linear in x: T[s, i] = C(q_s, e_i), so C(q_s, x) y = Σ_i x_i T[s, i] y
    T = np.stack(
        [
            np.asarray(cmap(Q.T, np.tile(np.eye(n)[i], (states, 1)).T))
            .reshape(n, n, states, order="F")
            .transpose(2, 0, 1)
            for i in range(n)
        ],
        axis=1,
    )
    X = rng.normal(size=(states, n))
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    best = np.zeros(states)
    for _ in range(20):  # alternating singular vectors of the bilinear map (x, y) ↦ C(q, x) y
        _, s, vt = np.linalg.svd(np.einsum("si,sikj->skj", X, T))
        Y = vt[:, 0, :]
        _, s2, vt2 = np.linalg.svd(np.einsum("sikj,sj->ski", T, Y))
        X = vt2[:, 0, :]
        best = np.maximum(best, np.maximum(s[:, 0], s2[:, 0]))
    v = float(best.max())
    return Bound(
        value=v,
        exact=False,
        guaranteed=False,
        attained=v,
        method=f"sampled, NOT guaranteed: largest ||C(q, x) y|| over unit x, y at {states} random states of the "
        f"joint ranges (alternating singular vectors, seed {seed})",
    )


def shipped_dir() -> Traversable:
    """The directory of the certificates shipped with the package (``data/bounds``, one ``ROBOT.json`` each)."""
    return resources.files("cac_design") / "data" / "bounds"


_SHIPPED: dict[str, dict | None] = {}


def shipped_bounds(canonical: dict | None) -> dict[str, Bound] | None:
    """The certificates shipped for a built-in arm whose canonical spec is ``canonical`` (else None).

    A shipped file (``data/bounds/NAME.json``) names the SHA-256 of the canonical spec it was computed for
    (:func:`spec_digest`); another spec of the same name (edited masses, another tip, a URDF file) gets the search.
    """
    if not canonical:
        return None
    name = str(canonical.get("name", ""))
    if name not in _SHIPPED:
        f = shipped_dir() / f"{name}.json"
        _SHIPPED[name] = json.loads(f.read_text(encoding="utf-8")) if f.is_file() else None
    data = _SHIPPED[name]
    if data is None or data.get("spec_sha256") != spec_digest(canonical):
        return None
    return {q: _shipped_bound(d) for q, d in data["bounds"].items()}


def _consistent(mf: ModelFunctions, q: str, b: Bound) -> bool:
    """A shipped bound must hold at the sampled states (a check at load, not a proof: that is the search's, run
    again by ``python tests/regen_bounds.py --check``); one that does not is not used, and the search runs."""
    s = sampled_bound(mf, q, states=500)
    ok = s.value >= b.value * (1 - 1e-9) if q == "rho_min" else s.value <= b.value * (1 + 1e-9)
    if not ok:
        import logging

        logging.getLogger("cac_design").warning(
            "the shipped bound %s = %.6g of %s fails at a sampled state (%.6g); searching instead",
            q,
            b.value,
            mf.name,
            s.value,
        )
    return ok


def _shipped_bound(d: dict) -> Bound:
    b = _from_json(d)
    how = f"shipped certificate, computed by cac-design {d.get('version')} with the {d.get('effort', 'default effort')}"
    return dataclasses.replace(b, method=f"{b.method} [{how}]")


def _recheck_key(mf: ModelFunctions, q: str, b: Bound, level: str = "full") -> str:
    """Cache key of a re-check (``level`` ``"full"`` or ``"spot"``) of one shipped certificate: the spec, the
    quantity, the record itself and the source of the box tests."""
    record = hashlib.sha256(json.dumps({"value": b.value, "proof": b.proof}, sort_keys=True).encode()).hexdigest()
    parts = ("recheck", spec_digest(mf.meta.get("spec") or {}), q, record, _FORMAT)
    source = cc.source_hash(*BOUND_SOURCES, "symbolic/spatial_recheck.py", "symbolic/partition.py")
    return cc.entry_key(*parts, source) if level == "full" else cc.entry_key(*parts, level, str(SPOT_LEAVES), source)


def verify_shipped(
    mf: ModelFunctions,
    q: str,
    b: Bound,
    *,
    recheck: str = "spot",
    derived: Derived | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    workers: int | None = None,
) -> bool:
    """Whether the shipped certificate ``b`` of ``q`` is proven by its own partition (:mod:`..symbolic.spatial_recheck`).

    ``"full"`` tests every leaf again; ``"spot"`` takes a cached full verdict when there is one, and otherwise
    checks the cover and the value and tests the :data:`SPOT_LEAVES` leaves nearest to failing.  Either verdict is
    cached (under :func:`_recheck_key`).  A certificate that fails is not used (a warning says why; the search runs instead).
    A certificate without a partition is not used either, unless it is a planar chain's (closed-form bounds)."""
    return (
        _verify(mf, q, b, recheck=recheck, derived=derived, cache_dir=cache_dir, use_cache=use_cache, workers=workers)
        is not None
    )


def _verify(
    mf: ModelFunctions,
    q: str,
    b: Bound,
    *,
    recheck: str,
    derived: Derived | None,
    cache_dir: str | os.PathLike | None,
    use_cache: bool,
    workers: int | None,
) -> str | None:
    """:func:`verify_shipped`: what was verified, or None when the certificate is refused.

    Both verdicts are cached: a re-check is a deterministic function of the certificate, the source of its box
    tests and this machine's arithmetic (all in the key), so a cached verdict is the verdict the re-check would
    give again.  A cached full verdict serves a spot request; a spot verdict is cached on its own key."""
    if b.proof is None:
        return None if mf.meta.get("kind") == "spatial" else "closed form"
    # a cached full verdict also serves a spot request; the requested level's own entry is _recheck_now's look-up
    verdict = _cached_full_verdict(mf, q, b, cache_dir) if use_cache and recheck == "spot" else None
    if verdict is None:
        verdict = _recheck_now(mf, q, b, recheck, derived, cache_dir, use_cache, workers)
    if not verdict["ok"]:
        import logging

        logging.getLogger("cac_design").warning(
            "the shipped certificate %s = %.6g of %s is rejected: %s; searching instead",
            q,
            b.value,
            mf.name,
            verdict["message"],
        )
        return None
    full = verdict["tested"] == verdict["leaves"]
    return ("partition re-checked in full, " if full else "spot re-check, ") + str(verdict["message"])


def _read_verdict(path: Path) -> dict:
    v = json.loads((path / "recheck.json").read_text(encoding="utf-8"))
    if not isinstance(v, dict) or set(v) != {"ok", "message", "tested", "leaves"}:
        raise ValueError("not a re-check verdict")
    return v


def _cached_full_verdict(mf: ModelFunctions, q: str, b: Bound, cache_dir: str | os.PathLike | None) -> dict | None:
    """The cached verdict of the full re-check, if there is one (a damaged entry counts as none)."""
    key = _recheck_key(mf, q, b, "full")
    where = cc.cache_root(cache_dir) / "bounds" / key
    if cc.verify(where, key=key):
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            return _read_verdict(where)
    return None


def _recheck_now(
    mf: ModelFunctions,
    q: str,
    b: Bound,
    recheck: str,
    derived: Derived | None,
    cache_dir: str | os.PathLike | None,
    use_cache: bool,
    workers: int | None,
) -> dict:
    """The verdict of the re-check ``recheck`` of the certificate ``b`` (full: on ``workers``; spot: the
    :data:`SPOT_LEAVES` leaves nearest to failing): read from its cache entry, or run and cached (an entry that does
    not load is run again)."""
    from ..symbolic.spatial_recheck import mass_model, recheck as run_recheck

    model = derived if derived is not None else mass_model(mf.spec)
    only = None if recheck == "full" else SPOT_LEAVES

    def build(tmp: Path) -> None:
        v = run_recheck(model, q, b.value, b.proof, workers=workers if only is None else None, only=only)
        (tmp / "recheck.json").write_text(json.dumps(dataclasses.asdict(v)) + "\n", encoding="utf-8")

    verdict, _, _ = cc.get_or_load(
        "bounds",
        _recheck_key(mf, q, b, recheck),
        build,
        _read_verdict,
        what=f"the {recheck} re-check of the shipped {q} of {mf.name}",
        cache_dir=cache_dir,
        use_cache=use_cache,
    )
    return verdict

"""A bound's proof tested again: the leaves of the partition that proved it, each passing its box test once more.

A guaranteed bound of :mod:`.spatial_bounds` ends with a partition of the searched joints' ranges into boxes each of
which passed its test (the eigenvalue bounds: sgn·(M(q) − tI) ≻ 0 on the box at the box's target t; the Coriolis
bound: a bound of ‖Γ(q)‖ on the box).  Its :attr:`~.spatial_bounds.BoundResult.proof` keeps those leaves in dyadic
coordinates (:mod:`.partition`) with what each test took (its target; its multiplier and the hull/local choice).
:func:`recheck` verifies, without any search:

1. the leaves tile the ranges (:func:`.partition.check_cover`);
2. the value follows from the leaves' data (ρ^m at most every leaf's target, ρ^M at least; c at least every leaf's
   recorded bound);
3. every leaf (or the ``only`` ones: a spot check) passes its test again on the box its codes give, bit for bit the
   box the search tested — a ρ^m leaf at its target, a c leaf with a bound at most the value — to within
   :data:`RECHECK_RTOL` relative.

The slack is for another machine's floating point: the same enclosure evaluated with another NumPy, BLAS or CPU
rounds differently in its last digits (a shipped SO-101 c leaf gives 0.020577170002221618 under NumPy 2.2 with
OpenBLAS's Haswell kernels against the value 0.020577170002214686 it proved where it was searched, 3e-13 relative).
Both are sound bounds of that leaf; what the re-check elsewhere proves is the value times 1 ± ``RECHECK_RTOL``,
and the verdict's message gives the largest excess it met.

Each test is a proof by itself (sound enclosures, directed rounding margins), so 1–3 prove the value whatever
produced the record: a record edited by hand fails one of them, it cannot pass one wrongly.  The first two take
milliseconds; the third costs one evaluation per leaf, a fraction of the search (which evaluates every box of
every round, and solves the multipliers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import newton_euler as ne, partition
from .box_pool import BoxPool
from .spatial_bounds import SETTINGS
from .spatial_bounds.coriolis import c_boxes
from .spatial_bounds.eigen import box_test
from .spatial_bounds.hull import christoffel_hull, hull_box_test, mass_hull
from .spatial_bounds.layout import Layout
from .spatial_bounds.search import Evaluator, chunks, hull_chunks, within
from .tensor_norm import QuarticNorm
from .trig_poly import TrigPolyM

#: relative slack of a re-check for another machine's rounding of the same enclosures (module docstring): four
#: orders above the 3e-13 measured between two NumPy/BLAS builds, far below any digit the documents print
RECHECK_RTOL = 1e-9


@dataclass(frozen=True)
class MassModel:
    """What the box tests read of a spatial arm — its spec, chain data, parameter flags and values — without the
    rest of :func:`.spatial_model.derive_spatial` (the base parameters, SymPy): a re-check at load needs no more."""

    spec: object
    data: object
    flags: tuple
    param_values: tuple

    @property
    def dof(self) -> int:
        return int(self.spec.dof)  # type: ignore[attr-defined]

    def joint_ranges(self) -> np.ndarray:
        """(n, 2): the intervals of q the bounds cover (as :meth:`.spatial_model.SpatialModel.joint_ranges`)."""
        return np.array([b.joint.range for b in self.spec.bodies], dtype=float)  # type: ignore[attr-defined]


def mass_model(spec) -> MassModel:
    """The :class:`MassModel` of a spatial spec."""
    return MassModel(
        spec=spec,
        data=ne.chain_data(spec),
        flags=tuple(ne.joint_parameter_flags(spec)),
        param_values=tuple(ne.parameter_values(spec)),
    )


@dataclass(frozen=True)
class Recheck:
    """The verdict of :func:`recheck`: ``ok``, what was verified or what failed, the leaves tested of all."""

    ok: bool
    message: str
    tested: int
    leaves: int


def _fail(msg: str, leaves: int = 0) -> Recheck:
    return Recheck(ok=False, message=msg, tested=0, leaves=leaves)


def _setup(model, quantity: str, proof: dict | None):
    """The expansion, layout, hull and leaves of a proof (or the message why the record is not one)."""
    if not isinstance(proof, dict) or "codes" not in proof or "grid" not in proof:
        return "the certificate holds no partition (a record without leaves cannot be re-checked)"
    try:
        codes = partition.decode(proof["codes"])
        pers = [int(p) for p in proof["grid"]]
        extra = {k: partition.decode(v) for k, v in proof.items() if k not in ("codes", "grid")}
    except (KeyError, TypeError, ValueError) as e:  # zlib.error is a subclass of Exception only
        return f"the partition record is malformed ({e})"
    except Exception as e:  # noqa: BLE001  (a corrupt compressed stream)
        return f"the partition record is malformed ({type(e).__name__}: {e})"
    tp = TrigPolyM(model)
    if quantity == "c":
        tp = tp.christoffel()
    if len(pers) != len(tp.dims):
        return f"the partition has {len(pers)} axes, the model searches {len(tp.dims)}"
    msg = partition.check_cover(codes, pers)
    if msg is not None:
        return f"the leaves do not cover the joint ranges: {msg}"
    for name, a in extra.items():
        if name in ("lid", "ratio", "bound", "targets") and len(a) != len(codes):
            return f"the partition's {name!r} has {len(a)} entries for {len(codes)} leaves"
    lo, hi = partition.boxes(codes, model.joint_ranges(), tp.dims, pers)
    return tp, lo, hi, extra


def _binding(model, lo, hi, extra, quantity: str, k: int) -> np.ndarray:
    """The ``k`` leaves nearest to failing, by the record: c, the largest recorded bounds; ρ^m, ρ^M, among the
    leaves at the weakest target those whose centre's extreme eigenvalue lies closest to it."""
    if quantity == "c":
        b = extra.get("bound", np.zeros(lo.shape[0]))
        return np.sort(np.argsort(-b, kind="stable")[:k])
    tg = extra.get("targets", np.zeros(lo.shape[0]))
    lam = np.linalg.eigvalsh(Evaluator(model).point(0.5 * (lo + hi)))  # M by the recursions, at every centre
    gap = (lam[:, 0] - tg) if quantity == "rho_min" else (tg - lam[:, -1])
    return np.sort(np.argsort(gap / np.maximum(np.abs(tg), 1e-300), kind="stable")[:k])


def recheck(
    model,
    quantity: str,
    value: float,
    proof: dict | None,
    *,
    only: int | np.ndarray | None = None,
    workers: int | None = None,
) -> Recheck:
    """Verify that the leaves of ``proof`` prove ``value`` for ``quantity`` (``"rho_min"``, ``"rho_max"``, ``"c"``)
    of ``model`` (module docstring).  ``only``: the leaves whose test is run again (default: all; a count k: the k
    leaves the record puts nearest to failing, a spot check — steps 1 and 2 are always whole)."""
    got = _setup(model, quantity, proof)
    if isinstance(got, str):
        return _fail(got)
    tp, lo, hi, extra = got
    L = lo.shape[0]
    if only is None:
        sel = np.arange(L)
    elif isinstance(only, int | np.integer):
        sel = _binding(model, lo, hi, extra, quantity, int(only))
    else:
        sel = np.unique(np.asarray(only, dtype=int))
    with BoxPool(workers) as pool:
        if quantity == "c":
            return _recheck_c(tp, lo, hi, extra, float(value), sel, pool)
        return _recheck_eigen(tp, lo, hi, extra, quantity, float(value), sel, pool)


def _recheck_eigen(tp, lo, hi, extra, quantity: str, value: float, sel: np.ndarray, pool: BoxPool) -> Recheck:
    side = "min" if quantity == "rho_min" else "max"
    tg = extra.get("targets")
    if tg is None:
        return _fail("the partition has no targets")
    L = lo.shape[0]
    weakest = float(tg.min() if side == "min" else tg.max())
    if (value > weakest) if side == "min" else (value < weakest):
        return _fail(f"the value {value!r} is beyond what its leaves prove ({weakest!r}, the weakest target)", L)
    lay = Layout(tp)
    hull = mass_hull(tp) if int(extra.get("hull", np.array([1]))[0]) else None
    pool.bind({"local": box_test, "hull": hull_box_test}, {"local": (tp, lay), "hull": (tp, lay, hull)})
    inside = within(lo[sel], hi[sel], tp.dims, hull)
    passes = np.zeros(len(sel), dtype=bool)
    for part, test in ((np.flatnonzero(~inside), None), (np.flatnonzero(inside), hull)):
        idx = sel[part]
        spans = pool.spans(chunks(tp, lay, idx.size) if test is None else hull_chunks(test, tp.n, idx.size))
        at = tg[idx] - np.abs(tg[idx]) * RECHECK_RTOL * (1.0 if side == "min" else -1.0)  # the slack
        res = pool.run(
            "local" if test is None else "hull", [(lo[idx[a:b]], hi[idx[a:b]], at[a:b], side) for a, b in spans]
        )
        for (a, b), (ok, _) in zip(spans, res):
            passes[part[a:b]] = ok
    if not passes.all():
        bad = sel[~passes]
        return Recheck(
            ok=False,
            tested=len(sel),
            leaves=L,
            message=f"{bad.size} of the {len(sel)} leaves tested fail their test (the first: leaf {int(bad[0])}, "
            f"box {np.round(lo[bad[0]], 6).tolist()} .. {np.round(hi[bad[0]], 6).tolist()})",
        )
    return Recheck(
        ok=True,
        tested=len(sel),
        leaves=L,
        message=f"{L} leaves cover the ranges; {len(sel)} passed their test again at their targets "
        f"(weakest {weakest:.6g})",
    )


def _recheck_c(gp, lo, hi, extra, value: float, sel: np.ndarray, pool: BoxPool) -> Recheck:
    L = lo.shape[0]
    need = ("lid", "ratio", "bound", "thr", "multipliers", "hull")
    if any(k not in extra for k in need):
        return _fail(f"the partition lacks {', '.join(k for k in need if k not in extra)}", L)
    recorded = extra["bound"]
    if float(recorded.max()) > value:
        return _fail(f"the value {value!r} is below a leaf's recorded bound {float(recorded.max())!r}", L)
    lay = Layout(gp, "joint" if len(gp.dims) <= SETTINGS.joint_c_max_dims else "split")
    qn = QuarticNorm(gp.n) if lay.joint else None
    hull = christoffel_hull(gp) if int(extra["hull"][0]) else None
    thr = float(extra["thr"][0])
    lid = extra["lid"]
    P = qn.P if qn is not None else 1
    bank = extra["multipliers"].reshape(-1, P, P)
    if lid.max(initial=-1) >= len(bank) or lid.min(initial=0) < -1:
        return _fail("a leaf names a multiplier the record does not hold", L)
    rbank = np.zeros(len(bank))
    if qn is not None:  # the residuals of the multipliers the tested leaves use
        for j in np.unique(lid[sel][lid[sel] >= 0]):
            rbank[j] = qn.residual(bank[j])
    bank, rbank = np.concatenate([bank, np.zeros((1, P, P))]), np.concatenate([rbank, [0.0]])
    pool.bind({"c": c_boxes}, {"c": (gp, lay)})
    spans = pool.spans(chunks(gp, lay, sel.size))
    args = []
    for a, b in spans:
        i = sel[a:b]
        sos = None if qn is None else (qn, bank[lid[i]], rbank[lid[i]], lid[i] >= 0, thr)
        args.append((lo[i], hi[i], sos, hull, extra["ratio"][i], thr))
    bound = np.concatenate([r[0] for r in pool.run("c", args)]) if args else np.zeros(0)
    over = bound > value * (1.0 + RECHECK_RTOL)
    if over.any():
        k = sel[np.flatnonzero(over)[0]]
        return Recheck(
            ok=False,
            tested=len(sel),
            leaves=L,
            message=f"{int(over.sum())} of the {len(sel)} leaves tested bound c above the value {value!r} "
            f"(the first: leaf {int(k)}, {float(bound[np.flatnonzero(over)[0]])!r})",
        )
    return Recheck(
        ok=True,
        tested=len(sel),
        leaves=L,
        message=f"{L} leaves cover the ranges; {len(sel)} bounded c by at most {value:.6g} again "
        f"(largest {float(bound.max(initial=0.0)):.6g}"
        + (f", {float(bound.max()) / value - 1.0:.1e} above it: rounding" if bound.size and bound.max() > value else "")
        + ")",
    )


__all__ = ["RECHECK_RTOL", "MassModel", "Recheck", "mass_model", "recheck"]

"""The boxes of the branch and bound: the result type, M at points, the initial grid, splitting, chunks and effort.

What both searches (:mod:`.eigen`, :mod:`.coriolis`) and the re-check of a shipped partition
(:mod:`..spatial_recheck`) share: boxes are arrays ``lo, hi`` (N, n) of the joint ranges, with dyadic codes
(:mod:`..partition`) that name them in the final partition.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .. import newton_euler as ne, partition
from ..arc_hull import ArcHull
from ..dual import Dual, dual_ops
from ..intervals import INTERVAL_OPS, Interval, matrix_enclosure
from ..trig_poly import TrigPolyM
from .layout import Layout
from .settings import SETTINGS, BoundSettings

_DUAL_INTERVAL = dual_ops(INTERVAL_OPS)


@dataclass(frozen=True, kw_only=True)
class BoundResult:
    """A guaranteed bound and what supports it."""

    value: float  # the certified bound (nan when none could be proven)
    attained: float  # the extreme found by sampling (a value actually taken)
    guaranteed: bool
    boxes: int
    seconds: float
    method: str
    #: the partition that proves the value (:func:`.partition.proof_record`), for a later re-check (None: none)
    proof: dict | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def tightness(self) -> float:
        """attained/value for lower bounds of a minimum, value/attained… normalised to ≤ 1."""
        if not np.isfinite(self.value) or self.value == 0:
            return 0.0
        r = self.attained / self.value
        return min(r, 1.0 / r) if r > 0 else 0.0


class Evaluator:
    """M and ∂M/∂q at sampled points, straight from the recursions (the values the bounds are compared with)."""

    def __init__(self, model):
        self.model = model
        self.data, self.vals, self.flags = model.data, model.param_values, model.flags
        self.n = model.dof

    def point(self, Q: np.ndarray) -> np.ndarray:
        """M at the points ``Q`` (N, n): (N, n, n)."""
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        M = ne.mass_matrix(kin, self.vals, self.flags)
        N = Q.shape[0]
        return np.moveaxis(np.array([[np.broadcast_to(np.asarray(e, float), (N,)) for e in r] for r in M]), -1, 0)

    def derivatives(self, lo: np.ndarray, hi: np.ndarray):
        """Enclosures of ∂M/∂q_k over the boxes [lo, hi] (points when lo = hi): (mid, rad) arrays (n, N, n, n)."""
        N = lo.shape[0]
        qI = [Interval(lo[:, i], hi[:, i]) for i in range(self.n)]
        mids = np.zeros((self.n, N, self.n, self.n))
        rads = np.zeros((self.n, N, self.n, self.n))
        for k in range(1, self.n):
            qd = [Dual(qI[i], 1.0 if i == k else 0.0) for i in range(self.n)]
            kin = ne.kinematics(self.data, qd, _DUAL_INTERVAL)
            Md = ne.mass_matrix(kin, self.vals, self.flags)
            mids[k], rads[k] = matrix_enclosure([[e.b if isinstance(e, Dual) else 0.0 for e in r] for r in Md], N)
        return mids, rads


def initial_boxes(ranges: np.ndarray, dims: list[int], target: int = 256, width: float | None = None, cap: int = 0):
    """A uniform grid of about ``target`` boxes over the ranges; with ``width``, an axis whose half-width would
    exceed 1.5·width is cut into boxes of half-width ≤ width instead, as far as the grid stays within ``cap``
    boxes (the axes refined in turn, the widest first).  Returns lo, hi, their codes and the cells per axis."""
    per0 = max(1, int(round(target ** (1 / max(1, len(dims))))))
    pers = [per0] * len(dims)
    if width is not None:
        span = [ranges[d, 1] - ranges[d, 0] for d in dims]
        want = [
            per0 if r / (2 * per0) <= 1.5 * width else max(per0, int(np.ceil(r / (2 * width) - 1e-9))) for r in span
        ]
        while True:
            grow = [k for k in range(len(dims)) if pers[k] < want[k]]
            if not grow:
                break
            k = max(grow, key=lambda j: (ranges[dims[j], 1] - ranges[dims[j], 0]) / pers[j])
            if int(np.prod(pers)) // pers[k] * (pers[k] + 1) > cap:
                break
            pers[k] += 1
    codes = partition.grid_codes(pers)
    lo, hi = partition.boxes(codes, ranges, dims, pers)
    return lo, hi, codes, pers


def split(lo, hi, k, codes=None, dims=None):
    """The boxes bisected along the joints ``k`` (one per box), lower halves first; with ``codes`` (and ``dims``, the
    searched joints) also the children's dyadic codes (:mod:`..partition`)."""
    ar = np.arange(len(k))
    mid = 0.5 * (lo[ar, k] + hi[ar, k])
    lo1, hi1, lo2, hi2 = lo.copy(), hi.copy(), lo.copy(), hi.copy()
    hi1[ar, k] = mid
    lo2[ar, k] = mid
    if codes is None:
        return np.concatenate([lo1, lo2]), np.concatenate([hi1, hi2])
    pos = np.searchsorted(np.asarray(dims), k)
    return np.concatenate([lo1, lo2]), np.concatenate([hi1, hi2]), partition.split_codes(codes, pos)


def chunks(tp: TrigPolyM, lay: Layout, N: int, elems: int | None = None):
    """Slices of N boxes that the local expansion's test takes at once (about ``elems`` array entries each;
    default :attr:`~.BoundSettings.local_chunk_entries` of the layout's settings)."""
    elems = lay.settings.local_chunk_entries if elems is None else elems
    verts = 3**lay.d if lay.joint else 2**lay.d
    per = max(1, elems // max(1, len(tp.Bs) * max(tp.n * tp.n * 2, verts, len(lay.explicit))))
    return [(a, min(N, a + per)) for a in range(0, N, per)]


def hull_chunks(hull: ArcHull, n: int, N: int, elems: int = SETTINGS.hull_chunk_entries):
    """Slices of N boxes whose vertex matrices hold about ``elems`` entries (64 MB) each."""
    per = max(1, elems // (hull.nvert * n * n))
    return [(a, min(N, a + per)) for a in range(0, N, per)]


def default_budget(boxes: int, work: float, lay: Layout, support: int, hull: ArcHull | None, share: float) -> int:
    """The default box count of a bound: ``boxes`` capped by ``work`` over the work of one box (its vertices times
    the support size; with ``hull``, its vertex entries over ``share`` instead), at least 256
    (:class:`.BoundSettings`: ``eigen_budget``, ``eigen_work``, ``hull_work_share`` and the Coriolis ones)."""
    verts = 3**lay.d if lay.joint else 2 * 2**lay.d
    if hull is not None:  # the arc hull's vertex matrices instead (UR5: 1,875 × 15 entries, Panda 15,625 × 28)
        return max(256, min(boxes, int(work * share // max(1, hull.nvert * len(hull.cols)))))
    return max(256, min(boxes, int(work // max(1, verts * support))))


def within(lo: np.ndarray, hi: np.ndarray, dims: list[int], hull: ArcHull | None) -> np.ndarray:
    """Which boxes the hull takes: every angle's half-width within its limit."""
    if hull is None:
        return np.zeros(lo.shape[0], dtype=bool)
    return np.all(0.5 * (hi - lo)[:, dims] < hull.max_width()[None, :] * (1 - 1e-9), axis=1)


def fit_widths(lo: np.ndarray, hi: np.ndarray, dims: list[int], limit: np.ndarray, codes: np.ndarray):
    """The boxes (and their codes) bisected until every angle's half-width is within the hull's ``limit``."""
    while True:
        over = 0.5 * (hi - lo)[:, dims] >= limit[None, :] * (1 - 1e-9)
        if not over.any():
            return lo, hi, codes
        cut = over.any(axis=1)
        k = np.array(dims)[np.argmax(over[cut], axis=1)]
        clo, chi, ccd = split(lo[cut], hi[cut], k, codes[cut], dims)
        lo, hi = np.concatenate([lo[~cut], clo]), np.concatenate([hi[~cut], chi])
        codes = np.concatenate([codes[~cut], ccd])


def timed_out(t0: float, time_limit: float | None) -> bool:
    """Whether ``time_limit`` seconds have passed since ``t0`` (never without a limit)."""
    return time_limit is not None and time.perf_counter() - t0 > time_limit


def stopped_note(stopped: bool) -> str:
    """The method text's note on a search the time limit stopped."""
    return "; stopped by the time limit, so the box count depends on the machine" if stopped else ""


def resolve(settings: BoundSettings | None) -> BoundSettings:
    """``settings``, or :data:`.SETTINGS` for None (a TypeError for anything else)."""
    if settings is None:
        return SETTINGS
    if not isinstance(settings, BoundSettings):
        raise TypeError(f"settings: {settings!r} is not a BoundSettings")
    return settings


__all__ = [
    "BoundResult",
    "Evaluator",
    "chunks",
    "default_budget",
    "fit_widths",
    "hull_chunks",
    "initial_boxes",
    "resolve",
    "split",
    "stopped_note",
    "timed_out",
    "within",
]

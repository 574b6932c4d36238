"""The arc hull's box tests: M and the Christoffel symbols over a whole box as a convex combination of vertex values.

:mod:`..arc_hull` encloses each angle's harmonics over a box in the convex hull of a few rational Bézier control
points, so M (or Γ) over the box lies in the convex hull of the product's vertex matrices (tensors), up to an
entrywise error and with no remainder.  A convex (concave) function of them — λ_max (λ_min), a norm — is then
largest (smallest) at a vertex, which keeps wide boxes tight where the local expansion of :mod:`.layout` is not:
on the Panda at half-width 0.2 the local test proves nothing while the hull's is within 0.98 of the box's sampled
minimum (0.3: 0.97), and at 0.5 its λ_max is within 0.96 against 0.41.

- :func:`mass_hull`, :func:`hull_box_test`, :func:`hull_scores`: the eigenvalue bounds (:mod:`.eigen`);
- :func:`christoffel_hull`, :func:`c_hull_bound`, :func:`power_norm`: the Coriolis bound (:mod:`.coriolis`).
"""

from __future__ import annotations

import numpy as np

from ..arc_hull import ArcHull, on_curve
from ..intervals import positive_definite_packed as _positive_definite_packed
from ..trig_poly import TrigPolyM
from .layout import Layout, centre
from .settings import SETTINGS, BoundSettings

_EPS = np.finfo(float).eps


def mass_hull(tp: TrigPolyM, settings: BoundSettings = SETTINGS) -> ArcHull | None:
    """The arc hull of M on its entries with i ≤ j, or None when its vertex matrices are too many
    (:attr:`~.BoundSettings.mass_hull_entries` per box)."""
    iu, ju = np.triu_indices(tp.n)
    hull = ArcHull(tp, iu * tp.n + ju)
    return hull if hull.nvert * len(hull.cols) <= settings.mass_hull_entries else None


def hull_box_test(tp: TrigPolyM, lay: Layout, hull: ArcHull, lo: np.ndarray, hi: np.ndarray, t, side: str):
    """sgn·(M(q) − tI) ≻ 0 on every box from the arc hull of M: (passes, splitting scores).

    Over the box M(q) = Σ_v w_v M_v + E with w ≥ 0, Σ w = 1, the vertex matrices M_v of
    :meth:`.ArcHull.vertices` and |E| ≤ e entrywise (fitting error, rounding), so ‖E‖₂ ≤ ‖e‖_F and
    λ_min is concave (λ_max convex): the box passes when every sgn(M_v − tI) − ‖e‖_F I is proven
    positive definite by Cholesky with Rump's margin (:func:`.intervals.positive_definite`).  No remainder:
    wide boxes pass where the local expansion's does not (the Panda's λ_min at half-width 0.2: within 0.98
    of the box's sampled minimum, against no pass at all).
    """
    N, n = lo.shape[0], tp.n
    t = np.broadcast_to(np.asarray(t, dtype=float), (N,))
    passes = np.zeros(N, dtype=bool)
    scores = np.zeros((N, len(tp.dims)))
    ce = centre(tp, lay, lo, hi, t, side)  # the splitting scores are the local expansion's, in the metric of X
    if ce is None:
        return passes, scores
    idx = ce.idx
    cfg = lay.settings
    scores[idx] = lay.axis_scores(tp, ce.mp, ce.gb, ce.Kf)
    sgn = 1.0 if side == "min" else -1.0
    iu, ju = np.triu_indices(n)
    C = 0.5 * (lo[idx] + hi[idx])
    W = np.nextafter(np.maximum(hi[idx] - C, C - lo[idx]), np.inf)  # covers [lo, hi] about the rounded centre
    F, err = hull.vertices(C, W)
    M, V, X = F.shape
    rows = F.reshape(M * V, X)  # one vertex matrix per row, its entries i ≤ j
    on_diag = np.flatnonzero(iu == ju)
    e2 = np.where(iu == ju, 1.0, 2.0) * err * err  # the full symmetric matrix of bounds, squared
    fro = np.repeat(np.sqrt(e2.sum(axis=1)) * (1 + 4 * X * _EPS), V)  # ‖E‖_F, rounded up
    tr = np.repeat(t[idx], V)
    ok_v = np.empty(M * V, dtype=bool)
    for a in range(0, M * V, cfg.pd_chunk):  # in slices that stay in cache
        b = min(M * V, a + cfg.pd_chunk)
        B = rows[a:b]
        D = B[:, on_diag]
        # ‖E‖_F and the rounding of the diagonal's subtraction (ε|M_ii − t| ≤ ε(|M_ii| + |t|))
        need = (fro[a:b] + 2 * _EPS * (np.abs(D).max(axis=1) + np.abs(tr[a:b]))) * (1 + 1e-12) + 1e-300
        B[:, on_diag] = D - tr[a:b, None]
        if sgn < 0:
            np.negative(B, out=B)
        ok_v[a:b] = _positive_definite_packed(B, n, need, chunk=b - a)
    ok_v = ok_v.reshape(M, V)
    passes[idx] = ok_v.all(axis=1)
    scores[idx] = hull_scores(hull, ok_v, scores[idx], cfg.hull_gap)
    return passes, scores


def hull_scores(hull: ArcHull, ok_v: np.ndarray, local: np.ndarray, gap_share: float = SETTINGS.hull_gap) -> np.ndarray:
    """Splitting scores of hull boxes from where their vertex matrices fail (ok_v: (M, V)).

    A vertex whose every index is an end point (:func:`.arc_hull.on_curve`) is M at a corner of the box; the
    other control points lie off the arc.  Along an axis whose interior points fail more often than its end points, the hull's relaxation is
    what fails: halving that axis shrinks its control polygon fourfold.  Where no axis shows such an excess
    (``gap_share``, :attr:`~.BoundSettings.hull_gap`; every vertex fails, or M fails near a face), the local expansion's scores stand.
    """
    M = ok_v.shape[0]
    fail = (~ok_v).reshape((M,) + tuple(hull.counts)).astype(float)
    d = len(hull.counts)
    gap = np.empty((M, d))
    for k, kind in enumerate(hull.kinds):
        f = fail.mean(axis=tuple(a + 1 for a in range(d) if a != k))  # (M, count)
        ends = list(on_curve(kind))
        gap[:, k] = np.delete(f, ends, axis=1).mean(axis=1) - f[:, ends].mean(axis=1)
    use = gap.max(axis=1) >= gap_share * fail.reshape(M, -1).mean(axis=1)
    out = local.copy()
    out[use] = gap[use]
    return out


def power_norm(U: np.ndarray) -> np.ndarray:
    """Proven upper bounds of ‖U‖₂ for a batch U (…, r, X), by the power trace.

    With G = U Uᵀ (r × r) and A = G/s for a power of two s ≥ tr G, λ_max(G) ≤ s tr(A¹⁶)^(1/16) =
    s ‖A⁸‖_F^(1/8), A⁸ by three squarings (at most r^(1/16) above λ_max, and much closer when one
    singular value dominates).  The rounding: ‖fl(G) − G‖₂ ≤ γ_X ‖U‖_F² = γ_X tr G, and the squarings'
    errors bounded by f⁸ with f = ‖A‖_F (each squaring at most γ_r times its factors' Frobenius norms,
    so 7.1 γ_r f⁸ in all).
    """
    G = U @ np.swapaxes(U, -1, -2)
    return _power_from_gram(G, U.shape[-1])


def _gram_trace(G: np.ndarray, X: int) -> np.ndarray:
    """tr G raised past its rounding (≥ ‖U‖_F², a sum of r·X squares) for the Gram matrices G = U Uᵀ."""
    g_x = X * _EPS / (1 - X * _EPS)
    return np.trace(G, axis1=-2, axis2=-1) * (1 + 2 * g_x)


def _power_from_gram(G: np.ndarray, X: int) -> np.ndarray:
    """:func:`power_norm` from the computed Gram matrices G = fl(U Uᵀ) (…, r, r) of U (…, r, X)."""
    r = G.shape[-1]
    g_x = X * _EPS / (1 - X * _EPS)
    tr = _gram_trace(G, X)
    s = np.exp2(np.ceil(np.log2(np.maximum(tr, 1e-300))))  # a power of two ≥ tr G: A = G/s exact, |A| ≤ 1
    A = G / s[..., None, None]
    f = np.sqrt((A * A).sum(axis=(-2, -1)))
    for _ in range(3):
        A = A @ A
    g_r = r * _EPS / (1 - r * _EPS)
    top = np.sqrt((A * A).sum(axis=(-2, -1))) * (1 + 2 * r * r * _EPS) + 7.1 * g_r * f**8 * (1 + 1e-10)
    lam = s * top**0.125 * (1 + 8 * _EPS)
    return np.sqrt(lam + g_x * tr * (1 + 4 * _EPS)) * (1 + 4 * _EPS) + 1e-300


def power_norm_max(U: np.ndarray) -> np.ndarray:
    """max over axis 1 of :func:`power_norm` of U (N, V, r, X), bit for bit, with the power trace taken only
    where it can reach that maximum.

    The computed value of :func:`power_norm` at one U is at most ``cap`` = √(φ(1 + 10⁻⁹) + γ_X tr(1 + 10⁻⁹))
    (1 + 10⁻⁹) + 10⁻³⁰⁰, φ the computed ‖G‖_F of the same fl(U Uᵀ): with A = G/s (exact) each computed squaring
    has ‖fl(B B)‖_F ≤ (1 + γ_r)‖B‖_F², so ‖fl(A⁸)‖_F ≤ (1 + γ_r)⁷ (φ/s)⁸ and the computed λ is at most
    φ(1 + 100ε) (each Frobenius sum, power and product a few ε more; φ/s ≥ 1/(4r), so no underflow counts).  The
    power trace is taken at the matrix of the largest cap per row, and then only where the cap is not below the
    value found there (NaN included; everywhere for traces below 10⁻²⁹⁰): no matrix left out can be the largest.
    """
    N, V, r, X = U.shape
    G = U @ np.swapaxes(U, -1, -2)
    g_x = X * _EPS / (1 - X * _EPS)
    tr = _gram_trace(G, X)
    phi = np.sqrt((G * G).sum(axis=(-2, -1)))
    cap = np.sqrt(phi * (1 + 1e-9) + g_x * tr * (1 + 1e-9)) * (1 + 1e-9) + 1e-300
    cap[~(tr >= 1e-290)] = np.inf
    rows = np.arange(N)
    first = np.argmax(cap, axis=1)
    best = _power_from_gram(G[rows, first], X)
    take = ~(cap < best[:, None])
    vals = np.full((N, V), -np.inf)
    vals[take] = _power_from_gram(G[take], X)
    return vals.max(axis=1)


def christoffel_hull(gp: TrigPolyM, reduce: tuple[int, ...] | None = None, settings: BoundSettings = SETTINGS):
    """The arc hull of the Christoffel symbols on their entries with i ≤ j (Γ_kij = Γ_kji), or None when too large.

    Beyond :attr:`~.BoundSettings.hull_max_vertices` vertex tensors, the weakest Bézier axes (by their share of the coefficients,
    up to :attr:`~.BoundSettings.hull_weak_share`) take three points instead of five; ``reduce`` names those axes instead."""
    n = gp.n
    iu, ju = np.triu_indices(n)
    cols = (np.arange(n)[:, None] * n * n + iu[None] * n + ju[None]).ravel()
    # an off-diagonal entry stands for two: scaled by fl(√2) ≥ √2, the unfolding's norms bound the full tensor's
    scale = np.tile(np.where(iu == ju, 1.0, np.nextafter(np.sqrt(2.0), np.inf)), n)
    hull = ArcHull(gp, cols, scale, reduce=reduce or ())
    if (
        reduce is None and hull.nvert > settings.hull_max_vertices
    ):  # the weakest Bézier axes on three points, while that is needed and allowed
        B = np.abs(hull.Bs).sum(axis=1)
        share = [
            float(B[gp.alpha[:, k] != 0].sum() / B.sum()) if kd == "bezier" else np.inf
            for k, kd in enumerate(hull.kinds)
        ]
        weak: list[int] = []
        for k in np.argsort(share, kind="stable"):
            if hull.nvert <= settings.hull_max_vertices or share[k] > settings.hull_weak_share:
                break
            weak.append(int(k))
            hull = ArcHull(gp, cols, scale, reduce=tuple(weak))
    return hull if hull.nvert <= settings.hull_max_vertices else None


def v_unfolding(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Where the unfolding V (rows i, columns (k, j)) of Γ_kij finds its entries among the hull's (k, i ≤ j), and
    which of them are off the diagonal (stored times fl(√2))."""
    iu, ju = np.triu_indices(n)
    pos = np.empty((n, n), dtype=int)
    pos[iu, ju] = pos[ju, iu] = np.arange(len(iu))
    i, k, j = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    return (k * len(iu) + pos[i, j]).reshape(n, n * n), (i != j).reshape(n, n * n)


def c_hull_bound(
    gp: TrigPolyM,
    hull: ArcHull,
    lo: np.ndarray,
    hi: np.ndarray,
    thr: float | None = None,
    settings: BoundSettings = SETTINGS,
) -> tuple[np.ndarray, np.ndarray]:
    """A guaranteed bound per box of max_q ‖Γ(q)(x, y)‖ (unit x, y) from the arc hull, and splitting scores.

    The bound is the largest power-trace bound of an unfolding over the vertex tensors, plus the Frobenius norm
    of the entrywise distance to their convex hull (:meth:`.ArcHull.vertices`) — no remainder: the unfolding U
    (rows k) on every box, and where that exceeds ``thr`` by at most :attr:`~.BoundSettings.hull_v_reach` (default: everywhere)
    also V (rows i, the bound of
    max_x ‖C(q, x)‖_F; the hull's entries divided by their fl(√2), rounded, and the error's norm unchanged since
    fl(√2) ≥ √2), the smaller kept — each is a convex function of the tensor, so its largest vertex value bounds
    it over the hull, and the two maxima may sit at different vertices.

    The score of an axis is how much the head drops when that axis keeps only its two points on the curve
    (:func:`.arc_hull.on_curve`: the box's faces there): the relaxation's share of the bound that splitting
    that axis removes first (zero everywhere when the head sits at a corner of the box; not computed, all zero,
    when ``thr`` is infinite)."""
    N, n = lo.shape[0], gp.n
    C = 0.5 * (lo + hi)
    W = np.nextafter(np.maximum(hi - C, C - lo), np.inf)  # covers [lo, hi] about the rounded centre
    bound, scores = np.empty(N), np.zeros((N, len(gp.dims)))
    vidx, voff = v_unfolding(n)
    div = np.where(voff, hull.scale[vidx], 1.0)
    per = max(1, settings.hull_entries // (hull.nvert * len(hull.cols)))
    for a in range(0, N, per):  # in slices of a few megabytes
        F, err = hull.vertices(C[a : a + per], W[a : a + per])
        e = hull.frobenius(err)
        U = F.reshape(F.shape[0], F.shape[1], n, -1)
        if thr is not None and np.isinf(thr):  # the joint layout: the largest vertex value alone (no V, no scores)
            bound[a : a + per] = power_norm_max(U) * (1 + 1e-12) + e
            continue
        vals = power_norm(U)
        b = vals.max(axis=1) * (1 + 1e-12) + e
        more = np.ones(len(b), dtype=bool) if thr is None else (b > thr) & (b <= settings.hull_v_reach * thr)
        if more.any():
            vv = power_norm(F[more][:, :, vidx] / div) * (1 + 4 * n * _EPS)  # fl(F/s): ε/2 per entry
            bv = vv.max(axis=1) * (1 + 1e-12) + e[more]
            smaller = np.flatnonzero(more)[bv < b[more]]
            vals[smaller] = vv[bv < b[more]]
            b[more] = np.minimum(b[more], bv)
        bound[a : a + per] = b
        grid = vals.reshape((len(b),) + tuple(hull.counts))
        top = vals.max(axis=1)
        for k, kind in enumerate(hull.kinds):
            scores[a : a + per, k] = top - np.take(grid, list(on_curve(kind)), axis=1 + k).reshape(len(b), -1).max(
                axis=1
            )
    return bound, scores


__all__ = [
    "c_hull_bound",
    "christoffel_hull",
    "hull_box_test",
    "hull_scores",
    "mass_hull",
    "power_norm",
    "power_norm_max",
    "v_unfolding",
]

"""The Coriolis bound c of property P3, ‖C(q, x)y‖ ≤ c‖x‖‖y‖: the Christoffel tensor's norm over the ranges.

C(q, x)y = Γ(q)(x, y) with the Christoffel symbols Γ_kij = ½(∂_iM_kj + ∂_jM_ki − ∂_kM_ij), a trigonometric
polynomial of the same kind as M.  Per box (:func:`c_boxes`) the bound is the smaller of the local expansion's
(:func:`c_local_boxes`: unfolding norms, or a sum-of-squares head, at the vertices, plus the rest) and, for wide
boxes, the arc hull's (:func:`.hull.c_hull_bound`); the search (:func:`coriolis_bound`) splits the boxes with the
largest bounds, best first, until the bound is within the goal of the sampled tight constant.
"""

from __future__ import annotations

import time

import numpy as np

from .. import partition
from ..arc_hull import ArcHull
from ..box_pool import BoxPool, check_workers
from ..tensor_norm import QuarticNorm
from ..trig_poly import TrigPolyM
from .hull import c_hull_bound, christoffel_hull
from .layout import Layout, explicit_saving
from .search import (
    BoundResult,
    Evaluator,
    chunks,
    default_budget,
    fit_widths,
    initial_boxes,
    resolve,
    split,
    stopped_note,
    timed_out,
)
from .settings import BoundSettings

_EPS = np.finfo(float).eps


def christoffel_from(Dm, Dr):
    """Γ_kij enclosures (mid, rad) from ∂M/∂q enclosures (n, N, n, n) → (N, n, n, n) indexed [k, i, j]."""
    n = Dm.shape[0]
    # D[i][N, a, b] = ∂M_ab/∂q_i
    mid = np.empty((Dm.shape[1], n, n, n))
    rad = np.empty_like(mid)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                mid[:, k, i, j] = 0.5 * (Dm[i][:, k, j] + Dm[j][:, k, i] - Dm[k][:, i, j])
                rad[:, k, i, j] = 0.5 * (Dr[i][:, k, j] + Dr[j][:, k, i] + Dr[k][:, i, j])
    return mid, np.nextafter(rad * (1 + 8 * _EPS), np.inf)


def tight_at(G: np.ndarray, rng, iters: int = 40) -> np.ndarray:
    """max ‖Γ(x, y)‖ over unit x, y by alternating maximisation, per point; G (N, k, i, j)."""
    N, n = G.shape[0], G.shape[1]
    best = np.zeros(N)
    for _start in range(3):
        z = rng.normal(size=(N, n))
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        for _ in range(iters):
            S = np.einsum("nk,nkij->nij", z, G)
            w, vecs = np.linalg.eigh(S)
            pick = np.argmax(np.abs(w), axis=1)
            x = vecs[np.arange(N), :, pick]
            g = np.einsum("nkij,ni,nj->nk", G, x, x)
            nz = np.linalg.norm(g, axis=1)
            z = g / np.maximum(nz, 1e-300)[:, None]
        best = np.maximum(best, nz)
    return best


def _grams(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Gram matrices of the two unfoldings of Γ (…, k, i, j): U Uᵀ (…, k, l) and V Vᵀ (…, i, a), V (rows i,
    columns (k, j)) gathered once and multiplied by its own transpose."""
    n = F.shape[-1]
    B = F.reshape(-1, n, n * n)
    GU = np.matmul(B, np.swapaxes(B, 1, 2))
    V = np.ascontiguousarray(F.reshape(-1, n, n, n).transpose(0, 2, 1, 3)).reshape(-1, n, n * n)
    GV = np.matmul(V, np.swapaxes(V, 1, 2))
    return GU.reshape(F.shape[:-3] + (n, n)), GV.reshape(F.shape[:-3] + (n, n))


def _norm_up(lam: np.ndarray, n: int) -> np.ndarray:
    """The spectral norm √λ_max of an unfolding from its Gram matrix's computed largest eigenvalue, rounded up."""
    # the Gram matrices' rounding (n² terms per entry, ‖|U|‖ ≤ √n ‖U‖: n³ε relative in λ) and eigvalsh's, doubled
    up = 1 + max(1024, 2 * n**3 + 64) * _EPS
    return np.sqrt(np.maximum(lam, 0.0)) * up + 1e-300


def unfold_norms(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spectral norms of the two unfoldings of Γ (…, k, i, j), rounded up: U (rows k), V (rows (k, j))."""
    GU, GV = _grams(F)
    n = F.shape[-1]
    return _norm_up(np.linalg.eigvalsh(GU)[..., -1], n), _norm_up(np.linalg.eigvalsh(GV)[..., -1], n)


def _largest_eigenvalues(G: np.ndarray) -> np.ndarray:
    """max over axis 1 of the largest computed eigenvalue (``eigvalsh``) of the symmetric G (N, V, r, r), bit for
    bit, with the eigenvalues computed only where they can reach that maximum.

    A computed λ_max is within O(rε)‖G‖ of the exact one (a backward-stable solver), so it stays below
    ``cap`` = ‖G‖_F (1 + 10⁻⁶): the eigenvalues are computed at the matrix of the largest cap per row, and then
    only where the cap is not below the value found there (NaN included).  Sound whatever the solver's error:
    a matrix left out has λ_max(G) ≤ ‖G‖_F below a computed value that the bound takes instead."""
    N, V = G.shape[:2]
    cap = np.sqrt((G * G).sum(axis=(-2, -1))) * (1 + 1e-6)
    cap[~np.isfinite(cap)] = np.inf
    best = np.linalg.eigvalsh(G[np.arange(N), np.argmax(cap, axis=1)])[..., -1]
    take = ~(cap < best[:, None])
    lam = np.full((N, V), -np.inf)
    lam[take] = np.linalg.eigvalsh(G[take])[..., -1]
    return lam.max(axis=1)


def unfold_max(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unfold_norms` of F (N, V, k, i, j), each maximised over the V tensors: (N,) twice, bit for bit
    those maxima (the rounding up is nondecreasing in λ), with fewer eigenvalues (:func:`_largest_eigenvalues`)."""
    GU, GV = _grams(F)
    n = F.shape[-1]
    return _norm_up(_largest_eigenvalues(GU), n), _norm_up(_largest_eigenvalues(GV), n)


def c_boxes(
    gp: TrigPolyM,
    lay: Layout,
    lo: np.ndarray,
    hi: np.ndarray,
    sos=None,
    hull: ArcHull | None = None,
    ratio: np.ndarray | None = None,
    thr: float | None = None,
):
    """Per box, as :func:`c_local_boxes`, and the ratio of the hull's bound to the local one (where only one of
    them was computed, the parent's ``ratio`` carried over).

    With ``hull``, a box wider than :attr:`~.BoundSettings.hull_min_width` (of ``lay.settings``) on some angle
    also gets the arc hull's bound (:func:`.hull.c_hull_bound`) and keeps the smaller.  ``ratio`` (the parent's,
    NaN for unknown) spares one of the two: below :attr:`~.BoundSettings.hull_margin` the hull's alone, above its
    inverse the local one alone; with split vertices (``lay`` not joint: no sums-of-squares head, and dearer than the
    hull) the hull takes every box within its widths, with its second unfolding where the first exceeds ``thr``
    (the threshold the search splits above) by at most :attr:`~.BoundSettings.hull_v_reach`.  A box with the hull's
    bound alone gets the local expansion's splitting scores (with split vertices the hull's, :func:`.hull.c_hull_bound`,
    where those are not all zero), the value attained at its centre
    (:func:`tight_at`: narrower boxes with their multipliers can come close to it, so the plateau stop must
    not take an upper bound there) and its rest +inf (no multiplier is solved for it)."""
    N, n = lo.shape[0], gp.n
    cfg = lay.settings
    if hull is None:
        return (*c_local_boxes(gp, lay, lo, hi, sos), np.full(N, np.nan))
    r = np.full(N, np.nan) if ratio is None else ratio
    W = 0.5 * (hi - lo)[:, gp.dims]
    within = np.all(hull.max_width()[None, :] * (1 - 1e-9) > W, axis=1)
    if lay.joint:
        wide = (W.max(axis=1) > cfg.hull_min_width) & within
    else:  # split vertices have no sums-of-squares head and cost more than the hull: the hull takes what it can
        wide, r = within, np.zeros(N)
    use_hull = wide & ~(r > 1 / cfg.hull_margin)
    use_local = ~wide | ~(r < cfg.hull_margin)
    bound, at_centre, scores, extra = np.full(N, np.inf), np.empty(N), np.empty((N, len(gp.dims))), np.full(N, np.inf)
    centre = np.empty((N, n, n, n))
    out_ratio = np.full(N, np.nan)
    loc = np.flatnonzero(use_local)
    if loc.size:
        s = None if sos is None else (sos[0], sos[1][loc], sos[2][loc], sos[3][loc], sos[4])
        bound[loc], at_centre[loc], scores[loc], centre[loc], extra[loc] = c_local_boxes(gp, lay, lo[loc], hi[loc], s)
    h = np.flatnonzero(use_hull)
    if h.size:
        # the second unfolding and the hull's scores only where the hull takes every box (split vertices): with
        # joint vertices the narrow boxes go to the local expansion, and both cost more than they bring there
        hb, hs = c_hull_bound(gp, hull, lo[h], hi[h], np.inf if lay.joint else thr, cfg)
        hscores = np.zeros((N, len(gp.dims)))
        hscores[h] = hs
        out_ratio[h] = np.where(use_local[h], hb / bound[h], r[h])
        bound[h] = np.minimum(bound[h], hb)
    out_ratio[loc] = np.where(use_hull[loc], out_ratio[loc], r[loc])
    alone = np.flatnonzero(use_hull & ~use_local)
    if alone.size:
        C = 0.5 * (lo[alone] + hi[alone])
        mp, gb = gp.maps(C), gp.gbar(np.nextafter(0.5 * (hi[alone] - lo[alone]), np.inf))
        Bf = gp.Bs.reshape(len(gp.Bs), -1)
        centre[alone] = (gp.weights(mp, lay.constant(len(alone)))[:, 0] @ Bf).reshape(-1, n, n, n)
        at_centre[alone] = tight_at(centre[alone], np.random.default_rng(0), iters=20)
        local = lay.axis_scores(gp, mp, gb, Bf)
        signal = hscores[alone].max(axis=1) > 1e-9 * bound[alone] if not lay.joint else np.zeros(len(alone), bool)
        scores[alone] = np.where(signal[:, None], hscores[alone], local)
    return bound, at_centre, scores, centre, extra, out_ratio


def c_local_boxes(gp: TrigPolyM, lay: Layout, lo: np.ndarray, hi: np.ndarray, sos=None):
    """Per box: a guaranteed bound of max_q ‖Γ(q)(x, y)‖ (unit x, y), the bound at the centre, scores,
    the centre's tensor (M, n, n, n) and the part of the bound outside the vertex head (rest and errors).

    Γ(c + δ) = Γ_sv(s, v) + rest + E with Γ_sv the terms of 1, s and v (affine in (s_i, v_i) on
    each axis).  The head bounds ‖Γ_sv‖ over the box by a convex function at the vertices of the
    triangles of :meth:`Layout.triangle` (``lay.joint``; otherwise the terms of s alone and of v
    alone at their own 2^d vertices, their bounds added): the smaller unfolding norm, and with
    ``sos = (qn, L, rho, use, thr)`` for the boxes ``use`` whose bound exceeds ``thr`` also the sum-of-squares bound of
    :mod:`.tensor_norm` with the box's multiplier L (N, P, P) and its residual rho (N,) — convex in
    Γ for a fixed L, so again maximal at a vertex.  The rest is bounded in the Frobenius norm (which
    dominates every one of these) like the eigenvalue test's.
    """
    N, n = lo.shape[0], gp.n
    C = 0.5 * (lo + hi)
    W = np.nextafter(0.5 * (hi - lo), np.inf)
    mp, gb = gp.maps(C), gp.gbar(W)
    Bf = gp.Bs.reshape(len(gp.Bs), -1)
    w0 = gp.weights(mp, lay.constant(N))
    centre = (w0[:, 0] @ Bf).reshape(N, n, n, n)
    tri = lay.triangle(gp, W) if lay.joint else None
    if tri is not None:  # the terms of 1, s, v at the triangle vertices (see :func:`.eigen.box_test`)
        Fs = lay.joint_vertices(gp, mp, tri, Bf).reshape(N, -1, n, n, n)
        head = np.minimum(*unfold_max(Fs))
    else:
        Fs = (gp.weights(mp, lay.vertex_vectors(gb, 1, True)) @ Bf).reshape(N, -1, n, n, n)
        # the terms of v alone at their own vertices v_i ∈ {0, 1 − cos w_i}
        Fv = ((gp.weights(mp, lay.vertex_vectors(gb, 2, False)) - w0) @ Bf).reshape(N, -1, n, n, n)
        head = np.minimum(*unfold_max(Fs))
        head_v = np.minimum(*unfold_max(Fv))
    hv = head_v if tri is None else 0.0
    uc, vc = unfold_norms(centre)
    at_centre = np.minimum(uc, vc)
    _, rest_w, a_mag = lay.rest_weights(gp, mp, gb, tri)
    norms = np.sqrt((Bf * Bf).sum(axis=1)) * (1 + 4 * Bf.shape[1] * _EPS)
    rest = rest_w @ norms
    rest = rest - explicit_saving(gp, lay, mp, gb, Bf, norms)
    mag = a_mag @ np.abs(Bf)
    err = np.sqrt(((gp.error.reshape(-1)[None, :] + gp.kappa(2 * len(gp.dims)) * _EPS * mag) ** 2).sum(axis=1))
    extra = rest * (1 + 1e-12) + err
    if sos is not None:
        qn, L, rho, use, thr = sos
        idx = np.flatnonzero(use & ((head + hv) * (1 + 1e-12) + extra > thr))
        for s0 in range(0, idx.size, 32):  # in batches of 32 boxes (each 3^d Gram matrices)
            a = idx[s0 : s0 + 32]
            Q, dQ = qn.gram(Fs[a])
            t = qn.bound_sq(Q, dQ, L[a][:, None], rho[a][:, None]).max(axis=1)
            head[a] = np.minimum(head[a], np.sqrt(t) * (1 + 4 * _EPS))
            Qc, dQc = qn.gram(centre[a])
            at_centre[a] = np.minimum(at_centre[a], np.sqrt(qn.bound_sq(Qc, dQc, L[a], rho[a])) * (1 + 4 * _EPS))
    bound = (head + hv) * (1 + 1e-12) + extra
    scores = lay.axis_scores(gp, mp, gb, Bf)
    return bound, at_centre, scores, centre, extra


def _c_hull_text(hull: ArcHull, lay: Layout) -> str:
    if lay.joint:
        return (
            f"boxes wider than {lay.settings.hull_min_width} rad bounded at the vertex tensors of their arc hull "
            f"(rational Bezier control points, power-trace norms), the others "
        )
    reduced = sum(kd == "arc_affine" for kd in hull.kinds)
    points = (
        f"rational Bezier control points, {reduced} weak angle{'s' if reduced > 1 else ''} on three points "
        f"and an error box"
        if reduced
        else "rational Bezier control points"
    )
    return (
        f"boxes within the hull's widths bounded at the {hull.nvert} vertex tensors of their arc hull ({points}; "
        f"power-trace norms of two unfoldings, split where the relaxation costs most), the others "
    )


def coriolis_bound(
    model,
    *,
    workers: int | None = None,
    budget: int | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    samples: int | None = None,
    goal: float | None = None,
    plateau: float | None = None,
    use_hull: bool = True,
    settings: BoundSettings | None = None,
) -> BoundResult:
    """Guaranteed c of property P3 over the ranges (:func:`c_boxes`), with the sampled tight constant.

    ``budget`` counts box evaluations (default: ``coriolis_budget`` of ``settings``, capped by ``coriolis_work``);
    ``seed``, ``samples``, ``goal``, ``plateau``: default ``coriolis_seed``, ``coriolis_samples``,
    ``coriolis_goal``, ``plateau``; ``settings``: a :class:`.BoundSettings` (default :data:`.SETTINGS`);
    ``workers``: processes that evaluate the boxes (default: serial; the same numbers either way,
    :mod:`..box_pool`); ``time_limit``: a wall-clock cap in seconds (a bound it stopped says so).

    Best-first: the boxes with the largest bounds are split (along the axis with the largest
    first- and second-order terms) until the global bound is within ``goal`` of the sampled
    tight constant, or within ``plateau`` of the largest figure at a box centre (a bound there, which splitting
    cannot pass; the value attained there for a box bounded by its arc hull alone), or the budget ends.  Boxes
    above the threshold whose rest is small get their own sum-of-squares multiplier (``sos_per_round`` per
    round, each counted as a box evaluated); their children inherit it, and the ratio of the hull's bound to
    the local one that decides which of the two a box computes (:func:`c_boxes`).  ``use_hull=False``: the
    local expansion alone, as a second method.
    """
    cfg = resolve(settings)
    with BoxPool(check_workers(workers)) as pool:
        t0 = time.perf_counter()
        ev = Evaluator(model)
        ranges = model.joint_ranges()
        n = model.dof
        rng = np.random.default_rng(cfg.coriolis_seed if seed is None else seed)
        Q = rng.uniform(ranges[:, 0], ranges[:, 1], (cfg.coriolis_samples if samples is None else samples, n))
        Dm, Dr = ev.derivatives(Q, Q)
        tight = float(tight_at(christoffel_from(Dm, Dr)[0], rng).max())
        if n == 1:  # M is constant: the Christoffel symbols vanish
            return BoundResult(
                value=0.0,
                attained=0.0,
                guaranteed=True,
                boxes=0,
                seconds=time.perf_counter() - t0,
                method="exact: M is constant (one joint), so C = 0",
            )
        search = _CoriolisSearch(
            model,
            pool,
            cfg,
            t0=t0,
            tight=tight,
            budget=budget,
            time_limit=time_limit,
            goal=cfg.coriolis_goal if goal is None else goal,
            plateau=cfg.plateau if plateau is None else plateau,
            use_hull=use_hull,
        )
        state = search.start()
        if state is None:  # the cap ended the initial grid: no partition is bounded, so nothing is proven
            return BoundResult(
                value=float("nan"),
                attained=tight,
                guaranteed=False,
                boxes=0,
                seconds=time.perf_counter() - t0,
                method=(
                    f"NOT guaranteed: the time limit of {time_limit:g} s ended the initial grid of "
                    f"{search.initial} boxes; tight constant sampled {tight:.6g}"
                ),
            )
        while search.dims:
            grown = search.step(state)
            if grown is None:
                break
            state = grown
        return search.result(state, ev, rng)


def _c_chunk(gp, lay, qn, hull, thr, lo, hi, sos, ratio):
    """:func:`c_boxes` of one chunk, its multipliers ``sos`` = (L, ρ, own) or None (a worker's call)."""
    return c_boxes(gp, lay, lo, hi, None if sos is None else (qn, *sos, thr), hull, ratio, thr)


def _own_multiplier(qn: QuarticNorm, F: np.ndarray) -> tuple[np.ndarray, float]:
    """The multiplier of the sum-of-squares head at the tensor F (n, n, n) of a box centre, and its residual (a
    worker's call: the same solve wherever it runs)."""
    L = qn.multiplier(qn.gram(F)[0])
    return L, qn.residual(L)


class _CoriolisSearch:
    """The state of one Coriolis search: the Christoffel expansion, its layout, hull and quartic norm, the bank of
    multipliers and the counts.  Its boxes are a list of per-box arrays (:meth:`start`): lo, hi, bound, value at the
    centre, scores, centre tensor, rest, multiplier index, own multiplier, hull/local ratio, dyadic codes and the
    ratio given to the box's last evaluation."""

    def __init__(
        self, model, pool: BoxPool, cfg: BoundSettings, *, t0, tight, budget, time_limit, goal, plateau, use_hull
    ):
        self.model, self.pool, self.cfg, self.t0, self.tight = model, pool, cfg, t0, tight
        self.time_limit, self.goal, self.plateau = time_limit, goal, plateau
        self.gp = gp = TrigPolyM(model).christoffel()
        self.lay = lay = Layout(gp, "joint" if len(gp.dims) <= cfg.joint_c_max_dims else "split", settings=cfg)
        self.qn = qn = QuarticNorm(model.dof) if lay.joint else None
        self.hull = hull = christoffel_hull(gp, settings=cfg) if use_hull else None
        self.dims = gp.dims
        if budget is None:
            budget = default_budget(
                cfg.coriolis_budget,
                cfg.coriolis_work,
                lay,
                len(gp.Bs),
                None if lay.joint else hull,
                cfg.c_hull_work_share,
            )
        self.budget = budget
        self.thr = tight / goal
        self.P = qn.P if qn is not None else 1
        self.bank = np.zeros((16, self.P, self.P))  # the multipliers, bank[lid]; their residuals in rbank
        self.rbank = np.zeros(16)
        self.nbank = 0
        self.sdps = 0
        pool.bind({"c": _c_chunk, "sdp": _own_multiplier}, {"c": (gp, lay, qn, hull, self.thr), "sdp": (qn,)})
        self.deadline = None if time_limit is None else t0 + time_limit
        self.evaluated, self.stopped, self.initial = 0, False, 0

    def run(self, lo, hi, lid, ratio):
        """The six per-box outputs of :func:`c_boxes`, or None when the time limit ends the evaluation first."""
        L, rho = self.bank[np.maximum(lid, 0)], self.rbank[np.maximum(lid, 0)]
        spans = self.pool.spans(chunks(self.gp, self.lay, lo.shape[0]))
        out = self.pool.run(
            "c",
            [
                (lo[a:b], hi[a:b], None if self.qn is None else (L[a:b], rho[a:b], lid[a:b] >= 0), ratio[a:b])
                for a, b in spans
            ],
            self.deadline,
        )
        if len(out) < len(spans):
            return None
        return [np.concatenate([o[i] for o in out]) for i in range(6)]

    def start(self):
        """The initial grid, evaluated, with its own multipliers: the boxes' state, or None when the time limit
        ended the grid's evaluation."""
        cfg, dims, hull = self.cfg, self.dims, self.hull
        ranges = self.model.joint_ranges()
        if hull is not None and not self.lay.joint:  # a coarse grid within the hull's widths (the split vertices
            # are its fallback only; the hull needs no narrow start)
            lo, hi, cd, self.pers = initial_boxes(ranges, dims, cfg.initial_boxes)
            lo, hi, cd = fit_widths(lo, hi, dims, hull.max_width(), cd)
        else:
            lo, hi, cd, self.pers = initial_boxes(
                ranges, dims, cfg.initial_boxes, width=cfg.c_initial_width, cap=self.budget // 2
            )
        self.initial = N = lo.shape[0]
        lid = np.full(N, -1)
        res = self.run(lo, hi, lid, np.full(N, cfg.hull_prior))
        if res is None:
            return None
        state = [lo, hi, *res[:5], lid, np.zeros(N, dtype=bool), res[5], cd, np.full(N, cfg.hull_prior)]
        self.evaluated = N
        self.evaluated += self.own_multipliers(state, np.arange(N))
        return state

    def own_multipliers(self, state, fresh) -> int:
        """Own multipliers (an SDP at the centre) for the fresh boxes still above the threshold whose rest is
        small enough for the head to matter, the largest bounds first; those boxes are evaluated again.  Returns
        how many were solved for (each counts as a box evaluated)."""
        qn, thr = self.qn, self.thr
        bound, _, _, Fc, extra, lid, own = state[2:9]
        cand = fresh[(bound[fresh] > thr) & ~own[fresh] & (extra[fresh] < self.cfg.sos_rest_share * thr)]
        cand = cand[np.argsort(-bound[cand])][: self.cfg.sos_per_round]
        if qn is None or not cand.size:
            return 0
        inherited = lid[cand].copy()
        # one SDP per box, on the workers; those the time limit stops keep their bounds (and inherited multipliers)
        solved = self.pool.run("sdp", [(Fc[i],) for i in cand], self.deadline)
        cand = cand[: len(solved)]
        for i, (L, rho) in zip(cand, solved):
            if self.nbank == len(self.bank):
                self.bank = np.concatenate([self.bank, np.zeros_like(self.bank)])
                self.rbank = np.concatenate([self.rbank, np.zeros_like(self.rbank)])
            self.bank[self.nbank], self.rbank[self.nbank] = L, rho
            lid[i], own[i] = self.nbank, True
            self.nbank += 1
        self.sdps += cand.size
        res = self.run(state[0][cand], state[1][cand], lid[cand], state[9][cand]) if cand.size else None
        if res is None:  # stopped: these boxes keep their bounds (and the multipliers those were computed with)
            lid[cand], own[cand] = inherited[: cand.size], False
            return cand.size
        for k in range(5):
            state[2 + k][cand] = res[k]
        state[11][cand] = state[9][cand]  # the ratio this evaluation was given
        state[9][cand] = res[5]
        return cand.size

    def step(self, state):
        """One round: the boxes with the largest bounds split and evaluated; None when the search stops (the goal,
        the plateau, the budget or the time limit reached, or no box above the threshold)."""
        lo, hi, bound, centre, scores = state[:5]
        glob = float(bound.max())
        self.stopped = timed_out(self.t0, self.time_limit)
        top = float(centre.max())
        if (
            self.tight >= self.goal * glob
            or glob <= self.plateau * top
            or self.evaluated >= self.budget
            or self.stopped
        ):
            return None
        order = np.argsort(-bound)
        take = order[
            : min(self.cfg.c_split_per_round, max(1, len(order) // 4), max(1, (self.budget - self.evaluated) // 2))
        ]
        take = take[bound[take] > max(self.thr, self.plateau * top)]
        if not take.size:
            return None
        keep = np.ones(len(bound), dtype=bool)
        keep[take] = False
        k = np.array(self.dims)[np.argmax(scores[take], axis=1)]
        clo, chi, ccd = split(lo[take], hi[take], k, state[10][take], self.dims)
        clid = np.concatenate([state[7][take], state[7][take]])  # children inherit the parent's multiplier
        # and its ratio, drifted towards the local expansion (whose remainder shrinks faster with the width),
        # so that a few splits on both are measured again
        cratio = np.concatenate([state[9][take], state[9][take]]) * self.cfg.hull_drift
        res = self.run(clo, chi, clid, cratio)
        if res is None:  # stopped within the round: the parents stand (their bounds hold), the children are dropped
            self.stopped = True
            return None
        child = [clo, chi, *res[:5], clid, np.zeros(len(clid), dtype=bool), res[5], ccd, cratio]
        self.evaluated += clo.shape[0]
        state = [np.concatenate([a[keep], b]) for a, b in zip(state, child)]
        self.evaluated += self.own_multipliers(state, np.arange(int(keep.sum()), len(state[0])))
        return state

    def result(self, state, ev: Evaluator, rng) -> BoundResult:
        """The bound (the largest leaf's), the tight constant raised by the best centres, and the partition."""
        lo, hi, bound, centre = state[:4]
        # the centres are states too: the tight constant there is a value attained
        best = np.argsort(-centre)[:64]
        Cb = 0.5 * (lo[best] + hi[best])
        Db, Dbr = ev.derivatives(Cb, Cb)
        tight = max(self.tight, float(tight_at(christoffel_from(Db, Dbr)[0], rng).max()))
        seconds = time.perf_counter() - self.t0
        upper = float(bound.max())
        used, lids = np.unique(state[7], return_inverse=True)  # the multipliers the leaves use, renumbered
        keep = used >= 0
        lids = np.where(state[7] >= 0, np.cumsum(keep)[lids.ravel()] - 1, -1)
        proof = partition.proof_record(
            self.pers,
            state[10],
            lid=lids,
            ratio=state[11],
            bound=bound,
            multipliers=self.bank[used[keep]].reshape(int(keep.sum()), self.P * self.P),
            thr=np.array([self.thr]),
            hull=np.array([int(self.hull is not None)]),
        )
        return BoundResult(
            value=upper,
            attained=tight,
            guaranteed=True,
            boxes=self.evaluated,
            seconds=seconds,
            proof=proof,
            method=(
                f"guaranteed: max over q of the Christoffel tensor's norm, branch and bound on its exact "
                f"trigonometric expansion ({self.evaluated} boxes): "
                + (_c_hull_text(self.hull, self.lay) if self.hull is not None else "")
                + "by vertex enumeration with unfolding norms"
                + (
                    f" and a sums-of-squares certificate ({self.sdps} solved multipliers)"
                    if self.qn is not None
                    else ""
                )
                + f"; the largest figure at a box centre is {float(centre.max()):.6g}; tight constant "
                f"sampled {tight:.6g}"
                f"{stopped_note(self.stopped)}"
            ),
        )


__all__ = [
    "c_boxes",
    "c_local_boxes",
    "christoffel_from",
    "coriolis_bound",
    "tight_at",
    "unfold_max",
    "unfold_norms",
]

"""Guaranteed bounds ρ^m ≤ λ(M(q)) ≤ ρ^M (P1) and ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (P3) over the joint ranges.

Method: branch and bound over boxes of q (joint limits; one turn for revolute joints, whose
dynamics are 2π-periodic; q₁ never enters M) on the *exact* expansion of M of
:mod:`.trig_poly` — a trigonometric polynomial of degree ≤ 2 per revolute joint (a polynomial
of degree ≤ 2 per prismatic one) whose fitting error is enclosed by interval arithmetic — with
a test per box that is a proof.  About a box centre c with half-widths w,

    M(c + δ) = Σ_γ B'_γ Π_i g_{γ_i}(δ_i),   g = (1, s, v, sv, v²),  s = sin δ ∈ [−sin w, sin w],
                                             v = 1 − cos δ ∈ [0, 1 − cos w].

Eigenvalue bounds (:func:`_box_test`).  With X = L⁻¹ for L Lᵀ = M(c) − tI (tI − M(c) for
ρ^M) the congruence X(M(c + δ) − tI)Xᵀ is split into

- the terms built from 1, s and v alone: affine in (s_i, v_i) on each axis (sv is not among
  them), so, with each (s_i, v_i) relaxed to a triangle that contains its arc
  (:meth:`_Layout.triangle`), λ_min over the box is attained at one of the 3^d vertices of the
  product of triangles (λ_min is concave along each axis' pair), and positive definiteness is
  proven there by a floating-point Cholesky with Rump's margin; for a large support the
  s-terms and the v-terms take 2^d vertices each instead (``JOINT_VERTEX_WORK``);
- the rest (sv, v², …: third order and higher), bounded by Σ_α ‖X B_α Xᵀ‖ times an exact
  majorant of its weights, the low-order terms taken one by one;
- the fitting error and all rounding, bounded entrywise and carried through |X|.

Congruence keeps inertia, so a pass proves M(q) ≻ tI on the box.  Measuring the perturbation
in the metric of M(c) − tI lets a box far from the minimiser pass although M varies a lot in
directions that do not change λ_min — which a Weyl bound Σ L_k w_k cannot see — and the
vertex enumeration keeps the first- and second-order terms exact, so boxes stay wide.  The
target t is a fraction (:data:`LEVELS`) of the extreme found by sampling and local
minimisation; when the budget cannot finish it, the open boxes are retried lower.

Where M's arc hull (:mod:`.arc_hull`) is affordable, a box within its widths is tested on the hull's
vertex matrices instead (:func:`_hull_box_test`): M over the box is a convex combination of them up to
an entrywise error, so λ_min ≥ the smallest at a vertex, with no remainder at all.  That keeps the
wide boxes: on the Panda at half-width 0.2 the local test proves nothing while the hull's is within 0.98
of the box's sampled minimum (0.3: 0.97), and at 0.5 its λ_max is within 0.96 against 0.41.

Coriolis bound (:func:`_c_boxes`).  The Christoffel symbols Γ_kij = ½(∂_iM_kj + ∂_jM_ki − ∂_kM_ij)
are a polynomial of the same kind; C(q, x)y = Γ(x, y) and ‖Γ(x, y)‖ ≤ ‖U‖₂‖x‖‖y‖ for the
unfolding U (n × n², rows k) and ≤ ‖V‖₂‖x‖‖y‖ for V (n² × n, columns i).  Both norms are convex,
so over the multi-affine part their maxima are at vertices; the rest is bounded in the
Frobenius norm.  The unfolding norms exceed the tight constant by 10–20 % on the example robots,
which no splitting removes; where that matters (the boxes still above the threshold) the head is
the sum-of-squares bound of :mod:`.tensor_norm` instead, with a multiplier solved for at the box
centre (inherited by the children) — exact at every configuration tried, and convex in Γ for a
fixed multiplier, so again maximal at a vertex.  The local expansion's remainder grows fast with
the width (on the UR5 its bound over the centre value is 4.0 at a half-width of 0.52 against 1.4 at
0.26), so a box wider than :data:`HULL_MIN_WIDTH` takes its bound from the arc hull of
:mod:`.arc_hull` instead: Γ over the whole box lies in the convex hull of a few vertex tensors
(rational Bézier control points of each angle's harmonics), with no remainder (1.7 at 0.52).  Beyond five
angles (the Panda) the vertices are enumerated for s and v apart, without a sums-of-squares head, and cost more
than the hull, which then takes every box within its widths: its weakest angle on three points and an error box
(:data:`HULL_WEAK_SHARE`), both unfoldings near the threshold, and the split along the angle whose off-curve
control points carry the head (:func:`_c_hull_bound`).  The
sampled value beside it is the largest ‖Γ(x, y)‖ found with unit x, y (alternating maximisation),
a lower bound of the tight constant.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from . import newton_euler as ne, partition
from .arc_hull import ArcHull, on_curve
from .box_pool import BoxPool, check_workers
from .dual import Dual, dual_ops
from .intervals import (
    INTERVAL_OPS,
    Interval,
    matrix_enclosure,
    positive_definite as _positive_definite,
    positive_definite_packed as _positive_definite_packed,
)
from .tensor_norm import QuarticNorm
from .trig_poly import TrigPolyM, product_grid

_EPS = np.finfo(float).eps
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


class _Evaluator:
    """M and ∂M/∂q at sampled points, straight from the recursions (the values the bounds are compared with)."""

    def __init__(self, model):
        self.model = model
        self.data, self.vals, self.flags = model.data, model.param_values, model.flags
        self.n = model.dof

    def point(self, Q: np.ndarray) -> np.ndarray:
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


def _sym_norm(A: np.ndarray) -> np.ndarray:
    """Spectral norms of a batch of symmetric matrices, rounded up."""
    ev = np.linalg.eigvalsh(A)
    return np.abs(ev).max(axis=-1) * (1 + 64 * _EPS) + 1e-300


class _Layout:
    """Vertex sets and local-basis selectors of one expansion (see :func:`_box_test`)."""

    def __init__(self, tp: TrigPolyM, mode: str | None = None, explicit_order: int = 4):
        d = len(tp.dims)
        self.d = d
        self.sizes = tp.sizes
        self.bits = product_grid([2] * d)
        #: triangle vertices over (s, v) on every axis when affordable (3^d of them), else s and v apart
        if mode is None:
            mode = "joint" if 3**d * len(tp.Bs) <= JOINT_VERTEX_WORK else "split"
        self.mode = mode
        self.joint = mode == "joint"
        # the rest's terms of order 3 and 4 (s = δ: 1, v = δ²: 2, sv: 3, v²: 4), kept exactly
        grid = product_grid(tp.sizes)
        order = grid.sum(axis=1)
        if mode == "joint":
            inside = np.all(grid <= 2, axis=1)
        else:
            inside = np.all(grid <= 1, axis=1) | np.all((grid == 0) | (grid == 2), axis=1)
        self.explicit = grid[~inside & (order <= explicit_order)]

    def triangle(self, tp: TrigPolyM, W: np.ndarray) -> list[np.ndarray]:
        """Per axis (N, 3, 2): the (s, v) vertices of a triangle that contains the box's arc.

        Revolute, w ≤ π/3: the arc {(sin δ, 1 − cos δ) : |δ| ≤ w} is convex, so it lies above its
        tangents at δ = ±w, which meet at (0, −v̄/cos w), and below v = v̄: the triangle
        (0, −v̄/cos w), (±s̄, v̄).  Wider (w > π/3): a triangle around the rectangle
        [−s̄, s̄] × [0, v̄], (0, −v̄), (±2s̄, v̄).  Prismatic: the parabola (δ, δ²) in
        (0, −w²), (±w, w²).  Coordinates rounded outwards.
        """
        out = []
        for i, pri in zip(tp.dims, tp.prismatic):
            w = W[:, i]
            if pri:
                sb, vb, apex = w, w * w, -w * w
            else:
                sb = np.sin(np.minimum(w, np.pi / 2))
                vb = 1 - np.cos(np.minimum(w, np.pi))
                narrow = w <= np.pi / 3
                apex = np.where(narrow, -vb / np.cos(np.minimum(w, np.pi / 3)), -vb)
                sb = np.where(narrow, sb, 2 * sb)
            up = 1 + 16 * _EPS
            sb, vb, apex = (
                np.nextafter(sb * up, np.inf),
                np.nextafter(vb * up, np.inf),
                np.nextafter(apex * up, -np.inf),
            )
            V = np.zeros((len(w), 3, 2))
            V[:, 0, 1] = apex
            V[:, 1, 0], V[:, 1, 1] = sb, vb
            V[:, 2, 0], V[:, 2, 1] = -sb, vb
            out.append(V)
        return out

    def joint_vertices(self, tp: TrigPolyM, mp, tri: list[np.ndarray], Kf: np.ndarray) -> np.ndarray:
        """Σ_α K_α Π_i (A_i g_i)[α_i] over the terms of 1, s, v at all 3^d triangle vertices, (M, 3^d, X).

        That part is affine in (s_i, v_i) on each axis (no s_i v_i product: sv is in the rest),
        so it is fixed by its 3^d coefficients of Π_i {1, s_i, v_i}, computed over the support;
        the vertex values follow by the per-axis map (1, s, v) of :meth:`triangle` (C order, the
        first axis slowest).  ``Kf``: the coefficients per box (M, S, X), or shared by all boxes (S, X).
        """
        d = self.d
        M = tri[0].shape[0] if tri else 1
        trits = product_grid([3] * d)
        vecs = []
        for k, p in enumerate(self.sizes):
            vec = np.zeros((M, len(trits), p))
            for c in range(3):
                vec[:, trits[:, k] == c, c] = 1.0
            vecs.append(vec)
        Wt = tp.weights(mp, vecs)
        if Kf.ndim == 2:  # coefficients shared by all boxes: one product
            T = (Wt.reshape(-1, Wt.shape[-1]) @ Kf).reshape((M,) + (3,) * d + (Kf.shape[-1],))
        else:
            T = (Wt @ Kf).reshape((M,) + (3,) * d + (Kf.shape[-1],))
        for k, V in enumerate(tri):
            Vmap = np.concatenate([np.ones((M, 3, 1)), V], axis=2)  # rows: vertex q → (1, s_q, v_q)
            T = np.moveaxis(T, 1 + k, -1)
            T = T @ np.swapaxes(Vmap, 1, 2).reshape((M,) + (1,) * (T.ndim - 3) + (3, 3))
            T = np.moveaxis(T, -1, 1 + k)
        return T.reshape(M, 3**d, Kf.shape[-1])

    def vertex_vectors(self, gb: list[np.ndarray], which: int, signed: bool) -> list[np.ndarray]:
        """Per axis (N, V, p): the local vectors e₀ + x e_which at every vertex of the box.

        ``signed``: x = ±ḡ (s or δ, a symmetric range); otherwise x ∈ {0, ḡ} (v or δ², nonnegative).
        """
        out = []
        for k, (g, p) in enumerate(zip(gb, self.sizes)):
            N = g.shape[0]
            bit = self.bits[:, k]
            x = (
                (2.0 * bit - 1.0)[None, :] * g[:, which : which + 1]
                if signed
                else bit[None, :] * g[:, which : which + 1]
            )
            vec = np.zeros((N, len(bit), p))
            vec[:, :, 0] = 1.0
            vec[:, :, which] = x
            out.append(vec)
        return out

    def constant(self, N: int) -> list[np.ndarray]:
        """The local vector e₀ (the function 1) on every axis, (N, 1, p)."""
        out = []
        for p in self.sizes:
            e = np.zeros((N, 1, p))
            e[:, :, 0] = 1.0
            out.append(e)
        return out

    def rest_weights(self, tp: TrigPolyM, mp, gb: list[np.ndarray], tri: list[np.ndarray] | None):
        """Weight majorants over the support, (M, S) each: all terms (a_all), the terms outside the vertex part
        (the rest, by inclusion–exclusion over the per-axis sums, with its subtraction's rounding), and the
        magnitude the rounding bound takes (the triangle vertices reach |s| ≤ 2ḡ_s, |v| ≤ max(ḡ_v, |apex|))."""
        a_all = tp.weights(mp, [g[:, None, :] for g in gb], absolute=True)[:, 0]
        if self.joint:
            assert tri is not None
            rest_w = np.maximum(a_all - tp.weights(mp, self.masked(gb, (0, 1, 2)), absolute=True)[:, 0], 0.0)
            gr = [g.copy() for g in gb]
            for g, V in zip(gr, tri):
                g[:, 1], g[:, 2] = np.abs(V[:, :, 0]).max(axis=1), np.abs(V[:, :, 1]).max(axis=1)
            a_mag = np.maximum(a_all, tp.weights(mp, [g[:, None, :] for g in gr], absolute=True)[:, 0])
        else:
            a_s = tp.weights(mp, self.masked(gb, (0, 1)), absolute=True)[:, 0]
            a_v = tp.weights(mp, self.masked(gb, (0, 2)), absolute=True)[:, 0]
            a_0 = tp.weights(mp, self.masked(gb, (0,)), absolute=True)[:, 0]
            rest_w = np.maximum(a_all - a_s - a_v + a_0, 0.0)
            a_mag = a_all
        return a_all, rest_w + 4 * (self.d + 2) * _EPS * a_all, a_mag

    def axis_scores(self, tp: TrigPolyM, mp, gb: list[np.ndarray], Kf: np.ndarray) -> np.ndarray:
        """Which axis to split, (M, d): the Frobenius sizes of each axis' first- and second-order terms alone.

        ``Kf``: the coefficients per box (M, S, X), or shared by all boxes (S, X)."""
        M = gb[0].shape[0]
        scores = np.zeros((M, self.d))
        for k in range(self.d):
            for which in (1, 2):
                vec = self.constant(M)
                e = np.zeros((M, 1, self.sizes[k]))
                e[:, 0, which] = gb[k][:, which]
                vec[k] = e
                w = tp.weights(mp, vec)[:, 0]
                Gk = np.einsum("ms,msx->mx", w, Kf) if Kf.ndim == 3 else w @ Kf
                scores[:, k] += np.sqrt((Gk * Gk).sum(axis=1))
        return scores

    @staticmethod
    def masked(gb: list[np.ndarray], keep: tuple[int, ...]) -> list[np.ndarray]:
        """ḡ with the local functions outside ``keep`` set to 0, as (N, 1, p) vectors."""
        out = []
        for g in gb:
            m = np.zeros_like(g)
            m[:, list(keep)] = g[:, list(keep)]
            out.append(m[:, None, :])
        return out


def _explicit_saving(tp: TrigPolyM, lay: _Layout, mp, gb, Kf: np.ndarray, Knorm: np.ndarray) -> np.ndarray:
    """How much the rest's majorant Σ_α ‖K_α‖ Π|A|ḡ overstates its low-order terms (``lay.explicit``), taken
    term by term as ḡ_γ ‖Σ_α K_α Π A‖ (Frobenius); ``Kf`` (M, S, X) may be shared by all boxes (S, X)."""
    if not len(lay.explicit):
        return np.zeros(gb[0].shape[0])
    Wt = Wa = None
    for (A, Aa), col, gk in zip(mp, tp.alpha.T, lay.explicit.T):
        f, fa = A[:, col][:, :, gk], Aa[:, col][:, :, gk]  # (M, S, E)
        Wt, Wa = (f, fa) if Wt is None or Wa is None else (Wt * f, Wa * fa)
    assert Wt is not None and Wa is not None  # the support has at least one axis here
    gbar_e = np.ones((gb[0].shape[0], len(lay.explicit)))
    for k, g in enumerate(gb):
        gbar_e = gbar_e * g[:, lay.explicit[:, k]]
    Ke = np.einsum("mse,msx->mex", Wt, Kf) if Kf.ndim == 3 else np.einsum("mse,sx->mex", Wt, Kf)
    exact = gbar_e * np.sqrt((Ke * Ke).sum(axis=2)) * (1 + 4 * Ke.shape[2] * _EPS)
    majorant = gbar_e * (np.einsum("mse,ms->me", Wa, Knorm) if Knorm.ndim == 2 else np.einsum("mse,s->me", Wa, Knorm))
    return (majorant - exact).sum(axis=1) * (1 - 1e-10)


def _box_test(tp: TrigPolyM, lay: _Layout, lo: np.ndarray, hi: np.ndarray, t, side: str):
    """The module docstring's certificate of sgn·(M(q) − tI) ≻ 0 on every box: (passes, splitting scores).

    With X = L⁻¹ for L Lᵀ = sgn(M(c) − tI) and K_α = sgn X B_α Xᵀ, the congruence
    X sgn(M(c+δ) − tI) Xᵀ is, in the local basis, a vertex part plus the rest plus X E Xᵀ.
    ``lay.joint``: the vertex part is every term of 1, s and v (affine in (s_i, v_i) per axis),
    proven positive definite at the 3^d triangle vertices by Cholesky.  Otherwise it is F_s(s) +
    G_v(v): the terms of 1 and s (multi-affine in s, smallest eigenvalue at a vertex
    s_i = ±sin w_i) and those of v alone without v² (multi-affine in v, zero at v = 0: vertices
    v_i ∈ {0, 1 − cos w_i}).  The rest (sv, v² and mixed terms: third order and higher) is bounded
    by Σ_α ‖K_α‖ times its weight majorant.  Prismatic axes use δ for s and δ² for v.
    """
    N, n = lo.shape[0], tp.n
    t = np.broadcast_to(np.asarray(t, dtype=float), (N,))
    passes = np.zeros(N, dtype=bool)
    scores = np.zeros((N, len(tp.dims)))
    ce = _centre(tp, lay, lo, hi, t, side)
    if ce is None:
        return passes, scores
    idx, mp, gb, X, Kf = ce.idx, ce.mp, ce.gb, ce.X, ce.Kf
    sgn = 1.0 if side == "min" else -1.0
    I = np.eye(n)
    A0i, ti = ce.A0, t[idx]
    XT, Xa = np.swapaxes(X, 1, 2), np.abs(X)
    XXT = sgn * ti[:, None, None] * (X @ XT)

    def combine(wts):  # (M, V, S) → (M, V, n, n)
        return (wts @ Kf).reshape(wts.shape[0], wts.shape[1], n, n)

    tri = lay.triangle(tp, ce.W) if lay.joint else None
    if tri is not None:  # all terms of 1, s, v: affine in (s_i, v_i) per axis, at the 3^d triangle vertices
        Fs = lay.joint_vertices(tp, mp, tri, Kf).reshape(len(idx), -1, n, n) - XXT[:, None]
        worst = None  # proven below by Cholesky at every vertex
    else:
        Fs = combine(tp.weights(mp, lay.vertex_vectors(gb, 1, True))) - XXT[:, None]
        wv = tp.weights(mp, lay.vertex_vectors(gb, 2, False)) - ce.w0[:, None, :]
        worst = np.linalg.eigvalsh(Fs)[:, :, 0].min(axis=1)
        worst += np.minimum(np.linalg.eigvalsh(combine(wv))[:, :, 0].min(axis=1), 0.0)
    _, rest_w, a_mag = lay.rest_weights(tp, mp, gb, tri)
    Knorm = np.sqrt((Kf * Kf).sum(axis=2)) * (1 + 4 * n * _EPS)
    rest = (rest_w * Knorm).sum(axis=1)
    rest = rest - _explicit_saving(tp, lay, mp, gb, Kf, Knorm)
    # fitting error of M and the rounding of everything above, in the metric of X
    mag = np.einsum("ns,sab->nab", a_mag, np.abs(tp.Bs))
    Err = tp.error + tp.kappa(2 * len(tp.dims) if lay.joint else 0) * _EPS * (mag + np.abs(ti)[:, None, None] * I)
    slack = _sym_norm(Xa @ Err @ np.swapaxes(Xa, 1, 2))
    P = X @ A0i @ XT - I  # X A0 Xᵀ is I up to rounding; its deviation is part of F_s already
    scale = 1.0 + np.abs(Fs).max(axis=(1, 2, 3)) + np.sqrt((P * P).sum(axis=(1, 2)))
    need = rest * (1 + 1e-12) + slack + 32 * n * _EPS * scale + 1e-12
    if worst is None:
        passes[idx] = _positive_definite(Fs, np.broadcast_to(need[:, None], Fs.shape[:2])).all(axis=1)
    else:
        passes[idx] = worst > need
    scores[idx] = lay.axis_scores(tp, mp, gb, Kf)
    return passes, scores


#: The eigenvalue bounds take a box's test from the arc hull of M (:mod:`.arc_hull`) when its vertex matrices stay
#: within this many entries per box (the Panda: 15,625 vertices × 28 entries) and the box within the hull's widths.
MASS_HULL_ENTRIES = 500_000
#: vertex matrices per slice of the hull's Cholesky (2,048 Panda matrices: 460 kB)
PD_CHUNK = 2048


def _mass_hull(tp: TrigPolyM) -> ArcHull | None:
    """The arc hull of M on its entries with i ≤ j, or None when its vertex matrices are too many."""
    iu, ju = np.triu_indices(tp.n)
    hull = ArcHull(tp, iu * tp.n + ju)
    return hull if hull.nvert * len(hull.cols) <= MASS_HULL_ENTRIES else None


@dataclass
class _Centre:
    """What both eigenvalue box tests take from the centres c, for the boxes ``idx`` where
    sgn(M(c) − tI) ≻ 0 (a box can pass only there); every other field is of those boxes only."""

    idx: np.ndarray
    W: np.ndarray  # half-widths, rounded up
    mp: list  # the maps A_i about c (:meth:`.TrigPolyM.maps`)
    gb: list  # the local basis' bounds ḡ
    w0: np.ndarray  # M(c) = Σ_α w0_α B_α
    A0: np.ndarray  # sgn(M(c) − tI)
    X: np.ndarray  # L⁻¹ for L Lᵀ = A0
    Kf: np.ndarray  # K_α = sgn X B_α Xᵀ, (M, S, n²)


def _centre(tp: TrigPolyM, lay: _Layout, lo: np.ndarray, hi: np.ndarray, t: np.ndarray, side: str) -> _Centre | None:
    """The centre part of :func:`_box_test` and :func:`_hull_box_test` (None when no centre clears t)."""
    N, n = lo.shape[0], tp.n
    C = 0.5 * (lo + hi)
    W = np.nextafter(0.5 * (hi - lo), np.inf)
    mp = tp.maps(C)
    gb = tp.gbar(W)
    sgn = 1.0 if side == "min" else -1.0
    w0 = tp.weights(mp, lay.constant(N))[:, 0]
    A0 = sgn * (np.einsum("ns,sab->nab", w0, tp.Bs) - t[:, None, None] * np.eye(n))
    idx = np.flatnonzero(np.linalg.eigvalsh(A0)[:, 0] > 0)
    if not idx.size:
        return None
    X = np.linalg.inv(np.linalg.cholesky(A0[idx]))
    K = sgn * np.einsum("nab,sbc,ndc->nsad", X, tp.Bs, X, optimize=True)  # (M, S, n, n)
    return _Centre(
        idx=idx,
        W=W[idx],
        mp=[(A[idx], Aa[idx]) for A, Aa in mp],
        gb=[g[idx] for g in gb],
        w0=w0[idx],
        A0=A0[idx],
        X=X,
        Kf=K.reshape(len(idx), len(tp.Bs), n * n),
    )


def _hull_box_test(tp: TrigPolyM, lay: _Layout, hull: ArcHull, lo: np.ndarray, hi: np.ndarray, t, side: str):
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
    ce = _centre(tp, lay, lo, hi, t, side)  # the splitting scores are the local expansion's, in the metric of X
    if ce is None:
        return passes, scores
    idx = ce.idx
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
    for a in range(0, M * V, PD_CHUNK):  # in slices that stay in cache
        b = min(M * V, a + PD_CHUNK)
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
    scores[idx] = _hull_scores(hull, ok_v, scores[idx])
    return passes, scores


#: a hull box is split along the axis whose interior control points fail most often beyond its end points, once
#: that excess is at least this share of the box's failure rate (below it, along the local expansion's choice)
HULL_GAP = 0.5


def _hull_scores(hull: ArcHull, ok_v: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Splitting scores of hull boxes from where their vertex matrices fail (ok_v: (M, V)).

    A vertex whose every index is an end point (:func:`.arc_hull.on_curve`) is M at a corner of the box; the
    other control points lie off the arc.  Along an axis whose interior points fail more often than its end points, the hull's relaxation is
    what fails: halving that axis shrinks its control polygon fourfold.  Where no axis shows such an excess
    (:data:`HULL_GAP`; every vertex fails, or M fails near a face), the local expansion's scores stand.
    """
    M = ok_v.shape[0]
    fail = (~ok_v).reshape((M,) + tuple(hull.counts)).astype(float)
    d = len(hull.counts)
    gap = np.empty((M, d))
    for k, kind in enumerate(hull.kinds):
        f = fail.mean(axis=tuple(a + 1 for a in range(d) if a != k))  # (M, count)
        ends = list(on_curve(kind))
        gap[:, k] = np.delete(f, ends, axis=1).mean(axis=1) - f[:, ends].mean(axis=1)
    use = gap.max(axis=1) >= HULL_GAP * fail.reshape(M, -1).mean(axis=1)
    out = local.copy()
    out[use] = gap[use]
    return out


def _sample_extreme(
    ev: _Evaluator, ranges: np.ndarray, side: str, *, samples: int, seed: int
) -> tuple[float, np.ndarray]:
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    n = ranges.shape[0]
    Q = rng.uniform(ranges[:, 0], ranges[:, 1], (samples, n))
    lam = np.linalg.eigvalsh(ev.point(Q))
    vals = lam[:, 0] if side == "min" else -lam[:, -1]
    order = np.argsort(vals)[:4]
    best, best_q = float(vals[order[0]]), Q[order[0]]

    def f(x):
        l = np.linalg.eigvalsh(ev.point(x[None, :]))[0]
        return float(l[0] if side == "min" else -l[-1])

    for i in order:
        res = minimize(f, Q[i], method="L-BFGS-B", bounds=list(map(tuple, ranges)), options={"maxiter": 60})
        if res.fun < best:
            best, best_q = float(res.fun), res.x
    return (best if side == "min" else -best), best_q


def _initial_boxes(ranges: np.ndarray, dims: list[int], target: int = 256, width: float | None = None, cap: int = 0):
    """A uniform grid of about ``target`` boxes over the ranges; with ``width``, an axis whose half-width would
    exceed 1.5·width is cut into boxes of half-width ≤ width instead, as far as the grid stays within ``cap``
    boxes (the axes refined in turn, the widest first)."""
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


def _split(lo, hi, k, codes=None, dims=None):
    """The boxes bisected along the joints ``k`` (one per box), lower halves first; with ``codes`` (and ``dims``, the
    searched joints) also the children's dyadic codes (:mod:`.partition`)."""
    ar = np.arange(len(k))
    mid = 0.5 * (lo[ar, k] + hi[ar, k])
    lo1, hi1, lo2, hi2 = lo.copy(), hi.copy(), lo.copy(), hi.copy()
    hi1[ar, k] = mid
    lo2[ar, k] = mid
    if codes is None:
        return np.concatenate([lo1, lo2]), np.concatenate([hi1, hi2])
    pos = np.searchsorted(np.asarray(dims), k)
    return np.concatenate([lo1, lo2]), np.concatenate([hi1, hi2]), partition.split_codes(codes, pos)


#: The Coriolis bound takes the triangle vertices up to this many angles (3^d unfolding norms per box), s and v
#: apart beyond.
JOINT_C_MAX_DIMS = 5
#: Vertex enumeration over (s, v) jointly when 3^d × (support size) stays below this (UR5: 17,982).
JOINT_VERTEX_WORK = 200_000


def _chunks(tp: TrigPolyM, lay: _Layout, N: int, elems: int = 4_000_000):
    verts = 3**lay.d if lay.joint else 2**lay.d
    per = max(1, elems // max(1, len(tp.Bs) * max(tp.n * tp.n * 2, verts, len(lay.explicit))))
    return [(a, min(N, a + per)) for a in range(0, N, per)]


#: Default effort of one bound, in boxes evaluated (measured with ``tests/bench_bounds.py``: a box costs
#: about 0.5 ms for the SO-101's eigenvalue bounds, 1.5 ms for the UR5's and 5 ms for a Coriolis box of
#: the UR5, so the UR5's three bounds take a few minutes, once per model build).  The effort is counted, not timed, so that a bound (and everything built on it: the LMI's ρ^m, c) is the
#: same number on every machine; a wall-clock ``time_limit`` can be added, and a bound it stopped says so.
#: The result is guaranteed whenever every box of the final partition certified a value.
EIGEN_BUDGET = 150_000
CORIOLIS_BUDGET = 20_000
BUDGET = CORIOLIS_BUDGET  # kept for callers that name one budget
#: Multipliers of the sum-of-squares head (:mod:`.tensor_norm`) are solved for at most this many boxes per
#: round, only where the rest and errors are below this share of the threshold (elsewhere the head is not what fails).
SOS_PER_ROUND = 32
SOS_REST_SHARE = 0.25
#: The Coriolis search cuts an axis whose initial half-width would exceed 1.5 times this (π/4) into boxes of half-width
#: ≤ π/6, within half the budget: beyond that the triangles and the rest are poor (measured on the UR5, bound over its
#: value at the centre: 4.3 at half-width 0.52, 27 at 0.79, 150 at 1.05).
C_INITIAL_WIDTH = np.pi / 6
#: The default box count is also capped by work: boxes × vertices per box × support size stays below this
#: (UR5 eigenvalue bounds 243 × 74 per box: the 150,000 boxes; Panda 128 × 2295: 8,500; UR5 Coriolis 243 × 127:
#: the 20,000; Panda 128 × 6800: 800).
EIGEN_WORK = 2.5e9
#: a box of the arc hull counts its vertex-matrix entries as work, at this multiple of :data:`EIGEN_WORK` (its
#: entries are cheaper than the local expansion's: the Panda's 15,625 × 28 per box, 45,714 boxes)
HULL_WORK_SHARE = 8.0
CORIOLIS_WORK = 7.0e8
#: where the Christoffel hull takes every box (split vertices: the Panda), its vertex-tensor entries count as
#: work at this multiple of :data:`CORIOLIS_WORK` (the Panda's 9,375 × 196 per box: 6,095 boxes, about 0.25 s
#: each; in a longer run its bound passed 0.8 of the sampled constant between 4,737 boxes, 0.782, and 5,761, 0.820)
C_HULL_WORK_SHARE = 16.0


def _default_budget(
    boxes: int, work: float, lay: _Layout, support: int, hull: ArcHull | None = None, share: float = HULL_WORK_SHARE
) -> int:
    verts = 3**lay.d if lay.joint else 2 * 2**lay.d
    if hull is not None:  # the arc hull's vertex matrices instead (UR5: 1,875 × 15 entries, Panda 15,625 × 28)
        return max(256, min(boxes, int(work * share // max(1, hull.nvert * len(hull.cols)))))
    return max(256, min(boxes, int(work // max(1, verts * support))))


def _within(lo: np.ndarray, hi: np.ndarray, dims: list[int], hull: ArcHull | None) -> np.ndarray:
    """Which boxes the hull takes: every angle's half-width within its limit."""
    if hull is None:
        return np.zeros(lo.shape[0], dtype=bool)
    return np.all(0.5 * (hi - lo)[:, dims] < hull.max_width()[None, :] * (1 - 1e-9), axis=1)


def _fit_widths(lo: np.ndarray, hi: np.ndarray, dims: list[int], limit: np.ndarray, codes: np.ndarray):
    """The boxes (and their codes) bisected until every angle's half-width is within the hull's ``limit``."""
    while True:
        over = 0.5 * (hi - lo)[:, dims] >= limit[None, :] * (1 - 1e-9)
        if not over.any():
            return lo, hi, codes
        split = over.any(axis=1)
        k = np.array(dims)[np.argmax(over[split], axis=1)]
        clo, chi, ccd = _split(lo[split], hi[split], k, codes[split], dims)
        lo, hi = np.concatenate([lo[~split], clo]), np.concatenate([hi[~split], chi])
        codes = np.concatenate([codes[~split], ccd])


def _hull_chunks(hull: ArcHull, n: int, N: int, elems: int = 8_000_000):
    """Slices of N boxes whose vertex matrices hold about ``elems`` entries (64 MB) each."""
    per = max(1, elems // (hull.nvert * n * n))
    return [(a, min(N, a + per)) for a in range(0, N, per)]


def _timed_out(t0: float, time_limit: float | None) -> bool:
    return time_limit is not None and time.perf_counter() - t0 > time_limit


def _stopped_note(stopped: bool) -> str:
    return "; stopped by the time limit, so the box count depends on the machine" if stopped else ""


#: Fractions of the sampled extreme tried as the target of the eigenvalue bounds: the first is the default goal,
#: those below :data:`FLOOR_LEVEL` are retries when the floor does not close (:func:`eigenvalue_bound`).
LEVELS = (0.97, 0.95, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)
#: the retries at lower levels stop once the evaluations would pass this multiple of the budget (each retry
#: evaluates every open box again; without a cap the Panda's eleven retries took 5.4 times its budget)
RETRY_SHARE = 3.0
#: the goal's share of the budget: beyond it the open boxes are closed at the floor level instead, and the floor's
#: part of the partition is then raised level by level (the Panda's λ_min: no partition within 30,000 boxes at 0.97,
#: one of 28,953 at 0.8; spending the budget at 0.97 first and then retrying lower levels closed none)
GOAL_SHARE = 1 / 3
#: the level the open boxes are closed at when the goal is beyond reach (the tightness the bounds promise)
FLOOR_LEVEL = 0.8


def eigenvalue_bound(model, side: str, *, workers: int | None = None, **kw) -> BoundResult:
    """Guaranteed min_q λ_min(M(q)) (``side="min"``) or max_q λ_max(M(q)) (``"max"``), boxes evaluated on ``workers``
    processes (default: serial; the same numbers either way, :mod:`.box_pool`); keywords of :func:`_eigenvalue_bound`."""
    with BoxPool(check_workers(workers)) as pool:
        return _eigenvalue_bound(model, side, pool=pool, **kw)


def _eigenvalue_bound(
    model,
    side: str,
    *,
    pool: BoxPool,
    budget: int | None = None,
    time_limit: float | None = None,
    goal: float = 0.97,
    seed: int = 11,
    samples: int = 20_000,
    use_hull: bool = True,
) -> BoundResult:
    """Guaranteed min_q λ_min(M(q)) (``side="min"``) or max_q λ_max(M(q)) (``"max"``) over the ranges.

    ``budget`` counts box evaluations (default: :data:`EIGEN_BUDGET`, capped by :data:`EIGEN_WORK`).
    Branch and bound towards a target: every open box is tested at t = level × the sampled
    extreme (divided by it for ``"max"``, :func:`_box_test`); boxes that fail are bisected along
    the axis with the largest first- and second-order terms (hull boxes: :func:`_hull_scores`).  The goal
    level has :data:`GOAL_SHARE` of ``budget``; when splitting its open boxes would pass that, they are closed at
    :data:`FLOOR_LEVEL` within the whole budget, and the part of the partition that passed there only is
    raised through the levels of :data:`LEVELS` above the floor up to the goal, one at a time, as long as a
    whole raise closes within the budget (one that does not is dropped: the floor's partition stands).  When the
    floor does not close either, the open boxes are retried at the lower levels (while the evaluations stay
    within :data:`RETRY_SHARE` × ``budget``).  A centre below the target lowers the sampled extreme and with
    it the target; boxes already passed at a higher target stay valid, and the bound is the weakest target
    any box of the final partition passed at.  It is guaranteed when every box of that partition passed.  A box within the widths of M's arc hull (:func:`_mass_hull`,
    the initial boxes split to fit) is tested on its vertex matrices (:func:`_hull_box_test`), the others by the
    local expansion; ``use_hull=False``: the local expansion alone, as a second method.
    """
    t0 = time.perf_counter()
    ev = _Evaluator(model)
    ranges = model.joint_ranges()
    attained, q_at = _sample_extreme(ev, ranges, side, samples=samples, seed=seed)
    if side == "min":
        top = float(np.linalg.eigvalsh(ev.point(q_at[None, :]))[0, -1])
        if attained <= 1e-12 * top:
            return BoundResult(
                value=float("nan"),
                attained=float(attained),
                guaranteed=False,
                boxes=0,
                seconds=time.perf_counter() - t0,
                method=(
                    f"NOT guaranteed: M is singular (lambda_min = {attained:.3g} at q = "
                    f"{np.round(q_at, 4).tolist()}): a joint moves neither mass offset nor inertia"
                ),
            )
    what = "lambda_min" if side == "min" else "lambda_max"
    if model.dof == 1:  # M never depends on q1: a constant, whose eigenvalue is exact up to rounding
        lam = np.linalg.eigvalsh(ev.point(q_at[None, :]))[0]
        value = lam[0] * (1 - 1e-12) if side == "min" else lam[-1] * (1 + 1e-12)
        return BoundResult(
            value=float(value),
            attained=float(attained),
            guaranteed=True,
            boxes=0,
            seconds=time.perf_counter() - t0,
            method=f"exact: M is constant (one joint); {what} up to rounding",
        )
    tp = TrigPolyM(model)
    lay = _Layout(tp)
    dims = tp.dims
    hull = _mass_hull(tp) if use_hull and dims else None
    if budget is None:
        budget = _default_budget(EIGEN_BUDGET, EIGEN_WORK, lay, len(tp.Bs), hull)
    lo, hi, cd, pers = _initial_boxes(ranges, dims)
    if hull is not None:
        lo, hi, cd = _fit_widths(lo, hi, dims, hull.max_width(), cd)
    weakest = min if side == "min" else max  # of two targets, the one a bound proven at both holds at
    pool.bind({"local": _box_test, "hull": _hull_box_test}, {"local": (tp, lay), "hull": (tp, lay, hull)})
    deadline = None if time_limit is None else t0 + time_limit
    evaluated, stopped, hulled = 0, False, 0

    def refine(lo, hi, cd, level: float, cap: float):
        """Test the boxes at t = level × the sampled extreme and split those that fail, while the evaluations stay
        within ``cap``: the boxes passed (lo, hi, codes, the target each passed at), the boxes still open (lo, hi,
        codes), and the weakest target any box passed at."""
        nonlocal attained, evaluated, stopped, hulled
        done, used = [], None
        while lo.shape[0]:
            tgt = level * attained if side == "min" else attained / level
            passes = np.zeros(lo.shape[0], dtype=bool)
            scores = np.zeros((lo.shape[0], len(dims)))
            inside = _within(lo, hi, dims, hull)
            hulled += int(inside.sum())
            for sel, test in ((np.flatnonzero(~inside), None), (np.flatnonzero(inside), hull)):
                spans = pool.spans(_chunks(tp, lay, sel.size) if test is None else _hull_chunks(test, tp.n, sel.size))
                # past the deadline the rest of the round stays open: the cap holds within a chunk
                res = pool.run(
                    "local" if test is None else "hull",
                    [(lo[sel[a:b]], hi[sel[a:b]], tgt, side) for a, b in spans],
                    deadline,
                )
                for (a, b), (ok, sc) in zip(spans, res):
                    passes[sel[a:b]], scores[sel[a:b]] = ok, sc
            evaluated += lo.shape[0]
            lam = np.linalg.eigvalsh(ev.point(0.5 * (lo + hi)))
            attained = (
                float(min(attained, lam[:, 0].min())) if side == "min" else float(max(attained, lam[:, -1].max()))
            )
            if passes.any():
                done.append((lo[passes], hi[passes], cd[passes], np.full(int(passes.sum()), tgt)))
                used = tgt if used is None else weakest(used, tgt)
            lo, hi, cd, scores = lo[~passes], hi[~passes], cd[~passes], scores[~passes]
            stopped = _timed_out(t0, time_limit)
            if not lo.shape[0] or stopped or not dims or evaluated + 2 * lo.shape[0] > cap:
                break
            k = np.array(dims)[np.argmax(scores + 1e-12 * (hi - lo)[:, dims], axis=1)]
            lo, hi, cd = _split(lo, hi, k, cd, dims)
        passed = (
            tuple(np.concatenate([d[i] for d in done]) for i in range(4))
            if done
            else (lo[:0], hi[:0], cd[:0], np.zeros(0))
        )
        return passed, (lo, hi, cd), used

    below = [lv for lv in LEVELS if lv < goal]
    floor = next((lv for lv in below if lv <= FLOOR_LEVEL), None) if goal > FLOOR_LEVEL else None
    level = goal
    first, (lo, hi, cd), value = refine(lo, hi, cd, goal, (GOAL_SHARE if floor is not None else 1.0) * budget)
    parts = [first]  # the passed boxes of the final partition
    if lo.shape[0] and floor is not None and not stopped:
        # the goal is beyond the budget's share: close the open boxes at the floor, then raise the floor's part
        # level by level for as long as a whole raise closes (a raise that does not leaves the floor standing)
        kept, (lo, hi, cd), at_floor = refine(lo, hi, cd, floor, budget)
        if not lo.shape[0]:
            level = floor
            for lv in [lv for lv in below if lv > floor][::-1] + [goal]:
                if stopped or evaluated + kept[0].shape[0] > budget:  # no room to test the floor's part again
                    break
                raised, (rlo, _, _), at_lv = refine(kept[0], kept[1], kept[2], lv, budget)
                if rlo.shape[0]:
                    break
                kept, at_floor, level = raised, at_lv, lv
            value = at_floor if value is None else weakest(value, at_floor)
        else:
            level = floor
            if at_floor is not None:
                value = at_floor if value is None else weakest(value, at_floor)
        parts.append(kept)
    for lv in [lv for lv in below if lv < level]:  # the budget is spent: retries of the open boxes at lower levels
        if not lo.shape[0] or stopped or evaluated + lo.shape[0] > RETRY_SHARE * budget:
            break
        level = lv
        again, (lo, hi, cd), at_lv = refine(lo, hi, cd, lv, -1.0)
        parts.append(again)
        if at_lv is not None:
            value = at_lv if value is None else weakest(value, at_lv)
    seconds = time.perf_counter() - t0
    if lo.shape[0]:
        return BoundResult(
            value=float("nan"),
            attained=float(attained),
            guaranteed=False,
            boxes=evaluated,
            seconds=seconds,
            method=(
                f"NOT guaranteed: branch and bound over the joint ranges left {lo.shape[0]} boxes open at "
                f"{level:g} of the sampled {what}(M) = {attained:.6g} within {evaluated} boxes"
                f"{_stopped_note(stopped)}"
            ),
        )
    leaves = partition.proof_record(
        pers,
        np.concatenate([p[2] for p in parts]),
        targets=np.concatenate([p[3] for p in parts]),
        hull=np.array([int(hull is not None)]),
    )
    return BoundResult(
        value=float(value),
        attained=float(attained),
        guaranteed=True,
        boxes=evaluated,
        seconds=seconds,
        method=(
            "guaranteed: branch and bound over the joint ranges on the exact trigonometric expansion of M "
            + _eigen_tests(hulled, evaluated, level)
            + f"; {what} sampled {attained:.6g}{_stopped_note(stopped)}"
        ),
        proof=leaves,
    )


def _eigen_tests(hulled: int, evaluated: int, level: float) -> str:
    """How the boxes of an eigenvalue bound were tested, for its method text."""
    hull = "at the vertex matrices of its arc hull (rational Bezier control points; "
    local = "by vertex enumeration and a congruence test ("
    target = f"target {level:g} of the extreme)"
    if hulled >= evaluated:
        return f"{hull}{evaluated} boxes, {target}"
    if hulled:
        return f"{hull}{hulled} of the {evaluated} boxes), the others {local}{target}"
    return f"{local}{evaluated} boxes, {target}"


def kinetic_energy_ceiling(model) -> tuple[float, str]:
    """A configuration-free upper bound of λ_max(M(q)) over the ranges.

    For body k with centre of mass c_k, a revolute joint j ≤ k moves c_k at speed at most
    D_jk |q̇_j|, with D_jk = Σ_{j<i≤k} max|p_i| + |c_k| (triangle inequality along the chain; a
    prismatic joint moves it at |q̇_j|), and turns it at |q̇_j|.  Hence
    q̇ᵀMq̇ ≤ Σ_k m_k(Σ_j D_jk|q̇_j|)² + λ_max(I_ck)(Σ_{rev j≤k}|q̇_j|)² + Σ I_a q̇² = |q̇|ᵀB|q̇| with
    B ≥ 0 entrywise, and λ_max(M) ≤ λ_max(B).
    """
    spec = model.spec
    n = spec.dof
    ranges = model.joint_ranges()
    reach = []
    for i, b in enumerate(spec.bodies):
        p0 = float(np.linalg.norm(b.joint.origin_xyz))
        if b.joint.type == "prismatic":
            p0 += float(np.abs(ranges[i]).max())
        reach.append(p0)
    B = np.zeros((n, n))
    for k, b in enumerate(spec.bodies):
        m = float(b.inertial.mass)
        ck = float(np.linalg.norm(b.inertial.com))
        d = np.zeros(n)
        e = np.zeros(n)
        for j in range(k + 1):
            if spec.bodies[j].joint.type == "prismatic":
                d[j] = 1.0
            else:
                d[j] = sum(reach[j + 1 : k + 1]) + ck
                e[j] = 1.0
        from ..spec.spatial import inertia_matrix

        lam_I = float(np.linalg.eigvalsh(inertia_matrix(b.inertial.inertia))[-1])
        B += m * np.outer(d, d) + lam_I * np.outer(e, e)
        B[k, k] += float(b.joint.armature)
    value = float(np.linalg.eigvalsh(B)[-1]) * (1 + 1e-12)
    return value, (
        "guaranteed, configuration-free: lambda_max(B) with B_jl = sum_k m_k D_jk D_lk + lambda_max(I_ck) "
        "(kinetic-energy ceiling by the triangle inequality along the chain)"
    )


def _christoffel_from(Dm, Dr):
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


def _tight_at(G: np.ndarray, rng, iters: int = 40) -> np.ndarray:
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


def _unfold_norms(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spectral norms of the two unfoldings of Γ (…, k, i, j), rounded up: U (rows k), V (rows (k, j))."""
    GU = np.einsum("...kij,...lij->...kl", F, F, optimize=True)
    GV = np.einsum("...kij,...kaj->...ia", F, F, optimize=True)
    # the Gram matrices' rounding (n² terms per entry, ‖|U|‖ ≤ √n ‖U‖: n³ε relative in λ) and eigvalsh's, doubled
    n = F.shape[-1]
    up = 1 + max(1024, 2 * n**3 + 64) * _EPS
    return (
        np.sqrt(np.maximum(np.linalg.eigvalsh(GU)[..., -1], 0.0)) * up + 1e-300,
        np.sqrt(np.maximum(np.linalg.eigvalsh(GV)[..., -1], 0.0)) * up + 1e-300,
    )


def _power_norm(U: np.ndarray) -> np.ndarray:
    """Proven upper bounds of ‖U‖₂ for a batch U (…, r, X), by the power trace.

    With G = U Uᵀ (r × r) and A = G/s for a power of two s ≥ tr G, λ_max(G) ≤ s tr(A¹⁶)^(1/16) =
    s ‖A⁸‖_F^(1/8), A⁸ by three squarings (at most r^(1/16) above λ_max, and much closer when one
    singular value dominates).  The rounding: ‖fl(G) − G‖₂ ≤ γ_X ‖U‖_F² = γ_X tr G, and the squarings'
    errors bounded by f⁸ with f = ‖A‖_F (each squaring at most γ_r times its factors' Frobenius norms,
    so 7.1 γ_r f⁸ in all).
    """
    X, r = U.shape[-1], U.shape[-2]
    G = U @ np.swapaxes(U, -1, -2)
    g_x = X * _EPS / (1 - X * _EPS)
    tr = np.trace(G, axis1=-2, axis2=-1) * (1 + 2 * g_x)  # ≥ ‖U‖_F²: a sum of r·X squares, rounded
    s = np.exp2(np.ceil(np.log2(np.maximum(tr, 1e-300))))  # a power of two ≥ tr G: A = G/s exact, |A| ≤ 1
    A = G / s[..., None, None]
    f = np.sqrt((A * A).sum(axis=(-2, -1)))
    for _ in range(3):
        A = A @ A
    g_r = r * _EPS / (1 - r * _EPS)
    top = np.sqrt((A * A).sum(axis=(-2, -1))) * (1 + 2 * r * r * _EPS) + 7.1 * g_r * f**8 * (1 + 1e-10)
    lam = s * top**0.125 * (1 + 8 * _EPS)
    return np.sqrt(lam + g_x * tr * (1 + 4 * _EPS)) * (1 + 4 * _EPS) + 1e-300


#: The Coriolis bound takes a box's head from the arc hull (:mod:`.arc_hull`) when its widest half-width
#: passes this (and the hull's vertices stay affordable); narrower boxes keep the local expansion (with joint
#: vertices; with split ones the hull takes every box within its widths).
HULL_MIN_WIDTH = 0.2
#: the most vertex tensors per box the hull may take (the UR5: 1,875; the Panda: 9,375, one axis reduced)
HULL_MAX_VERTICES = 10_000
#: a Bézier axis carrying at most this share of the expansion's coefficients (in absolute value) may take
#: three points instead of five (``arc_affine``, :mod:`.arc_hull`) when the hull would exceed
#: :data:`HULL_MAX_VERTICES` (the Panda's q7: 4.3 %; its next weakest, q5, 46 %; on a box of half-width 0.4 about
#: its sampled maximum the reduced axis adds 0.003 to a bound of 4.08)
HULL_WEAK_SHARE = 0.1
#: vertex-tensor entries per slice of boxes (16 MB)
HULL_ENTRIES = 2_000_000


def _christoffel_hull(gp: TrigPolyM, reduce: tuple[int, ...] | None = None):
    """The arc hull of the Christoffel symbols on their entries with i ≤ j (Γ_kij = Γ_kji), or None when too large.

    Beyond :data:`HULL_MAX_VERTICES` vertex tensors, the weakest Bézier axes (by their share of the coefficients,
    up to :data:`HULL_WEAK_SHARE`) take three points instead of five; ``reduce`` names those axes instead."""
    n = gp.n
    iu, ju = np.triu_indices(n)
    cols = (np.arange(n)[:, None] * n * n + iu[None] * n + ju[None]).ravel()
    # an off-diagonal entry stands for two: scaled by fl(√2) ≥ √2, the unfolding's norms bound the full tensor's
    scale = np.tile(np.where(iu == ju, 1.0, np.nextafter(np.sqrt(2.0), np.inf)), n)
    hull = ArcHull(gp, cols, scale, reduce=reduce or ())
    if (
        reduce is None and hull.nvert > HULL_MAX_VERTICES
    ):  # the weakest Bézier axes on three points, while that is needed and allowed
        B = np.abs(hull.Bs).sum(axis=1)
        share = [
            float(B[gp.alpha[:, k] != 0].sum() / B.sum()) if kd == "bezier" else np.inf
            for k, kd in enumerate(hull.kinds)
        ]
        weak: list[int] = []
        for k in np.argsort(share, kind="stable"):
            if hull.nvert <= HULL_MAX_VERTICES or share[k] > HULL_WEAK_SHARE:
                break
            weak.append(int(k))
            hull = ArcHull(gp, cols, scale, reduce=tuple(weak))
    return hull if hull.nvert <= HULL_MAX_VERTICES else None


#: the hull's second unfolding is computed only for boxes whose first one exceeds the threshold by at most this
#: factor: beyond it the second rarely brings a box below (at the Panda's largest U, 3.85, V is 3.54)
HULL_V_REACH = 1.15


def _v_unfolding(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Where the unfolding V (rows i, columns (k, j)) of Γ_kij finds its entries among the hull's (k, i ≤ j), and
    which of them are off the diagonal (stored times fl(√2))."""
    iu, ju = np.triu_indices(n)
    pos = np.empty((n, n), dtype=int)
    pos[iu, ju] = pos[ju, iu] = np.arange(len(iu))
    i, k, j = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    return (k * len(iu) + pos[i, j]).reshape(n, n * n), (i != j).reshape(n, n * n)


def _c_hull_bound(
    gp: TrigPolyM, hull: ArcHull, lo: np.ndarray, hi: np.ndarray, thr: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A guaranteed bound per box of max_q ‖Γ(q)(x, y)‖ (unit x, y) from the arc hull, and splitting scores.

    The bound is the largest power-trace bound of an unfolding over the vertex tensors, plus the Frobenius norm
    of the entrywise distance to their convex hull (:meth:`.ArcHull.vertices`) — no remainder: the unfolding U
    (rows k) on every box, and where that exceeds ``thr`` by at most :data:`HULL_V_REACH` (default: everywhere)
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
    vidx, voff = _v_unfolding(n)
    div = np.where(voff, hull.scale[vidx], 1.0)
    per = max(1, HULL_ENTRIES // (hull.nvert * len(hull.cols)))
    for a in range(0, N, per):  # in slices of a few megabytes
        F, err = hull.vertices(C[a : a + per], W[a : a + per])
        e = hull.frobenius(err)
        vals = _power_norm(F.reshape(F.shape[0], F.shape[1], n, -1))
        b = vals.max(axis=1) * (1 + 1e-12) + e
        more = np.ones(len(b), dtype=bool) if thr is None else (b > thr) & (b <= HULL_V_REACH * thr)
        if more.any():
            vv = _power_norm(F[more][:, :, vidx] / div) * (1 + 4 * n * _EPS)  # fl(F/s): ε/2 per entry
            bv = vv.max(axis=1) * (1 + 1e-12) + e[more]
            smaller = np.flatnonzero(more)[bv < b[more]]
            vals[smaller] = vv[bv < b[more]]
            b[more] = np.minimum(b[more], bv)
        bound[a : a + per] = b
        if thr is not None and np.isinf(thr):  # the joint layout: no second unfolding, and its own scores
            continue
        grid = vals.reshape((len(b),) + tuple(hull.counts))
        top = vals.max(axis=1)
        for k, kind in enumerate(hull.kinds):
            scores[a : a + per, k] = top - np.take(grid, list(on_curve(kind)), axis=1 + k).reshape(len(b), -1).max(
                axis=1
            )
    return bound, scores


#: hull over local bound of a parent below which its children take the hull's bound alone (and above whose
#: inverse the local one alone); in between both are computed and the smaller kept
HULL_MARGIN = 0.8
#: the factor a child's inherited ratio takes per split
HULL_DRIFT = 1.2
#: the ratio assumed for the initial boxes: the hull's bound alone, both on their children
HULL_PRIOR = 0.7


def _c_boxes(
    gp: TrigPolyM,
    lay: _Layout,
    lo: np.ndarray,
    hi: np.ndarray,
    sos=None,
    hull: ArcHull | None = None,
    ratio: np.ndarray | None = None,
    thr: float | None = None,
):
    """Per box, as :func:`_c_local_boxes`, and the ratio of the hull's bound to the local one (where only one of
    them was computed, the parent's ``ratio`` carried over).

    With ``hull``, a box wider than :data:`HULL_MIN_WIDTH` on some angle also gets the arc hull's bound
    (:func:`_c_hull_bound`) and keeps the smaller.  ``ratio`` (the parent's, NaN for unknown) spares one of
    the two: below :data:`HULL_MARGIN` the hull's alone (measured in a 9,000-box run on the UR5, whose boxes all
    stay wider than 0.5 rad on some angle: the hull's bound was the smaller on 99.6 % of them), above its
    inverse the local one alone; with split vertices (``lay`` not joint: no sums-of-squares head, and dearer than the
    hull) the hull takes every box within its widths, with its second unfolding where the first exceeds ``thr``
    (the threshold the search splits above) by at most :data:`HULL_V_REACH`.  A box with the hull's
    bound alone gets the local expansion's splitting scores (with split vertices the hull's, :func:`_c_hull_bound`,
    where those are not all zero), the value attained at its centre
    (:func:`_tight_at`: narrower boxes with their multipliers can come close to it, so the plateau stop must
    not take an upper bound there) and its rest +inf (no multiplier is solved for it)."""
    N, n = lo.shape[0], gp.n
    if hull is None:
        return (*_c_local_boxes(gp, lay, lo, hi, sos), np.full(N, np.nan))
    r = np.full(N, np.nan) if ratio is None else ratio
    W = 0.5 * (hi - lo)[:, gp.dims]
    within = np.all(hull.max_width()[None, :] * (1 - 1e-9) > W, axis=1)
    if lay.joint:
        wide = (W.max(axis=1) > HULL_MIN_WIDTH) & within
    else:  # split vertices have no sums-of-squares head and cost more than the hull: the hull takes what it can
        wide, r = within, np.zeros(N)
    use_hull = wide & ~(r > 1 / HULL_MARGIN)
    use_local = ~wide | ~(r < HULL_MARGIN)
    bound, at_centre, scores, extra = np.full(N, np.inf), np.empty(N), np.empty((N, len(gp.dims))), np.full(N, np.inf)
    centre = np.empty((N, n, n, n))
    out_ratio = np.full(N, np.nan)
    loc = np.flatnonzero(use_local)
    if loc.size:
        s = None if sos is None else (sos[0], sos[1][loc], sos[2][loc], sos[3][loc], sos[4])
        bound[loc], at_centre[loc], scores[loc], centre[loc], extra[loc] = _c_local_boxes(gp, lay, lo[loc], hi[loc], s)
    h = np.flatnonzero(use_hull)
    if h.size:
        # the second unfolding and the hull's scores where the hull takes every box (measured on the UR5 and the
        # SO-101, whose narrow boxes go to the local expansion: c 0.830 instead of 0.826 in 3.3 times the time, and
        # 0.908 instead of 0.910 in 1,601 boxes instead of 1,342)
        hb, hs = _c_hull_bound(gp, hull, lo[h], hi[h], np.inf if lay.joint else thr)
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
        at_centre[alone] = _tight_at(centre[alone], np.random.default_rng(0), iters=20)
        local = lay.axis_scores(gp, mp, gb, Bf)
        signal = hscores[alone].max(axis=1) > 1e-9 * bound[alone] if not lay.joint else np.zeros(len(alone), bool)
        scores[alone] = np.where(signal[:, None], hscores[alone], local)
    return bound, at_centre, scores, centre, extra, out_ratio


def _c_local_boxes(gp: TrigPolyM, lay: _Layout, lo: np.ndarray, hi: np.ndarray, sos=None):
    """Per box: a guaranteed bound of max_q ‖Γ(q)(x, y)‖ (unit x, y), the bound at the centre, scores,
    the centre's tensor (M, n, n, n) and the part of the bound outside the vertex head (rest and errors).

    Γ(c + δ) = Γ_sv(s, v) + rest + E with Γ_sv the terms of 1, s and v (affine in (s_i, v_i) on
    each axis).  The head bounds ‖Γ_sv‖ over the box by a convex function at the vertices of the
    triangles of :meth:`_Layout.triangle` (``lay.joint``; otherwise the terms of s alone and of v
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
    if tri is not None:  # the terms of 1, s, v at the triangle vertices (see :func:`_box_test`)
        Fs = lay.joint_vertices(gp, mp, tri, Bf).reshape(N, -1, n, n, n)
        u, v = _unfold_norms(Fs)
        head = np.minimum(u.max(axis=1), v.max(axis=1))
    else:
        Fs = (gp.weights(mp, lay.vertex_vectors(gb, 1, True)) @ Bf).reshape(N, -1, n, n, n)
        u, v = _unfold_norms(Fs)
        # the terms of v alone at their own vertices v_i ∈ {0, 1 − cos w_i}
        Fv = ((gp.weights(mp, lay.vertex_vectors(gb, 2, False)) - w0) @ Bf).reshape(N, -1, n, n, n)
        uv, vv = _unfold_norms(Fv)
        head = np.minimum(u.max(axis=1), v.max(axis=1))
        head_v = np.minimum(uv.max(axis=1), vv.max(axis=1))
    hv = head_v if tri is None else 0.0
    uc, vc = _unfold_norms(centre)
    at_centre = np.minimum(uc, vc)
    _, rest_w, a_mag = lay.rest_weights(gp, mp, gb, tri)
    norms = np.sqrt((Bf * Bf).sum(axis=1)) * (1 + 4 * Bf.shape[1] * _EPS)
    rest = rest_w @ norms
    rest = rest - _explicit_saving(gp, lay, mp, gb, Bf, norms)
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


def _c_hull_text(hull: ArcHull, lay: _Layout) -> str:
    if lay.joint:
        return (
            f"boxes wider than {HULL_MIN_WIDTH} rad bounded at the vertex tensors of their arc hull "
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


def coriolis_bound(model, *, workers: int | None = None, **kw) -> BoundResult:
    """Guaranteed c of property P3, boxes evaluated on ``workers`` processes (default: serial; the same numbers
    either way, :mod:`.box_pool`); keywords of :func:`_coriolis_bound`."""
    with BoxPool(check_workers(workers)) as pool:
        return _coriolis_bound(model, pool=pool, **kw)


def _c_chunk(gp, lay, qn, hull, thr, lo, hi, sos, ratio):
    """:func:`_c_boxes` of one chunk, its multipliers ``sos`` = (L, ρ, own) or None (a worker's call)."""
    return _c_boxes(gp, lay, lo, hi, None if sos is None else (qn, *sos, thr), hull, ratio, thr)


def _coriolis_bound(
    model,
    *,
    pool: BoxPool,
    budget: int | None = None,
    time_limit: float | None = None,
    seed: int = 13,
    samples: int = 4_000,
    goal: float = 0.9,
    plateau: float = 1.01,
    use_hull: bool = True,
) -> BoundResult:
    """Guaranteed c of property P3 over the ranges (:func:`_c_boxes`), with the sampled tight constant.

    Best-first: the boxes with the largest bounds are split (along the axis with the largest
    first- and second-order terms) until the global bound is within ``goal`` of the sampled
    tight constant, or within ``plateau`` of the largest figure at a box centre (a bound there, which splitting
    cannot pass; the value attained there for a box bounded by its arc hull alone), or the budget ends.  Boxes
    above the threshold whose rest is small get their own sum-of-squares multiplier (:data:`SOS_PER_ROUND` per
    round, each counted as a box evaluated); their children inherit it, and the ratio of the hull's bound to
    the local one that decides which of the two a box computes (:func:`_c_boxes`).  ``use_hull=False``: the
    local expansion alone, as a second method.
    """
    t0 = time.perf_counter()
    ev = _Evaluator(model)
    ranges = model.joint_ranges()
    n = model.dof
    rng = np.random.default_rng(seed)
    Q = rng.uniform(ranges[:, 0], ranges[:, 1], (samples, n))
    Dm, Dr = ev.derivatives(Q, Q)
    tight = float(_tight_at(_christoffel_from(Dm, Dr)[0], rng).max())
    if n == 1:  # M is constant: the Christoffel symbols vanish
        return BoundResult(
            value=0.0,
            attained=0.0,
            guaranteed=True,
            boxes=0,
            seconds=time.perf_counter() - t0,
            method="exact: M is constant (one joint), so C = 0",
        )
    gp = TrigPolyM(model).christoffel()
    lay = _Layout(gp, "joint" if len(gp.dims) <= JOINT_C_MAX_DIMS else "split")
    qn = QuarticNorm(n) if lay.joint else None
    hull = _christoffel_hull(gp) if use_hull else None
    dims = gp.dims
    if budget is None:
        budget = _default_budget(
            CORIOLIS_BUDGET, CORIOLIS_WORK, lay, len(gp.Bs), None if lay.joint else hull, C_HULL_WORK_SHARE
        )
    thr = tight / goal
    P = qn.P if qn is not None else 1
    bank = np.zeros((16, P, P))  # the multipliers, bank[lid]; their residuals in rbank
    rbank = np.zeros(16)
    nbank = 0
    sdps = 0

    pool.bind({"c": _c_chunk}, {"c": (gp, lay, qn, hull, thr)})
    deadline = None if time_limit is None else t0 + time_limit

    def run(lo, hi, lid, ratio):
        """The six per-box outputs of :func:`_c_boxes`, or None when the time limit ends the evaluation first."""
        L, rho = bank[np.maximum(lid, 0)], rbank[np.maximum(lid, 0)]
        spans = pool.spans(_chunks(gp, lay, lo.shape[0]))
        out = pool.run(
            "c",
            [
                (lo[a:b], hi[a:b], None if qn is None else (L[a:b], rho[a:b], lid[a:b] >= 0), ratio[a:b])
                for a, b in spans
            ],
            deadline,
        )
        if len(out) < len(spans):
            return None
        return [np.concatenate([o[i] for o in out]) for i in range(6)]

    def refine(state, fresh):
        """Own multipliers (an SDP at the centre) for the fresh boxes still above the threshold whose rest is
        small enough for the head to matter, the largest bounds first; those boxes are evaluated again."""
        nonlocal bank, rbank, nbank, sdps
        bound, _, _, Fc, extra, lid, own = state[2:9]
        cand = fresh[(bound[fresh] > thr) & ~own[fresh] & (extra[fresh] < SOS_REST_SHARE * thr)]
        cand = cand[np.argsort(-bound[cand])][:SOS_PER_ROUND]
        if qn is None or not cand.size:
            return 0
        inherited = lid[cand].copy()
        for i in cand:
            if _timed_out(t0, time_limit):  # the boxes without their own multiplier keep the bounds they have
                cand = cand[: np.flatnonzero(cand == i)[0]]
                break
            L = qn.multiplier(qn.gram(Fc[i])[0])
            if nbank == len(bank):
                bank, rbank = np.concatenate([bank, np.zeros_like(bank)]), np.concatenate([rbank, np.zeros_like(rbank)])
            bank[nbank], rbank[nbank] = L, qn.residual(L)
            lid[i], own[i] = nbank, True
            nbank += 1
        sdps += cand.size
        res = run(state[0][cand], state[1][cand], lid[cand], state[9][cand]) if cand.size else None
        if res is None:  # stopped: these boxes keep their bounds (and the multipliers those were computed with)
            lid[cand], own[cand] = inherited[: cand.size], False
            return cand.size
        for k in range(5):
            state[2 + k][cand] = res[k]
        state[11][cand] = state[9][cand]  # the ratio this evaluation was given
        state[9][cand] = res[5]
        return cand.size

    if hull is not None and not lay.joint:  # a coarse grid within the hull's widths (the split vertices are its
        # fallback only; the hull needs no narrow start)
        lo, hi, cd, pers = _initial_boxes(ranges, dims)
        lo, hi, cd = _fit_widths(lo, hi, dims, hull.max_width(), cd)
    else:
        lo, hi, cd, pers = _initial_boxes(ranges, dims, width=C_INITIAL_WIDTH, cap=budget // 2)
    lid = np.full(lo.shape[0], -1)
    res = run(lo, hi, lid, np.full(lo.shape[0], HULL_PRIOR))
    if res is None:  # the cap ended the initial grid: no partition is bounded, so nothing is proven
        return BoundResult(
            value=float("nan"),
            attained=tight,
            guaranteed=False,
            boxes=0,
            seconds=time.perf_counter() - t0,
            method=(
                f"NOT guaranteed: the time limit of {time_limit:g} s ended the initial grid of "
                f"{lo.shape[0]} boxes; tight constant sampled {tight:.6g}"
            ),
        )
    # per box: lo, hi, bound, value at the centre, scores, centre tensor, rest, multiplier, own, hull/local ratio
    # and the dyadic codes, the ratio given to the box's last evaluation
    state = [lo, hi, *res[:5], lid, np.zeros(lo.shape[0], dtype=bool), res[5], cd, np.full(lo.shape[0], HULL_PRIOR)]
    evaluated = lo.shape[0]
    evaluated += refine(state, np.arange(lo.shape[0]))
    stopped = False
    while dims:
        lo, hi, bound, centre, scores = state[:5]
        glob = float(bound.max())
        stopped = _timed_out(t0, time_limit)
        if tight >= goal * glob or glob <= plateau * float(centre.max()) or evaluated >= budget or stopped:
            break
        order = np.argsort(-bound)
        take = order[: min(512, max(1, len(order) // 4), max(1, (budget - evaluated) // 2))]
        take = take[bound[take] > max(thr, plateau * float(centre.max()))]
        if not take.size:
            break
        keep = np.ones(len(bound), dtype=bool)
        keep[take] = False
        k = np.array(dims)[np.argmax(scores[take], axis=1)]
        clo, chi, ccd = _split(lo[take], hi[take], k, state[10][take], dims)
        clid = np.concatenate([state[7][take], state[7][take]])  # children inherit the parent's multiplier
        # and its ratio, drifted towards the local expansion (whose remainder shrinks faster with the width),
        # so that a few splits on both are measured again
        cratio = np.concatenate([state[9][take], state[9][take]]) * HULL_DRIFT
        res = run(clo, chi, clid, cratio)
        if res is None:  # stopped within the round: the parents stand (their bounds hold), the children are dropped
            stopped = True
            break
        child = [clo, chi, *res[:5], clid, np.zeros(len(clid), dtype=bool), res[5], ccd, cratio]
        evaluated += clo.shape[0]
        state = [np.concatenate([a[keep], b]) for a, b in zip(state, child)]
        evaluated += refine(state, np.arange(int(keep.sum()), len(state[0])))
    lo, hi, bound, centre = state[:4]
    # the centres are states too: the tight constant there is a value attained
    best = np.argsort(-centre)[:64]
    Cb = 0.5 * (lo[best] + hi[best])
    Db, Dbr = ev.derivatives(Cb, Cb)
    tight = max(tight, float(_tight_at(_christoffel_from(Db, Dbr)[0], rng).max()))
    seconds = time.perf_counter() - t0
    upper = float(bound.max())
    used, lids = np.unique(state[7], return_inverse=True)  # the multipliers the leaves use, renumbered
    keep = used >= 0
    lids = np.where(state[7] >= 0, np.cumsum(keep)[lids.ravel()] - 1, -1)
    proof = partition.proof_record(
        pers,
        state[10],
        lid=lids,
        ratio=state[11],
        bound=bound,
        multipliers=bank[used[keep]].reshape(int(keep.sum()), P * P),
        thr=np.array([thr]),
        hull=np.array([int(hull is not None)]),
    )
    return BoundResult(
        value=upper,
        attained=tight,
        guaranteed=True,
        boxes=evaluated,
        seconds=seconds,
        proof=proof,
        method=(
            f"guaranteed: max over q of the Christoffel tensor's norm, branch and bound on its exact "
            f"trigonometric expansion ({evaluated} boxes): "
            + (_c_hull_text(hull, lay) if hull is not None else "")
            + "by vertex enumeration with unfolding norms"
            + (f" and a sums-of-squares certificate ({sdps} solved multipliers)" if qn is not None else "")
            + f"; the largest figure at a box centre is {float(centre.max()):.6g}; tight constant "
            f"sampled {tight:.6g}"
            f"{_stopped_note(stopped)}"
        ),
    )


__all__ = ["BoundResult", "coriolis_bound", "eigenvalue_bound"]

"""The local expansion about a box's centre: its vertex sets, weight majorants and the congruence of the centre.

About a box centre c with half-widths w the expansion of :mod:`..trig_poly` reads
M(c + δ) = Σ_γ B'_γ Π_i g_{γ_i}(δ_i) with g = (1, s, v, sv, v²), s = sin δ, v = 1 − cos δ (δ and δ² for a
prismatic joint).  :class:`Layout` holds what the box tests of both bounds enumerate on it (the triangle vertices
that contain each axis' arc, or the vertices of s and v apart) and the majorants of the rest; :func:`centre` the
congruence X = L⁻¹ of M(c) − tI that the eigenvalue tests measure in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scratch import Scratch
from ..trig_poly import TrigPolyM, product_grid
from .settings import SETTINGS, BoundSettings

_EPS = np.finfo(float).eps


def sym_norm(A: np.ndarray) -> np.ndarray:
    """Spectral norms of a batch of symmetric matrices, rounded up."""
    ev = np.linalg.eigvalsh(A)
    return np.abs(ev).max(axis=-1) * (1 + 64 * _EPS) + 1e-300


class Layout:
    """Vertex sets and local-basis selectors of one expansion (see :func:`.eigen.box_test`).

    ``mode``: ``"joint"`` (triangle vertices over (s, v) on every axis, 3^d of them) or ``"split"`` (s and v
    apart, 2^d each); default joint when 3^d × the support size is within
    :attr:`~.BoundSettings.joint_vertex_work`.  ``settings`` (default :data:`.SETTINGS`) travel with the layout
    to the box tests that take it.
    """

    def __init__(
        self, tp: TrigPolyM, mode: str | None = None, explicit_order: int = 4, settings: BoundSettings = SETTINGS
    ):
        self.settings = settings
        self._scratch = Scratch()  # the vertex tensors' temporaries (:meth:`joint_vertices`)
        d = len(tp.dims)
        self.d = d
        self.sizes = tp.sizes
        self.bits = product_grid([2] * d)
        #: triangle vertices over (s, v) on every axis when affordable (3^d of them), else s and v apart
        if mode is None:
            mode = "joint" if 3**d * len(tp.Bs) <= settings.joint_vertex_work else "split"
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
        d, S = self.d, len(tp.Bs)
        M = tri[0].shape[0] if tri else 1
        # the weights Π_i A_i[α_i, c_i] at every trit tuple c (C order): the one-hot products of
        # :meth:`.TrigPolyM.weights`, multiplied in the same order, by broadcasting
        X, keep = Kf.shape[-1], self._scratch.get  # two of each kind of temporary, in turn, kept between chunks
        Wt = np.ones((M, 1, S))
        for k, ((A, _), col) in enumerate(zip(mp, tp.alpha.T)):
            f = np.swapaxes(A[:, col, :3], 1, 2)  # (M, 3, S)
            if k:
                out = keep(("W", k % 2), (M, 3**k, 3, S))
                Wt = np.multiply(Wt[:, :, None, :], f[:, None, :, :], out=out).reshape(M, 3 ** (k + 1), S)
            else:
                Wt = f
        T = keep(("T", 0), (M, 3**d, X)) if d else None
        if Kf.ndim == 2:  # coefficients shared by all boxes: one product
            T = np.matmul(Wt.reshape(-1, S), Kf, out=None if T is None else T.reshape(-1, X))
        else:
            T = np.matmul(Wt, Kf, out=T)
        # the per-axis maps (1, s, v) → vertex, applied on the leading trit axes (each sum the product's)
        for k, V in enumerate(tri):
            Vmap = np.concatenate([np.ones((M, 3, 1)), V], axis=2)  # rows: vertex q → (1, s_q, v_q)
            dest = keep(("T", (k + 1) % 2), (M, 3**k, 3, 3 ** (d - 1 - k) * X)) if k < d - 1 else None
            T = np.matmul(Vmap[:, None], T.reshape(M, 3**k, 3, -1), out=dest)
        return T.reshape(M, 3**d, X)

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


def explicit_saving(tp: TrigPolyM, lay: Layout, mp, gb, Kf: np.ndarray, Knorm: np.ndarray) -> np.ndarray:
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


@dataclass
class Centre:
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


def centre(tp: TrigPolyM, lay: Layout, lo: np.ndarray, hi: np.ndarray, t: np.ndarray, side: str) -> Centre | None:
    """The centre part of :func:`.eigen.box_test` and :func:`.hull.hull_box_test` (None when no centre clears t)."""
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
    return Centre(
        idx=idx,
        W=W[idx],
        mp=[(A[idx], Aa[idx]) for A, Aa in mp],
        gb=[g[idx] for g in gb],
        w0=w0[idx],
        A0=A0[idx],
        X=X,
        Kf=K.reshape(len(idx), len(tp.Bs), n * n),
    )


__all__ = ["Centre", "Layout", "centre", "explicit_saving", "sym_norm"]

r"""Vertex tensors that enclose a trigonometric polynomial over a whole box, with no remainder.

The expansion of :mod:`.trig_poly` is multilinear in the harmonic vectors of the axes,

    F(q) = Σ_α B_α Π_i h_{α_i}(q_i),   h(q) = (1, cos q, sin q, cos 2q, sin 2q)   (prismatic: (1, q, q²)),

so if each axis' vector h(c_i + δ_i), |δ_i| ≤ w_i, lies in the convex hull of a few points
V_{i,0}, …, V_{i,r}, then F over the box lies in the convex hull of the Π_i (r_i + 1) tensors
Σ_α B_α Π_i V_{i,j_i}[α_i] (expand the product of convex combinations).  Any convex function of F
— a norm — is then bounded over the box by its largest value at those vertex tensors: no Taylor
remainder, so wide boxes stay tight where the local expansion of :mod:`.spatial_bounds` (a vertex
part plus a remainder) overstates several times.

Per axis the points are (:meth:`ArcHull.axis_vertices`), with h(c + δ) = R(c) h̃(δ):

- only (1, cos, sin) used: the arc {(cos δ, sin δ) : |δ| ≤ w} lies in the triangle of its chord
  and its end tangents, (1/cos w, 0) and (cos w, ±sin w) — three points (w < π/2);
- only (1, cos 2q, sin 2q) used: the same for the double angle (w < π/4);
- otherwise the rational Bézier form: with t = tan(δ/2), (1 + t²)² h̃(δ) is a polynomial vector of
  degree 4 in t, N(t) = Σ_j b_j B_j⁴(u) in the Bernstein basis on t ∈ [−τ, τ], τ = tan(w/2), and
  h̃ = Σ_j (b_j0 B_j(u) / Σ_k b_k0 B_k(u)) (b_j / b_j0): a convex combination of the five control
  points b_j / b_j0 as long as every b_j0 > 0 (the Bernstein coefficients of (1 + t²)²; true for
  w < π/2 and checked);
- prismatic: (1, q, q²) is quadratic in δ, so its three Bernstein control points on [−w, w];
- ``arc_affine`` (an axis the expansion depends on weakly, taken so to spare vertices: three points instead of
  five): the triangle of the arc for (1, cos δ, sin δ), and the double angle affine in it up to a box,
  cos 2δ = −1 − 2 cos w + 2(1 + cos w) cos δ + 2(cos δ − 1)(cos δ − cos w) with the last term in
  [−(1 − cos w)²/2, 0], and sin 2δ = (1 + cos w) sin δ + sin δ (2 cos δ − 1 − cos w) with the last term at most
  sin w (1 − cos w) in size: the points enclose h̃ up to that box, which joins their rounding bound φ.

The control points are floating-point numbers; their distance to the exact points (and that of the
rotation R(c)) is bounded entrywise and carried, like the rounding of the contraction and the
fitting error of the expansion, into an entrywise bound of the difference between F(q) and a
convex combination of the computed vertex tensors (:meth:`ArcHull.vertices`).

The vertex tensors come from a sparse multilinear contraction over the support of the expansion,
axis by axis from the last one (:meth:`ArcHull.contract`).
"""

from __future__ import annotations

from fractions import Fraction
from math import comb

import numpy as np

from .scratch import Scratch
from .trig_poly import TrigPolyM, harmonic_rotation

_EPS = np.finfo(float).eps

#: (1 + t²)² (1, cos δ, sin δ, cos 2δ, sin 2δ) as polynomials in t = tan(δ/2), coefficients of t⁰ … t⁴
HARMONIC_NUMERATORS = np.array(
    [[1, 0, 2, 0, 1], [1, 0, 0, 0, -1], [0, 2, 0, 2, 0], [1, 0, -6, 0, 1], [0, 4, 0, -4, 0]], dtype=float
)

#: widest half-width (rad) an axis may have for the hull (the end tangents must meet well inside)
MAX_HALF_WIDTH = 1.2


def bernstein_of_powers(deg: int) -> np.ndarray:
    """E[k, j]: the j-th Bernstein coefficient (degree ``deg``, u ∈ [0, 1]) of (2u − 1)^k, exact rationals rounded."""
    E = np.zeros((deg + 1, deg + 1))
    for k in range(deg + 1):
        a = [Fraction(comb(k, m) * 2**m * (-1) ** (k - m)) for m in range(k + 1)] + [Fraction(0)] * (deg - k)
        for j in range(deg + 1):
            E[k, j] = float(sum(Fraction(comb(j, m), comb(deg, m)) * a[m] for m in range(j + 1)))
    return E


#: the Bernstein coefficients of the powers of 2u − 1 at degree 4 (:func:`bernstein_of_powers`)
BERNSTEIN4 = bernstein_of_powers(4)


#: the kinds of axis :func:`axis_points` knows, and their number of points
POINTS = {"arc": 3, "arc2": 3, "prismatic": 3, "bezier": 5, "arc_affine": 3}


def max_width(kind: str) -> float:
    """The widest half-width an axis of this kind may have (the double-angle arcs need w < π/4)."""
    return 0.7 if kind == "arc2" else MAX_HALF_WIDTH


def on_curve(kind: str) -> tuple[int, int]:
    """The indices of the two points of :func:`axis_points` that lie on the curve (those of δ = ±w); the others
    are off it (the triangle's apex first, the Bézier and Bernstein points in order along the arc; the
    ``arc_affine`` points of δ = ±w lie on it up to their box)."""
    return (1, 2) if kind in ("arc", "arc2", "arc_affine") else (0, 2 if kind == "prismatic" else 4)


def axis_points(kind: str, c: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points V (N, r, p) whose hull holds h(c + δ) for |δ| ≤ w on an axis of the given kind (see
    :class:`ArcHull`), and a bound φ (N, p) of their rounding.

    ``w`` must bound the half-width from above; the points are exact for that w up to φ."""
    N = len(c)
    if kind == "prismatic":  # (1, c + δ, c² + 2cδ + δ²): Bernstein coefficients on δ ∈ [−w, w] (degree 2)
        one = np.ones_like(c)
        V = np.stack(
            [
                np.stack([one, c - w, c * c - 2 * c * w + w * w], -1),
                np.stack([one, c, c * c - w * w], -1),
                np.stack([one, c + w, c * c + 2 * c * w + w * w], -1),
            ],
            axis=1,
        )
        big = np.abs(c) + w
        phi = 8 * _EPS * np.stack([np.zeros_like(c), big, big * big + w * w], -1)
        return V, np.nextafter(phi, np.inf)
    if np.any(w > max_width(kind)):
        raise ValueError(f"{kind} axis: half-width {float(w.max()):.3g} is beyond the hull's {max_width(kind)}")
    if kind == "arc_affine":
        cw, sw = np.cos(w), np.sin(w)
        H = np.zeros((N, 3, 5))
        H[:, :, 0] = 1.0
        H[:, 0, 1] = 1.0 / cw
        H[:, 1, 1], H[:, 1, 2] = cw, sw
        H[:, 2, 1], H[:, 2, 2] = cw, -sw
        gap = (1.0 - cw) + _EPS  # ≥ 1 − cos w: cos w within an ulp (≤ ε/2 near 1), the subtraction exact
        rho1 = 0.25 * gap * gap * (1 + 4 * _EPS)  # the double angle's box about the chord, shifted to its middle
        H[:, :, 3] = (-1.0 - 2.0 * cw)[:, None] + (2.0 * (1.0 + cw))[:, None] * H[:, :, 1] - rho1[:, None]
        H[:, :, 4] = (1.0 + cw)[:, None] * H[:, :, 2]
        box = np.zeros((N, 5))
        box[:, 3] = rho1
        box[:, 4] = sw * gap * (1 + 4 * _EPS)
        # the points' rounding (cos w, sin w and 1/cos w within an ulp or two, a few operations each) on the box
        phiH = box[:, None, :] + 16 * _EPS * (np.abs(H) + 1.0)
        phiH[:, :, 0] = 0.0
    elif kind in ("arc", "arc2"):
        phi_ang = 2 * w if kind == "arc2" else w
        cw, sw = np.cos(phi_ang), np.sin(phi_ang)
        H = np.zeros((N, 3, 5))
        H[:, :, 0] = 1.0
        a, b = (3, 4) if kind == "arc2" else (1, 2)
        H[:, 0, a] = 1.0 / cw
        H[:, 1, a], H[:, 1, b] = cw, sw
        H[:, 2, a], H[:, 2, b] = cw, -sw
        phiH = 4 * _EPS * np.abs(H)
        phiH[:, :, 0] = 0.0
    else:
        tau = np.nextafter(np.tan(0.5 * w) * (1 + 4 * _EPS), np.inf)
        pw = np.stack([tau**e for e in range(5)], axis=-1)  # (N, 5): τ^k, each within k ulps
        b = np.einsum("hk,nk,kj->njh", HARMONIC_NUMERATORS, pw, BERNSTEIN4)  # (N, control j, harmonic h)
        babs = np.einsum("hk,nk,kj->njh", np.abs(HARMONIC_NUMERATORS), pw, np.abs(BERNSTEIN4))
        e = 16 * _EPS * babs  # |b̂ − b|: 5 terms, τ^k and E rounded
        den = b[:, :, 0] - e[:, :, 0]
        if np.any(den <= 0):
            raise ArithmeticError("the rational Bézier weights are not positive at this width")
        H = b / b[:, :, :1]
        phiH = (e + np.abs(H) * e[:, :, :1] * (1 + 2 * _EPS)) / den[:, :, None] + 2 * _EPS * np.abs(H)
        H[:, :, 0] = 1.0
        phiH[:, :, 0] = 0.0
    R = harmonic_rotation(c)
    Ra = np.abs(R)
    V = np.einsum("nab,nvb->nva", R, H)
    # |R̂ − R| ≤ 2ε|R̂| + ε (libm to an ulp), the products' rounding (5 terms), the points' own φ
    phiV = np.einsum("nab,nvb->nva", Ra, phiH) + 16 * _EPS * np.einsum("nab,nvb->nva", Ra + _EPS, np.abs(H))
    return V, np.nextafter(phiV.max(axis=1) * (1 + 1e-12), np.inf)


class ArcHull:
    """Vertex tensors of one expansion (:class:`.trig_poly.TrigPolyM`) over boxes (see the module docstring).

    ``cols``: the tail entries (flat indices of the coefficient tensors' trailing axes) to compute;
    ``scale``: a factor per entry (default 1) the vertex tensors carry, e.g. ≥ √m for an entry that stands for m
    equal ones, so that norms of the scaled entries bound those of the full tensor; its rounding is in the
    error bound.  ``reduce``: axes (indices into ``tp.dims``) of the Bézier kind to take as ``arc_affine``
    instead (three points, an error box that grows with the width).
    """

    def __init__(
        self,
        tp: TrigPolyM,
        cols: np.ndarray | None = None,
        scale: np.ndarray | None = None,
        reduce: tuple[int, ...] = (),
    ):
        self.tp = tp
        Bf = tp.Bs.reshape(len(tp.Bs), -1)
        self.cols = np.arange(Bf.shape[1]) if cols is None else np.asarray(cols)
        self.scale = np.ones(len(self.cols)) if scale is None else np.asarray(scale, dtype=float)
        self.Bs = np.ascontiguousarray(Bf[:, self.cols] * self.scale)
        self.Babs = np.abs(self.Bs)
        self.error = tp.error.reshape(-1)[self.cols] * self.scale * (1 + 2 * _EPS)
        d = len(tp.dims)
        self.kinds = []
        for k, pri in enumerate(tp.prismatic):
            used = set(np.unique(tp.alpha[:, k]).tolist()) if len(tp.alpha) else set()
            self.kinds.append(
                "prismatic" if pri else "arc" if used <= {0, 1, 2} else "arc2" if used <= {0, 3, 4} else "bezier"
            )
        for k in reduce:
            if self.kinds[k] != "bezier":
                raise ValueError(f"axis {k} is of the {self.kinds[k]} kind; only a Bezier axis is reduced")
            self.kinds[k] = "arc_affine"
        self.counts = [POINTS[kd] for kd in self.kinds]
        #: vertex tensors per box
        self.nvert = int(np.prod(self.counts)) if d else 1
        # the contraction plan, last axis first: per step the parent prefix of every key and its index on the axis
        self._plan = []
        self._dense: list[bool] = []
        keys = tp.alpha
        for m in range(d, 0, -1):
            if m > 1:
                uniq, parent = np.unique(keys[:, : m - 1], axis=0, return_inverse=True)
            else:
                uniq, parent = np.zeros((1, 0), dtype=int), np.zeros(len(keys), dtype=int)
            parent = np.asarray(parent).ravel()
            self._plan.append((parent, keys[:, m - 1].copy(), len(uniq)))
            # a step whose keys fill every (parent, index) slot in order needs no scatter (the widest ones)
            slots = parent * tp.sizes[m - 1] + keys[:, m - 1]
            self._dense.append(
                len(slots) == len(uniq) * tp.sizes[m - 1] and np.array_equal(slots, np.arange(len(slots)))
            )
            keys = uniq
        # rounding of the contraction: per axis a sum of p products (and the products along the axes), doubled,
        # and the scaling of the coefficients
        self.kappa = 4.0 * (sum(tp.sizes) + d + 5) * _EPS
        self._scratch = Scratch()  # the contraction's intermediate arrays, kept between calls

    def max_width(self) -> np.ndarray:
        """The widest half-width per axis the hull accepts (:func:`max_width`)."""
        return np.array([max_width(kd) for kd in self.kinds])

    # ------------------------------------------------------------------ per axis

    def axis_vertices(self, k: int, c: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`axis_points` of axis k."""
        return axis_points(self.kinds[k], c, w)

    # ------------------------------------------------------------------ the contraction

    def contract(self, Vs: list[np.ndarray], B: np.ndarray | None = None) -> np.ndarray:
        """Σ_α B_α Π_i V_i[j_i, α_i] for all vertex index tuples j (C order, the first axis slowest): (N, Π r_i, X).

        ``Vs``: per axis (N, r_i, p_i); ``B``: the coefficients over the support (S, X), default this hull's.
        The intermediate arrays are kept between calls of the same shapes (:class:`.scratch.Scratch`): the products are the
        same, without a fresh allocation (and its page faults) per step."""
        T = self.Bs if B is None else B
        N = Vs[0].shape[0] if Vs else 1
        if not Vs:
            return np.broadcast_to(T.sum(axis=0), (N, 1, T.shape[-1])).copy()
        R = T.shape[-1]
        last = len(self._plan) - 1
        for step, (parent, a, K) in enumerate(self._plan):
            k = last - step
            V = Vs[k]
            p, nv = self.tp.sizes[k], V.shape[1]
            if step == 0:  # the coefficients, shared by all boxes: one product
                D = self._scratch.get(("D0", R), (K, p, R), zero=True)
                D[parent, a] = T
                out = np.matmul(V.reshape(N * nv, p), D.transpose(1, 0, 2).reshape(p, K * R))
                T = self._scratch.get(("T", step, nv, R), (N, K, nv, R)) if step < last else np.empty((N, K, nv, R))
                T[...] = out.reshape(N, nv, K, R).transpose(0, 2, 1, 3)
                T = T.reshape(N, K, nv * R)
            else:
                if self._dense[step]:  # every slot filled, in order: the keys are the slots
                    D = T
                else:  # the keys into their (parent, index) slots, by one flat index; the empty slots stay zero
                    D = self._scratch.get(("D", step, R), (N, K * p, R), zero=True)
                    D[:, parent * p + a] = T
                dest = self._scratch.get(("T", step, nv, R), (N, K, nv, R)) if step < last else None
                T = np.matmul(V[:, None], D.reshape(N, K, p, R), out=dest).reshape(N, K, nv * R)
            R = nv * R
        return T.reshape(N, -1, self.Bs.shape[1] if B is None else B.shape[1])

    def vertices(self, C: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vertex tensors (N, V, X) over the boxes of centres C and half-widths W (N, n, bounds from above),
        and an entrywise bound (N, X) of the distance from F(q), any q in the box, to a convex combination of them:
        the fitting error, the rounding of the contraction and the control points' own."""
        Vs, Xs, Xp = [], [], []
        for k, i in enumerate(self.tp.dims):
            V, phi = self.axis_vertices(k, C[:, i], W[:, i])
            Vs.append(V)
            X = np.abs(V).max(axis=1)
            Xs.append(X[:, None, :])
            Xp.append(np.nextafter((X + phi) * (1 + 2 * _EPS), np.inf)[:, None, :])
        F = self.contract(Vs)
        if not Vs:
            return F, np.broadcast_to(self.error, F[:, 0].shape).copy()
        mag = self.contract(Xs, self.Babs)[:, 0]
        mag_p = self.contract(Xp, self.Babs)[:, 0]
        # Π(X + φ) − Π X weighted by |B|, both computed: the difference of the two sums with their rounding
        spread = np.maximum(mag_p * (1 + self.kappa) - mag * (1 - self.kappa), 0.0)
        err = self.error[None, :] + self.kappa * mag_p + spread
        return F, np.nextafter(err * (1 + 1e-12), np.inf)

    def frobenius(self, E: np.ndarray) -> np.ndarray:
        """The Frobenius norm (…,) of the scaled entries (…, X), rounded up."""
        return np.sqrt((E * E).sum(axis=-1)) * (1 + 4 * len(self.cols) * _EPS) + 1e-300


__all__ = [
    "BERNSTEIN4",
    "HARMONIC_NUMERATORS",
    "MAX_HALF_WIDTH",
    "POINTS",
    "ArcHull",
    "axis_points",
    "bernstein_of_powers",
    "max_width",
    "on_curve",
]

r"""M(q) of a serial arm as an exact trigonometric polynomial, expanded about any box centre.

Structure (from the composite-rigid-body algorithm, :func:`.newton_euler.mass_matrix`):
``M_jk = s_jᵀ(q) F_k(q)`` where the carried twist s_j at body k contains each joint rotation
R_{j+1}, …, R_k once and the composite inertia F_k contains each outboard rotation twice
(R I Rᵀ).  The rotation of a revolute joint is linear in (cos q_i, sin q_i), so every entry of M
is a trigonometric polynomial of degree ≤ 2 in each revolute angle (harmonics
``h = (1, cos q, sin q, cos 2q, sin 2q)``), and a polynomial of degree ≤ 2 in each prismatic
displacement (``h = (1, q, q²)``); M never depends on q₁.  Such a function is fixed by its values
on a tensor grid of 5 (resp. 3) nodes per axis, so

    M(q) = Σ_α B_α Π_i h_{α_i}(q_i)                                           (1)

with coefficient matrices B_α found by interpolation.  The interpolation error E = M − P of the
floating-point fit is itself such a polynomial, hence bounded everywhere by its node values
times the Lebesgue-type constant Λ = Π_i Σ_{α,j} max|h_α| |V_i⁻¹|_{αj}; the node values of M are
enclosed by interval arithmetic (:mod:`.intervals`), so ``error`` is a guaranteed entrywise
bound of |M(q) − P(q)| for every q.

About a centre c (q = c + δ) each axis' harmonics are a fixed linear map of the *local* basis
``g(δ) = (1, s, v, s v, v²)`` with s = sin δ, v = 1 − cos δ (prismatic: ``(1, δ, δ²)``):

    cos(c+δ) = cos c (1 − v) − sin c s,   cos 2(c+δ) = cos 2c (1 − 4v + 2v²) − sin 2c (2s − 2sv), …

so h(c + δ) = A_i(c_i) g(δ) per axis (:meth:`TrigPolyM.maps`) and M(c + δ) = Σ_α B_α Π_i
(A_i g)_{α_i}: any combination of local functions is weighted over the support α alone
(:meth:`TrigPolyM.weights`).  On a box of half-widths w, |s| ≤ sin w, 0 ≤ v ≤ 1 − cos w, so each
local function has an explicit magnitude bound ḡ (:meth:`TrigPolyM.gbar`).  Derivatives are
polynomials of the same kind — (cos q)' = −sin q, (cos 2q)' = −2 sin 2q, (q²)' = 2q — so ∂M/∂q_k
and the Christoffel symbols get the same expansion, their error bounds carried from the fit.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import newton_euler as ne
from .intervals import INTERVAL_OPS, Interval, matrix_enclosure

_EPS = np.finfo(float).eps

# local basis of a revolute axis, g = (1, s, v, sv, v²); h̃(δ) = (1, cos δ, sin δ, cos 2δ, sin 2δ) = T g
_T_REV = np.array([[1, 0, 0, 0, 0], [1, 0, -1, 0, 0], [0, 1, 0, 0, 0], [1, 0, -4, 0, 2], [0, 2, 0, -2, 0]], dtype=float)
# coefficients of f' from those of f in the harmonic basis: f = Σ b_α h_α, f' = Σ (b @ DH)_β h_β
# (cos)' = −sin, (sin)' = cos, (cos 2q)' = −2 sin 2q, (sin 2q)' = 2 cos 2q;  (q)' = 1, (q²)' = 2q
_DH_REV = np.zeros((5, 5))
_DH_REV[1, 2], _DH_REV[2, 1], _DH_REV[3, 4], _DH_REV[4, 3] = -1.0, 1.0, -2.0, 2.0
_DH_PRI = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0]], dtype=float)


def _harmonics(x: np.ndarray, prismatic: bool) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if prismatic:
        return np.stack([np.ones_like(x), x, x * x], axis=-1)
    return np.stack([np.ones_like(x), np.cos(x), np.sin(x), np.cos(2 * x), np.sin(2 * x)], axis=-1)


def harmonic_rotation(c: np.ndarray) -> np.ndarray:
    """R(c) (N, 5, 5) with h(c + δ) = R(c) h(δ) for the revolute harmonics h = (1, cos, sin, cos 2q, sin 2q)."""
    cc, sc, c2, s2 = np.cos(c), np.sin(c), np.cos(2 * c), np.sin(2 * c)
    R = np.zeros((len(c), 5, 5))
    R[:, 0, 0] = 1.0
    R[:, 1, 1], R[:, 1, 2], R[:, 2, 1], R[:, 2, 2] = cc, -sc, sc, cc
    R[:, 3, 3], R[:, 3, 4], R[:, 4, 3], R[:, 4, 4] = c2, -s2, s2, c2
    return R


def product_grid(sizes) -> np.ndarray:
    """All multi-indices of a tensor of the given axis sizes, C order, as (Π sizes, len(sizes)) (one empty row for none)."""
    rows = list(itertools.product(*[range(p) for p in sizes]))
    return np.array(rows, dtype=int).reshape(len(rows), len(sizes))


def mode(T: np.ndarray, A: np.ndarray, k: int) -> np.ndarray:
    """Contract axis ``1 + k`` of T (N, p₁…p_d, …) with A (N, p_k, p'_k) (or (p_k, p'_k)) per batch entry."""
    T = np.moveaxis(T, 1 + k, -1)
    sh = T.shape
    if A.ndim == 2:
        out = T @ A
    else:
        out = (T.reshape(sh[0], -1, sh[-1]) @ A).reshape(sh[:-1] + (A.shape[-1],))
    return np.moveaxis(out, -1, 1 + k)


class TrigPolyM:
    """The expansion (1) of one model's M(q) with a guaranteed bound of its fitting error."""

    def __init__(self, model):
        self.model = model
        self.n = n = model.dof
        self.data, self.vals, self.flags = model.data, model.param_values, model.flags
        self.dims = list(range(1, n))  # q1 never enters M
        self.prismatic = [bool(self.data.prismatic[i]) for i in self.dims]
        self.ranges = ranges = model.joint_ranges()
        self.sizes = [3 if p else 5 for p in self.prismatic]
        nodes, vinv, lam = [], [], []  # per axis: the nodes, the inverse node matrix, its Lebesgue-type constant
        for i, pri in zip(self.dims, self.prismatic):
            if pri:  # any three distinct nodes fit exactly; the error bound holds over the range through hmax
                lo, hi = ranges[i]
                x = np.array([lo, 0.5 * (lo + hi), hi]) if hi - lo > 1e-6 else np.array([lo - 0.5, lo, lo + 0.5])
            else:
                x = 2 * np.pi * np.arange(5) / 5
            V = _harmonics(x, pri)  # V[j, α] = h_α(x_j)
            Vi = np.linalg.inv(V)  # coefficients = Vi @ values
            hmax = (
                np.array([1.0, *(max(abs(ranges[i, 0]), abs(ranges[i, 1])) ** e for e in (1, 2))])
                if pri
                else np.ones(5)
            )
            lam.append(float((hmax[:, None] * np.abs(Vi)).sum()) * (1 + 1e-10))
            nodes.append(x)
            vinv.append(Vi)
        lebesgue = float(np.prod(lam)) if lam else 1.0
        grid = np.array(list(itertools.product(*nodes))) if self.dims else np.zeros((1, 0))
        Q = np.zeros((grid.shape[0], n))
        Q[:, self.dims] = grid
        mid, rad = self._enclose(Q)
        shape = tuple(self.sizes)
        vals = mid.reshape(shape + (n, n))[None]
        B = vals
        for k, Vi in enumerate(vinv):
            B = mode(B, Vi.T, k)
        self.B = B[0]
        # node values of the fit, and the rounding of that evaluation
        P = B
        Pabs = np.abs(B)
        for k, Vi in enumerate(vinv):
            V = np.linalg.inv(Vi)
            P = mode(P, V.T, k)
            Pabs = mode(Pabs, np.abs(V).T, k)
        dev = np.abs(P[0] - mid.reshape(vals.shape[1:])) + rad.reshape(vals.shape[1:])
        dev += 4 * (sum(self.sizes) + 2) * _EPS * Pabs[0]
        node_err = dev.reshape(-1, n, n).max(axis=0)
        #: Guaranteed entrywise bound of |M(q) − P(q)| over all q (the ranges for prismatic axes).
        self.error = np.nextafter(lebesgue * node_err * (1 + 1e-12), np.inf)
        # the derivative of E: |h'_α| ≤ α-order (revolute), ≤ 1, 2|q| (prismatic)
        dl = []
        for i, pri, Vi in zip(self.dims, self.prismatic, vinv):
            if pri:
                hp = np.array([0.0, 1.0, 2 * max(abs(ranges[i, 0]), abs(ranges[i, 1]))])
            else:
                hp = np.array([0.0, 1.0, 1.0, 2.0, 2.0])
            dl.append(float((hp[:, None] * np.abs(Vi)).sum()) * (1 + 1e-10))
        self.derivative_error = []  # per dim k: bound of |∂E/∂q_k|
        lam_arr = np.array(lam)
        for k in range(len(self.dims)):
            f = float(np.prod(np.delete(lam_arr, k))) * dl[k]
            self.derivative_error.append(np.nextafter(f * node_err * (1 + 1e-12), np.inf))
        self._compress()
        self._check()

    def _grid_hmax(self) -> tuple[np.ndarray, np.ndarray]:
        """All multi-indices α (C order) and max_q |Π_i h_{α_i}(q_i)| over the ranges for each."""
        idx = product_grid(self.sizes)
        hmax = np.ones(len(idx))
        for k, (i, pri) in enumerate(zip(self.dims, self.prismatic)):
            if pri:
                r = max(abs(self.ranges[i, 0]), abs(self.ranges[i, 1]))
                hmax = hmax * np.array([1.0, r, r * r])[idx[:, k]]
        return idx, hmax

    def _compress(self, rel: float = 1e-13) -> None:
        """Keep the support α of the coefficients (the rest, rounding noise of the fit, joins ``error``)."""
        tail = self.B.shape[len(self.dims) :]
        flat = self.B.reshape((-1,) + tail)
        size = np.abs(flat).reshape(flat.shape[0], -1).max(axis=1)
        keep = size > rel * max(size.max(), 1e-300)
        idx, hmax = self._grid_hmax()
        hm = hmax.reshape((-1,) + (1,) * len(tail))
        dropped = (np.abs(flat[~keep]) * hm[~keep]).sum(axis=0) if np.any(~keep) else 0.0
        self.error = np.nextafter(self.error + dropped * (1 + 1e-12), np.inf)
        self.alpha = idx[keep]  # lexicographic, so equal prefixes are contiguous
        self.Bs = flat[keep]
        self._select = [np.eye(p)[:, col] for p, col in zip(self.sizes, self.alpha.T)]  # one-hot (p, S) per axis

    def _enclose(self, Q: np.ndarray):
        kin = ne.kinematics(self.data, [Interval(Q[:, i]) for i in range(self.n)], INTERVAL_OPS)
        return matrix_enclosure(ne.mass_matrix(kin, self.vals, self.flags), Q.shape[0])

    def _check(self, samples: int = 64, seed: int = 3) -> None:
        """The structural claim behind (1), tried off the grid: a model outside the span is refused."""
        R = self.model.joint_ranges()
        Q = np.random.default_rng(seed).uniform(R[:, 0], R[:, 1], (samples, self.n))
        mid, rad = self._enclose(Q)
        dev = np.abs(self.evaluate(Q) - mid) - rad
        scale = np.abs(mid).max()
        if np.any(dev > self.error + 1e-9 * scale):
            raise ArithmeticError(
                "M(q) is not the trigonometric polynomial of degree 2 per joint the bounds assume "
                f"(deviation {dev.max():.3g})"
            )

    def evaluate(self, Q: np.ndarray) -> np.ndarray:
        """P(q) at points Q (N, n) → (N, n, n) (floating point; within ``error`` of M plus rounding)."""
        T = np.broadcast_to(self.B, (Q.shape[0],) + self.B.shape)
        for i, pri in zip(self.dims, self.prismatic):  # contract the leading axis each time
            T = np.einsum("n...a,na->n...", np.moveaxis(T, 1, -1), _harmonics(Q[:, i], pri))
        return T

    # ------------------------------------------------------------------ the local expansion about box centres

    def maps(self, C: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per axis, about the centres C (N, n): A_i (N, p, p) with h(c + δ) = A_i g(δ), and |A_i| rounded up."""
        N = C.shape[0]
        out = []
        for i, pri in zip(self.dims, self.prismatic):
            c = C[:, i]
            if pri:
                A = np.zeros((N, 3, 3))
                A[:, 0, 0] = A[:, 1, 1] = A[:, 2, 2] = 1.0
                A[:, 1, 0] = c
                A[:, 2, 0] = c * c
                A[:, 2, 1] = 2 * c
                Aabs = np.abs(A)
            else:
                R = harmonic_rotation(c)
                A = R @ _T_REV
                Aabs = np.abs(R) @ np.abs(_T_REV)
            out.append((A, np.nextafter(Aabs * (1 + 8 * _EPS), np.inf)))
        return out

    def weights(
        self, maps: list[tuple[np.ndarray, np.ndarray]], vecs: list[np.ndarray], *, absolute: bool = False
    ) -> np.ndarray:
        """Π_i (A_i g_i)[α_i] for local-basis vectors g_i (N, V, p) per axis: (N, V, S) over the support α.

        With ``absolute`` the maps are |A_i| (and the vectors should be nonnegative): a majorant.
        """
        out = None
        for (A, Aabs), g, E in zip(maps, vecs, self._select):
            h = np.einsum("nap,nvp->nva", Aabs if absolute else A, g)
            h = (h.reshape(-1, h.shape[-1]) @ E).reshape(
                h.shape[:2] + (E.shape[1],)
            )  # h[..., α_i] by a one-hot product
            out = h if out is None else out * h
        if out is None:
            return np.ones((vecs[0].shape[0] if vecs else 1, 1, len(self.Bs)))
        return out

    def gbar(self, W: np.ndarray) -> list[np.ndarray]:
        """Per axis: (N, p) bounds of |g_γ(δ)| for |δ| ≤ w (W: (N, n) half-widths)."""
        out = []
        for i, pri in zip(self.dims, self.prismatic):
            w = W[:, i]
            if pri:
                g = np.stack([np.ones_like(w), w, w * w], axis=-1)
            else:
                s = np.sin(np.minimum(w, np.pi / 2))
                v = 1 - np.cos(np.minimum(w, np.pi))
                g = np.stack([np.ones_like(w), s, v, s * v, v * v], axis=-1)
            out.append(np.nextafter(g * (1 + 8 * _EPS), np.inf))
        return out

    def kappa(self, n_extra: int = 0) -> float:
        """Rounding factor of a weighted sum over the support (products of d + 1 rounded factors, a
        congruence of 2n terms and a sum of S terms, doubled for safety): 2(2n + d + S + 4 + extra)."""
        return 2.0 * (2 * self.n + len(self.dims) + len(self.Bs) + 4 + n_extra)

    def christoffel(self) -> TrigPolyM:
        """Γ_kij = ½(∂_i M_kj + ∂_j M_ki − ∂_k M_ij) as a polynomial of the same kind, coefficients (…, n, n, n)."""
        n = self.n
        D = [np.zeros_like(self.B)] + [self._derivative_coefficients(k) for k in range(len(self.dims))]
        E = [np.zeros((n, n))] + [self.derivative_error[k] for k in range(len(self.dims))]
        G = np.empty(self.B.shape[: len(self.dims)] + (n, n, n))
        err = np.empty((n, n, n))
        for k in range(n):
            for i in range(n):
                for j in range(n):
                    G[..., k, i, j] = 0.5 * (D[i][..., k, j] + D[j][..., k, i] - D[k][..., i, j])
                    err[k, i, j] = 0.5 * (E[i][k, j] + E[j][k, i] + E[k][i, j])
        _, hmax = self._grid_hmax()  # rounding of the half-sums, over every q
        err += 8 * _EPS * np.einsum("a,akij->kij", hmax, np.abs(G.reshape((-1, n, n, n))))
        out = object.__new__(TrigPolyM)
        out.__dict__.update(self.__dict__)
        out.B = G
        out.error = np.nextafter(err * (1 + 1e-12), np.inf)
        out._compress()
        return out

    def derivative(self, j: int) -> TrigPolyM:
        """∂M/∂q_j as a polynomial of the same kind (coefficients B ×_k D_h, support and errors carried)."""
        k = self.dims.index(j)
        out = object.__new__(TrigPolyM)
        out.__dict__.update(self.__dict__)
        out.B = self._derivative_coefficients(k)
        out.error = self.derivative_error[k]
        out._compress()
        return out

    def _derivative_coefficients(self, k: int) -> np.ndarray:
        """The dense coefficients of ∂P/∂q along axis k (exact: the map multiplies by 0, ±1, ±2)."""
        return mode(self.B[None], _DH_PRI if self.prismatic[k] else _DH_REV, k)[0]


__all__ = ["TrigPolyM", "harmonic_rotation", "mode", "product_grid"]

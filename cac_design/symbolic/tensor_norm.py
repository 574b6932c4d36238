r"""Guaranteed upper bounds of the norm of a symmetric bilinear map by a sum-of-squares certificate.

The Coriolis constant of property P3 at one configuration is the norm of the Christoffel tensor,
a bilinear map Γ(x, y)_k = Σ_ij Γ_kij x_i y_j symmetric in (i, j):

    ‖Γ‖ = max_{|x| = |y| = 1} ‖Γ(x, y)‖ = max_{|x| = 1} ‖Γ(x, x)‖

(Banach: for every unit z, z·Γ is a symmetric bilinear form, whose norm is that of its quadratic
form).  So ‖Γ‖² is the maximum over the unit sphere of the quartic form

    p(x) = Σ_k (xᵀ Γ_k x)² = m(x)ᵀ Q m(x),    Q = Σ_k g_k g_kᵀ,

in the n(n+1)/2 quadratic monomials m(x) = (x_i², x_i x_j (i < j)), with g_k = (Γ_kii, 2Γ_kij).
Also ‖x‖⁴ = mᵀ D₀ m with D₀ = diag(1 on the squares, 2 on the products), and mᵀ L m ≡ 0 for every L
whose entries cancel monomial by monomial.  Hence

    t D₀ − Q − L ⪰ 0    ⟹    p(x) ≤ t ‖x‖⁴    for all x,

the first-order sum-of-squares (Shor) bound.  The unfolding norms (rows k against columns (i, j),
or (k, j) against i) are the special case L = 0 with a cruder metric; on the example robots they
exceed the tight constant by 10–20 %, whereas the best L (a semidefinite program, solved by
Clarabel, :meth:`QuarticNorm.multiplier`) met the tight constant to the solver's tolerance at every
configuration tried.

The program only *chooses* L.  The bound is proven afterwards (:meth:`QuarticNorm.bound_sq`): a
floating-point Cholesky factorisation of t D₀ − Q − L with Rump's margin, the rounding of Q added
to the margin, and the residual of the floating L (how far its entries fail to cancel exactly)
added to t.  An inaccurate or failed solve therefore costs tightness, never soundness.

The map Γ ↦ λ_max(D₀^{-1/2}(Q(Γ) + L)D₀^{-1/2}) is convex for a fixed L (Q(Γ) is a sum of
squares of linear maps of Γ, convex in the Loewner order), so over a polytope of tensors its
maximum is at a vertex: one multiplier serves a whole box of configurations
(:func:`.spatial_bounds.coriolis.c_boxes`).
"""

from __future__ import annotations

import itertools

import numpy as np

from .intervals import positive_definite

_EPS = np.finfo(float).eps


#: Clarabel's thread count for the multiplier programs.  One: the solves run in forked box workers
#: (``symbolic/box_pool.py``), and with Clarabel's default (0, automatic) its LDL factorisation (faer) waits on rayon's
#: thread pool, which a fork does not copy, so a worker forked after the parent had solved one such program waited
#: for ever.  One thread gives the bits of the threaded solve (tests/test_tensor_norm.py) and is no slower at these
#: sizes (21 × 21 cones for 6 joints: 19 against 22 ms a solve).
SDP_THREADS = 1


class QuarticNorm:
    """The certificate of the module docstring for n × n × n tensors (fixed structure, any Γ)."""

    def __init__(self, n: int):
        self.n = n
        self.iu = np.triu_indices(n)  # monomial a ↔ (i, j), i ≤ j
        P = self.P = len(self.iu[0])
        self.d0 = np.where(self.iu[0] == self.iu[1], 1.0, 2.0)
        # group the pairs (a ≤ b) of monomials by the quartic monomial m_a m_b they make
        groups: dict[tuple[int, ...], list[tuple[int, int]]] = {}
        for a, b in itertools.combinations_with_replacement(range(P), 2):
            key = tuple(sorted((int(self.iu[0][a]), int(self.iu[1][a]), int(self.iu[0][b]), int(self.iu[1][b]))))
            groups.setdefault(key, []).append((a, b))
        self.groups = list(groups.values())
        # free entries of L: every pair but one pivot per monomial (the pivot cancels the others)
        free, pivot_of = [], []
        for g in self.groups:
            diag = [k for k, (a, b) in enumerate(g) if a == b]
            p = diag[0] if diag else 0
            for k, ab in enumerate(g):
                if k != p:
                    free.append(ab)
                    pivot_of.append(g[p])
        self.free, self.pivot_of = free, pivot_of
        self._A = None

    @staticmethod
    def _c(a: int, b: int) -> float:
        return 1.0 if a == b else 2.0

    # ------------------------------------------------------------------ Q and its rounding

    def gram(self, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Q (…, P, P) of p(x) = Σ_k (xᵀ F_k x)² from F (…, k, i, j) (the upper triangle in (i, j) is read),
        and a bound (…,) of the Frobenius norm of its rounding error."""
        i, j = self.iu
        G = F[..., i, j] * self.d0  # (…, k, P): exact (a scaling by 1 or 2)
        Q = np.einsum("...ka,...kb->...ab", G, G)
        Qa = np.einsum("...ka,...kb->...ab", np.abs(G), np.abs(G))
        gamma = (self.n + 2) * _EPS / (1 - (self.n + 2) * _EPS)
        return Q, gamma * np.sqrt((Qa * Qa).sum(axis=(-2, -1)))

    # ------------------------------------------------------------------ the multiplier (SDP)

    def _structure(self):
        """Clarabel's data for min t s.t. t D₀ − Q − L(y) ⪰ 0 (PSD cone, upper triangle by columns, √2 off the diagonal)."""
        if self._A is None:
            from scipy import sparse

            P = self.P
            col_of = {}
            for c in range(P):
                for r in range(c + 1):
                    col_of[(r, c)] = len(col_of)
            k = len(col_of)
            # the cone's entry order (upper triangle by columns) and its √2 on the off-diagonal entries
            self._svec_r, self._svec_c = (np.array(x) for x in zip(*col_of))
            self._svec_w = np.where(self._svec_r == self._svec_c, 1.0, np.sqrt(2.0))
            rows, cols, vals = [], [], []
            for a in range(P):  # column 0: t → −svec(D₀)
                rows.append(col_of[(a, a)])
                cols.append(0)
                vals.append(-self.d0[a])
            for f, ((a, b), (pa, pb)) in enumerate(zip(self.free, self.pivot_of)):
                # L(y) gets y_f at (a, b) and −(c_ab / c_pivot) y_f at the pivot; the cone row is −L
                for (r, c), v in (((a, b), 1.0), ((pa, pb), -self._c(a, b) / self._c(pa, pb))):
                    rows.append(col_of[(min(r, c), max(r, c))])
                    cols.append(1 + f)
                    vals.append(v * (1.0 if r == c else np.sqrt(2.0)))
            self._A = sparse.csc_matrix((vals, (rows, cols)), shape=(k, 1 + len(self.free)))
        return self._A

    def multiplier(self, Q: np.ndarray) -> np.ndarray:
        """A good L for one Q (P, P): Clarabel's solution of the program (zero when the solve fails)."""
        import clarabel
        from scipy import sparse

        A = self._structure()
        P = self.P
        scale = max(float(np.abs(Q).max()), 1e-300)
        Qs = Q / scale
        b = -(Qs[self._svec_r, self._svec_c] * self._svec_w)
        q = np.zeros(A.shape[1])
        q[0] = 1.0
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_threads = SDP_THREADS
        solver = clarabel.DefaultSolver(
            sparse.csc_matrix((A.shape[1], A.shape[1])), q, A, b, [clarabel.PSDTriangleConeT(P)], settings
        )
        sol = solver.solve()
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            return np.zeros((P, P))
        return self.assemble(np.asarray(sol.x)[1:]) * scale

    def assemble(self, y: np.ndarray) -> np.ndarray:
        """L(y) (P, P): y on the free entries, each pivot cancelling its monomial's other entries."""
        P = self.P
        L = np.zeros((P, P))
        for f, ((a, b), (pa, pb)) in enumerate(zip(self.free, self.pivot_of)):
            L[a, b] = L[b, a] = y[f]
            v = L[pa, pb] - self._c(a, b) / self._c(pa, pb) * y[f]
            L[pa, pb] = L[pb, pa] = v
        return L

    def residual(self, L: np.ndarray) -> float:
        """A bound of |mᵀ L m| / ‖x‖⁴ for the floating L: Σ over monomials of |Σ c_ab L_ab| (exact sum bounded)."""
        total = 0.0
        for g in self.groups:
            terms = np.array([self._c(a, b) * L[a, b] for a, b in g])
            s = float(terms.sum())
            total += abs(s) + (len(g) + 1) * _EPS * float(np.abs(terms).sum())
        return total * (1 + 4 * len(self.groups) * _EPS)

    # ------------------------------------------------------------------ the proof

    def bound_sq(self, Q: np.ndarray, dQ: np.ndarray, L: np.ndarray, rho) -> np.ndarray:
        """Proven upper bounds (…,) of max_{|x|=1} p(x) for each Q (…, P, P) with multipliers L (broadcast against Q)
        and their residuals ``rho`` (broadcast against the result).

        t is the floating generalised eigenvalue of (Q + L, D₀), raised a little; t D₀ − Q − L ⪰ 0 is then
        proven by Cholesky with the rounding of Q (``dQ``) and of the matrix's own formation in the
        margin, and ``rho`` (:meth:`residual`) is added.  Where the proof fails the bound is +inf."""
        A = Q + L
        s = 1.0 / np.sqrt(self.d0)
        t = np.linalg.eigvalsh(A * s[:, None] * s[None, :])[..., -1]
        mag = np.abs(Q).max(axis=(-2, -1)) + np.abs(L).max(axis=(-2, -1))
        t = t + 1e-9 * np.abs(t) + 1e-12 * mag
        S = t[..., None, None] * np.diag(self.d0) - A
        # |fl(S) − S| ≤ 2ε(|t D₀| + |Q| + |L|) entrywise (two roundings of the formation)
        Sa = np.abs(t)[..., None, None] * np.diag(self.d0) + np.abs(Q) + np.abs(L)
        shift = dQ + 2 * _EPS * np.sqrt((Sa * Sa).sum(axis=(-2, -1))) + 1e-300
        ok = positive_definite(S, shift)
        return np.where(ok, t + rho, np.inf)

    def norm(self, F: np.ndarray) -> float:
        """A proven upper bound of ‖Γ‖ for one tensor F (n, n, n), with its own multiplier."""
        Q, dQ = self.gram(F)
        L = self.multiplier(Q)
        return float(np.sqrt(self.bound_sq(Q, dQ, L, self.residual(L))) * (1 + 4 * _EPS))


__all__ = ["QuarticNorm"]

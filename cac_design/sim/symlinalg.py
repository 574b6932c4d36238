"""Small symmetric-matrix algebra as CasADi SX expressions: packed storage, LDLᵀ inverse, Jacobi λ_min, ‖P⁻¹‖.

Everything here is straight-line SX (no branches), so it differentiates exactly and compiles to C.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

def tri_size(p: int) -> int:
    return p * (p + 1) // 2


def tri_indices(p: int) -> list[tuple[int, int]]:
    """Row-major upper triangle (i ≤ j): the packed order of a symmetric matrix in the state."""
    return [(i, j) for i in range(p) for j in range(i, p)]


def unpack_sym(v, p: int):
    """Symmetric p×p SX matrix from its packed upper triangle."""
    m = ca.SX.zeros(p, p)
    for k, (i, j) in enumerate(tri_indices(p)):
        m[i, j] = v[k]
        m[j, i] = v[k]
    return m


def pack_sym(m, p: int):
    return ca.vertcat(*[m[i, j] for (i, j) in tri_indices(p)])


def unpack_sym_np(v: np.ndarray, p: int) -> np.ndarray:
    """Numeric unpacking; ``v`` may carry leading batch dimensions."""
    v = np.asarray(v, float)
    out = np.zeros(v.shape[:-1] + (p, p))
    for k, (i, j) in enumerate(tri_indices(p)):
        out[..., i, j] = v[..., k]
        out[..., j, i] = v[..., k]
    return out


def pack_sym_np(m: np.ndarray) -> np.ndarray:
    p = m.shape[-1]
    return np.stack([m[..., i, j] for (i, j) in tri_indices(p)], axis=-1)


def ldl_inverse(a, p: int):
    """Inverse of a symmetric matrix by LDLᵀ without square roots (finite for any nonzero pivots)."""
    L = [[None] * p for _ in range(p)]
    D = [None] * p
    for j in range(p):
        dj = a[j, j]
        for k in range(j):
            dj = dj - L[j][k] * L[j][k] * D[k]
        D[j] = dj
        for i in range(j + 1, p):
            s = a[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k] * D[k]
            L[i][j] = s / dj
    # inverse: A⁻¹ = L⁻ᵀ D⁻¹ L⁻¹; columns of L⁻¹ by forward substitution
    Linv = [[ca.SX(0)] * p for _ in range(p)]
    for c in range(p):
        Linv[c][c] = ca.SX(1)
        for i in range(c + 1, p):
            s = ca.SX(0)
            for k in range(c, i):
                s = s - L[i][k] * Linv[k][c]
            Linv[i][c] = s
    inv = ca.SX.zeros(p, p)
    for i in range(p):
        for j in range(i, p):
            s = ca.SX(0)
            for k in range(j, p):
                s = s + Linv[k][i] * Linv[k][j] / D[k]
            inv[i, j] = s
            inv[j, i] = s
    return inv


def inverse_traces(a, p: int):
    """S1 = tr(A⁻¹), S2 = ‖A⁻¹‖_F² = tr(A⁻²) for symmetric A."""
    inv = ldl_inverse(a, p)
    s1 = sum(inv[i, i] for i in range(p))
    s2 = ca.sumsqr(inv)
    return s1, s2


def inv_norm(a, p: int, norm: str):
    """‖A⁻¹‖ for symmetric positive-definite A: ``"spectral"`` = 1/λ_min(A) (Jacobi), ``"frobenius"`` = sqrt(tr A⁻²)."""
    if norm == "spectral":
        return 1.0 / jacobi_eig_min(a, p, vectors=False)[0]
    if norm == "frobenius":
        _, s2 = inverse_traces(a, p)
        return ca.sqrt(s2)
    raise ValueError(norm)


#: cyclic Jacobi sweeps for :func:`jacobi_eig_min` (quadratic convergence; 6 sweeps reach
#: rounding level for p ≤ 6, tested against LAPACK)
JACOBI_SWEEPS = 6


def jacobi_eig_min(a, p: int, sweeps: int = JACOBI_SWEEPS, vectors: bool = True):
    """Smallest eigenvalue and a unit eigenvector of a symmetric SX matrix by cyclic Jacobi rotations.

    Notes
    -----
    Each rotation annihilates a_pq with t = 2 a_pq sgn(d) / (|d| + sqrt(d² + 4 a_pq²) + 10⁻³⁰⁰),
    d = a_qq − a_pp, sgn(0) = +1 (an inner rotation, |φ| ≤ π/4; t = 0 when a_pq = 0, so
    exactly diagonal matrices such as P₀ = I pass through unchanged).  The expression is branch-free
    and is *not* meant to be differentiated by AD (its derivative at coincident eigenvalues is
    undefined); the derivative of λ_min is supplied analytically as v vᵀ (:func:`lambda_min_grad`).
    The eigenvector is the column of the accumulated rotations belonging to the smallest diagonal.
    """
    A = [[a[i, j] for j in range(p)] for i in range(p)]
    V = [[ca.SX(1.0) if i == j else ca.SX(0.0) for j in range(p)] for i in range(p)]
    for _ in range(sweeps):
        for pi in range(p - 1):
            for qi in range(pi + 1, p):
                apq = A[pi][qi]
                d = A[qi][qi] - A[pi][pi]
                sgn = 2 * (d >= 0) - 1
                t = 2 * apq * sgn / (ca.fabs(d) + ca.sqrt(d * d + 4 * apq * apq) + 1e-300)
                c = 1 / ca.sqrt(1 + t * t)
                s = t * c
                tau = s / (1 + c)
                app, aqq = A[pi][pi] - t * apq, A[qi][qi] + t * apq
                for r in range(p):
                    if r in (pi, qi):
                        continue
                    arp, arq = A[r][pi], A[r][qi]
                    A[r][pi] = A[pi][r] = arp - s * (arq + tau * arp)
                    A[r][qi] = A[qi][r] = arq + s * (arp - tau * arq)
                A[pi][pi], A[qi][qi] = app, aqq
                A[pi][qi] = A[qi][pi] = ca.SX(0.0)
                for r in range(p if vectors else 0):
                    vrp, vrq = V[r][pi], V[r][qi]
                    V[r][pi] = vrp - s * (vrq + tau * vrp)
                    V[r][qi] = vrq + s * (vrp - tau * vrq)
    best = A[0][0]
    v = [V[r][0] for r in range(p)]
    for k in range(1, p):
        if vectors:
            cond = A[k][k] < best
            v = [ca.if_else(cond, V[r][k], v[r]) for r in range(p)]
        best = ca.fmin(best, A[k][k])
    return best, (ca.vertcat(*v) if vectors else None)


def lambda_min_grad_packed(v, p: int):
    """∂λ_min/∂(packed upper triangle) = (2 − δ_ij) v_i v_j for a simple eigenvalue with unit eigenvector v."""
    return ca.vertcat(*[(1 if i == j else 2) * v[i] * v[j] for (i, j) in tri_indices(p)])

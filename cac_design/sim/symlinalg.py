"""Small symmetric-matrix algebra as CasADi SX expressions: packed storage, LDLᵀ, λ_min, ‖P⁻¹‖.

Everything here is straight-line SX (no branches), so it differentiates exactly and compiles to C.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: regularisation of the Laguerre square root at coincident eigenvalues (relative to S1²)
LAGUERRE_SQRT_EPS = 1e-16
#: relative gap kept below λ_min by every iterate (so the LDLᵀ factors stay well conditioned)
LAGUERRE_GAP = 1e-10
#: number of Laguerre iterations (linear rate ≤ 0.375 per iteration for an exactly repeated λ_min, cubic otherwise)
LAGUERRE_ITERS = 20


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


def lambda_min(a, p: int, iters: int = LAGUERRE_ITERS):
    """Smallest eigenvalue of a symmetric positive-definite SX matrix by damped Laguerre iteration.

    Notes
    -----
    Laguerre's iteration for det(A − xI) from x₀ = 0 (left of every eigenvalue) moves
    monotonically towards λ_min; it is exact in one step when all eigenvalues coincide and
    cubically convergent otherwise.  With S1 = Σ 1/(λ_k − x), S2 = Σ 1/(λ_k − x)²::

        L = p / (S1 + sqrt((p − 1)(p S2 − S1²) + ε S1²)),   x ← x + max(L − γ x, 0)

    Laguerre's step never passes λ_min; γ = 1e-10 keeps every iterate at a relative distance
    ≥ γ below it, so the LDLᵀ factors stay well conditioned and the expression differentiates
    cleanly (the value is thereby low by at most γ relative).  For an exactly repeated λ_min of
    multiplicity m (P = s P₀ + rank-deficient data, P₀ = p₀ I) the iteration is linear with rate
    ≤ 0.375 (p = 5), so 20 iterations give ≤ 3e-9 relative; otherwise it is cubic.  ε = 1e-16
    regularises the square root where all eigenvalues coincide (p S2 = S1², e.g. P₀ = I at
    t = 0, where λ_min is not differentiable and any element of the subdifferential is
    acceptable to Newton).  Tested against LAPACK in tests/test_sim_linalg.py.
    """
    if p == 1:
        return a[0, 0]
    x = ca.SX(0)
    eye = ca.SX.eye(p)
    for _ in range(iters):
        s1, s2 = inverse_traces(a - x * eye, p)
        disc = ca.fmax((p - 1) * (p * s2 - s1 * s1), 0) + LAGUERRE_SQRT_EPS * s1 * s1
        step = p / (s1 + ca.sqrt(disc))
        x = x + ca.fmax(step - LAGUERRE_GAP * x, 0)
    return x


def inv_norm(a, p: int, norm: str):
    """‖A⁻¹‖ for symmetric positive-definite A: ``"spectral"`` = 1/λ_min(A), ``"frobenius"`` = sqrt(tr A⁻²)."""
    if norm == "spectral":
        return 1.0 / lambda_min(a, p)
    if norm == "frobenius":
        _, s2 = inverse_traces(a, p)
        return ca.sqrt(s2)
    raise ValueError(norm)

"""Euler–Lagrange dynamics of a chain: M, C (Christoffel symbols of the first kind), G, J.

With L = ½ q̇ᵀM(q)q̇ − V(q), the equations of motion are eq. (master)/(slave) of the paper,

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + F,

with  G = ∂V/∂q  and  C_kj = Σ_i c_ijk q̇_i,  c_ijk = ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k).
This choice of C makes Ṁ − 2C skew-symmetric (property P2).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .chain import PlanarChain


@dataclass(frozen=True)
class Dynamics:
    M: sp.Matrix  # n×n
    C: sp.Matrix  # n×n
    G: sp.Matrix  # n×1
    fk: sp.Matrix  # w×1
    J: sp.Matrix  # w×n
    christoffel: tuple  # c[i][j][k] as nested tuples


def christoffel(M: sp.Matrix, q) -> tuple:
    n = len(q)
    dM = [M.diff(qi) for qi in q]  # dM[i][a, b] = ∂M_ab/∂q_i
    return tuple(
        tuple(tuple(sp.expand((dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) / 2) for k in range(n)) for j in range(n))
        for i in range(n)
    )


def derive_dynamics(chain: PlanarChain) -> Dynamics:
    s = chain.sym
    n = chain.spec.dof
    M = chain.mass_matrix()
    c = christoffel(M, s.q)
    C = sp.Matrix(n, n, lambda k, j: sp.expand(sum(c[i][j][k] * s.dq[i] for i in range(n))))
    V = chain.potential()
    G = sp.Matrix([sp.expand(V.diff(qi)) for qi in s.q])
    fk = chain.end_effector()
    J = fk.jacobian(sp.Matrix(s.q))
    return Dynamics(M=M, C=C, G=G, fk=fk, J=J, christoffel=c)


def time_derivative(expr: sp.Matrix, q, dq) -> sp.Matrix:
    """d/dt of a matrix function of q along q̇ (chain rule)."""
    return sp.expand(sum((expr.diff(qi) * dqi for qi, dqi in zip(q, dq)), sp.zeros(*expr.shape)))

"""The paper's printed 2-DOF model (Section 5.1), transcribed here from the paper's LaTeX, with its errata applied.

This is the independent source of the paper robots' golden files (tests/golden/paper-*.json): the golden
expressions are derived by the code under test, and tests/test_golden.py checks them against this
transcription, so a golden file can fail for a reason other than change.  It uses nothing of the package.

The printed model, read as the paper means it (its C entries write the indices of q_{i2}, q̇_{i1}, q̇_{i2} as
q_{2_i}, q̇_{1_i}, q̇_{2_i}; read so), differs from the correct one in two places, both applied by
:func:`corrected` and named in :data:`ERRATA`:

- θ₂ is printed as a copy of θ₁; the printed M and C need θ₂ = l₁ l₂ m₂;
- the second term of G₁ lacks g: (1/l₁)(l₂² m₂ + l₁²(m₁ + m₂) − l₂² m₂) cos q₁ is l₁(m₁ + m₂) cos q₁ without g.

The paper does not print the forward kinematics, Y (eq. linearparametrization) or the filtered-regressor
pieces; they are checked through what the paper does print: J = ∂fk/∂q with the base at the origin, and the
identities Y θ = M a + C b − G, Y_Mdq θ = M q̇, Y_CtG θ = Cᵀ q̇ − G in the corrected printed M, C, G and θ.
"""

from __future__ import annotations

import sympy as sp

R = {"real": True}
P = {"positive": True}
q1, q2, dq1, dq2, ddq1, ddq2, a1, a2, b1, b2 = sp.symbols("q1 q2 dq1 dq2 ddq1 ddq2 a1 a2 b1 b2", **R)
g, l1, l2, m1, m2 = sp.symbols("g l1 l2 m1 m2", **P)

#: the corrections applied to the printed model (entry -> what was changed)
ERRATA = {"theta_2": "printed as theta_1; l1*l2*m2", "G_1": "second term multiplied by g"}


def printed() -> dict[str, sp.Matrix]:
    """The paper's M, C, G, J, Y_o and θ exactly as printed (θ₂ = θ₁, G₁ without g in its second term)."""
    c2, s2 = sp.cos(q2), sp.sin(q2)
    M = sp.Matrix(
        [
            [l2**2 * m2 + l1**2 * (m1 + m2) + 2 * l1 * l2 * m2 * c2, l2**2 * m2 + l1 * l2 * m2 * c2],
            [l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2],
        ]
    )
    C = sp.Matrix([[-l1 * l2 * m2 * s2 * dq2, -l1 * l2 * m2 * s2 * (dq1 + dq2)], [l1 * l2 * m2 * s2 * dq1, 0]])
    G = sp.Matrix(
        [
            sp.Rational(1) / l2 * g * l2**2 * m2 * sp.cos(q1 + q2)
            + sp.Rational(1) / l1 * (l2**2 * m2 + l1**2 * (m1 + m2) - l2**2 * m2) * sp.cos(q1),
            sp.Rational(1) / l2 * g * l2**2 * m2 * sp.cos(q1 + q2),
        ]
    )
    J = sp.Matrix(
        [
            [-l1 * sp.sin(q1) - l2 * sp.sin(q1 + q2), -l2 * sp.sin(q1 + q2)],
            [l1 * sp.cos(q1) + l2 * sp.cos(q1 + q2), l2 * sp.cos(q1 + q2)],
        ]
    )
    Y12 = 2 * c2 * ddq1 + c2 * ddq2 - 2 * s2 * dq1 * dq2 - s2 * dq2**2
    Y22 = c2 * ddq1 + s2 * dq1**2
    Yo = sp.Matrix(
        [[ddq1, Y12, ddq2, g * sp.cos(q1 + q2), g * sp.cos(q1)], [0, Y22, ddq1 + ddq2, g * sp.cos(q1 + q2), 0]]
    )
    th1 = l2**2 * m2 + l1**2 * (m1 + m2)
    theta = sp.Matrix([th1, th1, l2**2 * m2, l2 * m2, l1 * (m1 + m2)])
    return {"M": M, "C": C, "G": G, "J": J, "Yo": Yo, "theta": theta}


def corrected() -> dict[str, sp.Matrix]:
    """:func:`printed` with the two :data:`ERRATA` applied."""
    out = {k: v.copy() for k, v in printed().items()}
    out["theta"][1] = l1 * l2 * m2
    out["G"][0] = g * l2 * m2 * sp.cos(q1 + q2) + g * sp.Rational(1) / l1 * (
        l2**2 * m2 + l1**2 * (m1 + m2) - l2**2 * m2
    ) * sp.cos(q1)
    return out


def expected(robot_values: dict | None = None) -> dict[str, sp.Matrix]:
    """What each golden quantity must satisfy, from the corrected printed model.

    Returns the matrices that the golden ``M, C, G, J, Yo, theta`` must equal, and the right-hand sides that
    ``Y θ``, ``Y_Mdq θ``, ``Y_CtG θ`` and ``∂fk/∂q`` must equal (keys ``Y*theta`` …), plus ``fk(0)``.
    """
    m = corrected()
    M, C, G, J = m["M"], m["C"], m["G"], m["J"]
    a, b, dq = sp.Matrix([a1, a2]), sp.Matrix([b1, b2]), sp.Matrix([dq1, dq2])
    return {
        **m,
        "Y*theta": M * a + C * b - G,
        "Y_Mdq*theta": M * dq,
        "Y_CtG*theta": C.T * dq - G,
        "dfk/dq": J,
        "fk(0)": sp.Matrix([l1 + l2, 0]),
    }

"""The paper's printed 2-DOF model (Section 5, "Simulation Setup"), as printed, and the check.

:func:`paper_errata` compares every printed quantity — M, C, G, J, Y_o and θ — with the
derivation of the same robot and lists each disagreement with the corrected expression.
The printed expressions are transcribed here verbatim (typos included) in the paper's
symbols; they are data to check against, not inputs of the pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .model import DerivedModel


@dataclass(frozen=True, kw_only=True)
class Erratum:
    item: str
    printed: str
    corrected: str
    note: str

    def as_dict(self) -> dict:
        return {"item": self.item, "printed": self.printed, "corrected": self.corrected, "note": self.note}


def printed_model(model: DerivedModel) -> dict[str, sp.Matrix]:
    """The paper's printed M, C, G, J, Y_o and θ in ``model``'s symbols (2-DOF point masses)."""
    q1, q2 = model.q
    dq1, dq2 = model.dq
    ddq1, ddq2 = model.ddq
    g = model.g
    p = {s.name: s for s in model.params}
    m1, m2, l1, l2 = p["m1"], p["m2"], p["l1"], p["l2"]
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
            g * l2**2 * m2 * sp.cos(q1 + q2) / l2 + (l2**2 * m2 + l1**2 * (m1 + m2) - l2**2 * m2) * sp.cos(q1) / l1,
            g * l2**2 * m2 * sp.cos(q1 + q2) / l2,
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
    theta1 = l2**2 * m2 + l1**2 * (m1 + m2)
    theta = sp.Matrix([theta1, theta1, l2**2 * m2, l2 * m2, l1 * (m1 + m2)])  # θ₂ printed as a copy of θ₁
    return {"M": M, "C": C, "G": G, "J": J, "Yo": Yo, "theta": theta}


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.expand(a - b)) == 0


def paper_errata(model: DerivedModel) -> list[Erratum]:
    """Every disagreement between the printed model and the derivation of ``model``.

    Only defined for 2-DOF point-mass arms (the paper's robots); returns [] otherwise.
    """
    if model.dof != 2 or not all(l.is_point_mass for l in model.spec.links):
        return []
    pr = printed_model(model)
    out: list[Erratum] = []
    derived = {"M": model.M, "C": model.C, "G": model.G, "J": model.J}
    for key, mat in derived.items():
        for idx in range(len(mat)):
            i, j = divmod(idx, mat.cols)
            if not _same(pr[key][idx], mat[idx]):
                label = f"{key}_{i + 1}{j + 1}" if mat.cols > 1 else f"{key}_{i + 1}"
                note = f"printed {key} disagrees with the Lagrangian derivation"
                if _same(pr[key][idx].subs(model.g, 1), mat[idx].subs(model.g, 1)):
                    note += "; a term lacks the factor g"
                out.append(
                    Erratum(
                        item=label,
                        printed=str(sp.simplify(pr[key][idx])),
                        corrected=str(sp.factor(mat[idx])),
                        note=note,
                    )
                )
    # θ: compare entry by entry with the derived θ (same order as the paper when the preset
    # carries the paper's parameterization).
    names = list(model.theta_names)
    for k in range(min(len(names), pr["theta"].rows)):
        if not _same(pr["theta"][k], model.theta[k]):
            out.append(
                Erratum(
                    item=f"theta_{k + 1}",
                    printed=str(pr["theta"][k]),
                    corrected=str(model.theta[k]),
                    note="the printed M and C need this entry; the paper prints it as a copy of theta_1"
                    if k == 1
                    else "printed parameter disagrees with the derivation",
                )
            )
    # Y_o: the printed regressor against the derived one (same θ order).
    if model.Yo.shape == pr["Yo"].shape:
        for idx in range(len(model.Yo)):
            if not _same(pr["Yo"][idx], model.Yo[idx]):
                i, j = divmod(idx, model.Yo.cols)
                out.append(
                    Erratum(
                        item=f"Yo_{i + 1}{j + 1}",
                        printed=str(pr["Yo"][idx]),
                        corrected=str(model.Yo[idx]),
                        note="printed regressor disagrees with the derivation",
                    )
                )
    # The printed Y_o with the printed θ does not reproduce the printed (and derived) dynamics.
    resid = (pr["Yo"] * pr["theta"] - model.tau).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    if any(e != 0 for e in resid):
        out.append(
            Erratum(
                item="Yo*theta (printed)",
                printed="Yo*theta = M ddq + C dq + G",
                corrected=f"residual {[str(sp.factor(e)) for e in resid]}",
                note="with the printed theta the regression identity (P4) fails; with theta_2 = l1*l2*m2 it holds",
            )
        )
    out.append(
        Erratum(
            item="Y (eq. linearparametrization)",
            printed="not printed",
            corrected=f"Y = {[[str(e) for e in row] for row in model.Y.tolist()]} with a = lambda*e_v, b = lambda*e",
            note="derived: Y theta = M a + C(q, dq) b - G; e_v needs the remote velocity, "
            "so velocities travel through the channel",
        )
    )
    return out

"""Independent numpy checks of an LMI verdict: primal (λ_max(Π(R)) < 0) and dual (a Z ⪰ 0 refuting Π ≺ 0)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .lmi_inputs import LmiInputs, build_pi


@dataclass(frozen=True, kw_only=True)
class Certificate:
    """What numpy, not the solver, says about a verdict.

    Attributes
    ----------
    max_eig
        λ_max(Π(R_m, R_s)) of Π rebuilt with numpy (eq. (LMI_PI)) from the returned R (eigvalsh).
    min_eig_R
        min(λ_min(R_m), λ_min(R_s)); must be > 0.
    verified
        The check confirms the verdict: for "feasible", max_eig < 0 and min_eig_R > 0; for "infeasible"
        from the SDP, the dual bound is ≥ 0; for "infeasible" from the closed form, the numpy max_eig at
        the closed-form minimiser reproduces the closed-form margin (optimality is the closed form's theorem).
    dual_bound
        Lower bound on ⟨Z, Π(R)⟩ over all R ≻ 0 with Π(R) ⪯ 0, for the solver's dual Z (None if unused);
        ≥ 0 proves that no R ≻ 0 makes Π ≺ 0.
    basis
        One sentence saying which of the checks above was applied.
    kind
        Which certificate it is: ``"primal"`` (an R making the matrix negative definite: proves
        feasibility), ``"dual"`` (a Z refuting it: proves infeasibility), ``"closed-form"`` (infeasibility
        by the exact closed form, whose margin numpy reproduces) or ``"none"`` (no verdict to certify).
    """

    max_eig: float
    min_eig_R: float
    verified: bool
    dual_bound: float | None = None
    basis: str = ""
    kind: Literal["primal", "dual", "closed-form", "none"] = "primal"

    @property
    def proves(self) -> Literal["feasibility", "infeasibility"] | None:
        """What a verified certificate of this kind establishes (``None`` if unverified or ``kind="none"``)."""
        if not self.verified or self.kind == "none":
            return None
        return "feasibility" if self.kind == "primal" else "infeasibility"

    def as_dict(self) -> dict[str, Any]:
        db = self.dual_bound
        basis = self.basis
        if db is not None and not np.isfinite(db):  # JSON has no infinity
            basis += "; some α_i ≤ 0, so Π₁ or Π₂ ⪰ 0 for every R ≻ 0 (dual bound +∞)" if db > 0 else ""
            db = None

        def num(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "max_eig": num(self.max_eig),
            "verified": self.verified,
            "min_eig_R": num(self.min_eig_R),
            "dual_bound": db,
            "basis": basis,
            "kind": self.kind,
            "proves": self.proves,
        }


def primal_check(inputs: LmiInputs, R_m: Any, R_s: Any) -> tuple[float, float]:
    """(λ_max(Π(R)), min λ_min(R_i)) with numpy eigvalsh on the symmetrised matrices."""
    R_m = np.asarray(R_m, dtype=float)
    R_s = np.asarray(R_s, dtype=float)
    R_m, R_s = 0.5 * (R_m + R_m.T), 0.5 * (R_s + R_s.T)
    pi = build_pi(inputs, R_m, R_s)
    max_eig = float(np.linalg.eigvalsh(pi)[-1])
    min_r = float(min(np.linalg.eigvalsh(R_m)[0], np.linalg.eigvalsh(R_s)[0]))
    return max_eig, min_r


def dual_bound(inputs: LmiInputs, Z: Any) -> float:
    """Rigorous refutation bound from any symmetric Z (projected onto Z ⪰ 0, trace 1).

    If Π(R) ≺ 0 for some R ≻ 0 then Π₁ ≺ 0 gives 0 ≺ R_i ≺ (α_i/h_i) I (impossible if α_i ≤ 0), and
    ⟨Z, Π(R)⟩ < 0.  Writing ⟨Z, Π(R)⟩ = ⟨Z, Π(0)⟩ + ⟨C_m, R_m⟩ + ⟨C_s, R_s⟩ with
    C_m = h_m Z₁₁ − Z₃₃/h_m, C_s = h_s Z₂₂ − Z₄₄/h_s, the right side is ≥ ⟨Z, Π(0)⟩ + Σ_i (α_i/h_i) Σ_j
    min(λ_j(C_i), 0).  A non-negative value therefore proves strict infeasibility.
    """
    n = inputs.dof
    Z = np.asarray(Z, dtype=float)
    Z = 0.5 * (Z + Z.T)
    w, v = np.linalg.eigh(Z)
    Z = (v * np.clip(w, 0.0, None)) @ v.T
    tr = float(np.trace(Z))
    if not np.isfinite(tr) or tr <= 0.0:
        return -np.inf
    Z = Z / tr
    if inputs.alpha_m <= 0.0 or inputs.alpha_s <= 0.0:
        return np.inf  # Π₁ or Π₂ ⪰ −α I ⪰ 0 for every R ≻ 0: infeasible without any Z
    zero = np.zeros((n, n))
    blk = [slice(k * n, (k + 1) * n) for k in range(4)]
    base = float(np.sum(Z * build_pi(inputs, zero, zero)))
    C_m = inputs.h_m * Z[blk[0], blk[0]] - Z[blk[2], blk[2]] / inputs.h_m
    C_s = inputs.h_s * Z[blk[1], blk[1]] - Z[blk[3], blk[3]] / inputs.h_s
    neg_m = float(np.sum(np.minimum(np.linalg.eigvalsh(0.5 * (C_m + C_m.T)), 0.0)))
    neg_s = float(np.sum(np.minimum(np.linalg.eigvalsh(0.5 * (C_s + C_s.T)), 0.0)))
    return base + inputs.alpha_m / inputs.h_m * neg_m + inputs.alpha_s / inputs.h_s * neg_s


def certify_lmi(inputs: LmiInputs, R_m: Any, R_s: Any) -> Certificate:
    """Check a candidate (R_m, R_s) for strict feasibility of Π ≺ 0 (or Ξ ≺ 0) with numpy alone (any source of R).

    Examples
    --------
    >>> import numpy as np
    >>> from cac_design.analysis import LmiInputs
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, rho_m=0.894, rho_s=1.669)
    >>> certify_lmi(x, 1.0 * np.eye(2), 1.0 * np.eye(2)).verified
    True
    >>> certify_lmi(x, 5.0 * np.eye(2), 1.0 * np.eye(2)).verified   # h_m R_m ⪯ α_m I fails
    False
    """
    max_eig, min_r = primal_check(inputs, R_m, R_s)
    return Certificate(
        max_eig=max_eig,
        min_eig_R=min_r,
        verified=bool(max_eig < 0.0 and min_r > 0.0),
        basis=f"numpy λ_max({inputs.form.matrix}(R)) < 0 and R_i ≻ 0 for the given R",
        kind="primal",
    )

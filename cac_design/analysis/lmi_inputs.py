"""Inputs of the paper's LMIs Π (Theorem) and Ξ (Proposition), their validation and the numpy Π."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError

#: The paper's measured operating point (delay profiles of the simulation section) and gains.
PAPER_POINT = {"h_m": 0.6, "h_s": 1.2, "d_m": 0.9, "d_s": 0.95, "lam_m": 0.5, "lam_s": 0.5, "k_m": 100.0, "k_s": 100.0}
#: ρ^M = λ_max(M) of the paper robots at q2 = 0 (l1 = 0.5, l2 = 0.3; point masses 1.5/0.75 and 2.5/1.5),
#: property P1: the largest eigenvalue of [[θ1 + 2θ2, θ3 + θ2], [θ3 + θ2, θ3]] in full double precision
#: (equal to ``build_model(name).rho_max`` to rounding, tested), so that the LMI needs no model when no
#: robot is named.
PAPER_RHO_MAX = {"paper-master": 0.8941923316101117, "paper-slave": 1.6694596963407133}
PAPER_DOF = 2

#: Things the paper prints wrongly or leaves open in its stability section; reports carry these.
ERRATA: tuple[str, ...] = (
    "Theorem proof, eq. (dotV): the paper writes '-ξΠξ'; the bound that the proof establishes is "
    "dV/dt ≤ ξᵀΠξ − Σ(...), with ξ = col(q̇_m, q̇_s, L_m, L_s) (a transpose is missing and the sign is wrong).",
    "Proposition: the LMI Ξ reuses the label eq:LMI_PI of the Theorem's Π; here it is called eq. (LMI_XI). "
    "Ξ equals Π with the ν-terms doubled (2ν_m, 2ν_s), from V̄ = 2V₁ + V₂ + V₃ + 2V₄ (eq. barV).",
    "λ_m, λ_s are called positive definite matrices after eq. (eta_s), but Π uses them as scalars "
    "(−I/λ_m, λ_s(ρ_s^M)²…); they are taken as positive scalars.",
    "The LMI depends on K_i only through k_i = λ_min(K_i) (proof of the Theorem); any symmetric positive "
    "definite K_i is accepted and reduced to k_i.",
    "Π splits into two 2n×2n blocks sharing R_m, R_s; the LMI is strictly feasible iff 1/λ_i > ν_i and "
    "(h_m + h_s)² < (1/λ_m − ν_m)(1/λ_s − ν_s): the paper states no such condition (derived here, "
    "see cac_design.analysis.closed_form).",
    "Theorem proof, Jensen step for V₃: '(1/h_i) L_i R_i L_i' lacks a transpose: (1/h_i) L_iᵀ R_i L_i.",
    "Theorem proof: ξ = col(q̇_m, q̇_s, L_m, L_s) reuses the symbol of the adaptive coefficient ξ_i = α_i‖Y_iᵀη_i‖/κ_i0.",
    "Proposition proof: integrating eq. (dbarV) gives a sum over i of (4/(k_i²λ_i))∫‖F_i‖², printed as "
    "4/(k_iλ_i) without the sum.",
)


class Form(enum.Enum):
    """Which LMI: the Theorem's Π (free motion) or the Proposition's Ξ (external forces)."""

    THEOREM = "theorem"
    PROPOSITION = "proposition"

    @property
    def nu_factor(self) -> float:
        """Factor on the ν-terms: 1 in Π, eq. (LMI_PI); 2 in Ξ (Proposition)."""
        return 1.0 if self is Form.THEOREM else 2.0

    @property
    def matrix(self) -> str:
        """The symbol of the matrix whose negative definiteness is tested: ``"Π"`` or ``"Ξ"``."""
        return "Π" if self is Form.THEOREM else "Ξ"

    @property
    def label(self) -> str:
        """Equation label: ``"LMI_PI"`` (the paper's) or ``"LMI_XI"`` (the paper reuses LMI_PI for Ξ)."""
        return "LMI_PI" if self is Form.THEOREM else "LMI_XI"


def _finite(field_: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field_, value, "must be a real number") from None
    if not math.isfinite(v):
        raise InputError(field_, value, "must be finite")
    return v


def _scalar(field_: str, value: Any) -> float:
    """A positive LMI scalar (h_i, λ_i, ρ_i^M) within the documented range [MIN_POSITIVE, MAX_MAGNITUDE]."""
    from ..limits import MAX_MAGNITUDE, MIN_POSITIVE

    v = _finite(field_, value)
    if v <= 0.0:
        raise InputError(field_, value, "must be > 0")
    if not MIN_POSITIVE <= v <= MAX_MAGNITUDE:
        raise InputError(field_, value, f"must lie in [{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}] (limit)")
    return v


def _gain_matrix(field_: str, value: Any, dof: int) -> tuple[tuple[float, ...], ...]:
    from ..limits import MAX_DOF, MAX_MAGNITUDE, MIN_POSITIVE

    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field_, value, "must be a scalar or a square matrix of numbers") from None
    if arr.ndim == 0:  # a scalar k means k I
        arr = float(arr) * np.eye(dof)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 1:
        raise InputError(field_, value, "must be a scalar or a square matrix")
    if arr.shape[0] > MAX_DOF:
        raise InputError(field_, value, f"is {arr.shape[0]}x{arr.shape[0]}: too many joints (limit {MAX_DOF})")
    if not np.all(np.isfinite(arr)):
        raise InputError(field_, value, "must be finite")
    if np.abs(arr).max() > MAX_MAGNITUDE:
        raise InputError(field_, value, f"entries must lie within ±{MAX_MAGNITUDE:g} (limit)")
    scale = max(1.0, float(np.max(np.abs(arr))))
    if not np.allclose(arr, arr.T, rtol=0.0, atol=1e-12 * scale):
        raise InputError(field_, value, "must be symmetric")
    kmin = float(np.linalg.eigvalsh(arr)[0])
    if kmin <= 0.0:
        raise InputError(field_, value, "must be positive definite")
    if kmin < MIN_POSITIVE:
        raise InputError(field_, value, f"λ_min must be >= {MIN_POSITIVE:g} (limit)")
    return tuple(tuple(float(x) for x in row) for row in arr)


@dataclass(frozen=True, kw_only=True)
class LmiInputs:
    """Data of the LMI Π, eq. (LMI_PI), or Ξ (Proposition), validated on construction.

    Parameters
    ----------
    h_m, h_s
        Delay bounds, 0 ≤ T_i(t) ≤ h_i, eq. (BoundofDelay); must be > 0.
    d_m, d_s
        Delay-rate bounds, |Ṫ_i| ≤ d_i < 1, eq. (BoundofDelaysderivative); must lie in [0, 1).
    lam_m, lam_s
        The scalars λ_i of eqs. (eta_m), (eta_s); must be > 0.
    K_m, K_s
        Damping gains of eqs. (taum), (taus): a scalar k (meaning k I_n) or a symmetric positive
        definite n×n matrix; the LMI uses k_i = λ_min(K_i).
    rho_m, rho_s
        Upper inertia bounds ρ_i^M of property P1; must be > 0.
    form
        :class:`Form` (or its value ``"theorem"``/``"proposition"``).
    dof
        n, used when ``K_m``/``K_s`` are scalars; otherwise taken from the matrices.

    Raises
    ------
    cac_design.errors.InputError
        Naming the field, for anything outside Assumption 1 or the Theorem's hypotheses.

    See Also
    --------
    cac_design.analysis.resolve.lmi_inputs_for : the inputs of a scenario and/or robots.

    Examples
    --------
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, K_m=[[100, 0], [0, 80]],
    ...               rho_m=0.894, rho_s=1.669, form="proposition")
    >>> x.k_m, x.form.matrix, round(x.alpha_m, 4)        # k_m = λ_min(K_m); Ξ doubles the ν-terms
    (80.0, 'Ξ', 1.9977)
    >>> LmiInputs(h_m=0.6, h_s=1.2, d_m=1.0, d_s=0.95, lam_m=0.5, lam_s=0.5, rho_m=0.894, rho_s=1.669)
    Traceback (most recent call last):
    ...
    cac_design.errors.InputError: d_m: must lie in [0, 1) (Assumption 1) (got 1.0)
    """

    h_m: float
    h_s: float
    d_m: float
    d_s: float
    lam_m: float
    lam_s: float
    K_m: Any = 100.0
    K_s: Any = 100.0
    rho_m: float
    rho_s: float
    form: Form = Form.THEOREM
    dof: int = PAPER_DOF
    _k: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("h_m", "h_s", "lam_m", "lam_s", "rho_m", "rho_s"):
            set_(self, name, _scalar(name, getattr(self, name)))
        for name in ("d_m", "d_s"):
            v = _finite(name, getattr(self, name))
            if not 0.0 <= v < 1.0:
                raise InputError(name, getattr(self, name), "must lie in [0, 1) (Assumption 1)")
            set_(self, name, v)
        if isinstance(self.dof, bool) or not isinstance(self.dof, (int, np.integer)) or self.dof < 1:
            raise InputError("dof", self.dof, "must be a positive integer")
        from ..limits import MAX_DOF

        if self.dof > MAX_DOF:
            raise InputError("dof", self.dof, f"too many joints (limit {MAX_DOF})")
        try:
            set_(self, "form", Form(self.form))
        except ValueError:
            raise InputError("form", self.form, "must be 'theorem' or 'proposition'") from None
        K_m = _gain_matrix("K_m", self.K_m, int(self.dof))
        K_s = _gain_matrix("K_s", self.K_s, int(self.dof))
        if len(K_m) != len(K_s):
            raise InputError("K_s", self.K_s, f"must be {len(K_m)}x{len(K_m)} like K_m")
        set_(self, "K_m", K_m)
        set_(self, "K_s", K_s)
        set_(self, "dof", len(K_m))
        set_(self, "_k", (float(np.linalg.eigvalsh(np.array(K_m))[0]), float(np.linalg.eigvalsh(np.array(K_s))[0])))

    # -- derived scalars -------------------------------------------------------------------
    @property
    def k_m(self) -> float:
        """k_m = λ_min(K_m)."""
        return self._k[0]

    @property
    def k_s(self) -> float:
        """k_s = λ_min(K_s)."""
        return self._k[1]

    @property
    def nu_m(self) -> float:
        """ν_m = λ_s (ρ_s^M)² d_m² / ((1 − d_m) k_s²), times 2 for Ξ (proof of the Theorem, eq. (V4))."""
        return nu_term(self.lam_s, self.rho_s, self.d_m, self.k_s, self.form.nu_factor)

    @property
    def nu_s(self) -> float:
        """ν_s = λ_m (ρ_m^M)² d_s² / ((1 − d_s) k_m²), times 2 for Ξ."""
        return nu_term(self.lam_m, self.rho_m, self.d_s, self.k_m, self.form.nu_factor)

    @property
    def alpha_m(self) -> float:
        """α_m = 1/λ_m − ν_m, so that Π₁ = h_m R_m − α_m I."""
        return 1.0 / self.lam_m - self.nu_m

    @property
    def alpha_s(self) -> float:
        """α_s = 1/λ_s − ν_s, so that Π₂ = h_s R_s − α_s I."""
        return 1.0 / self.lam_s - self.nu_s

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description, with the derived k_i, ν_i, α_i."""
        return {
            "h_m": self.h_m,
            "h_s": self.h_s,
            "d_m": self.d_m,
            "d_s": self.d_s,
            "lam_m": self.lam_m,
            "lam_s": self.lam_s,
            "K_m": [list(r) for r in self.K_m],
            "K_s": [list(r) for r in self.K_s],
            "k_m": self.k_m,
            "k_s": self.k_s,
            "rho_m": self.rho_m,
            "rho_s": self.rho_s,
            "form": self.form.value,
            "dof": self.dof,
            "nu_m": self.nu_m,
            "nu_s": self.nu_s,
            "alpha_m": self.alpha_m,
            "alpha_s": self.alpha_s,
        }


def nu_term(lam_j: Any, rho_j: Any, d_i: Any, k_j: Any, factor: float = 1.0) -> Any:
    """ν_i = factor · λ_j (ρ_j^M)² d_i² / ((1 − d_i) k_j²), j ≠ i (vectorised; proof of the Theorem)."""
    return factor * lam_j * rho_j**2 * d_i**2 / ((1.0 - d_i) * k_j**2)


def build_pi(inputs: LmiInputs, R_m: Any, R_s: Any) -> np.ndarray:
    """Π of eq. (LMI_PI) (or Ξ, by ``inputs.form``) as a dense 4n×4n numpy array, in the paper's layout.

    Ordering of ξ = col(q̇_m, q̇_s, L_m, L_s) (proof of the Theorem):
    Π = [[Π₁, 0, 0, −I], [0, Π₂, −I, 0], [0, −I, −R_m/h_m, 0], [−I, 0, 0, −R_s/h_s]],
    Π₁ = −I/λ_m + h_m R_m + ν_m I, Π₂ = −I/λ_s + h_s R_s + ν_s I.

    Examples
    --------
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, rho_m=0.894, rho_s=1.669)
    >>> P = build_pi(x, np.eye(2), np.eye(2))
    >>> P.shape, bool(np.allclose(P, P.T)), bool(np.linalg.eigvalsh(P)[-1] < 0)   # R_i = I already works
    ((8, 8), True, True)
    """
    n = inputs.dof
    R_m = np.asarray(R_m, dtype=float).reshape(n, n)
    R_s = np.asarray(R_s, dtype=float).reshape(n, n)
    eye, zero = np.eye(n), np.zeros((n, n))
    pi1 = inputs.h_m * R_m - inputs.alpha_m * eye
    pi2 = inputs.h_s * R_s - inputs.alpha_s * eye
    return np.block(
        [
            [pi1, zero, zero, -eye],
            [zero, pi2, -eye, zero],
            [zero, -eye, -R_m / inputs.h_m, zero],
            [-eye, zero, zero, -R_s / inputs.h_s],
        ]
    )

"""The LMI of the Theorem (Π, eq. (LMI_PI)) and of the Proposition (Ξ) at one point: verdict, margin, certificate.

Entry point: :func:`check_lmi`.  The margin is t* = min over R_m, R_s ⪰ εI of λ_max(Π) (negative ⇔ strictly
feasible).  Three paths (:class:`Method`): the SDP (cvxpy + Clarabel, certificate checked with numpy), the
exact closed form of :mod:`cac_design.analysis.closed_form`, or both (closed-form margin, SDP certificate,
verdicts compared).  A solve that is not ``optimal``, or whose numpy check does not confirm it, is never
reported as feasible: see :class:`LmiStatus`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from .certificate import Certificate, dual_bound, primal_check
from .closed_form import CF_TOL, EPS_R, margin_closed_form
from .lmi_inputs import ERRATA, Form, LmiInputs, build_pi  # noqa: F401  (re-exported)

__all__ = ["ERRATA", "Form", "LmiInputs", "LmiResult", "LmiStatus", "Method", "build_pi", "check_lmi", "lmi_record"]


class Method(enum.Enum):
    """How the margin is obtained."""

    SDP = "sdp"
    CLOSED_FORM = "closed-form"
    BOTH = "both"


class LmiStatus(enum.Enum):
    """Outcome of a check; only ``FEASIBLE`` means the LMI is (certified) strictly feasible."""

    FEASIBLE = "feasible"  #: margin < −tolerance and the numpy certificate confirms it
    INFEASIBLE = "infeasible"  #: margin > tolerance (certified by the dual, or exact closed form)
    BOUNDARY = "boundary"  #: |margin| ≤ tolerance: not decidable at this accuracy
    INACCURATE = "inaccurate"  #: solver returned optimal_inaccurate and no checked certificate settles it
    SOLVER_FAILED = "solver_failed"  #: solver error or status other than optimal; no verdict
    CHECK_FAILED = "check_failed"  #: the numpy check (or the other path) contradicts the solver; no verdict


@dataclass(frozen=True, kw_only=True)
class LmiResult:
    """Result of :func:`check_lmi`.

    Attributes
    ----------
    status
        :class:`LmiStatus`; ``feasible`` is ``status is LmiStatus.FEASIBLE``.
    margin
        t* (closed form for ``closed-form``/``both``, SDP optimum for ``sdp``); ``None`` if the solve failed.
    R_m, R_s
        Certificate matrices (the SDP's for ``sdp``/``both``, r_i* I for ``closed-form``).
    certificate
        The numpy check, :class:`~cac_design.analysis.certificate.Certificate`.
    method, solver, solver_status, tolerance
        Path, solver name (``None`` for the closed form), its raw status, and the decision tolerance on |t*|.
    margin_sdp, margin_closed_form
        Both margins when available (``both`` has the two).
    detail
        Human-readable explanation of a non-feasible status.

    Examples
    --------
    >>> from cac_design.analysis import check_lmi, lmi_inputs_for
    >>> r = check_lmi(lmi_inputs_for("A"), "closed-form")
    >>> r.status.value, r.feasible, round(r.margin, 4), r.R_m.shape
    ('feasible', True, -0.1038, (2, 2))
    """

    status: LmiStatus
    margin: float | None
    R_m: np.ndarray | None
    R_s: np.ndarray | None
    certificate: Certificate | None
    inputs: LmiInputs
    method: Method
    solver: str | None
    solver_status: str | None
    tolerance: float
    margin_sdp: float | None = None
    margin_closed_form: float | None = None
    solve_time: float | None = None
    detail: str = ""

    @property
    def feasible(self) -> bool:
        """``True`` only for a certified strictly feasible LMI (``status is LmiStatus.FEASIBLE``)."""
        return self.status is LmiStatus.FEASIBLE

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict with the contract fields of ``cac-design lmi --json`` (plus ``matrix``, ``equation``)."""

        def mat(R: np.ndarray | None) -> list[list[float]] | None:
            return None if R is None else [[float(x) for x in row] for row in np.asarray(R)]

        def num(x: float | None) -> float | None:  # JSON has no NaN or infinity
            return None if x is None or not math.isfinite(x) else x

        return {
            "feasible": self.feasible,
            "status": self.status.value,
            "margin": num(self.margin),
            "matrix": self.inputs.form.matrix,
            "equation": self.inputs.form.label,
            "R_m": mat(self.R_m),
            "R_s": mat(self.R_s),
            "certificate": None if self.certificate is None else self.certificate.as_dict(),
            "inputs": self.inputs.as_dict(),
            "method": self.method.value,
            "solver": self.solver,
            "solver_status": self.solver_status,
            "tolerance": self.tolerance,
            "margin_sdp": num(self.margin_sdp),
            "margin_closed_form": num(self.margin_closed_form),
            "eps_R": EPS_R,
            "detail": self.detail,
        }


def _norm(inputs: LmiInputs, R_m: np.ndarray, R_s: np.ndarray) -> float:
    return float(np.linalg.norm(build_pi(inputs, R_m, R_s), 2))


def _verdict(t: float, tol: float) -> LmiStatus:
    if t < -tol:
        return LmiStatus.FEASIBLE
    if t > tol:
        return LmiStatus.INFEASIBLE
    return LmiStatus.BOUNDARY


#: relative gap by which the exact condition (h_m + h_s)² < α_m α_s must fail for an infeasible verdict that
#: stands on the condition alone (when floating point cannot reproduce the margin at an extreme scale)
CONDITION_RTOL = 1e-9


def condition_infeasible(inputs: LmiInputs) -> str | None:
    """Why the LMI is infeasible by the exact condition, robustly at any scale (``None``: it is not, clearly).

    α_i ≤ 0 makes the diagonal block h_i R_i − α_i I ⪰ 0 for every R_i ≻ 0 (no R can make the matrix negative
    definite: elementary); otherwise infeasibility is (h_m + h_s)² ≥ α_m α_s of the closed-form theorem,
    compared as h_m + h_s ≥ √α_m √α_s (no overflow) with a relative gap above :data:`CONDITION_RTOL`.
    """
    a_m, a_s = inputs.alpha_m, inputs.alpha_s
    if a_m <= 0.0 or a_s <= 0.0:
        which = "α_m" if a_m <= 0.0 else "α_s"
        return f"{which} ≤ 0, so {inputs.form.matrix}'s diagonal block h_i R_i − α_i I ⪰ 0 for every R_i ≻ 0"
    H, G = inputs.h_m + inputs.h_s, math.sqrt(a_m) * math.sqrt(a_s)
    if H >= G * (1.0 + CONDITION_RTOL):
        return f"h_m + h_s = {H:.9g} ≥ √(α_m α_s) = {G:.9g} (the exact condition of the closed form)"
    return None


def _closed_form(inputs: LmiInputs) -> LmiResult:
    with np.errstate(all="ignore"):  # extreme scales: the verdict rests on the condition, not on warnings
        ts, r_ms, r_ss, _ = margin_closed_form(inputs.h_m, inputs.h_s, inputs.alpha_m, inputs.alpha_s)
    t, r_m, r_s = float(ts[0]), float(r_ms[0]), float(r_ss[0])
    eye = np.eye(inputs.dof)
    R_m, R_s = r_m * eye, r_s * eye
    try:
        max_eig, min_r = primal_check(inputs, R_m, R_s)
    except (np.linalg.LinAlgError, ValueError):
        max_eig, min_r = math.nan, math.nan
    status = _verdict(t, CF_TOL) if math.isfinite(t) else LmiStatus.BOUNDARY
    X = inputs.form.matrix
    # eigvalsh is backward stable: its error is a small multiple of eps·‖Π‖ (‖Π‖ grows like 1/h as h → 0)
    with np.errstate(all="ignore"):
        agrees = bool(abs(max_eig - t) <= 1e-12 * (1.0 + abs(t)) + 1e-13 * _norm(inputs, R_m, R_s))
    by_condition = condition_infeasible(inputs)
    if by_condition is not None and status is not LmiStatus.INFEASIBLE:
        status = LmiStatus.INFEASIBLE  # the margin lost its sign in floating point; the condition did not
    kind: Any
    if status is LmiStatus.FEASIBLE:
        verified = agrees and max_eig < 0.0 and min_r > 0.0
        basis, kind = f"numpy λ_max({X}(r* I)) < 0 at the closed-form minimiser", "primal"
    elif status is LmiStatus.INFEASIBLE:
        verified = agrees or by_condition is not None
        if agrees:
            basis = (
                f"numpy λ_max({X}(r* I)) reproduces the closed-form margin t* > 0; "
                "optimality by the closed-form theorem"
            )
        else:
            basis = f"{by_condition}; numpy cannot reproduce the margin at this scale"
        kind = "closed-form"
    else:
        verified = agrees
        basis, kind = f"numpy λ_max({X}(r* I)) reproduces the closed-form margin; |t*| within the tolerance", "none"
    detail = ""
    if not verified:
        status, detail = LmiStatus.CHECK_FAILED, f"numpy λ_max({X}) = {max_eig:.3e} vs closed form {t:.3e}"
    cert = Certificate(max_eig=max_eig, min_eig_R=min_r, verified=verified, basis=basis, kind=kind)
    return LmiResult(
        status=status,
        margin=t,
        R_m=R_m,
        R_s=R_s,
        certificate=cert,
        inputs=inputs,
        method=Method.CLOSED_FORM,
        solver=None,
        solver_status=None,
        tolerance=CF_TOL,
        margin_closed_form=t,
        detail=detail,
    )


def _sdp(inputs: LmiInputs) -> LmiResult:
    from .sdp import SDP_TOL, SOLVER_NAME, get_sdp

    sol = get_sdp(inputs.dof).solve(inputs)
    common: dict[str, Any] = dict(
        inputs=inputs,
        method=Method.SDP,
        solver=SOLVER_NAME,
        solver_status=sol.status,
        tolerance=SDP_TOL,
        solve_time=sol.solve_time,
    )
    if sol.t is None or sol.R_m is None or sol.R_s is None or sol.status not in ("optimal", "optimal_inaccurate"):
        if inputs.alpha_m <= 0.0 or inputs.alpha_s <= 0.0:  # infeasible without any solve: a verdict at any scale
            return _elementary_infeasible(inputs, common, f"solver status {sol.status}")
        return LmiResult(
            status=LmiStatus.SOLVER_FAILED,
            margin=None,
            R_m=None,
            R_s=None,
            certificate=None,
            detail=f"solver status {sol.status}",
            **common,
        )
    max_eig, min_r = primal_check(inputs, sol.R_m, sol.R_s)
    claim = _verdict(sol.t, SDP_TOL)
    X = inputs.form.matrix
    db = None
    detail = ""
    kind: Any
    if claim is LmiStatus.FEASIBLE:
        verified = max_eig < 0.0 and min_r > 0.0
        basis, kind = f"numpy λ_max({X}(R)) < 0 and R_i ≻ 0 for the returned R", "primal"
    elif claim is LmiStatus.INFEASIBLE:
        db = dual_bound(inputs, sol.Z) if sol.Z is not None else -np.inf
        verified = db >= 0.0
        basis = f"dual bound ⟨Z, {X}(R)⟩ ≥ 0 for every R ≻ 0 with {X}(R) ⪯ 0 (numpy, from the solver's Z)"
        kind = "dual"
    else:
        verified = False
        basis, kind = "|margin| within the SDP tolerance: no verdict to certify", "none"
    # the returned R really attains t (up to the solver's tolerance, relative to the size of Π)
    primal_ok = abs(max_eig - sol.t) <= SDP_TOL * (1.0 + abs(sol.t)) + 1e-9 * _norm(inputs, sol.R_m, sol.R_s)
    status = claim
    proof = bool(verified and primal_ok)
    if sol.status == "optimal_inaccurate":
        robust = claim is LmiStatus.INFEASIBLE or max_eig < -1e-9 * _norm(inputs, sol.R_m, sol.R_s)
        if claim in (LmiStatus.FEASIBLE, LmiStatus.INFEASIBLE) and verified and robust:
            # the certificate is checked with numpy and proves the verdict whatever the solver's accuracy
            # (typically a large n): the verdict stands, its margin is the inaccurate solver's
            detail = (
                f"solver status optimal_inaccurate; the verdict rests on the numpy-checked {kind} certificate; "
                "the margin is the solver's, inaccurate"
            )
            proof = True  # a proof of the verdict; the solver's t need not be attained by this R
        else:
            status, detail = LmiStatus.INACCURATE, "solver status optimal_inaccurate"
    elif claim is not LmiStatus.BOUNDARY and not (verified and primal_ok):
        status = LmiStatus.CHECK_FAILED
        detail = (
            f"numpy check does not confirm '{claim.value}': λ_max(Π(R)) = {max_eig:.6e}, "
            f"solver t = {sol.t:.6e}, min eig R = {min_r:.3e}, dual bound = {db}"
        )
    if (
        status in (LmiStatus.CHECK_FAILED, LmiStatus.INACCURATE)
        and claim is not LmiStatus.FEASIBLE
        and (inputs.alpha_m <= 0.0 or inputs.alpha_s <= 0.0)
    ):
        return _elementary_infeasible(inputs, common, detail, margin=sol.t)
    cert = Certificate(max_eig=max_eig, min_eig_R=min_r, verified=proof, dual_bound=db, basis=basis, kind=kind)
    return LmiResult(
        status=status,
        margin=sol.t,
        R_m=sol.R_m,
        R_s=sol.R_s,
        certificate=cert,
        margin_sdp=sol.t,
        detail=detail,
        **common,
    )


def _elementary_infeasible(
    inputs: LmiInputs, common: dict[str, Any], trouble: str, margin: float | None = None
) -> LmiResult:
    """Infeasible because some α_i ≤ 0 (the diagonal block h_i R_i − α_i I ⪰ 0 for every R_i ≻ 0): no solver needed.

    The SDP path's verdict when the solver itself cannot cope with the scale (``trouble`` says how it failed).
    """
    X = inputs.form.matrix
    which = "α_m" if inputs.alpha_m <= 0.0 else "α_s"
    cert = Certificate(
        max_eig=math.nan,
        min_eig_R=math.nan,
        verified=True,
        dual_bound=math.inf,
        basis=f"{which} ≤ 0: {X}'s diagonal block h_i R_i − α_i I ⪰ 0 for every R_i ≻ 0",
        kind="dual",
    )
    return LmiResult(
        status=LmiStatus.INFEASIBLE,
        margin=margin,
        R_m=None,
        R_s=None,
        certificate=cert,
        detail=f"infeasible by {which} ≤ 0 (the SDP solve did not settle it: {trouble})",
        margin_sdp=margin,
        **common,
    )


def check_lmi(inputs: LmiInputs, method: Method | str = Method.BOTH) -> LmiResult:
    """Decide strict feasibility of Π ≺ 0 (eq. (LMI_PI)) or Ξ ≺ 0 (Proposition) at one point.

    Parameters
    ----------
    inputs
        Validated :class:`LmiInputs` (``inputs.form`` chooses Π or Ξ).
    method
        ``"sdp"``, ``"closed-form"`` or ``"both"`` (default: closed-form margin, SDP certificate; any
        disagreement beyond the SDP tolerance gives :attr:`LmiStatus.CHECK_FAILED`).

    Returns
    -------
    LmiResult

    Notes
    -----
    The margin is t* = min over R_m, R_s ⪰ εI of λ_max(Π(R_m, R_s)), Π of eq. (LMI_PI) (Ξ: ν-terms doubled).
    Exact result (derived in :mod:`cac_design.analysis.closed_form`): the LMI is strictly feasible if and only if

        1/λ_m > ν_m,  1/λ_s > ν_s  and  (h_m + h_s)² < (1/λ_m − ν_m)(1/λ_s − ν_s),

    ν_m = c λ_s (ρ_s^M)² d_m² / ((1 − d_m) k_s²), ν_s = c λ_m (ρ_m^M)² d_s² / ((1 − d_s) k_m²), c = 1 (Theorem) or
    2 (Proposition), k_i = λ_min(K_i); the optimum is attained at R_i = r_i* I.  The SDP path does not use this
    result; ``"both"`` compares the two.

    Examples
    --------
    >>> from cac_design.analysis import LmiInputs, check_lmi
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5,
    ...               K_m=100.0, K_s=100.0, rho_m=0.89419233, rho_s=1.6694597)
    >>> check_lmi(x, "closed-form").feasible
    True
    """
    try:
        method = Method(method)
    except ValueError:
        raise InputError("method", method, "must be 'sdp', 'closed-form' or 'both'") from None
    if method is Method.CLOSED_FORM:
        return _closed_form(inputs)
    sdp = _sdp(inputs)
    if method is Method.SDP:
        return sdp
    cf = _closed_form(inputs)
    assert cf.margin is not None  # the closed form always has a margin
    status, detail = sdp.status, sdp.detail
    cert, R_m, R_s = sdp.certificate, sdp.R_m, sdp.R_s
    disagree = sdp.margin is not None and not abs(sdp.margin - cf.margin) <= sdp.tolerance * (1.0 + abs(cf.margin))
    certified = {LmiStatus.FEASIBLE, LmiStatus.INFEASIBLE}
    if cf.status in certified and sdp.status in certified and sdp.status is not cf.status:
        status = LmiStatus.CHECK_FAILED  # two certified verdicts that contradict each other
        detail = f"SDP says {sdp.status.value}, the closed form {cf.status.value}"
    elif (
        cf.status is LmiStatus.INFEASIBLE
        and cf.certificate is not None
        and cf.certificate.verified
        and sdp.status in (LmiStatus.SOLVER_FAILED, LmiStatus.INACCURATE, LmiStatus.CHECK_FAILED)
    ):
        # an infeasible point is a verdict at any scale: the SDP could not settle it (a failed, inaccurate or
        # unconfirmed solve, typically at an extreme scale) and does not contradict the exact closed form, whose
        # certificate gives the verdict.  Feasibility still needs the SDP's own primal certificate.
        status, cert, R_m, R_s = cf.status, cf.certificate, cf.R_m, cf.R_s
        detail = (
            f"{cf.status.value} by the closed form (its certificate checked with numpy); the SDP did not "
            f"settle it: {sdp.detail or sdp.status.value}"
        )
    elif disagree:
        if status in certified and status is cf.status:  # the same certified verdict, margins apart at this scale
            detail = f"SDP margin {sdp.margin:.9e} differs from the closed form {cf.margin:.9e}; verdicts agree"
        else:
            status = LmiStatus.CHECK_FAILED
            detail = f"SDP margin {sdp.margin:.9e} disagrees with the closed form {cf.margin:.9e}"
    elif status is LmiStatus.BOUNDARY and cf.status is not LmiStatus.BOUNDARY:
        detail = f"SDP cannot decide (|t| ≤ {sdp.tolerance:g}); closed form says {cf.status.value}"
    return LmiResult(
        status=status,
        margin=cf.margin,
        R_m=R_m,
        R_s=R_s,
        certificate=cert,
        inputs=inputs,
        method=Method.BOTH,
        solver=sdp.solver,
        solver_status=sdp.solver_status,
        tolerance=sdp.tolerance,
        margin_sdp=sdp.margin,
        margin_closed_form=cf.margin,
        solve_time=sdp.solve_time,
        detail=detail,
    )


def lmi_record(
    inputs: LmiInputs,
    method: Method | str = Method.BOTH,
    ratio: float | None = None,
    max_delay: bool = True,
    sources: Mapping[str, str] | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """One check as the JSON-ready record of ``cac-design lmi --json`` (and ``result.json``).

    Keys: ``feasible``, ``status``, ``margin``, ``matrix`` (Π or Ξ), ``equation``, ``R_m``, ``R_s``,
    ``certificate`` {``max_eig``, ``verified``, ``kind``, ``proves``, …}, ``inputs``, ``method``, ``solver``,
    ``tolerance``, …; with ``max_delay`` also ``h_max`` (the largest h_m, with h_s = ratio·h_m, see
    :func:`cac_design.analysis.margin.delay_margin`) and ``h_max_detail``; ``sources`` (where each input came
    from), the entries of ``provenance`` (e.g. :meth:`ResolvedLmiInputs.provenance
    <cac_design.analysis.resolve.ResolvedLmiInputs.provenance>`: ``robots``, ``scenario``, ``delay_bounds``)
    and ``errata``.

    Examples
    --------
    >>> from cac_design.analysis import LmiInputs
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, rho_m=0.894, rho_s=1.669)
    >>> rec = lmi_record(x, "closed-form")
    >>> rec["feasible"], rec["matrix"], rec["certificate"]["proves"], round(rec["h_max"], 4)
    (True, 'Π', 'feasibility', 0.9995)
    """
    from .margin import delay_margin

    method = Method(method)
    out = check_lmi(inputs, method).as_dict()
    if max_delay:
        hm = delay_margin(inputs, ratio=ratio, method=method.value).as_dict()
        out["h_max"] = hm["h_m"]
        out["h_max_detail"] = hm
    out["sources"] = dict(sources or {})
    out.update(provenance or {})
    out["errata"] = list(ERRATA)
    return out

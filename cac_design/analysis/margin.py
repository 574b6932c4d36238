"""Delay margin: the largest delay bound keeping Π ≺ 0 (eq. (LMI_PI)) or Ξ ≺ 0 feasible at given gains and d."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..errors import InputError, SolverError
from .closed_form import delay_margin_closed_form
from .lmi_inputs import LmiInputs

#: Bracket width at which the SDP bisection stops (the brief asks for 1e-6).
BISECT_TOL = 1e-7


@dataclass(frozen=True, kw_only=True)
class DelayMargin:
    """Largest h_m (with h_s = ratio · h_m) for which the LMI is strictly feasible (a supremum, not attained).

    Attributes
    ----------
    h_max
        The bound on h_m; ``h_s_max = ratio * h_max``.  From the closed form when available, else the SDP.
    ratio
        h_s/h_m along which the bound is taken (1: equal delay bounds).
    closed_form, sdp
        The closed-form value √(α_m α_s)/(1 + ratio) and the SDP bisection midpoint (``None`` if not run).
    sdp_bracket
        (lo, hi): SDP feasible at lo (or lo = 0), infeasible at hi.
    method, tolerance, n_solves
        Path of ``h_max``, its accuracy, number of SDP solves.
    detail
        Why the SDP cross-check is missing, when it could not be carried out (``""`` otherwise).
    """

    h_max: float
    ratio: float
    method: str
    tolerance: float
    closed_form: float | None = None
    sdp: float | None = None
    sdp_bracket: tuple[float, float] | None = None
    n_solves: int = 0
    detail: str = ""

    @property
    def h_s_max(self) -> float:
        return self.ratio * self.h_max

    def as_dict(self) -> dict:
        return {
            "h_m": self.h_max,
            "h_s": self.h_s_max,
            "ratio": self.ratio,
            "method": self.method,
            "tolerance": self.tolerance,
            "closed_form": self.closed_form,
            "sdp": self.sdp,
            "sdp_bracket": None if self.sdp_bracket is None else list(self.sdp_bracket),
            "n_solves": self.n_solves,
            "detail": self.detail,
        }


def _sdp_feasible(inputs: LmiInputs, h: float, ratio: float) -> bool | None:
    """Is the LMI strictly feasible at h_m = h, h_s = ratio·h by the SDP (``None``: the solve cannot tell)?

    An ``optimal`` solve decides by the sign of its margin.  An ``optimal_inaccurate`` one (Clarabel near the
    boundary, mostly for n > 2) decides only when numpy certifies it: λ_max(Π(R)) < 0 for the returned R
    (feasible) or a non-negative dual bound from its Z (infeasible); otherwise the point lies within the
    solver's accuracy of the boundary and is undecided.
    """
    from .certificate import dual_bound, primal_check
    from .sdp import get_sdp

    x = dataclasses.replace(inputs, h_m=h, h_s=ratio * h)
    sol = get_sdp(inputs.dof).solve(x)
    if sol.t is not None and sol.status == "optimal":
        return sol.t < 0.0
    if sol.t is not None and sol.status == "optimal_inaccurate" and sol.R_m is not None and sol.R_s is not None:
        max_eig, min_r = primal_check(x, sol.R_m, sol.R_s)
        if max_eig < 0.0 and min_r > 0.0:
            return True
        if sol.Z is not None and dual_bound(x, sol.Z) >= 0.0:
            return False
        return None
    raise SolverError(f"SDP status {sol.status} at h_m = {h!r} during the delay-margin bisection")


def _decided(inputs: LmiInputs, h: float, ratio: float) -> bool:
    """:func:`_sdp_feasible`, where an undecided answer is a failure."""
    ok = _sdp_feasible(inputs, h, ratio)
    if ok is None:
        raise SolverError(f"SDP cannot decide feasibility at h_m = {h!r} (inaccurate solve, no numpy certificate)")
    return ok


def _bisect_sdp(inputs: LmiInputs, ratio: float, tol: float) -> tuple[float, float, int]:
    """Bracket [lo, hi] of the delay margin: feasible at lo (or lo = 0), infeasible at hi.

    Where midpoints are undecided (within the SDP's accuracy of the boundary) the bracket is shrunk from both
    sides onto that undecided band instead, and its width is then the accuracy actually reached (> ``tol``).
    """
    n = 1
    lo, hi = 0.0, 1e-6
    if not _decided(inputs, hi, ratio):
        return 0.0, hi, n
    lo, hi = hi, 1.0
    while True:  # double until a decided infeasible point; an undecided probe only moves on
        n += 1
        ok = _sdp_feasible(inputs, hi, ratio)
        if ok is False:
            break
        if ok:
            lo = hi
        hi = 2.0 * hi
        if hi > 1e6:
            raise SolverError("delay-margin bisection found no infeasible h_m below 1e6")
    band: list[float] | None = None  # [u_lo, u_hi]: undecided points seen inside (lo, hi)
    while True:
        if band is None:
            if hi - lo <= tol:
                break
            probes = [0.5 * (lo + hi)]
        else:  # shrink (lo, u_lo) and (u_hi, hi): the bracket ends as tight as the SDP's accuracy allows
            probes = [
                p for p, w in ((0.5 * (lo + band[0]), band[0] - lo), (0.5 * (band[1] + hi), hi - band[1])) if w > tol
            ]
            if not probes:
                break
        for h in probes:
            if not lo < h < hi:
                continue
            n += 1
            ok = _sdp_feasible(inputs, h, ratio)
            if ok is None:
                band = [min(h, band[0]), max(h, band[1])] if band else [h, h]
                continue
            if ok:
                lo = h
            else:
                hi = h
            if band is not None and not (lo < band[0] and band[1] < hi):
                band = [u for u in band if lo < u < hi] or None
                band = None if band is None else [min(band), max(band)]
    return lo, hi, n


def delay_margin(
    inputs: LmiInputs, ratio: float | None = None, method: str = "both", tol: float = BISECT_TOL
) -> DelayMargin:
    """Largest delay bound keeping the LMI of ``inputs.form`` strictly feasible (the h_i of ``inputs`` are ignored).

    Parameters
    ----------
    inputs
        Gains, λ_i, d_i, ρ_i^M and the form; h_m, h_s are replaced along the ray.
    ratio
        h_s/h_m (> 0); ``None`` means h_m = h_s.
    method
        ``"closed-form"`` (exact: h_m^max = √(α_m α_s)/(1 + ratio), see
        :func:`cac_design.analysis.closed_form.delay_margin_closed_form`), ``"sdp"`` (bisection on the sign of
        the SDP margin, to ``tol``) or ``"both"`` (closed-form value, SDP bisection as cross-check; a
        disagreement beyond the bracket raises :class:`~cac_design.errors.SolverError`).
    tol
        Bracket width of the bisection.

    Returns
    -------
    DelayMargin

    Raises
    ------
    cac_design.errors.InputError
        For ``ratio`` ≤ 0 or an unknown ``method``.
    cac_design.errors.SolverError
        When an SDP solve fails or the SDP bracket excludes the closed form (``"both"``).

    Examples
    --------
    >>> from cac_design.analysis import LmiInputs
    >>> x = LmiInputs(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5,
    ...               rho_m=0.8941923316101117, rho_s=1.6694596963407133)
    >>> m = delay_margin(x, method="closed-form")        # h_m = h_s < √(α_m α_s)/2
    >>> round(m.h_max, 6)
    0.999537
    >>> round(delay_margin(x, ratio=2.0, method="closed-form").h_s_max, 6)   # h_s = 2 h_m
    1.332717
    """
    from ..limits import MAX_MAGNITUDE, MIN_POSITIVE

    r = 1.0 if ratio is None else float(ratio)
    if not math.isfinite(r) or r <= 0.0:
        raise InputError("ratio", ratio, "must be a finite number > 0")
    if not MIN_POSITIVE <= r <= MAX_MAGNITUDE:
        raise InputError("ratio", ratio, f"must lie in [{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}] (limit)")
    if method not in ("closed-form", "sdp", "both"):
        raise InputError("method", method, "must be 'sdp', 'closed-form' or 'both'")
    if method != "closed-form" and (inputs.alpha_m <= 0.0 or inputs.alpha_s <= 0.0):
        # infeasible at every delay bound (the diagonal block h_i R_i − α_i I ⪰ 0): no bisection needed
        return DelayMargin(
            h_max=0.0,
            ratio=r,
            method=method,
            tolerance=0.0,
            closed_form=0.0 if method == "both" else None,
            sdp=0.0,
            sdp_bracket=(0.0, 0.0),
            detail="α_m or α_s ≤ 0: infeasible for every delay bound",
        )
    if method == "sdp":
        lo, hi, n = _bisect_sdp(inputs, r, tol)
        mid = 0.5 * (lo + hi)
        return DelayMargin(
            h_max=mid, ratio=r, method="sdp", tolerance=hi - lo, sdp=mid, sdp_bracket=(lo, hi), n_solves=n
        )
    cf = float(delay_margin_closed_form(inputs.alpha_m, inputs.alpha_s, r))
    if method == "closed-form":
        return DelayMargin(h_max=cf, ratio=r, method="closed-form", tolerance=1e-12 * max(1.0, cf), closed_form=cf)
    try:
        lo, hi, n = _bisect_sdp(inputs, r, tol)
    except SolverError as exc:  # the SDP cannot cope with this scale; the exact value stands, said so
        return DelayMargin(
            h_max=cf,
            ratio=r,
            method="both",
            tolerance=1e-12 * max(1.0, cf),
            closed_form=cf,
            detail=f"SDP cross-check not carried out: {exc}",
        )
    mid = 0.5 * (lo + hi)
    slack = 10.0 * tol
    if not (lo - slack <= cf <= hi + slack):
        raise SolverError(f"SDP delay-margin bracket [{lo:.9g}, {hi:.9g}] excludes the closed form {cf:.9g}")
    return DelayMargin(
        h_max=cf,
        ratio=r,
        method="both",
        tolerance=1e-12 * max(1.0, cf),
        closed_form=cf,
        sdp=mid,
        sdp_bracket=(lo, hi),
        n_solves=n,
    )

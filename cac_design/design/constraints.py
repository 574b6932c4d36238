r"""The design's hard constraints: the LMI in closed form (strict, with a stated margin) and the effort limits.

LMI.  At the design's delay bounds (h_i, d_i) the Theorem's Π ≺ 0 (the Proposition's Ξ ≺ 0 where a force
acts) is strictly feasible iff (h_m + h_s)² < α_m α_s, α_i = 1/λ_i − ν_i > 0
(:mod:`cac_design.analysis.closed_form`); the constraint used is the exact optimal margin
t* = min_R λ_max(Π) ≤ −``margin`` (:func:`~cac_design.analysis.closed_form.margin_closed_form`), which is
cheap (no SDP) and exact, so a candidate violating it is rejected before it is simulated.  The SDP
re-verifies the final design with its certificate.

Effort.  |τ_ij(t)| ≤ τ̄_ij for every joint and every run of the ensemble, τ̄ the effort limits (given, or
the robot description's).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.closed_form import margin_closed_form
from ..analysis.lmi_inputs import LmiInputs
from ..errors import InputError
from ..spec.scenario import Scenario

#: default LMI margin: λ_max of the LMI matrix at most −0.01 (the paper's point, Scenario A: t* = −0.104 for Ξ)
LMI_MARGIN = 0.01


@dataclass(frozen=True, kw_only=True)
class LmiConstraint:
    """t*(gains) ≤ −margin at the design's delay bounds (closed form)."""

    base: LmiInputs
    margin: float = LMI_MARGIN

    def inputs(self, sc: Scenario) -> LmiInputs:
        """The LMI's inputs at the scenario's gains (K_i: scalar or diagonal) and the design's delay bounds."""
        n = self.base.dof

        def k(v: Any) -> Any:
            return float(v) if not isinstance(v, tuple) else np.diag(np.broadcast_to(np.asarray(v, float), (n,)))

        return dataclasses.replace(
            self.base, lam_m=sc.cac.master.lam, lam_s=sc.cac.slave.lam, K_m=k(sc.cac.master.K), K_s=k(sc.cac.slave.K)
        )

    def value(self, sc: Scenario) -> float:
        """The exact margin t* (negative: strictly feasible)."""
        x = self.inputs(sc)
        return float(margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)[0][0])

    def delay_scale(self, sc: Scenario) -> float:
        """The largest s with the LMI strictly feasible at (s h_m, s h_s) and the same rates: √(α_m α_s)/(h_m + h_s).

        The ν_i do not depend on h (:mod:`cac_design.analysis.closed_form`, "Delay margin"), so s* h_i is the
        certified delay bound of each channel along the design's ratio h_s/h_m; 0 when some α_i ≤ 0.
        """
        from ..analysis.closed_form import delay_margin_closed_form

        x = self.inputs(sc)
        return float(delay_margin_closed_form(x.alpha_m, x.alpha_s, x.h_s / x.h_m)) / x.h_m

    def violation(self, t_star: float) -> float:
        return max(0.0, t_star + self.margin)

    def as_dict(self) -> dict[str, Any]:
        b = self.base
        return {
            "form": b.form.value,
            "matrix": b.form.matrix,
            "margin": self.margin,
            "h_m": b.h_m,
            "h_s": b.h_s,
            "d_m": b.d_m,
            "d_s": b.d_s,
            "rho_m": b.rho_m,
            "rho_s": b.rho_s,
            "condition": "t* = min_R lambda_max <= -margin (closed form), i.e. (h_m + h_s)^2 < alpha_m alpha_s "
            "with room",
        }


def lmi_constraint(
    scenario: Scenario, models: Any, boxes: Any, margin: float = LMI_MARGIN, base_dir: Any = None
) -> LmiConstraint:
    """The LMI constraint of a scenario's form and robots at the delay boxes' bounds."""
    from ..analysis.resolve import lmi_inputs_for

    if not (isinstance(margin, (int, float)) and 0 <= margin < 10):
        raise InputError("margin", margin, "must be a number in [0, 10)")
    x = lmi_inputs_for(scenario, models=models, base_dir=base_dir)
    x = dataclasses.replace(x, h_m=boxes[0].h, h_s=boxes[1].h, d_m=boxes[0].d, d_s=boxes[1].d)
    return LmiConstraint(base=x, margin=float(margin))


def effort_limits(given: Any, robot: tuple[np.ndarray | None, np.ndarray | None], n: int) -> tuple[np.ndarray, ...]:
    """The limits per joint of both sides: ``given`` (None, a number, or per side a number or n numbers), else
    the robots' own; every joint needs one."""
    out = []
    for k, side in enumerate(("master", "slave")):
        g = given[k] if isinstance(given, (tuple, list)) and len(given) == 2 else given
        if g is None:
            lim = robot[k]
            if lim is None:
                raise InputError(
                    f"max_torque_{side}",
                    None,
                    "no effort limit known for this robot: give one (--max-torque, or the scenario's [actuators])",
                )
        else:
            lim = np.broadcast_to(np.asarray(g, float), (n,)) if np.size(g) in (1, n) else None
            if lim is None or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
                raise InputError(f"max_torque_{side}", g, f"must be one positive number or {n} of them")
        out.append(np.array(lim, float))
    return tuple(out)


def effort_violation(peaks: dict[str, list[float]], limits: tuple[np.ndarray, ...]) -> float:
    """Σ over joints of the relative excess max(0, peak/limit − 1)."""
    v = 0.0
    for side, lim in zip(("master", "slave"), limits):
        v += float(np.sum(np.maximum(0.0, np.asarray(peaks[side]) / lim - 1.0)))
    return v


__all__ = ["LMI_MARGIN", "LmiConstraint", "effort_limits", "effort_violation", "lmi_constraint"]

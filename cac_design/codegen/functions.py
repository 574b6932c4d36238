"""The numeric hand-off object: a robot's derived quantities as CasADi Functions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from ..spec.robot import RobotSpec
    from ..spec.spatial import SpatialRobotSpec


@dataclass(frozen=True, kw_only=True, eq=False)
class ModelFunctions:
    """CasADi Functions of one robot, produced by :func:`cac_design.codegen.build_model`.

    This is what the simulator and the analysis consume; neither needs SymPy.
    Conventions (n = ``dof``, p = ``n_params``, w = task-space dimension, 2 for planar arms):

    ==========  ===========================  =========  ==========================================
    Function    inputs                       output     identity
    ==========  ===========================  =========  ==========================================
    ``M``       ``q``                        ``M`` n×n  inertia matrix, property P1
    ``C``       ``q, dq``                    ``C`` n×n  Coriolis matrix (Christoffel, 1st kind), P2
    ``G``       ``q``                        ``G`` n×1  gravity torque
    ``fk``      ``q``                        ``p`` w×1  end-effector position
    ``J``       ``q``                        ``J`` w×n  end-effector Jacobian ∂fk/∂q
    ``Yo``      ``q, dq, ddq``               ``Yo`` n×p Yo θ = M ddq + C dq + G, eq. (regeressor)
    ``Y``       ``q, dq, a, b``              ``Y`` n×p  Y θ = M a + C(q, dq) b − G, eq. (linearparametrization)
    ``Y_Mdq``   ``q, dq``                    ``Y`` n×p  Y θ = M(q) dq          (filtered prediction error)
    ``Y_CtG``   ``q, dq``                    ``Y`` n×p  Y θ = Cᵀ(q, dq) dq − G  (filtered prediction error)
    ``J6``      ``q``                        ``J`` 6×n  geometric Jacobian of the tip, world-aligned,
                                                        rows (v_x, v_y, v_z, ω_x, ω_y, ω_z)
    ``fk_links`` ``q``                       ``p`` w×(n+1) origins of joints 1…n, then the tip
    ``ID``      ``q, dq, ddq``               ``tau`` n×1 M ddq + C dq + G (+ friction): inverse dynamics
    ==========  ===========================  =========  ==========================================

    When joint friction is modelled (spatial arms with viscous or Coulomb coefficients),
    D(dq) = F_v dq + F_c tanh(dq/ε) joins the identities: Yo θ = M ddq + C dq + G + D,
    Y θ = M a + C b − G − D, Y_CtG θ = Cᵀ dq − G − D (so the closed loop eq. (closeddynamics)
    keeps its form); the armature is part of M.  The sign convention is
    M q̈ + C q̇ + G (+ D) = τ + J_wᵀ F, as Pinocchio's ``rnea`` without friction.

    ``M``, ``C``, ``G``, ``ID`` carry the robot's numbers; ``Yo``, ``Y``, ``Y_Mdq``, ``Y_CtG``,
    ``fk``, ``J``, ``J6``, ``fk_links`` carry only kinematic constants and gravity, so the
    plant can be rebuilt from them with θ as a run-time input.

    Timing: one call of a Function from Python costs about 15 µs of CasADi overhead whatever
    the robot; evaluate many states at once with ``f.map(N)`` (about 1 µs per state or less
    for a 6-DOF arm with the compiled backend), or embed the Functions in a larger graph.

    The two last ones give the acceleration-free filtered regressor of the paper's Remark:
    with W(s) = α/(s+α), W[τ + F] = (α Y_Mdq − α W[Y_Mdq] − W[Y_CtG]) θ for q̇(0) = 0,
    because M q̈ + C q̇ = d/dt(M q̇) − Cᵀ q̇ (property P2: Ṁ = C + Cᵀ).

    Every Function accepts numeric (DM/numpy) or symbolic (SX/MX) arguments, so the
    simulator can embed them in one right-hand side with exact Jacobians.

    Examples
    --------
    >>> import numpy as np
    >>> from cac_design.codegen import build_model
    >>> mf = build_model("paper-master")
    >>> M = np.asarray(mf.M([0.1, 0.2]))                          # 2 x 2, symmetric positive definite
    >>> bool(np.allclose(M, M.T)), mf.task_dim, np.asarray(mf.J([0.1, 0.2])).shape
    (True, 2, (2, 2))
    >>> tau = np.asarray(mf.Yo([0.1, 0.2], [0, 0], [0.3, 0.1])) @ mf.theta   # Y_o θ = M q̈ + C q̇ + G
    >>> bool(np.allclose(tau, M @ [0.3, 0.1] + np.asarray(mf.G([0.1, 0.2])).ravel()))
    True
    """

    name: str
    dof: int
    task_dim: int
    theta: np.ndarray
    theta_names: tuple[str, ...]
    M: ca.Function
    C: ca.Function
    G: ca.Function
    fk: ca.Function
    J: ca.Function
    Yo: ca.Function
    Y: ca.Function
    Y_Mdq: ca.Function
    Y_CtG: ca.Function
    J6: ca.Function | None = None
    fk_links: ca.Function | None = None
    ID: ca.Function | None = None
    backend: str = "sx"  # "sx" (CasADi expression graphs) or "compiled" (generated C, shared library)
    cache_key: str = ""
    meta: dict = field(default_factory=dict)
    #: the robot spec the model was built from (what its bounds are certified from)
    spec: RobotSpec | SpatialRobotSpec | None = field(default=None, repr=False)
    #: bounds computed so far, by (quantity, mode, budget, time limit) (:func:`.bounds.certify_bounds`)
    bound_memo: dict = field(default_factory=dict, repr=False)

    @property
    def n_params(self) -> int:
        return int(self.theta.shape[0])

    def bounds(self, which: str | Sequence[str] | None = None, **kw: Any) -> dict:
        """The bounds ``which`` (default ρ^m, ρ^M, c) as :class:`~cac_design.symbolic.certify.Bound`, computed on
        first request and cached (:func:`cac_design.codegen.certify_bounds`, whose keywords ``kw`` are)."""
        from .bounds import certify_bounds

        return certify_bounds(self, which, **kw)

    def bound(self, quantity: str, **kw: Any) -> Any:
        """One bound: ``"rho_min"``, ``"rho_max"`` or ``"c"`` (:meth:`bounds`)."""
        return self.bounds(quantity, **kw)[quantity]

    @property
    def rho_min(self) -> float:
        """Guaranteed lower bound ρ^m of λ_min(M(q)) over the joint ranges, P1 (computed on first use)."""
        return float(self.bound("rho_min").value)

    @property
    def rho_max(self) -> float:
        """Guaranteed upper bound ρ^M of λ_max(M(q)) over the joint ranges, P1 (computed on first use)."""
        return float(self.bound("rho_max").value)

    @property
    def c_bound(self) -> float:
        """Guaranteed Coriolis bound c of P3, ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (computed on first use)."""
        return float(self.bound("c").value)

    FUNCTION_NAMES = ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")
    #: Functions added later; a cache entry written before them may lack them.
    EXTRA_FUNCTION_NAMES = ("J6", "fk_links", "ID")

    def functions(self) -> dict[str, ca.Function]:
        """The CasADi Functions by name, in a fixed order (the extra ones when present)."""
        out = {k: getattr(self, k) for k in self.FUNCTION_NAMES}
        out.update({k: getattr(self, k) for k in self.EXTRA_FUNCTION_NAMES if getattr(self, k) is not None})
        return out

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names from the robot description (``q1``… for planar chains)."""
        return tuple(self.meta.get("joint_names") or (f"q{k + 1}" for k in range(self.dof)))

    @property
    def joint_limits(self) -> np.ndarray:
        """(n, 2) lower and upper limits; ±inf where a joint has none (planar, continuous)."""
        lim = self.meta.get("joint_limits")
        if not lim:
            return np.tile([-np.inf, np.inf], (self.dof, 1))
        return np.array([[-np.inf if lo is None else lo, np.inf if hi is None else hi] for lo, hi in lim], dtype=float)

"""The numeric hand-off object: a robot's derived quantities as CasADi Functions."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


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
    ==========  ===========================  =========  ==========================================

    The two last ones give the acceleration-free filtered regressor of the paper's Remark:
    with W(s) = α/(s+α), W[τ + F] = (α Y_Mdq − α W[Y_Mdq] − W[Y_CtG]) θ for q̇(0) = 0,
    because M q̈ + C q̇ = d/dt(M q̇) − Cᵀ q̇ (property P2: Ṁ = C + Cᵀ).

    Every Function accepts numeric (DM/numpy) or symbolic (SX/MX) arguments, so the
    simulator can embed them in one right-hand side with exact Jacobians.
    """

    name: str
    dof: int
    task_dim: int
    theta: np.ndarray
    theta_names: tuple[str, ...]
    rho_min: float
    rho_max: float
    c_bound: float
    M: ca.Function
    C: ca.Function
    G: ca.Function
    fk: ca.Function
    J: ca.Function
    Yo: ca.Function
    Y: ca.Function
    Y_Mdq: ca.Function
    Y_CtG: ca.Function
    backend: str = "sx"  # "sx" (CasADi expression graphs) or "compiled" (generated C, shared library)
    cache_key: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def n_params(self) -> int:
        return int(self.theta.shape[0])

    FUNCTION_NAMES = ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")

    def functions(self) -> dict[str, ca.Function]:
        """The CasADi Functions by name, in a fixed order."""
        return {k: getattr(self, k) for k in self.FUNCTION_NAMES}

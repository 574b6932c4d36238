"""The symbolic hand-off object :class:`DerivedModel` and :func:`derive`, the whole derivation."""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeVar, overload

import sympy as sp

from ..spec.robot import RobotSpec, load_robot
from .chain import make_chain
from .dynamics import derive_dynamics
from .parse import parse_expression
from .regressor import BaseParameters, base_parameters, reparameterization

if TYPE_CHECKING:
    from ..progress import Stages
    from ..spec.spatial import SpatialRobotSpec
    from .spatial_model import SpatialModel

#: a SymPy expression or matrix (what :meth:`DerivedModel.numeric` substitutes into)
_Sym = TypeVar("_Sym", sp.Basic, sp.MatrixBase)


@dataclass(frozen=True, eq=False)
class DerivedModel:
    """Everything derived for one robot, symbolic in ``q, dq, ddq, a, b`` and the parameters.

    Identities (all certified by :mod:`.certify`):

    - ``Yo θ ≡ M ddq + C dq + G``                      eq. (regeressor), property P4
    - ``Y θ ≡ M a + C(q, dq) b − G``                   eq. (linearparametrization), a = λe_v, b = λe
    - ``Y_Mdq θ ≡ M dq``,  ``Y_CtG θ ≡ Cᵀ dq − G``     the acceleration-free pieces of the Remark

    ``theta`` holds θ as expressions in the physical parameters ``params``; ``values`` the
    numbers of the spec (and g), so ``theta_values`` are the true parameters.
    """

    spec: RobotSpec
    q: tuple
    dq: tuple
    ddq: tuple
    a: tuple
    b: tuple
    g: sp.Symbol
    params: tuple
    values: dict
    meaning: dict
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    fk: sp.Matrix
    J: sp.Matrix
    christoffel: tuple
    theta_names: tuple
    theta: tuple
    Yo: sp.Matrix
    Y: sp.Matrix
    Y_Mdq: sp.Matrix
    Y_CtG: sp.Matrix
    base: BaseParameters
    A: sp.Matrix  # β = A θ
    parameterization: str  # "automatic" or "user"
    timings: dict = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return self.spec.dof

    @property
    def theta_values(self) -> list[float]:
        return [float(t.subs(self.values)) for t in self.theta]

    def numeric(self, expr: _Sym) -> _Sym:
        """``expr`` with the physical parameters and g replaced by the spec's numbers."""
        return expr.subs(self.values)

    @property
    def tau(self) -> sp.Matrix:
        return self.M * sp.Matrix(self.ddq) + self.C * sp.Matrix(self.dq) + self.G


@overload
def derive(robot: RobotSpec) -> DerivedModel: ...
@overload
def derive(robot: SpatialRobotSpec) -> SpatialModel: ...
@overload
def derive(robot: str | os.PathLike[str]) -> DerivedModel | SpatialModel: ...


def derive(robot: str | os.PathLike[str] | RobotSpec | SpatialRobotSpec) -> DerivedModel | SpatialModel:
    """Derive M, C, G, J, the base parameters and all regressors of ``robot``.

    Parameters
    ----------
    robot
        A preset name, a spec file path, or a spec.  Planar chains give a
        :class:`DerivedModel` (Lagrangian, exact SymPy expressions); spatial arms (URDF, DH)
        a :class:`~cac_design.symbolic.spatial_model.SpatialModel` (recursive Newton–Euler).
        If the spec carries a ``parameterization``, θ is that vector and the regressors are
        derived for it (or a :class:`~cac_design.errors.InputError` explains why none
        exists); otherwise θ is the automatic base set.

    Examples
    --------
    >>> from cac_design.symbolic.model import derive
    >>> m = derive("paper-master")
    >>> m.theta_names[:2], m.theta[1], m.M[1, 1]
    (('theta1', 'theta2'), l1*l2*m2, l2**2*m2)
    """
    spec = load_robot(robot)
    from ..spec.spatial import SpatialRobotSpec

    if isinstance(spec, SpatialRobotSpec):
        from .spatial_model import derive_spatial

        return derive_spatial(spec)
    from ..progress import Stages

    with Stages(f"deriving {spec.name} ({spec.dof} joints)") as st:
        return _derive_planar(spec, st)


def _derive_planar(spec: RobotSpec, st: Stages) -> DerivedModel:
    st.stage("dynamics")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    chain = make_chain(spec)
    s = chain.sym
    user_theta: tuple = ()
    if spec.parameterization is not None:  # parsed first: a bad expression costs no derivation
        symtab = {p.name: p for p in s.params}
        user_theta = tuple(
            parse_expression(expr, symtab, field=f"parameterization.{name}") for name, expr in spec.parameterization
        )
    dyn = derive_dynamics(chain)
    if spec.gravity == 0:  # a horizontal arm: no gravity terms, so no gravity-only parameter columns
        dyn = dataclasses.replace(dyn, G=sp.zeros(*dyn.G.shape))
    timings["dynamics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    st.stage("base parameters")
    n = spec.dof
    dqv, ddqv = sp.Matrix(s.dq), sp.Matrix(s.ddq)
    tau = (dyn.M * ddqv + dyn.C * dqv + dyn.G).applyfunc(sp.expand)
    base = base_parameters(tau, s.params, s.q + s.dq + s.ddq, {s.g: s.values[s.g]})
    Yb = base.project(tau, "M ddq + C dq + G")
    timings["base_parameters"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    st.stage("parameterization")
    if spec.parameterization is None:
        names = tuple(f"theta{k + 1}" for k in range(len(base.beta)))
        theta = tuple(base.beta)
        A = sp.eye(len(theta))
        kind = "automatic"
    else:
        names = tuple(p[0] for p in spec.parameterization)
        theta = user_theta
        A = reparameterization(base, list(theta), list(names))
        kind = "user"
    timings["parameterization"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    st.stage("regressors")
    a = sp.symbols(f"a1:{n + 1}", real=True)
    b = sp.symbols(f"b1:{n + 1}", real=True)
    E_Y = dyn.M * sp.Matrix(a) + dyn.C * sp.Matrix(b) - dyn.G
    E_Mdq = dyn.M * dqv
    E_CtG = dyn.C.T * dqv - dyn.G
    Yo = (Yb * A).applyfunc(sp.expand)
    Y = (base.project(E_Y, "M a + C b - G") * A).applyfunc(sp.expand)
    Y_Mdq = (base.project(E_Mdq, "M dq") * A).applyfunc(sp.expand)
    Y_CtG = (base.project(E_CtG, "C^T dq - G") * A).applyfunc(sp.expand)
    timings["regressors"] = time.perf_counter() - t0
    return DerivedModel(
        spec=spec,
        q=s.q,
        dq=s.dq,
        ddq=s.ddq,
        a=a,
        b=b,
        g=s.g,
        params=s.params,
        values=s.values,
        meaning=s.meaning,
        M=dyn.M,
        C=dyn.C,
        G=dyn.G,
        fk=dyn.fk,
        J=dyn.J,
        christoffel=dyn.christoffel,
        theta_names=names,
        theta=theta,
        Yo=Yo,
        Y=Y,
        Y_Mdq=Y_Mdq,
        Y_CtG=Y_CtG,
        base=base,
        A=A,
        parameterization=kind,
        timings=timings,
    )

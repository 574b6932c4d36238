"""The derived model of a spatial arm (:class:`SpatialModel`) and :func:`derive_spatial`.

Where the planar pipeline expands a Lagrangian, a spatial arm is derived by recursion
(:mod:`.newton_euler`): the model holds the chain's numbers, the parameter vectors and the
base-parameter grouping, and evaluates every quantity on demand — as numpy arrays over
batches of states (certificates, bounds, tests), as CasADi graphs (code generation) or,
only when asked, as SymPy expressions (documents and ``derive --expressions``; they grow
quickly with the number of joints).

Identities, with D(q̇) the joint friction (viscous·q̇ + Coulomb·tanh(q̇/ε)) and the armature in M:

- ``Yo θ ≡ M q̈ + C q̇ + G + D``              eq. (regeressor), property P4
- ``Y θ ≡ M a + C(q, q̇) b − G − D(q̇)``       eq. (linearparametrization), a = λe_v, b = λe
- ``Y_Mdq θ ≡ M q̇``,  ``Y_CtG θ ≡ Cᵀ q̇ − G − D``  the acceleration-free pieces of the Remark

Friction enters Y with the sign of G so that τ = −Y θ̂ − K η still gives the closed loop
eq. (closeddynamics), M η̇ + C η + K η = Y θ̃ + F + …: the plant's M q̈ + C q̇ + G + D = τ + F
and Y θ differ exactly by M(q̈ − a) + C(q̇ − b).  C is the Christoffel matrix, obtained
without Christoffel symbols as C(q, q̇) = ½ ∂(C q̇)/∂q̇ (C q̇ is quadratic in q̇, and the
Christoffel form is its symmetric polarisation), so Ṁ − 2C is skew.  Cᵀ q̇ = ∂T/∂q with T the
kinetic energy (a consequence of Ṁ = C + Cᵀ), which gives Y_CtG from the energy regressor.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy as sp

from ..errors import InputError
from ..spec.spatial import SpatialRobotSpec
from . import newton_euler as ne
from .base_params import BaseParameterSet, find_base_parameters
from .dual import Dual, dual_ops
from .parse import parse_expression

SYMPY_OPS = ne.Ops(sp.sin, sp.cos, sp.tanh)
_MEANING = {
    "m": "mass of body {k} [kg]",
    "mx": "first moment m*c_x of body {k} [kg m]",
    "my": "first moment m*c_y of body {k} [kg m]",
    "mz": "first moment m*c_z of body {k} [kg m]",
    "Ixx": "inertia of body {k} about its frame origin, xx [kg m^2]",
    "Ixy": "inertia of body {k} about its origin, xy",
    "Ixz": "inertia of body {k} about its origin, xz",
    "Iyy": "inertia of body {k} about its origin, yy",
    "Iyz": "inertia of body {k} about its origin, yz",
    "Izz": "inertia of body {k} about its origin, zz",
    "Ia": "armature (rotor inertia) of joint {k}",
    "Fv": "viscous friction of joint {k}",
    "Fc": "Coulomb friction of joint {k} (smooth sign tanh(dq/eps))",
}


def _arr(x, N):
    """A backend scalar (float or array of N states) as an array of N states."""
    return np.broadcast_to(np.asarray(x, dtype=float), (N,))


def _stack(rows, N) -> np.ndarray:
    """Nested lists of scalars → array (N, rows, cols)."""
    return np.moveaxis(np.array([[_arr(e, N) for e in row] for row in rows]), -1, 0)


@dataclass(frozen=True, eq=False)
class SpatialModel:
    """Everything derived for one spatial arm (module docstring); built by :func:`derive_spatial`."""

    spec: SpatialRobotSpec
    data: ne.ChainData
    flags: tuple
    param_names: tuple[str, ...]
    params: tuple[sp.Symbol, ...]
    param_values: tuple[float, ...]
    base: BaseParameterSet
    theta_names: tuple[str, ...]
    theta: tuple[sp.Expr, ...]  # θ in the physical parameters
    A: np.ndarray  # β = A θ
    S: np.ndarray  # P × p: Yo = Y_full S
    parameterization: str
    timings: dict = field(default_factory=dict)

    # --- the hand-off interface shared with the planar DerivedModel
    @property
    def dof(self) -> int:
        return self.spec.dof

    @property
    def task_dim(self) -> int:
        return 3

    @cached_property
    def q(self):
        return sp.symbols(f"q1:{self.dof + 1}", real=True)

    @cached_property
    def dq(self):
        return sp.symbols(f"dq1:{self.dof + 1}", real=True)

    @cached_property
    def ddq(self):
        return sp.symbols(f"ddq1:{self.dof + 1}", real=True)

    @cached_property
    def a(self):
        return sp.symbols(f"a1:{self.dof + 1}", real=True)

    @cached_property
    def b(self):
        return sp.symbols(f"b1:{self.dof + 1}", real=True)

    @property
    def values(self) -> dict:
        return dict(zip(self.params, self.param_values))

    @property
    def meaning(self) -> dict:
        out = {}
        for nm in self.param_names:
            stem = nm.rstrip("0123456789")
            out[nm] = _MEANING[stem].format(k=nm[len(stem) :])
        return out

    @property
    def theta_values(self) -> list[float]:
        return [float(v) for v in self.theta_vector]

    @cached_property
    def theta_vector(self) -> np.ndarray:
        """θ for the spec's numbers: β = T π, θ = A⁻¹ β."""
        beta = self.base.T @ np.array(self.param_values)
        return np.linalg.solve(self.A, beta)

    @property
    def n_params(self) -> int:
        return len(self.theta_names)

    def joint_ranges(self) -> np.ndarray:
        """(n, 2): the intervals of q the bounds cover (limits; one turn for revolute joints)."""
        return np.array([b.joint.range for b in self.spec.bodies], dtype=float)

    # --- numeric evaluation over batches of states (numpy backend)
    def batch(self, Q, DQ=None, DDQ=None) -> dict:
        """M, C, G, D, τ, Yo at N states (arrays (N, n)); returns arrays with the state index first."""
        Q = np.atleast_2d(Q)
        N, n = Q.shape
        DQ = np.zeros_like(Q) if DQ is None else np.atleast_2d(DQ)
        DDQ = np.zeros_like(Q) if DDQ is None else np.atleast_2d(DDQ)
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        M = _stack(ne.mass_matrix(kin, self.param_values, self.flags), N)
        G = _stack([ne.inverse_dynamics(kin, [0.0] * n, [0.0] * n, self.param_values, self.flags, ne.NUMPY_OPS)], N)[
            :, 0
        ]
        Yf = _stack(ne.regressor(kin, list(DQ.T), list(DDQ.T), self.flags, ne.NUMPY_OPS), N)
        return {"M": M, "G": G, "Yfull": Yf, "Yo": Yf @ self.S, "kin": kin}

    def coriolis_batch(self, Q, DQ) -> np.ndarray:
        """The Christoffel C(q, q̇) at N states, (N, n, n), by polarisation of the velocity products."""
        Q, DQ = np.atleast_2d(Q), np.atleast_2d(DQ)
        N, n = Q.shape
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        zero = [0.0] * n

        def h(V):
            return _stack(
                [
                    ne.inverse_dynamics(
                        kin, list(V.T), zero, self.param_values, self.flags, ne.NUMPY_OPS, gravity=False, friction=False
                    )
                ],
                N,
            )[:, 0]

        C = np.empty((N, n, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = 1.0
            C[:, :, k] = 0.25 * (h(DQ + e) - h(DQ - e))
        return C

    def friction_batch(self, DQ) -> np.ndarray:
        """D(q̇) at N states, (N, n)."""
        DQ = np.atleast_2d(DQ)
        out = np.zeros_like(DQ, dtype=float)
        for k, b in enumerate(self.spec.bodies):
            out[:, k] = b.joint.viscous * DQ[:, k] + b.joint.coulomb * np.tanh(DQ[:, k] / self.spec.friction_width)
        return out

    def regressor_pieces_batch(self, Q, DQ, A, B) -> dict:
        """Numeric Y, Y_Mdq, Y_CtG at N states (module docstring identities), arrays (N, n, p)."""
        Q, DQ, A, B = (np.atleast_2d(x) for x in (Q, DQ, A, B))
        N, n = Q.shape
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        zero = [0.0] * n
        fl = self.flags

        def reg(V, Acc, gravity, friction=False):
            return _stack(
                ne.regressor(
                    kin,
                    list(V.T) if V is not None else zero,
                    list(Acc.T) if Acc is not None else zero,
                    fl,
                    ne.NUMPY_OPS,
                    gravity=gravity,
                    friction=friction,
                ),
                N,
            )

        Ya = reg(None, A, False)
        Yh = lambda V: reg(V, None, False)  # noqa: E731
        YCb = 0.25 * (Yh(DQ + B) - Yh(DQ - B))
        YG = reg(None, None, True)
        YD = reg(DQ, None, False, friction=True) - Yh(DQ)
        # ∂T/∂q by forward-mode dual numbers, one direction per joint
        dual = dual_ops(ne.NUMPY_OPS)
        dT = np.empty((N, n, len(self.param_names)))
        for k in range(n):
            qd = [Dual(Q[:, i], 1.0 if i == k else 0.0) for i in range(n)]
            kd = ne.kinematics(self.data, qd, dual)
            row = ne.kinetic_energy_row(kd, list(DQ.T), fl)
            dT[:, k, :] = np.stack([_arr(e.b if isinstance(e, Dual) else 0.0, N) for e in row], axis=-1)
        S = self.S
        return {"Y": (Ya + YCb - YG - YD) @ S, "Y_Mdq": reg(None, DQ, False) @ S, "Y_CtG": (dT - YG - YD) @ S}

    def mdot_batch(self, Q, DQ) -> np.ndarray:
        """Ṁ(q, q̇) = Σ_k ∂M/∂q_k q̇_k at N states, by one dual-number pass of the CRBA."""
        Q, DQ = np.atleast_2d(Q), np.atleast_2d(DQ)
        N, n = Q.shape
        kd = ne.kinematics(self.data, [Dual(Q[:, i], DQ[:, i]) for i in range(n)], dual_ops(ne.NUMPY_OPS))
        Md = ne.mass_matrix(kd, self.param_values, self.flags)
        return _stack([[e.b if isinstance(e, Dual) else 0.0 for e in row] for row in Md], N)

    def fk_batch(self, Q) -> dict:
        Q = np.atleast_2d(Q)
        N = Q.shape[0]
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        return {
            "fk": _stack([[x] for x in ne.tip_position(kin)], N)[:, :, 0],
            "J6": _stack(ne.geometric_jacobian(kin), N),
            "links": _stack(ne.link_points(kin), N),
        }

    # --- SymPy expressions (on request; large for long chains)
    @cached_property
    def _sym(self) -> dict:
        n = self.dof
        kin = ne.kinematics(self.data, self.q, SYMPY_OPS)
        zero = [0] * n
        vals = self.param_values
        fl = self.flags
        M = sp.Matrix(ne.mass_matrix(kin, vals, fl))
        h = sp.Matrix(ne.inverse_dynamics(kin, self.dq, zero, vals, fl, SYMPY_OPS, gravity=False, friction=False))
        C = h.jacobian(sp.Matrix(self.dq)) / 2
        G = sp.Matrix(ne.inverse_dynamics(kin, zero, zero, vals, fl, SYMPY_OPS, friction=False))
        S = sp.Matrix(self.S.shape[0], self.S.shape[1], lambda i, j: _num(float(self.S[i, j])))

        def reg(v, acc, gravity, friction=False):
            return sp.Matrix(ne.regressor(kin, v, acc, fl, SYMPY_OPS, gravity=gravity, friction=friction))

        Yfull = reg(self.dq, self.ddq, True, True)
        Yh = reg(self.dq, zero, False)
        YCb = sum((Yh.diff(self.dq[k]) * self.b[k] for k in range(n)), sp.zeros(n, len(self.param_names))) / 2
        YG = reg(zero, zero, True)
        YD = reg(self.dq, zero, False, True) - Yh
        eT = sp.Matrix([ne.kinetic_energy_row(kin, self.dq, fl)])
        dT = eT.jacobian(sp.Matrix(self.q)).T
        fk = sp.Matrix(ne.tip_position(kin))
        J6 = sp.Matrix(ne.geometric_jacobian(kin))
        return {
            "M": M,
            "C": C,
            "G": G,
            "fk": fk,
            "J": J6[:3, :],
            "J6": J6,
            "fk_links": sp.Matrix(ne.link_points(kin)),
            "Yo": Yfull * S,
            "Y": (reg(zero, self.a, False) + YCb - YG - YD) * S,
            "Y_Mdq": reg(zero, self.dq, False) * S,
            "Y_CtG": (dT - YG - YD) * S,
        }

    def expression(self, name: str) -> sp.Matrix:
        """One quantity as a SymPy matrix in q, dq, ddq, a, b with the spec's numbers substituted."""
        return self._sym[name]

    def numeric(self, expr):
        """Compatibility with the planar model: expressions here already carry the numbers."""
        return expr


def _num(x: float):
    return sp.Integer(int(x)) if x == int(x) else sp.Float(x, 17)


def _linear_rows(exprs, symbols, names, where_prefix: str) -> np.ndarray:
    """Coefficient matrix Θ of expressions linear in ``symbols`` (no constant term)."""
    out = np.zeros((len(exprs), len(symbols)))
    for i, (name, e) in enumerate(zip(names, exprs)):
        try:
            poly = sp.Poly(sp.expand(e), *symbols)
        except sp.PolynomialError:
            raise InputError(
                f"{where_prefix}.{name}", str(e), "must be linear in the inertial and joint parameters"
            ) from None
        for monom, coef in zip(poly.monoms(), poly.coeffs()):
            if sum(monom) != 1:
                raise InputError(
                    f"{where_prefix}.{name}",
                    str(e),
                    "must be linear in the inertial and joint parameters (a constant or product term was found)",
                )
            out[i, monom.index(1)] = float(coef)
    return out


def _parse_theta(symbols, spec) -> tuple:
    """The user's θ expressions, parsed (bounded, before any derivation work)."""
    table = {s.name: s for s in symbols}
    return tuple(parse_expression(e, table, field=f"parameterization.{nm}") for nm, e in spec.parameterization)


def _user_theta(base: BaseParameterSet, symbols, spec, theta=None) -> tuple[tuple, tuple, np.ndarray]:
    names = tuple(p[0] for p in spec.parameterization)
    if theta is None:
        theta = _parse_theta(symbols, spec)
    Theta = _linear_rows(theta, symbols, names, "parameterization")
    r, s = base.T.shape[0], len(theta)
    # β = A θ for every π  ⇔  T = A Θ
    A_t, *_ = np.linalg.lstsq(Theta.T, base.T.T, rcond=None)
    A = A_t.T
    resid = np.abs(A @ Theta - base.T).max(axis=1)
    bad = [i for i in range(r) if resid[i] > 1e-9 * max(1.0, np.abs(base.T[i]).max())]
    if bad:
        beta = base.beta_expressions(symbols)
        raise InputError(
            "parameterization",
            list(names),
            "θ does not span the dynamics: the base parameter(s) "
            + ", ".join(str(beta[i]) for i in bad[:3])
            + (" …" if len(bad) > 3 else "")
            + " cannot be formed from θ",
        )
    if s != r or np.linalg.matrix_rank(A) < s:
        unused = [names[j] for j in range(s) if np.abs(A[:, j]).max() < 1e-12]
        detail = f" ({', '.join(unused)} do(es) not affect the dynamics)" if unused else ""
        raise InputError(
            "parameterization",
            list(names),
            f"not a base: θ has {s} entries but the dynamics identify {r} combinations" + detail,
        )
    return names, theta, A


def derive_spatial(spec: SpatialRobotSpec, *, seed: int = 20260101) -> SpatialModel:
    """Derive the :class:`SpatialModel` of ``spec``: parameters, base set and θ (module docstring).

    Parameters
    ----------
    spec
        A spatial arm; with ``parameterization`` θ is that vector (linear in the physical
        parameters, and a base: β = A θ with A invertible), otherwise the automatic base set.
    """
    t0 = time.perf_counter()
    data = ne.chain_data(spec)
    flags = ne.joint_parameter_flags(spec)
    names = ne.parameter_names(spec)
    values = ne.parameter_values(spec)
    symbols = tuple(sp.Symbol(nm, real=True) for nm in names)
    ranges = np.array([b.joint.range for b in spec.bodies], dtype=float)
    n = spec.dof
    user_theta = _parse_theta(symbols, spec) if spec.parameterization is not None else None

    def sample(rng, N):
        Q = rng.uniform(ranges[:, 0], ranges[:, 1], (N, n))
        DQ, DDQ = rng.normal(size=(N, n)), rng.normal(size=(N, n))
        kin = ne.kinematics(data, list(Q.T), ne.NUMPY_OPS)
        Y = _stack(ne.regressor(kin, list(DQ.T), list(DDQ.T), flags, ne.NUMPY_OPS), N)
        return Y.reshape(N * n, len(names))

    base = find_base_parameters(sample, names, seed=seed)
    t1 = time.perf_counter()
    r = len(base.kept)
    E = np.zeros((len(names), r))
    for c, k in enumerate(base.kept):
        E[k, c] = 1.0
    if spec.parameterization is None:
        theta_names = tuple(f"theta{k + 1}" for k in range(r))
        theta = base.beta_expressions(symbols)
        A = np.eye(r)
        kind = "automatic"
    else:
        theta_names, theta, A = _user_theta(base, symbols, spec, user_theta)
        kind = "user"
    return SpatialModel(
        spec=spec,
        data=data,
        flags=flags,
        param_names=names,
        params=symbols,
        param_values=values,
        base=base,
        theta_names=theta_names,
        theta=tuple(theta),
        A=A,
        S=E @ A,
        parameterization=kind,
        timings={"base_parameters": t1 - t0, "parameterization": time.perf_counter() - t1},
    )


__all__ = ["SpatialModel", "derive_spatial"]

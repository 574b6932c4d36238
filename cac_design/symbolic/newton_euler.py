"""Recursive kinematics and dynamics of a spatial serial arm, generic in the scalar type.

One implementation serves every backend: SymPy expressions (documents), numpy arrays of
states (sampling, certificates, batched checks), CasADi SX (code generation, passed in by
:mod:`cac_design.codegen`), intervals and dual numbers (guaranteed bounds).  A backend is a
scalar type with ``+ - *`` and an :class:`Ops` giving ``sin``, ``cos``, ``tanh``.  Exact zeros
and ones of the kinematic constants are folded away at construction, so the expression
graphs stay as sparse as the robot's geometry.

Notation (all vectors of body k in body-frame k coordinates, origin at the joint):
R_k, p_k — rotation and position of body k in body k−1; a_k the joint axis; ω_k, ω̇_k the
angular velocity and acceleration; α_k the linear acceleration of the origin with gravity
folded in (α_0 = −g, the classic base-acceleration trick); π_k the ten inertial parameters
``(m, mx, my, mz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz)`` about the body origin.

Forward recursion (revolute joint; prismatic in :func:`accelerations`)::

    ω_k = R_kᵀ ω_{k−1} + a_k q̇_k
    ω̇_k = R_kᵀ ω̇_{k−1} + a_k q̈_k + (R_kᵀ ω_{k−1}) × a_k q̇_k
    α_k = R_kᵀ (α_{k−1} + ω̇_{k−1} × p_k + ω_{k−1} × (ω_{k−1} × p_k))

Newton–Euler about the origin, linear in π_k::

    f_k = m α_k + ω̇_k × h_k + ω_k × (ω_k × h_k),   n_k = I_k ω̇_k + ω_k × (I_k ω_k) + h_k × α_k

and the torque of joint j is the power pairing of the wrenches outboard with joint j's unit
twist carried to each body, τ_j = Σ_{k≥j} (ᵏX_j s_j)ᵀ (f_k, n_k), which gives the regressor
row by row without a backward pass (:func:`regressor`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Names of the ten inertial parameters of one body, in the order of π_k.
INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
#: Joint parameters that join π when modelled (nonzero in the spec): armature, viscous, Coulomb.
JOINT_PARAM_NAMES = ("Ia", "Fv", "Fc")


@dataclass(frozen=True)
class Ops:
    """The transcendental functions of one scalar backend."""

    sin: Callable
    cos: Callable
    tanh: Callable


NUMPY_OPS = Ops(np.sin, np.cos, np.tanh)


# ----------------------------------------------------------------------------- scalar helpers


def _const(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def add(a, b):
    if _const(a) and a == 0:
        return b
    if _const(b) and b == 0:
        return a
    if _const(a) and _const(b):
        return float(a) + float(b)
    return a + b


def sub(a, b):
    if _const(b) and b == 0:
        return a
    if _const(a) and a == 0:
        return neg(b)
    if _const(a) and _const(b):
        return float(a) - float(b)
    return a - b


def neg(a):
    if _const(a):
        return -float(a) if a != 0 else 0.0
    return -a


def mul(a, b):
    if _const(a):
        if a == 0:
            return 0.0
        if a == 1:
            return b
        if a == -1:
            return neg(b)
    if _const(b):
        if b == 0:
            return 0.0
        if b == 1:
            return a
        if b == -1:
            return neg(a)
    if _const(a) and _const(b):
        return float(a) * float(b)
    return a * b


def dot(u, v):
    acc = 0.0
    for x, y in zip(u, v):
        acc = add(acc, mul(x, y))
    return acc


def cross(u, v):
    return (
        sub(mul(u[1], v[2]), mul(u[2], v[1])),
        sub(mul(u[2], v[0]), mul(u[0], v[2])),
        sub(mul(u[0], v[1]), mul(u[1], v[0])),
    )


def vadd(u, v):
    return tuple(add(x, y) for x, y in zip(u, v))


def vscale(s, v):
    return tuple(mul(s, x) for x in v)


def matvec(R, v):
    return tuple(dot(row, v) for row in R)


def matTvec(R, v):
    return tuple(dot((R[0][k], R[1][k], R[2][k]), v) for k in range(3))


def matmul(A, B):
    return tuple(tuple(dot(A[i], (B[0][j], B[1][j], B[2][j])) for j in range(3)) for i in range(3))


def transpose(R):
    return tuple(tuple(R[j][i] for j in range(3)) for i in range(3))


def _axis_rotation(a, c, s):
    """Rodrigues' R = c 1 + s [a]× + (1 − c) a aᵀ with exact zeros for axis-aligned a."""
    one_c = sub(1.0, c)

    def diag(k):
        a2 = a[k] * a[k]
        if a2 == 1:
            return 1.0
        if a2 == 0:
            return c
        return add(c, mul(a2, one_c))

    def off(i, j, k, sign):
        return add(mul(a[i] * a[j], one_c), mul(sign * a[k], s))

    return (
        (diag(0), off(0, 1, 2, -1.0), off(0, 2, 1, 1.0)),
        (off(1, 0, 2, 1.0), diag(1), off(1, 2, 0, -1.0)),
        (off(2, 0, 1, -1.0), off(2, 1, 0, 1.0), diag(2)),
    )


# ----------------------------------------------------------------------------- structure


@dataclass(frozen=True)
class ChainData:
    """The numbers of a chain the recursions need (plain floats, from a spec)."""

    R0: tuple  # per joint: fixed rotation (3×3 tuple of floats)
    p0: tuple  # per joint: fixed translation
    axis: tuple  # per joint: unit axis
    prismatic: tuple[bool, ...]
    R_tip: tuple
    p_tip: tuple
    gravity: tuple[float, ...]  # 3 values
    friction_width: float

    @property
    def n(self) -> int:
        return len(self.R0)


def chain_data(spec) -> ChainData:
    """:class:`ChainData` of a :class:`~cac_design.spec.spatial.SpatialRobotSpec`."""

    def mat(rowmajor):
        return tuple(tuple(float(rowmajor[3 * i + j]) for j in range(3)) for i in range(3))

    return ChainData(
        R0=tuple(mat(b.joint.origin_rotation) for b in spec.bodies),
        p0=tuple(tuple(float(v) for v in b.joint.origin_xyz) for b in spec.bodies),
        axis=tuple(tuple(float(v) for v in b.joint.axis) for b in spec.bodies),
        prismatic=tuple(b.joint.type == "prismatic" for b in spec.bodies),
        R_tip=mat(spec.tip_rotation),
        p_tip=tuple(float(v) for v in spec.tip_xyz),
        gravity=tuple(float(v) for v in spec.gravity),
        friction_width=float(spec.friction_width),
    )


def joint_parameter_flags(spec) -> tuple[tuple[bool, bool, bool], ...]:
    """Per joint: which of armature, viscous and Coulomb friction are modelled (nonzero)."""
    return tuple((b.joint.armature > 0, b.joint.viscous > 0, b.joint.coulomb > 0) for b in spec.bodies)


def parameter_names(spec) -> tuple[str, ...]:
    """The full parameter vector π: ten inertial parameters per body, then its joint terms."""
    out = []
    for k, (_b, flags) in enumerate(zip(spec.bodies, joint_parameter_flags(spec)), start=1):
        out += [f"{nm}{k}" for nm in INERTIAL_NAMES]
        out += [f"{nm}{k}" for nm, on in zip(JOINT_PARAM_NAMES, flags) if on]
    return tuple(out)


def parameter_values(spec) -> tuple[float, ...]:
    """The spec's numbers for :func:`parameter_names`."""
    out = []
    for b, flags in zip(spec.bodies, joint_parameter_flags(spec)):
        out += list(b.inertial.origin_parameters())
        out += [v for v, on in zip((b.joint.armature, b.joint.viscous, b.joint.coulomb), flags) if on]
    return tuple(float(v) for v in out)


# ----------------------------------------------------------------------------- kinematics


@dataclass
class Kinematics:
    """Configuration-dependent quantities shared by every pass at one q."""

    data: ChainData
    q: Sequence[Any]
    R: list  # R_k: body k in body k−1
    p: list  # p_k: origin of body k in body k−1
    R_world: list  # body k in the base frame
    o_world: list  # origin of body k in the base frame
    joint_origin: list  # origin of joint frame k (before its motion) in the base frame
    twists: list  # twists[j][k] for k ≥ j: joint j's unit twist (u_v, u_ω) at body k, body-k coordinates


def kinematics(data: ChainData, q: Sequence[Any], ops: Ops) -> Kinematics:
    """Link transforms and carried joint twists at ``q`` (O(n²) twists, O(n) transforms)."""
    n = data.n
    R, p = [], []
    for k in range(n):
        a = data.axis[k]
        if data.prismatic[k]:
            R.append(data.R0[k])
            p.append(vadd(data.p0[k], vscale(q[k], matvec(data.R0[k], a))))
        else:
            Rj = _axis_rotation(a, ops.cos(q[k]), ops.sin(q[k]))
            R.append(matmul(data.R0[k], Rj))
            p.append(data.p0[k])
    Rw, ow, jo = [], [], []
    Rprev, oprev = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), (0.0, 0.0, 0.0)
    for k in range(n):
        jo.append(vadd(oprev, matvec(Rprev, data.p0[k])))
        oprev = vadd(oprev, matvec(Rprev, p[k]))
        Rprev = matmul(Rprev, R[k])
        Rw.append(Rprev)
        ow.append(oprev)
    twists = []
    for j in range(n):
        a = data.axis[j]
        tw = {j: ((a, (0.0, 0.0, 0.0)) if data.prismatic[j] else ((0.0, 0.0, 0.0), a))}
        uv, uw = tw[j]
        for k in range(j + 1, n):
            uv = matTvec(R[k], vadd(uv, cross(uw, p[k])))
            uw = matTvec(R[k], uw)
            tw[k] = (uv, uw)
        twists.append(tw)
    return Kinematics(data=data, q=q, R=R, p=p, R_world=Rw, o_world=ow, joint_origin=jo, twists=twists)


def tip_position(kin: Kinematics):
    return vadd(kin.o_world[-1], matvec(kin.R_world[-1], kin.data.p_tip))


def tip_rotation(kin: Kinematics):
    return matmul(kin.R_world[-1], kin.data.R_tip)


def geometric_jacobian(kin: Kinematics) -> list[list]:
    """6×n Jacobian of the tip, world-aligned: rows (v_x, v_y, v_z, ω_x, ω_y, ω_z)."""
    pt = tip_position(kin)
    cols = []
    for k in range(kin.data.n):
        z = matvec(kin.R_world[k], kin.data.axis[k])
        if kin.data.prismatic[k]:
            cols.append(list(z) + [0.0, 0.0, 0.0])
        else:
            cols.append(list(cross(z, vadd(pt, vscale(-1.0, kin.o_world[k])))) + list(z))
    return [[cols[k][r] for k in range(kin.data.n)] for r in range(6)]


def link_points(kin: Kinematics) -> list[list]:
    """3×(n+1): the joint-frame origins of joints 1…n, then the tip (for drawing the arm)."""
    pts = list(kin.joint_origin) + [tip_position(kin)]
    return [[pt[r] for pt in pts] for r in range(3)]


# ----------------------------------------------------------------------------- dynamics


def accelerations(kin: Kinematics, dq, ddq, *, gravity: bool = True):
    """Body velocities and accelerations: lists of (v, ω, ω̇, α) per body (module docstring)."""
    d = kin.data
    zero = (0.0, 0.0, 0.0)
    w, wd = zero, zero
    v = zero
    alpha = tuple(-g for g in d.gravity) if gravity else zero
    alpha = tuple(0.0 if x == 0 else x for x in alpha)
    out = []
    for k in range(d.n):
        R, p, a = kin.R[k], kin.p[k], d.axis[k]
        alpha = matTvec(R, vadd(vadd(alpha, cross(wd, p)), cross(w, cross(w, p))))
        v = matTvec(R, vadd(v, cross(w, p)))
        w_in = matTvec(R, w)
        wd = matTvec(R, wd)
        if d.prismatic[k]:
            w = w_in
            aq = vscale(dq[k], a)
            alpha = vadd(vadd(alpha, vscale(2.0, cross(w, aq))), vscale(ddq[k], a))
            v = vadd(v, aq)
        else:
            aq = vscale(dq[k], a)
            w = vadd(w_in, aq)
            wd = vadd(vadd(wd, vscale(ddq[k], a)), cross(w_in, aq))
        out.append((v, w, wd, alpha))
    return out


def _L_T(w, z):
    """L(w)ᵀ z with I w = L(w) (Ixx, Ixy, Ixz, Iyy, Iyz, Izz)."""
    return (
        mul(w[0], z[0]),
        add(mul(w[1], z[0]), mul(w[0], z[1])),
        add(mul(w[2], z[0]), mul(w[0], z[2])),
        mul(w[1], z[1]),
        add(mul(w[2], z[1]), mul(w[1], z[2])),
        mul(w[2], z[2]),
    )


def _body_row(tw, body) -> list:
    """(ᵏX_j s_j)ᵀ A_k: the ten regressor entries of body k in joint j's row."""
    uv, uw = tw
    _v, w, wd, alpha = body
    row_m = dot(uv, alpha)
    row_h = vadd(vadd(cross(uv, wd), cross(w, cross(w, uv))), cross(alpha, uw))
    row_I = tuple(add(x, y) for x, y in zip(_L_T(wd, uw), _L_T(w, cross(uw, w))))
    return [row_m, *row_h, *row_I]


def regressor(kin: Kinematics, dq, ddq, flags, ops: Ops, *, gravity: bool = True, friction: bool = True) -> list[list]:
    """Y_full(q, q̇, q̈) (n × P) with Y_full π = M q̈ + C q̇ + G + D(q̇), π as :func:`parameter_names`.

    ``gravity=False`` drops G, ``friction=False`` drops D (the armature stays in M).
    Joint j's row has zeros for bodies inboard of j (the regressor is block upper triangular).
    """
    d = kin.data
    bodies = accelerations(kin, dq, ddq, gravity=gravity)
    n = d.n
    rows = []
    for j in range(n):
        row: list = []
        for k in range(n):
            row += _body_row(kin.twists[j][k], bodies[k]) if k >= j else [0.0] * 10
            ia, fv, fc = flags[k]
            if ia:
                row.append(ddq[k] if k == j else 0.0)
            if fv:
                row.append(dq[k] if (k == j and friction) else 0.0)
            if fc:
                row.append(smooth_sign(dq[k], d.friction_width, ops) if (k == j and friction) else 0.0)
        rows.append(row)
    return rows


def smooth_sign(x, width: float, ops: Ops):
    """tanh(x/ε): the smooth Coulomb sign of stated width ε (|error| < 0.0025 for |x| > 3ε)."""
    if _const(x) and x == 0:
        return 0.0
    return ops.tanh(mul(1.0 / width, x))


def kinetic_energy_row(kin: Kinematics, dq, flags) -> list:
    """e_T(q, q̇) (1 × P) with e_T π = T = ½ q̇ᵀ M(q) q̇ (armature included)."""
    bodies = accelerations(kin, dq, [0.0] * kin.data.n, gravity=False)
    row: list = []
    for k, (v, w, _wd, _a) in enumerate(bodies):
        row.append(mul(0.5, dot(v, v)))
        row += list(cross(v, w))
        row += [
            mul(0.5, mul(w[0], w[0])),
            mul(w[0], w[1]),
            mul(w[0], w[2]),
            mul(0.5, mul(w[1], w[1])),
            mul(w[1], w[2]),
            mul(0.5, mul(w[2], w[2])),
        ]
        ia, fv, fc = flags[k]
        if ia:
            row.append(mul(0.5, mul(dq[k], dq[k])))
        row += [0.0] * (int(fv) + int(fc))
    return row


def _unpack(pi):
    m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz = pi
    return m, (hx, hy, hz), ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))


def split_parameters(values: Sequence[Any], flags) -> tuple[list, list]:
    """π → (per body 10-tuples, per joint (Ia, Fv, Fc) with 0 where not modelled)."""
    bodies, joints, i = [], [], 0
    for fl in flags:
        bodies.append(tuple(values[i : i + 10]))
        i += 10
        extra = []
        for on in fl:
            if on:
                extra.append(values[i])
                i += 1
            else:
                extra.append(0.0)
        joints.append(tuple(extra))
    return bodies, joints


def inverse_dynamics(
    kin: Kinematics, dq, ddq, values, flags, ops: Ops, *, gravity: bool = True, friction: bool = True
) -> list:
    """τ = M q̈ + C q̇ + G + D(q̇) by the recursive Newton–Euler algorithm, parameters ``values``."""
    d = kin.data
    bodies_pi, joints_pi = split_parameters(values, flags)
    acc = accelerations(kin, dq, ddq, gravity=gravity)
    n = d.n
    f_out, n_out = [None] * n, [None] * n
    f_next = n_next = None
    for k in range(n - 1, -1, -1):
        m, h, I = _unpack(bodies_pi[k])
        _v, w, wd, alpha = acc[k]
        f = vadd(vadd(vscale(m, alpha), cross(wd, h)), cross(w, cross(w, h)))
        nn = vadd(vadd(matvec(I, wd), cross(w, matvec(I, w))), cross(h, alpha))
        if f_next is not None:
            Rn, pn = kin.R[k + 1], kin.p[k + 1]
            fr = matvec(Rn, f_next)
            f = vadd(f, fr)
            nn = vadd(vadd(nn, matvec(Rn, n_next)), cross(pn, fr))
        f_out[k], n_out[k] = f, nn
        f_next, n_next = f, nn
    tau = []
    for k in range(n):
        a = d.axis[k]
        t = dot(a, f_out[k]) if d.prismatic[k] else dot(a, n_out[k])
        ia, fv, fc = joints_pi[k]
        t = add(t, mul(ia, ddq[k]))
        if friction:
            t = add(t, mul(fv, dq[k]))
            t = add(t, mul(fc, smooth_sign(dq[k], d.friction_width, ops)))
        tau.append(t)
    return tau


def mass_matrix(kin: Kinematics, values, flags) -> list[list]:
    """M(q) by the composite-rigid-body algorithm (symmetric by construction), armature included."""
    d = kin.data
    bodies_pi, joints_pi = split_parameters(values, flags)
    n = d.n
    comp: list[tuple[Any, Any, Any] | None] = [None] * n  # composite (m, h, I) of body k and all outboard
    nxt = None
    for k in range(n - 1, -1, -1):
        m, h, I = _unpack(bodies_pi[k])
        if nxt is not None:
            m2, h2, I2 = nxt
            R, p = kin.R[k + 1], kin.p[k + 1]
            Rh = matvec(R, h2)
            RIRt = matmul(matmul(R, I2), transpose(R))
            pp = dot(p, p)
            ph = dot(p, Rh)
            # I_O = R I' Rᵀ + m'(|p|² 1 − p pᵀ) + 2(p·Rh') 1 − p (Rh')ᵀ − (Rh') pᵀ
            newI = []
            for i in range(3):
                row = []
                for j in range(3):
                    e = add(RIRt[i][j], mul(m2, sub(pp if i == j else 0.0, mul(p[i], p[j]))))
                    e = add(e, mul(2.0, ph) if i == j else 0.0)
                    e = sub(e, add(mul(p[i], Rh[j]), mul(Rh[i], p[j])))
                    row.append(e)
                newI.append(tuple(row))
            m = add(m, m2)
            h = vadd(vadd(h, Rh), vscale(m2, p))
            I = tuple(tuple(add(I[i][j], newI[i][j]) for j in range(3)) for i in range(3))
        comp[k] = (m, h, I)
        nxt = comp[k]
    M = [[0.0] * n for _ in range(n)]
    for k in range(n):
        ck = comp[k]
        assert ck is not None  # the loop above set every body's
        m, h, I = ck
        a = d.axis[k]
        if d.prismatic[k]:
            F = (vscale(m, a), cross(h, a))
        else:
            F = (cross(a, h), matvec(I, a))
        for j in range(k + 1):
            uv, uw = kin.twists[j][k]
            val = add(dot(uv, F[0]), dot(uw, F[1]))
            if j == k:
                val = add(val, joints_pi[k][0])
            M[j][k] = val
            M[k][j] = val
    return M


__all__ = [
    "ChainData",
    "INERTIAL_NAMES",
    "JOINT_PARAM_NAMES",
    "Kinematics",
    "NUMPY_OPS",
    "Ops",
    "accelerations",
    "chain_data",
    "geometric_jacobian",
    "inverse_dynamics",
    "joint_parameter_flags",
    "kinematics",
    "kinetic_energy_row",
    "link_points",
    "mass_matrix",
    "parameter_names",
    "parameter_values",
    "regressor",
    "smooth_sign",
    "split_parameters",
    "tip_position",
    "tip_rotation",
]

"""Spatial serial arms: typed, validated, hashable specs of revolute/prismatic chains.

A :class:`SpatialRobotSpec` is what a URDF file (:mod:`.urdf`) or a Denavit–Hartenberg
table (:mod:`.dh`) becomes once the chain is chosen and fixed joints are merged: a tuple of
:class:`BodySpec`, one per moving joint, each with

- its :class:`JointSpec`: the fixed transform from the previous body's frame to the joint
  frame (``origin_xyz``, ``origin_rotation``), the unit axis in the joint frame, the type
  (``revolute``, ``continuous`` or ``prismatic``), limits, armature and friction;
- its :class:`Inertial`: mass, centre of mass and inertia tensor about the centre of mass,
  all in the body frame (the joint frame moved by the joint), with every rigidly attached
  link already merged in.

The body frame of body k is the URDF child-link frame of joint k: ``B_k = B_{k-1} ·
T(origin_k) · motion_k(q_k)`` with motion_k a rotation about ``axis`` (revolute,
continuous) or a translation along it (prismatic).  The tip frame is ``B_n · T(tip)``.

Specs are frozen keyword-only dataclasses; every number is validated on construction and a
bad one raises :class:`~cac_design.errors.InputError` naming the field and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError

JOINT_TYPES = ("revolute", "continuous", "prismatic")

#: Default width ε of the smooth Coulomb sign tanh(q̇/ε) [rad/s or m/s].
DEFAULT_FRICTION_WIDTH = 0.01

#: Inertia tensors are checked for positive semi-definiteness and the triangle inequality
#: with this relative tolerance (CAD exports round their digits).
_INERTIA_RTOL = 1e-6


def _num(field: str, value: Any, *, nonneg: bool = False, positive: bool = False) -> float:
    from ..limits import check_number

    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(field, value, "must be a number")
    return check_number(field, value, nonneg=nonneg, positive=positive)


def _vec(field: str, value: Any, n: int) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise InputError(field, value, f"must be a list of {n} numbers")
    return tuple(_num(f"{field}[{k}]", v) for k, v in enumerate(value))


def rotation_rpy(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention (fixed axes x, y, z)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp_, cy, sy = _cs(r) + _cs(p) + _cs(y)
    return np.array(
        [
            [cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
            [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
            [-sp_, cp * sr, cp * cr],
        ]
    )


#: Angles within this distance of a multiple of π/2 are taken as that multiple (URDF files
#: print π/2 as 1.57079632679, which is 4.9e-12 off); larger offsets are data and are kept.
SNAP_ANGLE = 1e-9


def _cs(angle: float) -> tuple[float, float]:
    k = round(angle / (math.pi / 2))
    if abs(angle - k * math.pi / 2) <= SNAP_ANGLE:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(angle), math.sin(angle)


def rotation_axis_angle(axis, angle: float) -> np.ndarray:
    """Rodrigues' rotation about a unit ``axis`` by ``angle``."""
    a = np.asarray(axis, dtype=float)
    c, s = _cs(angle)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _clean(x: np.ndarray) -> np.ndarray:
    """Exact zeros and ±1 where a composed rotation is within rounding of them."""
    x = np.array(x, dtype=float)
    x[np.abs(x) < 1e-15] = 0.0
    for v in (1.0, -1.0):
        x[np.abs(x - v) < 1e-15] = v
    return x


def _check_rotation(field: str, value: Any) -> tuple[float, ...]:
    R = np.array(_vec(field, value, 9)).reshape(3, 3)
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        raise InputError(field, value, "must be a rotation matrix (row-major, orthonormal, det +1)")
    return tuple(float(v) for v in R.ravel())


@dataclass(frozen=True, kw_only=True)
class Inertial:
    """Mass properties of one rigid body, in its body frame.

    Parameters
    ----------
    mass
        kg, >= 0.
    com
        Centre of mass, m, in the body frame.
    inertia
        Inertia tensor about the centre of mass, body-frame axes, kg m², as
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` (the URDF attribute order).  It must be positive
        semi-definite and satisfy the triangle inequality of principal moments (physical
        consistency), to a relative tolerance of 1e-6.
    """

    mass: float
    com: tuple[float, ...] = (0.0, 0.0, 0.0)  # 3 values (validate)
    inertia: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # 6 values (validate)

    def validate(self, where: str) -> None:
        _num(f"{where}.mass", self.mass, nonneg=True)
        _vec(f"{where}.com", self.com, 3)
        vals = _vec(f"{where}.inertia", self.inertia, 6)
        I = inertia_matrix(vals)
        ev = np.linalg.eigvalsh(I)
        scale = max(float(np.abs(ev).max()), 1e-300)
        if ev[0] < -_INERTIA_RTOL * scale:
            raise InputError(
                f"{where}.inertia",
                self.inertia,
                f"is not positive semi-definite (principal moments {', '.join(f'{e:.6g}' for e in ev)})",
            )
        if ev[0] + ev[1] < ev[2] - _INERTIA_RTOL * scale:
            raise InputError(
                f"{where}.inertia",
                self.inertia,
                "violates the triangle inequality of principal moments "
                f"({ev[0]:.6g} + {ev[1]:.6g} < {ev[2]:.6g}): no rigid body has it",
            )

    @property
    def is_void(self) -> bool:
        """No mass and no rotational inertia."""
        return float(self.mass) == 0.0 and not any(float(v) for v in self.inertia)

    def origin_parameters(self) -> tuple[float, ...]:
        """The ten inertial parameters about the body-frame origin.

        ``(m, mx, my, mz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz)`` with (mx, my, mz) = m·com and the
        inertia about the origin I_O = I_C + m(|c|²1 − c cᵀ) (parallel axes).
        """
        m = float(self.mass)
        c = np.array(self.com, dtype=float)
        IO = inertia_matrix(self.inertia) + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
        h = m * c
        return (
            m,
            *map(float, h),
            float(IO[0, 0]),
            float(IO[0, 1]),
            float(IO[0, 2]),
            float(IO[1, 1]),
            float(IO[1, 2]),
            float(IO[2, 2]),
        )


def inertia_matrix(v) -> np.ndarray:
    """The symmetric 3×3 matrix of ``(ixx, ixy, ixz, iyy, iyz, izz)``."""
    ixx, ixy, ixz, iyy, iyz, izz = (float(x) for x in v)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def combine_inertials(parts) -> Inertial:
    """One :class:`Inertial` of rigidly joined parts ``(R, p, inertial)`` (part frame in body frame)."""
    m_tot, h_tot, IO_tot = 0.0, np.zeros(3), np.zeros((3, 3))
    for R, p, part in parts:
        R, p = np.asarray(R, dtype=float), np.asarray(p, dtype=float)
        m = float(part.mass)
        c = R @ np.array(part.com, dtype=float) + p
        Ic = R @ inertia_matrix(part.inertia) @ R.T
        m_tot += m
        h_tot += m * c
        IO_tot += Ic + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    com = h_tot / m_tot if m_tot > 0 else np.zeros(3)
    Ic = IO_tot - m_tot * (float(com @ com) * np.eye(3) - np.outer(com, com))
    Ic = 0.5 * (Ic + Ic.T)
    return Inertial(
        mass=m_tot,
        com=tuple(float(v) for v in com),
        inertia=(float(Ic[0, 0]), float(Ic[0, 1]), float(Ic[0, 2]), float(Ic[1, 1]), float(Ic[1, 2]), float(Ic[2, 2])),
    )


@dataclass(frozen=True, kw_only=True)
class JointSpec:
    """One moving joint of a serial chain.

    Parameters
    ----------
    name
        The joint's name (URDF joint name, or ``joint<k>`` for DH tables).
    type
        ``"revolute"`` (limited), ``"continuous"`` (unlimited revolute) or ``"prismatic"``.
    origin_xyz, origin_rotation
        Fixed transform from the previous body frame (or the base) to the joint frame:
        translation (m) and row-major rotation matrix.
    axis
        Unit joint axis in the joint frame.
    lower, upper
        Joint limits (rad or m); ``None`` for continuous joints.  Prismatic joints need them.
    velocity, effort
        Velocity and effort limits (kept for documents; ``None`` when not given).
    armature
        Rotor inertia reflected to the joint, kg m² (or kg), >= 0: adds to M_kk.
    viscous, coulomb
        Viscous (N m s/rad) and Coulomb (N m) friction, >= 0: the joint torque
        D_k(q̇) = viscous·q̇_k + coulomb·tanh(q̇_k/ε).
    """

    name: str
    type: str
    origin_xyz: tuple[float, ...] = (0.0, 0.0, 0.0)  # 3 values (validate)
    origin_rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    armature: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0

    def validate(self, where: str) -> None:
        if self.type not in JOINT_TYPES:
            raise InputError(f"{where}.type", self.type, f"must be one of {', '.join(JOINT_TYPES)}")
        _vec(f"{where}.origin_xyz", self.origin_xyz, 3)
        _check_rotation(f"{where}.origin_rotation", self.origin_rotation)
        ax = np.array(_vec(f"{where}.axis", self.axis, 3))
        if abs(np.linalg.norm(ax) - 1.0) > 1e-9:
            raise InputError(f"{where}.axis", self.axis, "must be a unit vector")
        if self.type == "continuous":
            if self.lower is not None or self.upper is not None:
                raise InputError(f"{where}.lower", self.lower, "a continuous joint has no limits")
        else:
            if self.lower is None or self.upper is None:
                raise InputError(
                    f"{where}.lower" if self.lower is None else f"{where}.upper",
                    None,
                    f"a {self.type} joint needs lower and upper limits",
                )
            lo, hi = _num(f"{where}.lower", self.lower), _num(f"{where}.upper", self.upper)
            if hi < lo:
                raise InputError(f"{where}.upper", self.upper, f"must be >= lower ({self.lower})")
        for f in ("velocity", "effort"):
            if getattr(self, f) is not None:
                _num(f"{where}.{f}", getattr(self, f), nonneg=True)
        for f in ("armature", "viscous", "coulomb"):
            _num(f"{where}.{f}", getattr(self, f), nonneg=True)

    @property
    def is_revolute(self) -> bool:
        return self.type in ("revolute", "continuous")

    @property
    def range(self) -> tuple[float, float]:
        """The interval of q the bounds are taken over: the limits, or one full turn for revolute joints."""
        if self.type == "continuous":
            return (-math.pi, math.pi)
        # validate(): a revolute or prismatic joint has both limits
        assert self.lower is not None and self.upper is not None, f"joint {self.name} has no limits"
        lo, hi = float(self.lower), float(self.upper)
        if self.is_revolute and hi - lo >= 2 * math.pi:
            return (-math.pi, math.pi)  # the dynamics are 2π-periodic in a revolute angle
        return (lo, hi)


@dataclass(frozen=True, kw_only=True)
class BodySpec:
    """A moving body: the joint that drives it and its (merged) mass properties.

    ``merged`` names the links rigidly attached to it whose inertia is included.
    """

    name: str
    joint: JointSpec
    inertial: Inertial
    merged: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True)
class DHRow:
    """One row of a Denavit–Hartenberg table as given (kept for documents and round trips).

    Standard (distal) convention: T = Rz(θ) Tz(d) Tx(a) Rx(α); modified (proximal, Craig):
    T = Rx(α) Tx(a) Rz(θ) Tz(d).  The joint variable adds to θ (revolute) or to d (prismatic).
    """

    joint: str
    a: float
    alpha: float
    d: float
    theta: float


@dataclass(frozen=True, kw_only=True)
class SpatialRobotSpec:
    """A spatial serial arm of revolute, continuous and prismatic joints.

    Parameters
    ----------
    name
        Identifier (letters, digits, ``_-.``).
    bodies
        The moving bodies from the base outwards; at least one.
    tip_xyz, tip_rotation
        Fixed transform from the last body frame to the tip (end-effector) frame, where the
        operator or environment force acts (``fk``, ``J``).
    gravity
        Gravity vector in the base frame, m/s² (any vector, zero included).
    friction_width
        Width ε > 0 of the smooth Coulomb sign tanh(q̇/ε).
    kind
        Where the description came from: ``"urdf"``, ``"dh"`` (standard) or ``"dh-modified"``.
    source, base_link, tip_link
        Provenance: file (or built-in) name and the chosen chain ends.
    locked
        Joints off the chain held fixed, with their values: ``((name, q), …)``.
    dh
        The DH table as given (DH specs only).
    parameterization
        Optional user θ as ``((name, expression), …)``; expressions are linear in the
        inertial parameters (``m1, mx1, my1, mz1, Ixx1, Ixy1, Ixz1, Iyy1, Iyz1, Izz1, …``,
        about each body origin) and the friction/armature parameters (``Ia1, Fv1, Fc1, …``).
    """

    name: str
    bodies: tuple[BodySpec, ...]
    tip_xyz: tuple[float, ...] = (0.0, 0.0, 0.0)  # 3 values (__post_init__)
    tip_rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    gravity: tuple[float, ...] = (0.0, 0.0, -9.81)  # 3 values (__post_init__)
    friction_width: float = DEFAULT_FRICTION_WIDTH
    kind: str = "urdf"
    source: str = ""
    base_link: str = ""
    tip_link: str = ""
    locked: tuple[tuple[str, float], ...] = ()
    dh: tuple[DHRow, ...] | None = None
    parameterization: tuple[tuple[str, str], ...] | None = None
    description: str = ""

    def __post_init__(self) -> None:
        from ..limits import MAX_DOF, check_count
        from .robot import check_parameterization, check_robot_name

        check_robot_name(self.name)
        if not isinstance(self.bodies, tuple):
            object.__setattr__(self, "bodies", tuple(self.bodies))
        if not self.bodies:
            raise InputError("bodies", self.bodies, "the chain has no moving joint")
        check_count("joints", len(self.bodies), MAX_DOF, "moving joints in the chain")
        for k, b in enumerate(self.bodies):
            where = f"joints.{b.joint.name}" if isinstance(b, BodySpec) else f"bodies[{k}]"
            if not isinstance(b, BodySpec):
                raise InputError(where, b, "must be a BodySpec")
            b.joint.validate(where)
            b.inertial.validate(f"links.{b.name}.inertial")
        names = [b.joint.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise InputError("joints", names, "joint names must be distinct")
        object.__setattr__(self, "gravity", _vec("gravity", self.gravity, 3))
        object.__setattr__(self, "tip_xyz", _vec("tip_xyz", self.tip_xyz, 3))
        _check_rotation("tip_rotation", self.tip_rotation)
        _num("friction_width", self.friction_width, positive=True)
        if self.kind not in ("urdf", "dh", "dh-modified"):
            raise InputError("kind", self.kind, "must be 'urdf', 'dh' or 'dh-modified'")
        # A joint whose whole outboard side has neither mass nor inertia makes M singular.
        void_from = None
        for k in range(len(self.bodies) - 1, -1, -1):
            if self.bodies[k].inertial.is_void:
                void_from = k
            else:
                break
        if void_from is not None:
            b = self.bodies[void_from]
            raise InputError(
                f"links.{b.name}.inertial",
                b.inertial.mass,
                f"no mass or inertia beyond joint {b.joint.name}: M would be singular (give the link an <inertial>)",
            )
        if self.parameterization is not None:
            object.__setattr__(self, "parameterization", check_parameterization(self.parameterization))

    @property
    def dof(self) -> int:
        return len(self.bodies)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(b.joint.name for b in self.bodies)

    def canonical(self) -> dict:
        """A plain, order-preserving dict of the spec (for hashing and documents)."""

        def joint(j: JointSpec) -> dict:
            return {
                "name": j.name,
                "type": j.type,
                "origin_xyz": list(j.origin_xyz),
                "origin_rotation": list(j.origin_rotation),
                "axis": list(j.axis),
                "lower": j.lower,
                "upper": j.upper,
                "velocity": j.velocity,
                "effort": j.effort,
                "armature": j.armature,
                "viscous": j.viscous,
                "coulomb": j.coulomb,
            }

        return {
            "name": self.name,
            "kind": self.kind,
            "source": self.source,
            "base_link": self.base_link,
            "tip_link": self.tip_link,
            "gravity": list(self.gravity),
            "friction_width": self.friction_width,
            "tip_xyz": list(self.tip_xyz),
            "tip_rotation": list(self.tip_rotation),
            "bodies": [
                {
                    "name": b.name,
                    "joint": joint(b.joint),
                    "mass": b.inertial.mass,
                    "com": list(b.inertial.com),
                    "inertia": list(b.inertial.inertia),
                    "merged": list(b.merged),
                }
                for b in self.bodies
            ],
            "locked": [list(x) for x in self.locked],
            "dh": None if self.dh is None else [[r.joint, r.a, r.alpha, r.d, r.theta] for r in self.dh],
            "parameterization": None if self.parameterization is None else [list(p) for p in self.parameterization],
        }


def planar_as_spatial(spec) -> SpatialRobotSpec:
    """The same planar chain as a :class:`SpatialRobotSpec` (joints about z, links along x).

    Link k's frame turns with q_k at joint k; the next joint sits at (l_k, 0, 0), the centre
    of mass at (c_k, 0, 0), the inertia I_k about z (and I_k/2 about x and y, which planar
    motion never excites); gravity is g·(ĝ_x, ĝ_y, 0).  The dynamics M, C, G are those of
    the planar model exactly, so the spatial tools (bounds, Pinocchio) apply to planar arms.
    """
    bodies = []
    prev_len = 0.0
    for k, link in enumerate(spec.links):
        c = float(link.length if link.com is None else link.com)
        I = float(link.inertia)
        joint = JointSpec(name=f"q{k + 1}", type="continuous", origin_xyz=(prev_len, 0.0, 0.0), axis=(0.0, 0.0, 1.0))
        bodies.append(
            BodySpec(
                name=f"link{k + 1}",
                joint=joint,
                inertial=Inertial(mass=float(link.mass), com=(c, 0.0, 0.0), inertia=(I / 2, 0.0, 0.0, I / 2, 0.0, I)),
            )
        )
        prev_len = float(link.length)
    g = float(spec.gravity)
    gd = spec.gravity_direction
    return SpatialRobotSpec(
        name=spec.name,
        bodies=tuple(bodies),
        tip_xyz=(prev_len, 0.0, 0.0),
        gravity=(g * gd[0], g * gd[1], 0.0),
        kind="urdf",
        source=f"planar spec {spec.name}",
        base_link="base",
        tip_link="tip",
        description=spec.description,
    )


__all__ = [
    "BodySpec",
    "DHRow",
    "Inertial",
    "JointSpec",
    "SpatialRobotSpec",
    "combine_inertials",
    "inertia_matrix",
    "planar_as_spatial",
    "rotation_axis_angle",
    "rotation_rpy",
    "JOINT_TYPES",
    "DEFAULT_FRICTION_WIDTH",
]

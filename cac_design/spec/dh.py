"""Denavit–Hartenberg tables (standard and modified) → :class:`~cac_design.spec.spatial.SpatialRobotSpec`.

TOML layout (``kind = "dh"`` for the standard/distal convention, ``kind = "dh-modified"`` for
Craig's proximal one)::

    name = "scara"
    kind = "dh"
    gravity = [0.0, 0.0, -9.81]     # base frame, m/s^2; any vector, zero included
    friction_width = 0.01           # optional, ε of tanh(dq/ε)
    [[links]]
    joint = "revolute"              # "revolute" or "prismatic"
    a = 0.4                         # m
    alpha = 0.0                     # rad
    d = 0.3                         # m (prismatic: constant offset added to q)
    theta = 0.0                     # rad (revolute: constant offset added to q)
    limits = [-2.5, 2.5]            # optional for revolute (none: continuous), required for prismatic
    mass = 2.0
    com = [-0.2, 0.0, 0.0]          # centre of mass in the DH frame of this link
    inertia = { xx = 0.01, yy = 0.03, zz = 0.03, xy = 0.0, xz = 0.0, yz = 0.0 }  # about the COM
    armature = 0.0                  # optional, kg m^2
    viscous = 0.0                   # optional, N m s/rad
    coulomb = 0.0                   # optional, N m
    [tool]                          # optional: tip frame in the last DH frame
    xyz = [0.0, 0.0, 0.1]
    rpy = [0.0, 0.0, 0.0]

Standard convention, link i: ``T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)``, the joint variable
added to θ_i or d_i; the link's inertial data are given in frame i (the frame at the *far*
end of link i).  Modified convention: ``T_i = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i)``, the
row holding ``a = a_{i-1}``, ``alpha = α_{i-1}`` as Craig's table prints them, inertial data
in frame i (at joint i).  Both are converted exactly to the joint-origin form of
:mod:`.spatial` (a rotation about z commutes with a translation along z, so the joint motion
can always be placed at the end of a fixed transform).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InputError
from .spatial import (
    DEFAULT_FRICTION_WIDTH,
    BodySpec,
    DHRow,
    Inertial,
    JointSpec,
    SpatialRobotSpec,
    _clean,
    _num,
    _vec,
    combine_inertials,
    rotation_rpy,
)

_LINK_KEYS = {
    "joint",
    "name",
    "a",
    "alpha",
    "d",
    "theta",
    "limits",
    "mass",
    "com",
    "inertia",
    "armature",
    "viscous",
    "coulomb",
    "velocity",
    "effort",
}
_TOP_KEYS = {"name", "kind", "gravity", "friction_width", "links", "tool", "parameterization", "description"}
_INERTIA_KEYS = ("xx", "xy", "xz", "yy", "yz", "zz")


def _snap(t: float) -> float:
    """Angles within 1e-9 of a multiple of π/2 are that multiple (so cos, sin are exact)."""
    k = round(t / (math.pi / 2))
    return k * math.pi / 2 if abs(t - k * math.pi / 2) <= 1e-9 else t


def _T(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _trig_clean(T):
    T = T.copy()
    T[:3, :3] = _clean(T[:3, :3])
    T[:3, 3] = np.where(np.abs(T[:3, 3]) < 1e-15, 0.0, T[:3, 3])
    return T


def dh_transform(a: float, alpha: float, d: float, theta: float, *, modified: bool) -> np.ndarray:
    """The fixed DH transform of one row (joint variable zero)."""
    a, d = float(a), float(d)
    ct, st = _cos_sin(theta)
    ca, sa = _cos_sin(alpha)
    Rz = np.array([[ct, -st, 0], [st, ct, 0], [0, 0, 1.0]])
    Rx = np.array([[1.0, 0, 0], [0, ca, -sa], [0, sa, ca]])
    if modified:  # Rx(α) Tx(a) Rz(θ) Tz(d)
        return _trig_clean(_T(Rx, [a, 0, 0]) @ _T(Rz, [0, 0, d]))
    return _trig_clean(_T(Rz, [0, 0, d]) @ _T(Rx, [a, 0, 0]))  # Rz(θ) Tz(d) Tx(a) Rx(α)


def _cos_sin(t: float) -> tuple[float, float]:
    t = _snap(float(t))
    k = round(t / (math.pi / 2))
    if t == k * math.pi / 2:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(t), math.sin(t)


def _inertia(where: str, raw) -> tuple[float, ...]:
    if raw is None:
        return (0.0,) * 6
    if not isinstance(raw, dict):
        raise InputError(where, raw, "must be a table { xx = , yy = , zz = , xy = , xz = , yz = }")
    bad = sorted(set(raw) - set(_INERTIA_KEYS))
    if bad:
        raise InputError(f"{where}.{bad[0]}", raw[bad[0]], f"unknown key (allowed: {', '.join(_INERTIA_KEYS)})")
    return tuple(_num(f"{where}.{k}", raw.get(k, 0.0)) for k in _INERTIA_KEYS)


def spec_from_dh_dict(data: dict, *, source: str = "spec") -> SpatialRobotSpec:
    """Build a :class:`SpatialRobotSpec` from a parsed DH TOML mapping (module docstring)."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise InputError(
            unknown[0], data[unknown[0]], f"unknown key in {source} (allowed: {', '.join(sorted(_TOP_KEYS))})"
        )
    kind = data.get("kind")
    modified = kind == "dh-modified"
    for key in ("name", "links"):
        if key not in data:
            raise InputError(key, None, f"missing in {source}")
    rows = data["links"]
    if not isinstance(rows, list) or not rows:
        raise InputError("links", rows, "must be a non-empty array of tables ([[links]])")
    from ..limits import MAX_DOF, check_count

    check_count("links", len(rows), MAX_DOF, "rows")
    tables: list[DHRow] = []
    fixed: list[np.ndarray] = []
    joints: list[dict] = []
    for i, raw in enumerate(rows):
        row, T, joint = _dh_row(i, raw, modified)
        tables.append(row)
        fixed.append(T)
        joints.append(joint)
    tool = data.get("tool", {})
    if not isinstance(tool, dict) or set(tool) - {"xyz", "rpy"}:
        raise InputError("tool", tool, "must be a table with xyz and rpy")
    T_tool = _T(
        rotation_rpy(_vec("tool.rpy", tool.get("rpy", [0, 0, 0]), 3)), _vec("tool.xyz", tool.get("xyz", [0, 0, 0]), 3)
    )
    bodies = [_dh_body(i, jd, fixed, modified) for i, jd in enumerate(joints)]
    T_tip = (np.eye(4) if modified else fixed[len(rows) - 1]) @ T_tool
    T_tip = _trig_clean(T_tip)
    g = data.get("gravity", [0.0, 0.0, -9.81])
    name = data["name"]
    for k in ("name", "description"):
        if k in data and not isinstance(data[k], str):
            raise InputError(k, data[k], "must be a string")
    return SpatialRobotSpec(
        name=name,
        bodies=tuple(bodies),
        tip_xyz=tuple(map(float, T_tip[:3, 3])),
        tip_rotation=tuple(map(float, T_tip[:3, :3].ravel())),
        gravity=_vec("gravity", g, 3),
        friction_width=data.get("friction_width", DEFAULT_FRICTION_WIDTH),
        kind="dh-modified" if modified else "dh",
        source=source,
        base_link="base",
        tip_link="tool",
        dh=tuple(tables),
        parameterization=_parameterization(data.get("parameterization")),
        description=data.get("description", ""),
    )


def _dh_row(i: int, raw: Any, modified: bool) -> tuple[DHRow, np.ndarray, dict]:
    """Row ``i`` of ``[[links]]``: its DH parameters, its fixed transform and its joint's fields (with the inertial)."""
    where = f"links[{i}]"
    if not isinstance(raw, dict):
        raise InputError(where, raw, "must be a table")
    bad = sorted(set(raw) - _LINK_KEYS)
    if bad:
        raise InputError(f"{where}.{bad[0]}", raw[bad[0]], f"unknown key (allowed: {', '.join(sorted(_LINK_KEYS))})")
    jt = raw.get("joint", "revolute")
    if jt not in ("revolute", "prismatic"):
        raise InputError(f"{where}.joint", jt, "must be 'revolute' or 'prismatic'")
    vals = {k: _num(f"{where}.{k}", raw.get(k, 0.0)) for k in ("a", "alpha", "d", "theta")}
    if "mass" not in raw:
        raise InputError(f"{where}.mass", None, "missing")
    lim = raw.get("limits")
    lo: float | None
    hi: float | None
    if lim is not None:
        lo, hi = _vec(f"{where}.limits", lim, 2)
    elif jt == "prismatic":
        raise InputError(f"{where}.limits", None, "a prismatic joint needs limits = [lower, upper]")
    else:
        lo = hi = None
    name = raw.get("name", f"joint{i + 1}")
    if not isinstance(name, str) or not name:
        raise InputError(f"{where}.name", name, "must be a non-empty string")
    T = dh_transform(vals["a"], vals["alpha"], vals["d"], vals["theta"], modified=modified)
    inert = Inertial(
        mass=_num(f"{where}.mass", raw["mass"], nonneg=True),
        com=_vec(f"{where}.com", raw.get("com", [0.0, 0.0, 0.0]), 3),
        inertia=_inertia(f"{where}.inertia", raw.get("inertia")),
    )
    inert.validate(where)
    joint = dict(
        name=name,
        type=("prismatic" if jt == "prismatic" else "revolute" if lo is not None else "continuous"),
        lower=lo,
        upper=hi,
        inertial=inert,
        **{k: _num(f"{where}.{k}", raw.get(k, 0.0), nonneg=True) for k in ("armature", "viscous", "coulomb")},
        **{
            k: (None if raw.get(k) is None else _num(f"{where}.{k}", raw[k], nonneg=True))
            for k in ("velocity", "effort")
        },
    )
    return DHRow(joint=jt, **vals), T, joint


def _dh_body(i: int, jd: dict, fixed: list[np.ndarray], modified: bool) -> BodySpec:
    """The body of row ``i``: its joint's origin and its inertial in the body frame."""
    if modified:
        origin = fixed[i]  # joint motion after the row's fixed transform; body frame = DH frame i
        to_body = np.eye(4)
    else:
        origin = fixed[i - 1] if i > 0 else np.eye(4)  # motion first, then the row's fixed part
        to_body = fixed[i]  # DH frame i in the body frame
    jd = dict(jd)
    inert = jd.pop("inertial")
    R, p = to_body[:3, :3], to_body[:3, 3]
    body_inert = combine_inertials([(R, p, inert)]) if not np.allclose(to_body, np.eye(4)) else inert
    joint = JointSpec(
        origin_xyz=tuple(map(float, origin[:3, 3])),
        origin_rotation=tuple(map(float, origin[:3, :3].ravel())),
        axis=(0.0, 0.0, 1.0),
        **jd,
    )
    return BodySpec(name=f"link{i + 1}", joint=joint, inertial=body_inert)


def _parameterization(par: Any) -> tuple | None:
    """The ``[parameterization]`` table as ``((name, expression), …)``, each expression a string."""
    if par is None:
        return None
    if not isinstance(par, dict):
        raise InputError("parameterization", par, 'must be a table of name = "expression"')
    for k, v in par.items():
        if not isinstance(v, str):
            raise InputError(f"parameterization.{k}", v, "must be a string expression")
    return tuple(par.items())


__all__ = ["dh_transform", "spec_from_dh_dict"]

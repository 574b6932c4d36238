"""Robot descriptions: typed, validated, hashable specs of serial revolute arms.

A :class:`RobotSpec` is a chain of :class:`LinkSpec` objects joined by revolute joints.
Today the chain is planar (``kind="planar"``: every joint axis is the plane normal, the arm
moves in the vertical x-y plane), which covers the paper's 2-DOF model (point masses at the
link ends) and arms with distributed links.  The spec is laid out so that spatial chains
drop in without reshaping it: each link carries its own joint description (``joint``) and
inertial description (``mass``, ``com``, ``inertia``), and the derivation consumes a chain
through per-link velocity Jacobians, not through planar formulas spread over the code.

Specs are frozen keyword-only dataclasses: they are hashable (they key caches), are varied
with :func:`dataclasses.replace`, and are validated on construction with errors that name
the field and the value (:class:`cac_design.errors.InputError`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

from ..errors import InputError, did_you_mean
from ..limits import MAX_DOF, MAX_NAME_LENGTH, MAX_THETA, check_count, check_number

if TYPE_CHECKING:
    from .spatial import SpatialRobotSpec

_NAME_OK = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")


def _check_number(field_name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(field_name, value, "must be a number")
    return check_number(field_name, value, positive=positive, nonneg=nonneg)


def check_robot_name(name: Any) -> None:
    """A robot's name: a non-empty identifier of letters, digits, '_-.' of at most MAX_NAME_LENGTH characters."""
    if not isinstance(name, str) or not name or not set(name) <= _NAME_OK or name in (".", ".."):
        raise InputError("name", name, "must be a non-empty identifier of letters, digits, '_', '-', '.'")
    if len(name) > MAX_NAME_LENGTH:
        raise InputError("name", name, f"is {len(name)} characters long (limit {MAX_NAME_LENGTH})")


def check_parameterization(par: Any) -> tuple[tuple[str, str], ...]:
    """A user parameterization: at most MAX_THETA distinct (name, expression) string pairs."""
    if isinstance(par, (str, bytes)) or not hasattr(par, "__len__"):
        raise InputError("parameterization", par, "must be (name, expression) pairs")
    check_count("parameterization", len(par), MAX_THETA, "entries")
    out = []
    for k, p in enumerate(par):
        p = tuple(p) if isinstance(p, (list, tuple)) else (p,)
        if len(p) != 2 or not all(isinstance(s, str) and s for s in p):
            raise InputError(f"parameterization[{k}]", p, "must be a (name, expression) pair of strings")
        out.append(p)
    names = [p[0] for p in out]
    if len(set(names)) != len(names):
        raise InputError("parameterization", names, "names must be distinct")
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class LinkSpec:
    """One rigid link and the revolute joint that drives it.

    Parameters
    ----------
    length
        Distance from this link's joint to the next joint (or the end effector), m, > 0.
    mass
        Link mass, kg, > 0.
    com
        Distance of the centre of mass from the link's joint along the link, m, in
        ``[0, length]``; ``None`` means a point mass at the link end (``com = length``),
        the paper's model.
    inertia
        Moment of inertia about the centre of mass, about the joint axis, kg m², >= 0;
        0 for a point mass.
    joint
        Joint type; only ``"revolute"`` today.

    Examples
    --------
    >>> from cac_design.spec.robot import LinkSpec
    >>> LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01).is_point_mass, LinkSpec(length=0.3, mass=0.8).is_point_mass
    (False, True)
    >>> from cac_design.spec.robot import RobotSpec       # links are checked where they form an arm
    >>> RobotSpec(name="x", links=(LinkSpec(length=0.3, mass=-1.0),))
    Traceback (most recent call last):
    ...
    cac_design.errors.InputError: links[0].mass: must be > 0 (got -1.0)
    """

    length: float
    mass: float
    com: float | None = None
    inertia: float = 0.0
    joint: str = "revolute"

    def validate(self, where: str) -> None:
        _check_number(f"{where}.length", self.length, positive=True)
        _check_number(f"{where}.mass", self.mass, positive=True)
        if self.com is not None:
            c = _check_number(f"{where}.com", self.com, nonneg=True)
            if c > float(self.length) * (1 + 1e-12):
                raise InputError(f"{where}.com", self.com, f"must lie on the link, <= length {self.length}")
        _check_number(f"{where}.inertia", self.inertia, nonneg=True)
        if self.joint != "revolute":
            raise InputError(f"{where}.joint", self.joint, "only 'revolute' joints are supported")

    @property
    def is_point_mass(self) -> bool:
        """True for the paper's model: all mass at the link end, no rotational inertia."""
        return self.com is None and self.inertia == 0.0


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """A serial arm of revolute joints.

    Parameters
    ----------
    name
        Identifier (letters, digits, ``_-.``).
    links
        The links from the base outwards; at least one.
    gravity
        Gravity magnitude g, m/s², >= 0.
    gravity_direction
        Unit direction of gravity in the base frame (planar: a 2-vector); the default
        ``(0, -1)`` gives the paper's G with cos q1 terms (joint angles from the x axis, y up).
    kind
        ``"planar"``; reserved for ``"dh"``/``"urdf"`` chains.
    parameterization
        Optional user parameter vector θ: names and expressions in the physical
        parameters (``m1, l1, c1, I1, m2, …``), as strings parsed by the toolkit's restricted
        expression parser (never ``eval``).  ``None`` asks for the automatic base set.

    Examples
    --------
    >>> from cac_design.spec.robot import LinkSpec, RobotSpec
    >>> arm = RobotSpec(name="arm2", links=(LinkSpec(length=0.5, mass=1.5), LinkSpec(length=0.3, mass=0.75)))
    >>> arm.dof, arm.kind, arm.gravity
    (2, 'planar', 9.81)
    """

    name: str
    links: tuple[LinkSpec, ...]
    gravity: float = 9.81
    gravity_direction: tuple[float, ...] = (0.0, -1.0)
    kind: str = "planar"
    parameterization: tuple[tuple[str, str], ...] | None = None
    description: str = ""

    def __post_init__(self) -> None:
        check_robot_name(self.name)
        if not isinstance(self.links, tuple):
            object.__setattr__(self, "links", tuple(self.links))
        if len(self.links) == 0:
            raise InputError("links", self.links, "at least one link is needed")
        check_count("links", len(self.links), MAX_DOF, "links")
        for i, link in enumerate(self.links):
            if not isinstance(link, LinkSpec):
                raise InputError(f"links[{i}]", link, "must be a LinkSpec")
            link.validate(f"links[{i}]")
        _check_number("gravity", self.gravity, nonneg=True)
        gd = tuple(float(_check_number(f"gravity_direction[{k}]", v)) for k, v in enumerate(self.gravity_direction))
        if self.kind != "planar":
            raise InputError("kind", self.kind, "only 'planar' chains are supported")
        if len(gd) != 2:
            raise InputError("gravity_direction", self.gravity_direction, "a planar arm needs a 2-vector")
        norm = math.hypot(*gd)
        if abs(norm - 1.0) > 1e-9:
            raise InputError("gravity_direction", self.gravity_direction, "must be a unit vector")
        object.__setattr__(self, "gravity_direction", gd)
        if self.parameterization is not None:
            object.__setattr__(self, "parameterization", check_parameterization(self.parameterization))

    @property
    def dof(self) -> int:
        return len(self.links)

    def canonical(self) -> dict:
        """A plain, order-preserving dict of the spec (for hashing and documents)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "gravity": float(self.gravity),
            "gravity_direction": list(self.gravity_direction),
            "links": [
                {
                    "length": float(l.length),
                    "mass": float(l.mass),
                    "com": None if l.com is None else float(l.com),
                    "inertia": float(l.inertia),
                    "joint": l.joint,
                }
                for l in self.links
            ],
            "parameterization": None if self.parameterization is None else [list(p) for p in self.parameterization],
        }


# ----------------------------------------------------------------------------- presets

#: The paper's θ (Section 5), in its order, with θ₂ corrected to l₁l₂m₂ (the paper prints θ₂ as a
#: copy of θ₁; the printed M and C need l₁l₂m₂).  Expressions in the physical parameters.
PAPER_PARAMETERIZATION: tuple[tuple[str, str], ...] = (
    ("theta1", "l2^2*m2 + l1^2*(m1 + m2)"),
    ("theta2", "l1*l2*m2"),
    ("theta3", "l2^2*m2"),
    ("theta4", "l2*m2"),
    ("theta5", "l1*(m1 + m2)"),
)


def _paper_arm(name: str, m1: float, m2: float, description: str) -> RobotSpec:
    return RobotSpec(
        name=name,
        links=(LinkSpec(length=0.5, mass=m1), LinkSpec(length=0.3, mass=m2)),
        gravity=9.81,
        parameterization=PAPER_PARAMETERIZATION,
        description=description,
    )


PRESETS: dict[str, RobotSpec] = {
    "paper-master": _paper_arm(
        "paper-master",
        1.5,
        0.75,
        "The paper's master: 2-link planar arm, point masses m1=1.5, m2=0.75 kg, l1=0.5, l2=0.3 m",
    ),
    "paper-slave": _paper_arm(
        "paper-slave",
        2.5,
        1.5,
        "The paper's slave: 2-link planar arm, point masses m1=2.5, m2=1.5 kg, l1=0.5, l2=0.3 m",
    ),
}


# ----------------------------------------------------------------------------- TOML

_TOP_KEYS = {"name", "kind", "gravity", "gravity_direction", "links", "parameterization", "description"}
_LINK_KEYS = {f.name for f in fields(LinkSpec)}


def spec_from_dict(data: dict, *, source: str = "spec") -> RobotSpec:
    """Build a :class:`RobotSpec` from a parsed TOML/JSON mapping, naming any bad key.

    The expected layout::

        name = "arm3"
        gravity = 9.81
        [[links]]
        length = 0.5
        mass = 1.0
        com = 0.25        # optional: omitted = point mass at the link end
        inertia = 0.02    # optional
        [parameterization]  # optional, ordered: name = "expression"
        theta1 = "l1^2*m1"
    """
    if not isinstance(data, dict):
        raise InputError(source, data, "must be a table")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise InputError(
            unknown[0], data[unknown[0]], f"unknown key in {source} (allowed: {', '.join(sorted(_TOP_KEYS))})"
        )
    for key in ("name", "links"):
        if key not in data:
            raise InputError(key, None, f"missing in {source}")
    raw_links = data["links"]
    if not isinstance(raw_links, list):
        raise InputError("links", raw_links, "must be an array of tables ([[links]])")
    check_count("links", len(raw_links), MAX_DOF, "links")
    links = []
    for i, raw in enumerate(raw_links):
        if not isinstance(raw, dict):
            raise InputError(f"links[{i}]", raw, "must be a table")
        bad = sorted(set(raw) - _LINK_KEYS)
        if bad:
            raise InputError(
                f"links[{i}].{bad[0]}", raw[bad[0]], f"unknown key (allowed: {', '.join(sorted(_LINK_KEYS))})"
            )
        for key in ("length", "mass"):
            if key not in raw:
                raise InputError(f"links[{i}].{key}", None, "missing")
        links.append(LinkSpec(**raw))
    kwargs = {k: data[k] for k in ("name", "kind", "gravity", "description") if k in data}
    for k in ("name", "kind", "description"):
        if k in kwargs and not isinstance(kwargs[k], str):
            raise InputError(k, kwargs[k], "must be a string")
    if "gravity_direction" in data:
        gd = data["gravity_direction"]
        if not isinstance(gd, list):
            raise InputError("gravity_direction", gd, "must be an array of numbers")
        kwargs["gravity_direction"] = tuple(gd)
    if "parameterization" in data:
        par = data["parameterization"]
        if not isinstance(par, dict):
            raise InputError("parameterization", par, 'must be a table of name = "expression"')
        for k, v in par.items():
            if not isinstance(v, str):
                raise InputError(f"parameterization.{k}", v, "must be a string expression")
        kwargs["parameterization"] = tuple(par.items())
    return RobotSpec(links=tuple(links), **kwargs)


#: Built-in spatial arms: URDF package data (``cac_design/data/robots``) and their default chain.
BUILTIN_URDF: dict[str, tuple[str, dict]] = {
    "ur5": (
        "ur5.urdf",
        {
            "base": "base_link",
            "tip": "tool0",
            "description": "Universal Robots UR5 (ur_description), base_link to the tool0 flange",
        },
    ),
    "panda": (
        "panda.urdf",
        {
            "base": "panda_link0",
            "tip": "panda_hand_tcp",
            "description": "Franka Emika Panda (franka_description), link0 to the hand's TCP; fingers locked at 0",
        },
    ),
    "so101": (
        "so101.urdf",
        {
            "base": "base_link",
            "tip": "gripper_frame_link",
            "description": "SO-101 arm (SO-ARM100): its five arm joints, gripper jaw locked at 0",
        },
    ),
    "scara": (
        "scara.urdf",
        {
            "base": "base",
            "tip": "tool",
            "description": "A SCARA arm (RRPR) with a prismatic quill, written for cac-design",
        },
    ),
}


def builtin_urdf_path(name: str) -> Path:
    """The packaged URDF file of a built-in spatial robot."""
    from importlib import resources

    return Path(str(resources.files("cac_design") / "data" / "robots" / BUILTIN_URDF[name][0]))


def robot_names() -> list[str]:
    """Every built-in robot name (planar presets, then spatial arms)."""
    return list(PRESETS) + list(BUILTIN_URDF)


def _builtin(builtin: str, *, base: str | None = None, tip: str | None = None, **extra: Any) -> SpatialRobotSpec:
    from .urdf import load_urdf

    name = builtin
    fname, defaults = BUILTIN_URDF[builtin]
    kw = dict(defaults)
    if base is not None:
        kw["base"] = base
    if tip is not None:
        kw["tip"] = tip
    kw.update(extra)
    kw.setdefault("name", name)
    return load_urdf(builtin_urdf_path(builtin), source=f"{fname} (built-in {builtin})", **kw)


_URDF_TOML_KEYS = {
    "name",
    "kind",
    "urdf",
    "base",
    "tip",
    "gravity",
    "friction_width",
    "joints",
    "parameterization",
    "description",
}


def _spec_from_urdf_toml(data: dict[str, Any], where: Path) -> SpatialRobotSpec:
    """A TOML wrapper around a URDF file: chain ends, gravity, armature and friction (``kind = "urdf"``).

    ::

        kind = "urdf"
        urdf = "ur5"            # a built-in robot's URDF, or a file path relative to this file
        base = "base_link"      # optional
        tip = "tool0"           # optional
        gravity = [0, 0, -9.81] # optional
        [joints.shoulder_pan_joint]
        armature = 0.1          # kg m^2
        viscous = 0.5           # N m s/rad (replaces the URDF's damping)
        coulomb = 1.0           # N m (replaces the URDF's friction)
    """
    from .spatial import _vec
    from .urdf import load_urdf

    unknown = sorted(set(data) - _URDF_TOML_KEYS)
    if unknown:
        raise InputError(unknown[0], data[unknown[0]], f"unknown key (allowed: {', '.join(sorted(_URDF_TOML_KEYS))})")
    if "urdf" not in data or not isinstance(data["urdf"], str):
        raise InputError("urdf", data.get("urdf"), "must name a URDF file or a built-in robot")
    kw: dict[str, Any] = {}
    for k in ("name", "base", "tip", "description"):
        if k in data:
            if not isinstance(data[k], str):
                raise InputError(k, data[k], "must be a string")
            kw[k] = data[k]
    if "gravity" in data:
        kw["gravity"] = _vec("gravity", data["gravity"], 3)
    if "friction_width" in data:
        kw["friction_width"] = data["friction_width"]
    joints = data.get("joints", {})
    if not isinstance(joints, dict):
        raise InputError("joints", joints, "must be a table of [joints.NAME] tables")
    overrides = {}
    for jn, tab in joints.items():
        if not isinstance(tab, dict) or set(tab) - {"armature", "viscous", "coulomb"}:
            raise InputError(f"joints.{jn}", tab, "must be a table of armature, viscous, coulomb")
        for k, v in tab.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise InputError(f"joints.{jn}.{k}", v, "must be a number >= 0")
        overrides[jn] = tab
    kw["joint_overrides"] = overrides
    if "parameterization" in data:
        par = data["parameterization"]
        if not isinstance(par, dict) or not all(isinstance(v, str) for v in par.values()):
            raise InputError("parameterization", par, 'must be a table of name = "expression"')
        kw["parameterization"] = tuple(par.items())
    ref = data["urdf"]
    if ref in BUILTIN_URDF:
        return _builtin(ref, **kw)
    path = (where.parent / ref) if not Path(ref).is_absolute() else Path(ref)
    if not path.is_file():
        raise InputError(
            "urdf", ref, f"neither a built-in robot ({', '.join(BUILTIN_URDF)}) nor a file next to {where.name}"
        )
    return load_urdf(path, **kw)


@overload
def load_robot(robot: RobotSpec, *, base: str | None = None, tip: str | None = None) -> RobotSpec: ...
@overload
def load_robot(robot: SpatialRobotSpec, *, base: str | None = None, tip: str | None = None) -> SpatialRobotSpec: ...
@overload
def load_robot(
    robot: str | os.PathLike[str], *, base: str | None = None, tip: str | None = None
) -> RobotSpec | SpatialRobotSpec: ...


def load_robot(
    robot: str | os.PathLike[str] | RobotSpec | SpatialRobotSpec, *, base: str | None = None, tip: str | None = None
) -> RobotSpec | SpatialRobotSpec:
    """A robot spec from a name, a file, or a spec.

    Parameters
    ----------
    robot
        A planar preset (``paper-master``, ``paper-slave``), a built-in spatial arm (``ur5``,
        ``panda``, ``so101``, ``scara``), a URDF file (``*.urdf``), a TOML spec file
        (planar; ``kind = "dh"``/``"dh-modified"`` DH table; ``kind = "urdf"`` URDF wrapper),
        or a :class:`RobotSpec`/:class:`~cac_design.spec.spatial.SpatialRobotSpec` as is.
    base, tip
        Link names choosing the chain of a URDF robot (built-in or file); default: the root
        link and the end of the longest chain (:mod:`cac_design.spec.urdf`).

    Examples
    --------
    >>> from cac_design.spec.robot import load_robot
    >>> load_robot("paper-master").links[1].mass
    0.75
    >>> ur5 = load_robot("ur5")
    >>> ur5.dof, ur5.bodies[0].joint.name
    (6, 'shoulder_pan_joint')
    """
    from .spatial import SpatialRobotSpec

    if isinstance(robot, (RobotSpec, SpatialRobotSpec)):
        _no_chain_choice(base, tip, "applies to URDF robots named by file or built-in name only")
        return robot
    key = str(robot)
    if key in PRESETS:
        _no_chain_choice(base, tip, f"{key} is a planar preset without links to choose")
        return PRESETS[key]
    if key in BUILTIN_URDF:
        return _builtin(key, base=base, tip=tip)
    path = Path(key)
    if path.is_dir():
        raise InputError("ROBOT", key, "is a directory, not a robot spec file")
    if not path.is_file():
        raise InputError(
            "ROBOT",
            key,
            f"neither a built-in robot ({', '.join(robot_names())}) nor a spec file" + did_you_mean(key, robot_names()),
        )
    if path.suffix.lower() == ".urdf":
        from .urdf import load_urdf

        return load_urdf(path, base=base, tip=tip)
    return _load_robot_toml(path, base, tip)


def _no_chain_choice(base: str | None, tip: str | None, why: str) -> None:
    """Reject ``base``/``tip`` for a robot whose chain cannot be chosen."""
    if base is not None or tip is not None:
        raise InputError("base" if base is not None else "tip", base or tip, why)


def _load_robot_toml(path: Path, base: str | None, tip: str | None) -> RobotSpec | SpatialRobotSpec:
    """A robot spec file: planar, a DH table (``kind = "dh"``/``"dh-modified"``) or a URDF wrapper."""
    from ..io import load_toml

    data = load_toml(path, "ROBOT", what="robot spec file")
    kind = data.get("kind", "planar") if isinstance(data, dict) else "planar"
    if kind in ("dh", "dh-modified"):
        _no_chain_choice(base, tip, "a DH table has no links to choose")
        from .dh import spec_from_dh_dict

        return spec_from_dh_dict(data, source=path.name)
    if kind == "urdf":
        if base is not None:
            data = {**data, "base": base}
        if tip is not None:
            data = {**data, "tip": tip}
        return _spec_from_urdf_toml(data, path)
    _no_chain_choice(base, tip, "a planar spec has no links to choose")
    return spec_from_dict(data, source=path.name)


def spec_to_toml(spec: RobotSpec) -> str:
    """The spec as TOML that :func:`load_robot` reads back."""
    import tomli_w

    d: dict[str, Any] = {
        "name": spec.name,
        "kind": spec.kind,
        "gravity": float(spec.gravity),
        "gravity_direction": list(spec.gravity_direction),
    }
    if spec.description:
        d["description"] = spec.description
    links = []
    for l in spec.links:
        row = {"length": float(l.length), "mass": float(l.mass)}
        if l.com is not None:
            row["com"] = float(l.com)
        if l.inertia:
            row["inertia"] = float(l.inertia)
        links.append(row)
    d["links"] = links
    if spec.parameterization is not None:
        d["parameterization"] = dict(spec.parameterization)
    return tomli_w.dumps(d)


__all__ = [
    "BUILTIN_URDF",
    "LinkSpec",
    "RobotSpec",
    "PRESETS",
    "PAPER_PARAMETERIZATION",
    "builtin_urdf_path",
    "load_robot",
    "robot_names",
    "spec_from_dict",
    "spec_to_toml",
]

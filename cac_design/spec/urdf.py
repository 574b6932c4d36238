"""URDF files → :class:`~cac_design.spec.spatial.SpatialRobotSpec`: chain selection and merging.

The reader uses the standard library's XML parser on the kinematic and inertial subset of
URDF (``<link>/<inertial>``, ``<joint>`` with ``<origin>``, ``<axis>``, ``<limit>``,
``<dynamics>``, ``<mimic>``); visual, collision, transmission and simulator elements are
ignored, so meshes are never opened.  Documents with a DTD or entities are refused.

Chain selection (``base`` and ``tip`` link names):

- ``base`` defaults to the root of the link tree; it is fixed to the world, and everything
  that is not below it does not move with the arm and is ignored;
- ``tip`` defaults to the child link of the last moving joint of the longest chain (most
  moving joints) below ``base``; when several chains tie, the tip must be named;
- fixed joints on the chain are composed into the next joint's origin (or the tip
  transform); every link hanging off the chain — through fixed joints, or through moving
  joints, which are then locked at q = 0 (clipped into their limits) — is merged into the
  body it hangs from, inertia tensors transformed and summed exactly (parallel axes);
- closed loops, floating and planar joints, mimic joints on the chain, unknown link names
  and physically inconsistent inertias are one-line :class:`~cac_design.errors.InputError`.

``<dynamics damping friction>`` become viscous and Coulomb friction of the joint; URDF has
no armature, which TOML wrappers can add (see :func:`cac_design.spec.robot.load_robot`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import overload

import numpy as np

from ..errors import InputError
from .spatial import (
    DEFAULT_FRICTION_WIDTH,
    BodySpec,
    Inertial,
    JointSpec,
    SpatialRobotSpec,
    _clean,
    combine_inertials,
    rotation_rpy,
)

_MOVING = {"revolute", "continuous", "prismatic"}
_KNOWN = _MOVING | {"fixed", "floating", "planar"}


@dataclass
class _Link:
    name: str
    inertial: Inertial | None
    inertial_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    inertial_p: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    R: np.ndarray
    p: np.ndarray
    axis: np.ndarray
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    damping: float
    friction: float
    mimic: str | None


def _floats(elem, attr: str, n: int, where: str, default=None) -> np.ndarray:
    text = elem.get(attr) if elem is not None else None
    if text is None:
        if default is None:
            raise InputError(f"{where}.{attr}", None, "missing")
        return np.array(default, dtype=float)
    try:
        vals = [float(t) for t in text.split()]
    except ValueError:
        raise InputError(f"{where}.{attr}", text, "must be numbers separated by spaces") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{where}.{attr}", text, f"must be {n} finite numbers")
    from ..limits import MAX_MAGNITUDE

    if any(abs(v) > MAX_MAGNITUDE for v in vals):
        raise InputError(f"{where}.{attr}", text, f"must lie within ±{MAX_MAGNITUDE:g}")
    return np.array(vals)


@overload
def _scalar(elem, attr: str, where: str, default: float) -> float: ...


@overload
def _scalar(elem, attr: str, where: str, default: None = None) -> float | None: ...


def _scalar(elem, attr: str, where: str, default: float | None = None) -> float | None:
    if elem is None or elem.get(attr) is None:
        return default
    return float(_floats(elem, attr, 1, where)[0])


def _origin(elem, where: str) -> tuple[np.ndarray, np.ndarray]:
    o = elem.find("origin")
    xyz = _floats(o, "xyz", 3, f"{where}.origin", (0, 0, 0))
    rpy = _floats(o, "rpy", 3, f"{where}.origin", (0, 0, 0))
    return rotation_rpy(rpy), xyz


def parse_urdf_text(text: str, *, source: str = "URDF") -> tuple[str, dict[str, _Link], dict[str, _Joint]]:
    """The robot name, links and joints of a URDF document (no chain selection yet)."""
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise InputError(source, "<!DOCTYPE", "URDF documents with a DTD or entities are not accepted")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(source, str(exc), "is not well-formed XML") from None
    if root.tag != "robot":
        raise InputError(source, root.tag, "the root element must be <robot>")
    from ..limits import MAX_URDF_ELEMENTS, check_count

    check_count(source, len(root.findall("link")) + len(root.findall("joint")), MAX_URDF_ELEMENTS, "links and joints")
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        link = _parse_link(el, links)
        links[link.name] = link
    joints: dict[str, _Joint] = {}
    for el in root.findall("joint"):
        joint = _parse_joint(el, links, joints)
        joints[joint.name] = joint
    return root.get("name") or "robot", links, joints


def _parse_link(el: ET.Element, links: dict[str, _Link]) -> _Link:
    """One ``<link>``: its name and its inertial (mass, inertia about the centre of mass, the inertial frame)."""
    name = el.get("name")
    if not name:
        raise InputError("link.name", None, "every <link> needs a name")
    if name in links:
        raise InputError(f"links.{name}", name, "is defined twice")
    where = f"links.{name}.inertial"
    inn = el.find("inertial")
    if inn is None:
        return _Link(name=name, inertial=None)
    mass_el = inn.find("mass")
    mass = _scalar(mass_el, "value", f"{where}.mass", 0.0)
    if mass < 0:
        raise InputError(f"{where}.mass", mass, "must be >= 0")
    ie = inn.find("inertia")
    vals = [(_scalar(ie, k, f"{where}.inertia", 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
    R, p = _origin(inn, where)
    # the inertia is given about the centre of mass in the rotated inertial frame
    inert = Inertial(mass=mass, com=(0.0, 0.0, 0.0), inertia=tuple(vals))
    inert.validate(where)
    return _Link(name=name, inertial=inert, inertial_R=R, inertial_p=p)


def _parse_joint(el: ET.Element, links: dict[str, _Link], joints: dict[str, _Joint]) -> _Joint:
    """One ``<joint>``: type, parent and child links, origin, unit axis, limits, dynamics, mimic."""
    name = el.get("name")
    if not name:
        raise InputError("joint.name", None, "every <joint> needs a name")
    where = f"joints.{name}"
    if name in joints:
        raise InputError(where, name, "is defined twice")
    jtype = el.get("type")
    if jtype not in _KNOWN:
        raise InputError(f"{where}.type", jtype, f"must be one of {', '.join(sorted(_KNOWN))}")
    par, chi = el.find("parent"), el.find("child")
    parent = None if par is None else par.get("link")
    child = None if chi is None else chi.get("link")
    if not parent or not child:
        raise InputError(where, name, "needs <parent link=...> and <child link=...>")
    for role, ln in (("parent", parent), ("child", child)):
        if ln not in links:
            raise InputError(f"{where}.{role}", ln, "names no <link> of this robot")
    R, p = _origin(el, where)
    axis = _floats(el.find("axis"), "xyz", 3, f"{where}.axis", (1, 0, 0))
    if jtype in _MOVING:
        nrm = float(np.linalg.norm(axis))
        if nrm == 0:
            raise InputError(f"{where}.axis", list(axis), "must not be zero")
        axis = axis / nrm
    lim = el.find("limit")
    lower, upper = _joint_limits(lim, jtype, where)
    dyn = el.find("dynamics")
    damping = _scalar(dyn, "damping", f"{where}.dynamics", 0.0)
    friction = _scalar(dyn, "friction", f"{where}.dynamics", 0.0)
    for key, v in (("damping", damping), ("friction", friction)):
        if v < 0:
            raise InputError(f"{where}.dynamics.{key}", v, "must be >= 0")
    mim = el.find("mimic")
    return _Joint(
        name=name,
        type=jtype,
        parent=parent,
        child=child,
        R=R,
        p=p,
        axis=axis,
        lower=lower,
        upper=upper,
        velocity=_scalar(lim, "velocity", f"{where}.limit"),
        effort=_scalar(lim, "effort", f"{where}.limit"),
        damping=damping,
        friction=friction,
        mimic=None if mim is None else mim.get("joint"),
    )


def _joint_limits(lim: ET.Element | None, jtype: str, where: str) -> tuple[float | None, float | None]:
    """``(lower, upper)`` of a revolute or prismatic joint (required there), ``(None, None)`` otherwise."""
    if jtype not in ("revolute", "prismatic"):
        return None, None
    if lim is None:
        raise InputError(f"{where}.limit", None, f"a {jtype} joint needs <limit lower upper>")
    lower = _scalar(lim, "lower", f"{where}.limit", 0.0)
    upper = _scalar(lim, "upper", f"{where}.limit", 0.0)
    if upper < lower:
        raise InputError(f"{where}.limit.upper", upper, f"must be >= lower ({lower})")
    return lower, upper


def _tree(links, joints):
    parent_joint: dict[str, _Joint] = {}
    children: dict[str, list[_Joint]] = {n: [] for n in links}
    for j in joints.values():
        if j.child in parent_joint:
            raise InputError(
                f"joints.{j.name}.child",
                j.child,
                f"already the child of joint {parent_joint[j.child].name}: a closed loop, which a serial chain cannot have",
            )
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [n for n in links if n not in parent_joint]
    if not roots:
        raise InputError("joints", sorted(joints), "every link has a parent: the joints form a closed loop")
    # cycles: walk up from every link
    for n in links:
        seen, cur = set(), n
        while cur in parent_joint:
            if cur in seen:
                raise InputError(f"links.{n}", n, "lies on a closed loop of joints")
            seen.add(cur)
            cur = parent_joint[cur].parent
    if len(roots) > 1:
        raise InputError("links", roots, "the links form more than one tree (several have no parent joint)")
    return roots[0], parent_joint, children


def _moving_depth(link: str, children) -> dict[str, int]:
    """For every link below ``link``: the number of moving joints on the path to it."""
    out, stack = {link: 0}, [link]
    while stack:
        cur = stack.pop()
        for j in children[cur]:
            out[j.child] = out[cur] + (1 if j.type in _MOVING else 0)
            stack.append(j.child)
    return out


def _T(R, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _joint_motion(j: _Joint, q: float) -> np.ndarray:
    if j.type == "prismatic":
        return _T(np.eye(3), j.axis * q)
    a = j.axis
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return _T(np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * (K @ K), np.zeros(3))


def spec_from_urdf_text(
    text: str,
    *,
    name: str | None = None,
    base: str | None = None,
    tip: str | None = None,
    source: str = "URDF",
    gravity=(0.0, 0.0, -9.81),
    joint_overrides: dict | None = None,
    parameterization=None,
    description: str = "",
    friction_width: float | None = None,
) -> SpatialRobotSpec:
    """Parse a URDF document and select the serial chain ``base`` → ``tip`` (module docstring).

    Parameters
    ----------
    joint_overrides
        ``{joint name: {"armature": …, "viscous": …, "coulomb": …}}`` added to (replacing) the
        URDF's ``<dynamics>`` values.
    """
    robot_name, links, joints = parse_urdf_text(text, source=source)
    root, parent_joint, children = _tree(links, joints)
    base = root if base is None else base
    tip = _choose_tip(robot_name, links, parent_joint, children, base, tip)
    path = _chain_path(parent_joint, base, tip)
    on_path = {j.name for j in path}
    overrides = dict(joint_overrides or {})
    for jn in overrides:
        if jn not in joints:
            raise InputError(f"joints.{jn}", jn, "names no joint of this URDF")
        if jn not in on_path or joints[jn].type not in _MOVING:
            raise InputError(f"joints.{jn}", jn, "is not a moving joint of the chosen chain")
    bodies, locked, T_tip = _ChainBodies(links, children, on_path, overrides).build(path)
    # T_tip is the fixed transform from the last body to the tip link
    tipR, tipp = _clean(T_tip[:3, :3]), T_tip[:3, 3]
    return SpatialRobotSpec(
        name=name or _valid_name(robot_name),
        bodies=tuple(bodies),
        tip_xyz=tuple(map(float, tipp)),
        tip_rotation=tuple(map(float, tipR.ravel())),
        gravity=tuple(gravity),
        kind="urdf",
        source=source,
        base_link=base,
        tip_link=tip,
        locked=tuple(locked),
        parameterization=parameterization,
        description=description,
        friction_width=DEFAULT_FRICTION_WIDTH if friction_width is None else friction_width,
    )


def _choose_tip(robot_name: str, links: dict, parent_joint: dict, children: dict, base: str, tip: str | None) -> str:
    """The tip link: given, or the end of the one longest moving chain below ``base``."""
    if base not in links:
        raise InputError("base", base, f"names no link of {robot_name} (links: {', '.join(links)})")
    depth = _moving_depth(base, children)
    if tip is None:
        best = max(depth.values())
        if best == 0:
            raise InputError("base", base, "has no moving joint below it")
        ends = sorted({parent_joint[n].child for n in depth if depth[n] == best and parent_joint[n].type in _MOVING})
        if len(ends) != 1:
            raise InputError(
                "tip", None, f"several longest chains below {base} end at {', '.join(ends)}: name the tip link"
            )
        tip = ends[0]
    if tip not in links:
        raise InputError("tip", tip, f"names no link of {robot_name} (links: {', '.join(links)})")
    if tip not in depth:
        raise InputError("tip", tip, f"is not below the base link {base}")
    return tip


def _chain_path(parent_joint: dict, base: str, tip: str) -> list[_Joint]:
    """The joints from ``base`` down to ``tip``, checked to form a serial arm with a moving joint."""
    path: list[_Joint] = []
    cur = tip
    while cur != base:
        j = parent_joint[cur]
        path.append(j)
        cur = j.parent
    path.reverse()
    for j in path:
        if j.type in ("floating", "planar"):
            raise InputError(
                f"joints.{j.name}.type", j.type, "floating and planar joints are not supported in a serial arm"
            )
        if j.type in _MOVING and j.mimic:
            raise InputError(
                f"joints.{j.name}.mimic", j.mimic, "a mimic joint on the chain is not an independent coordinate"
            )
    if not any(j.type in _MOVING for j in path):
        raise InputError("tip", tip, f"no moving joint between {base} and {tip}")
    return path


class _ChainBodies:
    """The bodies of a serial chain: one per moving joint, with every rigidly attached link merged into it."""

    def __init__(self, links: dict, children: dict, on_path: set[str], overrides: dict):
        self.links, self.children, self.on_path, self.overrides = links, children, on_path, overrides
        self.locked: list[tuple[str, float]] = []
        self.bodies: list[BodySpec] = []

    def attached(self, link: str, T_body: np.ndarray, parts: list, merged: list) -> None:
        """Collect the inertials of ``link`` and of every off-chain link rigidly hanging from it."""
        L = self.links[link]
        if L.inertial is not None:
            Tin = T_body @ _T(L.inertial_R, L.inertial_p)
            parts.append((Tin[:3, :3], Tin[:3, 3], L.inertial))
        merged.append(link)
        for j in self.children[link]:
            if j.name in self.on_path:
                continue
            if j.type in ("floating", "planar"):
                raise InputError(
                    f"joints.{j.name}.type", j.type, "floating and planar joints are not supported in a serial arm"
                )
            Tj = T_body @ _T(j.R, j.p)
            if j.type in _MOVING:
                qlock = 0.0 if j.lower is None else min(max(0.0, j.lower), j.upper)
                self.locked.append((j.name, qlock))
                Tj = Tj @ _joint_motion(j, qlock)
            self.attached(j.child, Tj, parts, merged)

    def close(self, j: _Joint | None, origin, link: str | None, parts: list, merged: list) -> None:
        """Append the body of moving joint ``j`` (nothing before the first moving joint)."""
        if j is None or link is None:
            return
        ov = self.overrides.get(j.name, {})
        ax = _clean(j.axis)
        lower, upper = (None, None) if j.type == "continuous" else (j.lower, j.upper)
        R, p = origin
        joint = JointSpec(
            name=j.name,
            type=j.type,
            origin_xyz=tuple(map(float, p)),
            origin_rotation=tuple(map(float, _clean(R).ravel())),
            axis=(float(ax[0]), float(ax[1]), float(ax[2])),
            lower=lower,
            upper=upper,
            velocity=j.velocity,
            effort=j.effort,
            armature=float(ov.get("armature", 0.0)),
            viscous=float(ov.get("viscous", j.damping)),
            coulomb=float(ov.get("coulomb", j.friction)),
        )
        inertial = combine_inertials(parts) if parts else Inertial(mass=0.0)
        self.bodies.append(BodySpec(name=link, joint=joint, inertial=inertial, merged=tuple(merged)))

    def build(self, path: list[_Joint]) -> tuple[list[BodySpec], list[tuple[str, float]], np.ndarray]:
        """``(bodies, locked joints, fixed transform from the last body to the tip)`` along ``path``."""
        T_pending = np.eye(4)  # fixed transform accumulated since the last moving joint
        link: str | None = None
        parts: list = []
        merged: list = []
        pending: _Joint | None = None
        origin = None
        for j in path:
            T_pending = T_pending @ _T(j.R, j.p)
            if j.type == "fixed":
                if pending is not None:
                    # the child is rigidly attached to the current body: merge it there
                    sub_parts: list = []
                    sub_merged: list = []
                    self.attached(j.child, T_pending, sub_parts, sub_merged)
                    parts += sub_parts
                    merged += sub_merged
                continue
            self.close(pending, origin, link, parts, merged)
            pending, origin = j, (T_pending[:3, :3].copy(), T_pending[:3, 3].copy())
            link = j.child
            parts, merged = [], []
            self.attached(j.child, np.eye(4), parts, merged)
            T_pending = np.eye(4)
        self.close(pending, origin, link, parts, merged)
        return self.bodies, self.locked, T_pending


def _valid_name(text: str) -> str:
    from .robot import _NAME_OK

    return "".join(ch if ch in _NAME_OK else "-" for ch in text) or "robot"


def load_urdf(path: str | Path, **kwargs) -> SpatialRobotSpec:
    """Read a URDF file; keyword arguments as in :func:`spec_from_urdf_text`."""
    from ..io import read_text_input

    path = Path(path)
    text = read_text_input(path, "ROBOT", what="URDF file")
    kwargs.setdefault("source", path.name)
    return spec_from_urdf_text(text, **kwargs)


__all__ = ["load_urdf", "parse_urdf_text", "spec_from_urdf_text"]

"""MuJoCo models of a master–slave pair, written as MJCF from the same robot specs the toolkit derives its models from.

Each arm becomes a chain of bodies, one per moving joint of its
:class:`~cac_design.spec.spatial.SpatialRobotSpec` (planar specs through
:func:`~cac_design.spec.spatial.planar_as_spatial`): the body frame is placed by the joint's
``origin_xyz``/``origin_rotation`` in its parent, the joint (``hinge`` or ``slide``) sits at the body
origin along ``axis`` with ``armature`` and ``damping`` (= the spec's viscous coefficient) and, where the
spec has Coulomb friction, ``frictionloss``; the body's ``<inertial>`` is the spec's merged mass, centre
of mass and inertia tensor, so ``inertiafromgeom="false"``: geometry never adds mass.

Geometry is for contact and pictures only.  Where the URDF has ``<collision>`` primitives (box,
cylinder, sphere, capsule; meshes are skipped) they become the body's geoms, placed in the body frame
through the fixed (and locked) joints that merge their link into it (:func:`collision_geoms`);
otherwise (the shipped URDFs have none) each body gets a capsule from its origin to the next joint
origin (to the tip for the last body).  A sphere of radius ``tip_radius`` marks the tip.  Only the slave's tip sphere and the wall collide
(``contype``/``conaffinity`` masks): the toolkit's spring wall acts on the tip alone, and so does
MuJoCo's.  The wall is a plane with normal −n placed ``tip_radius`` beyond the scenario's wall
position, so the sphere touches it exactly when the tip point reaches nᵀp = position.

Both arms live in one model, their bases ``separation`` apart along the world x axis (they never
touch: no other geom pair collides), so one ``mj_step`` advances both and one camera sees both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..spec.spatial import SpatialRobotSpec, inertia_matrix, planar_as_spatial

#: a body whose smallest principal moment lies below INERTIA_FLOOR·m·reach² (a point mass, the paper's arms)
#: gets that much added about each axis: MuJoCo needs positive moments; M changes by about 1e-12 relative
INERTIA_FLOOR = 1e-12


@dataclass(frozen=True, kw_only=True)
class ContactParams:
    """MuJoCo contact parameters of the tip–wall pair (``solref``, ``solimp``, friction), as given to the geom.

    ``solref = (-stiffness, -damping)`` is MuJoCo's direct form and ``solimp = (d, d, width, 0.5, 2)``
    a constant impedance d: the reference acceleration along the normal is
    a_ref = −(damping/d)·v − (stiffness/d²)·d·r per penetration r (MuJoCo scales the direct form by
    the impedance's maximum, here d).  In a static push the tip feels a spring of
    k_eff = stiffness/((1 − d)·w) N/m, w MuJoCo's approximate inverse inertia of the contact (see
    :func:`matched_contact`).
    """

    stiffness: float
    damping: float
    impedance: float = 0.95
    width: float = 0.001
    friction: float = 0.0
    source: str = ""

    def __post_init__(self):
        for k in ("stiffness", "damping"):
            if not (np.isfinite(getattr(self, k)) and getattr(self, k) >= 0):
                raise InputError(f"contact.{k}", getattr(self, k), "must be a finite number >= 0")
        if not 0.0 < self.impedance < 1.0:
            raise InputError("contact.impedance", self.impedance, "must lie in (0, 1)")

    def solref(self) -> str:
        return f"{-self.stiffness:.17g} {-self.damping:.17g}"

    def solimp(self) -> str:
        d = self.impedance
        return f"{d:.17g} {d:.17g} {self.width:.17g} 0.5 2"


def matched_contact(
    k_wall: float, inverse_weight: float, *, impedance: float = 0.95, damping_ratio: float = 1.0
) -> ContactParams:
    """Contact parameters whose static spring is the scenario's wall stiffness ``k_wall``, in every pose.

    MuJoCo regularises a soft contact by R = w (1 − d)/d with w its approximate inverse inertia of
    the contact (``efc_diagApprox``: for a frictionless tip–world contact the translational
    ``body_invweight0`` of the tip's body, a constant of the model, :func:`contact_inverse_weight`).
    Its force is f = (A + R)⁻¹(a_ref − a₀) with A = nᵀ J M⁻¹ Jᵀ n the exact inverse inertia; at rest
    (a₁ = a₀ + A f = 0) this gives R f = −a_ref = (stiffness/d)·r (:class:`ContactParams`), so
    f = stiffness·r/(w (1 − d)) whatever the pose: stiffness = k_wall·w·(1 − d) gives f = k_wall r
    (tested by a static push).  The damping puts the contact's own oscillator (a₁ ≈ (1 − d) a₀ + d a_ref:
    ω² = stiffness/d, 2ζω = damping) at ``damping_ratio`` (MuJoCo's default 1): our spring wall has none,
    which is one of the differences the comparison states.
    """
    if not (inverse_weight > 0 and np.isfinite(inverse_weight)):
        raise InputError("contact.inverse_weight", inverse_weight, "must be a finite number > 0")
    k = k_wall * (1.0 - impedance) * inverse_weight
    b = 2.0 * damping_ratio * np.sqrt(k / impedance) if k > 0 else 0.0
    return ContactParams(
        stiffness=float(k),
        damping=float(b),
        impedance=impedance,
        source=f"matched: static k_eff = {k_wall:g} N/m (MuJoCo's inverse weight of the contact "
        f"{inverse_weight:.6g} 1/kg), impedance {impedance:g}, damping ratio {damping_ratio:g}",
    )


def contact_inverse_weight(model) -> float:
    """MuJoCo's approximate inverse inertia of a frictionless tip–wall contact (its ``efc_diagApprox``).

    The translational ``body_invweight0`` of the slave tip sphere's (welded) body plus the world's (0),
    computed by MuJoCo's compiler at ``qpos0``; :func:`matched_contact` needs it.
    """
    b = int(model.body_weldid[model.geom_bodyid[model.geom("s_tipgeom").id]])
    return float(model.body_invweight0[b, 0] + model.body_invweight0[0, 0])


@dataclass(frozen=True, kw_only=True)
class WallGeom:
    """The slave's wall in its base frame: unit normal ``normal`` (3), plane nᵀp = ``position``."""

    normal: tuple[float, ...]
    position: float
    contact: ContactParams


def as_spatial(spec) -> SpatialRobotSpec:
    """A spatial spec of ``spec`` (planar specs are embedded with joints about z, links along x)."""
    return spec if isinstance(spec, SpatialRobotSpec) else planar_as_spatial(spec)


def _f(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def reach(spec: SpatialRobotSpec) -> float:
    """Sum of the joint offsets and the tip offset (m): the arm's size, which scales its capsules."""
    return float(sum(np.linalg.norm(b.joint.origin_xyz) for b in spec.bodies[1:]) + np.linalg.norm(spec.tip_xyz))


@dataclass(frozen=True, kw_only=True)
class Collisions:
    """Collision primitives of one arm read from its URDF: body index → MJCF geom elements (body frame)."""

    geoms: dict[int, tuple[str, ...]]
    skipped: tuple[str, ...] = ()  # "link: mesh" entries that have no primitive


def _origin_T(el) -> np.ndarray:
    from ..spec.spatial import rotation_rpy

    T = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        T[:3, 3] = [float(v) for v in (o.get("xyz") or "0 0 0").split()]
        T[:3, :3] = rotation_rpy([float(v) for v in (o.get("rpy") or "0 0 0").split()])
    return T


def _joint_T(j, q: float) -> np.ndarray:
    from ..spec.spatial import rotation_axis_angle

    T = np.eye(4)
    T[:3, :3], T[:3, 3] = j.R, j.p
    M = np.eye(4)
    if j.type == "prismatic":
        M[:3, 3] = np.asarray(j.axis, float) * q
    elif j.type in ("revolute", "continuous"):
        M[:3, :3] = rotation_axis_angle(j.axis, q)
    return T @ M


def _link_in_body(link: str, parent: dict, body_of: dict, locked: dict) -> tuple[int, np.ndarray] | None:
    """(body index, transform body → link) of ``link``, or ``None`` for links fixed to the base."""
    T = np.eye(4)
    cur = link
    while cur not in body_of:
        j = parent.get(cur)
        if j is None:
            return None
        T = _joint_T(j, locked.get(j.name, 0.0)) @ T
        cur = j.parent
    return body_of[cur], T


_PRIMITIVES = {"box": ("size", 3, 0.5), "sphere": ("radius", 1, 1.0)}


def _geom_size(g) -> str | None:
    """MuJoCo ``type="…" size="…"`` of a URDF ``<geometry>`` child (None for meshes and unknown shapes)."""
    if g.tag in _PRIMITIVES:
        attr, n, scale = _PRIMITIVES[g.tag]
        v = [float(x) * scale for x in (g.get(attr) or "").split()]
        if len(v) != n or min(v) <= 0:
            raise InputError(f"collision.{g.tag}.{attr}", g.get(attr), f"must be {n} number(s) > 0")
        return f'type="{g.tag}" size="{_f(v)}"'
    if g.tag in ("cylinder", "capsule"):
        r, ln = float(g.get("radius", "nan")), float(g.get("length", "nan"))
        if not (r > 0 and ln >= 0):
            raise InputError(
                f"collision.{g.tag}",
                f"radius={g.get('radius')} length={g.get('length')}",
                "needs radius > 0 and length >= 0",
            )
        return f'type="{g.tag}" size="{r:.17g} {ln / 2:.17g}"'
    return None


def collision_geoms(urdf_text: str, spec: SpatialRobotSpec, prefix: str) -> Collisions:
    """The ``<collision>`` primitives of ``urdf_text`` as MJCF geoms in the bodies of ``spec`` (its chain).

    A link's primitive lands in the body its link is merged into (the spec's chain selection), placed
    by the composed fixed and locked joints and the collision's ``<origin>``; links fixed to the base
    are not moving bodies and are left out.  The geoms do not collide (``contype=0``): the toolkit's
    wall acts on the tip alone, and so does MuJoCo's (module docstring).
    """
    import xml.etree.ElementTree as ET  # noqa: N817

    from ..spec.urdf import parse_urdf_text

    _, _, joints = parse_urdf_text(urdf_text, source=spec.source or "URDF")  # validates (no DTD, well-formed)
    parent = {j.child: j for j in joints.values()}
    body_of = {b.name: k for k, b in enumerate(spec.bodies)}
    locked = dict(spec.locked)
    geoms: dict[int, list[str]] = {}
    skipped: list[str] = []
    for el in ET.fromstring(urdf_text).findall("link"):
        name = el.get("name", "")
        for i, col in enumerate(el.findall("collision")):
            where = _link_in_body(name, parent, body_of, locked)
            g = col.find("geometry")
            shape = _geom_size(g[0]) if g is not None and len(g) else None
            if shape is None:
                skipped.append(f"{name}: {g[0].tag if g is not None and len(g) else 'no geometry'}")
                continue
            if where is None:
                skipped.append(f"{name}: fixed to the base")
                continue
            k, T = where
            T = T @ _origin_T(col)
            geoms.setdefault(k, []).append(
                f'<geom name="{prefix}c_{name}_{i}" {shape} pos="{_f(T[:3, 3])}" '
                f'xyaxes="{_f(T[:3, 0])} {_f(T[:3, 1])}" contype="0" conaffinity="0" rgba="0.5 0.6 0.7 1"/>'
            )
    return Collisions(geoms={k: tuple(v) for k, v in geoms.items()}, skipped=tuple(skipped))


def _body_xml(
    spec: SpatialRobotSpec,
    k: int,
    prefix: str,
    radius: float,
    tip: str,
    size: float,
    collisions: Collisions | None = None,
) -> str:
    b = spec.bodies[k]
    j = b.joint
    R = np.array(j.origin_rotation, float).reshape(3, 3)
    nxt = np.array(spec.bodies[k + 1].joint.origin_xyz if k + 1 < spec.dof else spec.tip_xyz, float)
    jtype = "slide" if j.type == "prismatic" else "hinge"
    fl = f' frictionloss="{j.coulomb:.17g}"' if j.coulomb > 0 else ""
    ine = b.inertial
    I = np.array(ine.inertia, float)  # ixx ixy ixz iyy iyz izz -> MuJoCo fullinertia: ixx iyy izz ixy ixz iyz
    floor = INERTIA_FLOOR * max(ine.mass, 1e-9) * size**2
    if np.linalg.eigvalsh(inertia_matrix(I))[0] < floor:  # a point mass: MuJoCo needs positive moments
        I[[0, 3, 5]] += floor
    full = (I[0], I[3], I[5], I[1], I[2], I[4])
    if collisions is not None and k in collisions.geoms:
        geom = "".join(collisions.geoms[k])
    elif np.linalg.norm(nxt) > 1e-9:
        geom = (
            f'<geom name="{prefix}g{k + 1}" type="capsule" size="{radius:.6g}" fromto="0 0 0 {_f(nxt)}" '
            f'contype="0" conaffinity="0" rgba="{"0.3 0.5 0.8 1" if prefix == "m_" else "0.8 0.5 0.3 1"}"/>'
        )
    else:
        geom = (
            f'<geom name="{prefix}g{k + 1}" type="sphere" size="{1.2 * radius:.6g}" contype="0" '
            f'conaffinity="0" rgba="0.5 0.5 0.5 1"/>'
        )
    inner = _body_xml(spec, k + 1, prefix, radius, tip, size, collisions) if k + 1 < spec.dof else tip
    return (
        f'<body name="{prefix}b{k + 1}" pos="{_f(j.origin_xyz)}" xyaxes="{_f(R[:, 0])} {_f(R[:, 1])}">'
        f'<joint name="{prefix}j{k + 1}" type="{jtype}" axis="{_f(j.axis)}" armature="{j.armature:.17g}" '
        f'damping="{j.viscous:.17g}"{fl} limited="false"/>'
        f'<inertial pos="{_f(ine.com)}" mass="{ine.mass:.17g}" fullinertia="{_f(full)}"/>'
        f"{geom}{inner}</body>"
    )


def _tip_xml(spec: SpatialRobotSpec, prefix: str, radius: float, collide: bool) -> str:
    R = np.array(spec.tip_rotation, float).reshape(3, 3)
    ct = 'contype="1" conaffinity="0"' if collide else 'contype="0" conaffinity="0"'
    return (
        f'<site name="{prefix}tip" pos="{_f(spec.tip_xyz)}" xyaxes="{_f(R[:, 0])} {_f(R[:, 1])}"/>'
        f'<geom name="{prefix}tipgeom" type="sphere" size="{radius:.6g}" pos="{_f(spec.tip_xyz)}" {ct} '
        f'condim="{3 if collide else 1}" rgba="0.9 0.2 0.2 1"/>'
    )


def _arm_xml(
    spec: SpatialRobotSpec,
    prefix: str,
    base: np.ndarray,
    radius: float,
    tip_radius: float,
    collide: bool,
    size: float,
    collisions: Collisions | None = None,
) -> str:
    tip = _tip_xml(spec, prefix, tip_radius, collide)
    body = _body_xml(spec, 0, prefix, radius, tip, size, collisions)
    return f'<body name="{prefix}base" pos="{_f(base)}">{body}</body>'


def pair_xml(
    master,
    slave,
    *,
    wall: WallGeom | None,
    timestep: float,
    integrator: str = "RK4",
    tip_radius: float | None = None,
    separation: float | None = None,
    collisions: tuple[Collisions | None, Collisions | None] = (None, None),
) -> str:
    """MJCF text of the master (joints ``m_j1…``) and slave (``s_j1…``) arms, with the slave's wall.

    Parameters
    ----------
    master, slave
        Robot specs (planar or spatial).
    wall
        The slave's wall in its base frame, or ``None`` (free motion).
    timestep, integrator
        MuJoCo's step (s) and integrator (``RK4``, ``implicitfast``, ``Euler`` …).
    tip_radius, separation
        Radius of the tip spheres (default 2 % of the slave's reach) and distance of the two bases along
        world x (default 2.5 reaches).
    collisions
        The master's and the slave's URDF collision primitives (:func:`collision_geoms`), or ``None``
        each: capsules between joint origins.
    """
    ms, ss = as_spatial(master), as_spatial(slave)
    if np.abs(np.subtract(ms.gravity, ss.gravity)).max() > 0:
        raise InputError(
            "slave.gravity",
            list(ss.gravity),
            f"differs from the master's {list(ms.gravity)}: one MuJoCo model has one gravity vector",
        )
    size = max(reach(ms), reach(ss), 1e-3)
    r_tip = 0.02 * size if tip_radius is None else float(tip_radius)
    sep = 2.5 * size if separation is None else float(separation)
    bm, bs = np.array([-sep / 2, 0.0, 0.0]), np.array([sep / 2, 0.0, 0.0])
    parts = [
        _arm_xml(ms, "m_", bm, 0.03 * size, r_tip, False, size, collisions[0]),
        _arm_xml(ss, "s_", bs, 0.03 * size, r_tip, True, size, collisions[1]),
    ]
    if wall is not None:
        n = np.asarray(wall.normal, float)
        point = bs + (wall.position + r_tip) * n
        c = wall.contact
        parts.append(
            f'<geom name="wall" type="plane" size="{size:.6g} {size:.6g} 0.01" pos="{_f(point)}" '
            f'zaxis="{_f(-n)}" contype="0" conaffinity="1" condim="{3 if c.friction > 0 else 1}" '
            f'friction="{max(c.friction, 0.0):.17g} 0.005 0.0001" solref="{c.solref()}" '
            f'solimp="{c.solimp()}" rgba="0.6 0.6 0.6 0.5"/>'
        )
    cam = f'<camera name="overview" pos="0 {-3.2 * size:.6g} {1.2 * size:.6g}" xyaxes="1 0 0 0 0.35 1"/>'
    return (
        f'<mujoco model="cac-validate-{ms.name}-{ss.name}">'
        '<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>'
        f'<option timestep="{timestep:.17g}" integrator="{integrator}" gravity="{_f(ms.gravity)}"/>'
        f'<visual><global offwidth="640" offheight="480"/></visual>'
        f'<worldbody><light pos="0 0 {4 * size:.6g}" dir="0 0 -1"/>{cam}{"".join(parts)}</worldbody>'
        "</mujoco>"
    )


def load_pair(xml: str):
    """The compiled ``mujoco.MjModel`` of :func:`pair_xml` text (MuJoCo's own compiler errors become InputError)."""
    import mujoco

    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:  # the MJCF compiler's message names the element
        raise InputError(
            "mujoco.model", str(e).splitlines()[0] if str(e) else "", "MuJoCo rejected the model"
        ) from None


def full_mass_matrix(model, data) -> np.ndarray:
    """MuJoCo's dense joint-space inertia matrix (``mj_fullM``; its signature changed between MuJoCo 3 and 4)."""
    import mujoco

    out = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, out)
    except TypeError:  # MuJoCo 3: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, out, data.qM)
    return out

"""Denavit–Hartenberg input: published tables against the URDFs (Pinocchio), dynamics through a second route, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cac_design.codegen.generate import casadi_functions
from cac_design.errors import InputError
from cac_design.spec.dh import spec_from_dh_dict
from cac_design.spec.robot import builtin_urdf_path
from cac_design.symbolic.model import derive

pin = pytest.importorskip("pinocchio")

HALF_PI = math.pi / 2
UNIT_INERTIA = {"xx": 0.01, "yy": 0.012, "zz": 0.008, "xy": 0.0005, "xz": -0.0003, "yz": 0.0002}


def _links(rows, joint="revolute"):
    return [
        {
            "joint": joint,
            "a": a,
            "alpha": al,
            "d": d,
            "theta": th,
            "mass": 1.0,
            "com": [0.01, 0.02, 0.03],
            "inertia": dict(UNIT_INERTIA),
        }
        for a, al, d, th in rows
    ]


def _fk(spec, Q):
    f = casadi_functions(derive(spec))["fk"]
    return np.array([np.array(f(q)).ravel() for q in Q])


def test_ur5_standard_dh_matches_the_urdf_flange():
    """Universal Robots' published DH table of the UR5 against ur5.urdf's tool0 in its DH-conform 'base' frame."""
    rows = [
        (0, HALF_PI, 0.089159, 0),
        (-0.425, 0, 0, 0),
        (-0.39225, 0, 0, 0),
        (0, HALF_PI, 0.10915, 0),
        (0, -HALF_PI, 0.09465, 0),
        (0, 0, 0.0823, 0),
    ]
    spec = spec_from_dh_dict({"name": "ur5-dh", "kind": "dh", "links": _links(rows)})
    model = pin.buildModelFromUrdf(str(builtin_urdf_path("ur5")))
    data = model.createData()
    Q = np.random.default_rng(1).uniform(-math.pi, math.pi, (200, 6))
    ref = []
    for q in Q:
        pin.framesForwardKinematics(model, data, q)
        ref.append((data.oMf[model.getFrameId("base")].inverse() * data.oMf[model.getFrameId("tool0")]).translation)
    np.testing.assert_allclose(_fk(spec, Q), np.array(ref), atol=1e-9)


def test_panda_modified_dh_matches_the_urdf_flange():
    """Franka's published (Craig) table of the Panda against panda.urdf's link8 (the flange)."""
    rows = [
        (0, 0, 0.333, 0),
        (0, -HALF_PI, 0, 0),
        (0, HALF_PI, 0.316, 0),
        (0.0825, HALF_PI, 0, 0),
        (-0.0825, -HALF_PI, 0.384, 0),
        (0, HALF_PI, 0, 0),
        (0.088, HALF_PI, 0, 0),
    ]
    spec = spec_from_dh_dict(
        {
            "name": "panda-dh",
            "kind": "dh-modified",
            "links": _links(rows),
            "tool": {"xyz": [0, 0, 0.107], "rpy": [0, 0, 0]},
        }
    )
    model = pin.buildModelFromUrdf(str(builtin_urdf_path("panda")))
    data = model.createData()
    Q = np.random.default_rng(2).uniform(-2.5, 2.5, (200, 7))
    ref = []
    for q in Q:
        qf = np.concatenate([q, [0.0, 0.0]])
        pin.framesForwardKinematics(model, data, qf)
        ref.append(data.oMf[model.getFrameId("panda_link8")].translation.copy())
    np.testing.assert_allclose(_fk(spec, Q), np.array(ref), atol=1e-9)


def _urdf_of_dh(rows, types, modified, inertials, tool=(0.0, 0.0, 0.0)):
    """A URDF of a DH chain written independently of cac_design.spec.dh: constant parts as fixed joints."""
    out = ['<?xml version="1.0"?>', '<robot name="dh">', '<link name="L0"/>']
    prev = "L0"

    def fixed(name, parent, child, xyz, rpy):
        out.append(
            f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/></joint>'
        )

    def inertial(k):
        m, c, I = inertials[k]
        return (
            f'<inertial><mass value="{m!r}"/><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}"/><inertia ixx="{I["xx"]!r}" '
            f'ixy="{I["xy"]!r}" ixz="{I["xz"]!r}" iyy="{I["yy"]!r}" iyz="{I["yz"]!r}" izz="{I["zz"]!r}"/></inertial>'
        )

    for k, ((a, al, d, th), jt) in enumerate(zip(rows, types)):
        lim = (
            '<limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>'
            if jt == "prismatic"
            else '<limit lower="-3.2" upper="3.2" effort="1" velocity="1"/>'
        )
        if modified:  # Rx(α) Tx(a), then Rz(θ) Tz(d), then the joint; link k's frame is after the joint
            out.append(f'<link name="A{k}"/>')
            fixed(f"fa{k}", prev, f"A{k}", (a, 0.0, 0.0), (al, 0.0, 0.0))
            out.append(f'<link name="B{k}"/>')
            fixed(f"fb{k}", f"A{k}", f"B{k}", (0.0, 0.0, d), (0.0, 0.0, th))
            out.append(f'<link name="F{k}">{inertial(k)}</link>')
            out.append(
                f'<joint name="joint{k + 1}" type="{jt}"><parent link="B{k}"/><child link="F{k}"/>'
                f'<axis xyz="0 0 1"/>{lim}</joint>'
            )
            prev = f"F{k}"
        else:  # the joint about/along z, then Rz(θ) Tz(d) Tx(a) Rx(α) to frame k (where link k's inertial is given)
            out.append(f'<link name="M{k}"/>')
            out.append(
                f'<joint name="joint{k + 1}" type="{jt}"><parent link="{prev}"/><child link="M{k}"/>'
                f'<axis xyz="0 0 1"/>{lim}</joint>'
            )
            out.append(f'<link name="F{k}">{inertial(k)}</link>')
            fixed(f"f{k}", f"M{k}", f"F{k}", (a * math.cos(th), a * math.sin(th), d), (al, 0.0, th))
            prev = f"F{k}"
    out.append('<link name="tool"/>')
    fixed("ft", prev, "tool", tool, (0.0, 0.0, 0.0))
    out.append("</robot>")
    return "\n".join(out)


@pytest.mark.parametrize("modified", [False, True], ids=["standard", "modified"])
def test_dh_dynamics_equal_pinocchio_on_an_independent_urdf(modified, tmp_path):
    rng = np.random.default_rng(7 + modified)
    rows = [(0.0, HALF_PI, 0.3, 0.2), (0.35, 0.0, 0.05, -0.4), (0.0, -HALF_PI, 0.1, 0.0), (0.05, 0.7, 0.2, 0.3)]
    types = ["revolute", "revolute", "prismatic", "revolute"]
    inertials = []
    links = []
    for _k, ((a, al, d, th), jt) in enumerate(zip(rows, types)):
        m = float(rng.uniform(0.5, 3.0))
        c = [float(x) for x in rng.uniform(-0.1, 0.1, 3)]
        I = {"xx": 0.02, "yy": 0.025, "zz": 0.03, "xy": 0.001, "xz": -0.002, "yz": 0.0015}
        inertials.append((m, c, I))
        row = {"joint": jt, "a": a, "alpha": al, "d": d, "theta": th, "mass": m, "com": c, "inertia": I}
        if jt == "prismatic":
            row["limits"] = [-0.5, 0.5]
        else:
            row["limits"] = [-3.2, 3.2]
        links.append(row)
    spec = spec_from_dh_dict(
        {
            "name": "dh4",
            "kind": "dh-modified" if modified else "dh",
            "links": links,
            "gravity": [0.0, -3.0, -9.0],
            "tool": {"xyz": [0.0, 0.0, 0.12]},
        }
    )
    urdf = tmp_path / "dh.urdf"
    urdf.write_text(_urdf_of_dh(rows, types, modified, inertials, tool=(0.0, 0.0, 0.12)))
    pm = pin.buildModelFromUrdf(str(urdf))
    pm.gravity.linear = np.array([0.0, -3.0, -9.0])
    pd = pm.createData()
    funcs = casadi_functions(derive(spec))
    fid = pm.getFrameId("tool")
    for _ in range(200):
        q = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-0.5, 0.5, 1), rng.uniform(-3, 3, 1)])
        dq, ddq = rng.normal(size=4), rng.normal(size=4)
        M = pin.crba(pm, pd, q)
        np.testing.assert_allclose(np.array(funcs["M"](q)), np.triu(M) + np.triu(M, 1).T, atol=1e-12)
        np.testing.assert_allclose(np.array(funcs["ID"](q, dq, ddq)).ravel(), pin.rnea(pm, pd, q, dq, ddq), atol=1e-11)
        pin.framesForwardKinematics(pm, pd, q)
        np.testing.assert_allclose(np.array(funcs["fk"](q)).ravel(), pd.oMf[fid].translation, atol=1e-12)


@pytest.mark.parametrize(
    "link, field",
    [
        ({"joint": "prismatic", "mass": 1.0}, "links[0].limits"),
        ({"joint": "helical", "mass": 1.0}, "links[0].joint"),
        ({"mass": 1.0, "colour": 3}, "links[0].colour"),
        ({"mass": 1.0, "inertia": {"xx": 1.0, "qq": 2.0}}, "links[0].inertia.qq"),
        ({"mass": -1.0}, "links[0].mass"),
        ({"a": 0.1}, "links[0].mass"),
        ({"mass": 1.0, "com": [0, 0]}, "links[0].com"),
    ],
)
def test_bad_dh_rows_name_the_field(link, field):
    with pytest.raises(InputError) as exc:
        spec_from_dh_dict({"name": "bad", "kind": "dh", "links": [link]})
    assert exc.value.field == field

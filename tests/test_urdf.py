"""URDF input: built-in robots, chain selection, merging of fixed links, and one-line errors naming the field."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest

from cac_design.errors import InputError
from cac_design.spec import load_robot
from cac_design.spec.robot import BUILTIN_URDF, builtin_urdf_path
from cac_design.spec.spatial import Inertial, combine_inertials, inertia_matrix
from cac_design.spec.urdf import spec_from_urdf_text


def test_builtin_robots_and_their_chains():
    ur5 = load_robot("ur5")
    assert ur5.dof == 6 and ur5.base_link == "base_link" and ur5.tip_link == "tool0"
    assert ur5.joint_names[0] == "shoulder_pan_joint" and ur5.tip_xyz == (0.0, 0.0823, 0.0)
    panda = load_robot("panda")
    assert panda.dof == 7 and dict(panda.locked) == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert "panda_hand" in panda.bodies[-1].merged and panda.tip_link == "panda_hand_tcp"
    so101 = load_robot("so101")
    assert so101.dof == 5 and dict(so101.locked) == {"gripper": 0.0}
    assert [b.joint.type for b in load_robot("scara").bodies] == ["revolute", "revolute", "prismatic", "continuous"]
    assert load_robot("panda", tip="panda_leftfinger").dof == 8


def test_shipped_files_name_source_and_licence():
    for name, (_fname, _) in BUILTIN_URDF.items():
        head = builtin_urdf_path(name).read_text(encoding="utf-8")[:800]
        assert "Licence:" in head and ("Source:" in head or "Written for cac-design" in head), name


def _upstream(rel: str) -> Path | None:
    p = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / rel
    return p if p.is_file() else None


@pytest.mark.parametrize(
    "name, rel",
    [
        ("ur5", "ur_description/urdf/ur5_robot.urdf"),
        ("panda", "panda_description/urdf/panda.urdf"),
        ("so101", "so_arm_description/urdf/so101.urdf"),
    ],
)
def test_shipped_descriptions_equal_example_robot_data(name, rel):
    path = _upstream(rel)
    if path is None:
        pytest.skip("example-robot-data is not installed")
    _, defaults = BUILTIN_URDF[name]
    ours = load_robot(name).canonical()
    theirs = spec_from_urdf_text(
        path.read_text(encoding="utf-8"), name=name, base=defaults["base"], tip=defaults["tip"], source=ours["source"]
    ).canonical()
    assert ours == theirs


def test_default_tip_is_the_end_of_the_longest_chain_and_ties_are_refused():
    ur5 = spec_from_urdf_text(builtin_urdf_path("ur5").read_text())
    assert ur5.base_link == "world" and ur5.tip_link == "wrist_3_link" and ur5.dof == 6
    with pytest.raises(InputError) as exc:
        spec_from_urdf_text(builtin_urdf_path("panda").read_text())
    assert exc.value.field == "tip" and "panda_leftfinger" in str(exc.value)


def _urdf(body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="t">{body}</robot>'


LINK = '<link name="{n}"><inertial><mass value="1"/><origin xyz="0.1 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'


def _joint(name, parent, child, jtype="revolute", extra='<axis xyz="0 0 1"/><limit lower="-1" upper="1"/>'):
    return f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>'


def _two_link(j2type="revolute", j2extra='<axis xyz="0 0 1"/><limit lower="-1" upper="1"/>', more=""):
    return _urdf(
        LINK.format(n="a")
        + LINK.format(n="b")
        + LINK.format(n="c")
        + _joint("j1", "a", "b")
        + _joint("j2", "b", "c", j2type, j2extra)
        + more
    )


@pytest.mark.parametrize(
    "text, kwargs, field",
    [
        (_two_link(more=_joint("j3", "a", "c")), {}, "joints.j3.child"),  # closed loop
        (_two_link("floating", ""), {"tip": "c"}, "joints.j2.type"),
        (_two_link("planar", '<axis xyz="0 0 1"/>'), {"tip": "c"}, "joints.j2.type"),
        (_two_link(), {"base": "nowhere"}, "base"),
        (_two_link(), {"tip": "nowhere"}, "tip"),
        (_two_link(), {"base": "c", "tip": "a"}, "tip"),
        (_two_link("revolute", '<axis xyz="0 0 1"/>'), {}, "joints.j2.limit"),
        (
            _two_link("revolute", '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/><mimic joint="j1"/>'),
            {},
            "joints.j2.mimic",
        ),
        (_two_link("revolute", '<axis xyz="0 0 0"/><limit lower="-1" upper="1"/>'), {}, "joints.j2.axis"),
        (_two_link("revolute", '<axis xyz="0 0 1"/><limit lower="1" upper="-1"/>'), {}, "joints.j2.limit.upper"),
        (
            _two_link("revolute", '<origin xyz="0 zero 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/>'),
            {},
            "joints.j2.origin.xyz",
        ),
        (
            _two_link("revolute", '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/><dynamics damping="-1"/>'),
            {},
            "joints.j2.dynamics.damping",
        ),
        (
            _urdf(
                LINK.format(n="a")
                + '<link name="b"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.01" izz="0.01"/></inertial></link>'
                + _joint("j1", "a", "b")
            ),
            {},
            "links.b.inertial.inertia",
        ),  # triangle inequality
        (
            _urdf(
                LINK.format(n="a")
                + '<link name="b"><inertial><mass value="1"/><inertia ixx="-0.1" iyy="0.1" izz="0.1"/></inertial></link>'
                + _joint("j1", "a", "b")
            ),
            {},
            "links.b.inertial.inertia",
        ),  # not positive semi-definite
        (
            _urdf(LINK.format(n="a") + '<link name="b"/>' + _joint("j1", "a", "b")),
            {},
            "links.b.inertial",
        ),  # nothing moves
        (_urdf(LINK.format(n="a") + _joint("j1", "a", "ghost")), {}, "joints.j1.child"),
        ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x "y">]><robot name="t"/>', {}, "URDF"),
        ("<robot name='t'><link name='a'>", {}, "URDF"),
    ],
)
def test_bad_urdf_is_one_line_naming_the_field(text, kwargs, field):
    with pytest.raises(InputError) as exc:
        spec_from_urdf_text(text, **kwargs)
    assert exc.value.field == field, str(exc.value)
    assert "\n" not in str(exc.value)


def test_fixed_links_merge_into_their_parent_exactly():
    # body b = two point-like parts: its own inertial and a fixed child d, both expressible by hand
    text = _urdf(
        LINK.format(n="a") + '<link name="b"><inertial><mass value="2"/><origin xyz="0.2 0 0"/>'
        '<inertia ixx="0.001" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="d"><inertial><mass value="1"/><origin xyz="0 0 0.1" rpy="0 0 1.5707963267948966"/>'
        '<inertia ixx="0.003" iyy="0.001" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        + _joint("j1", "a", "b")
        + '<joint name="f" type="fixed"><parent link="b"/><child link="d"/>'
        '<origin xyz="0.3 0 0"/></joint>'
    )
    spec = spec_from_urdf_text(text, tip="d")
    inert = spec.bodies[0].inertial
    assert spec.dof == 1 and spec.bodies[0].merged == ("b", "d") and spec.tip_xyz == (0.3, 0.0, 0.0)
    assert inert.mass == pytest.approx(3.0)
    np.testing.assert_allclose(inert.com, [(2 * 0.2 + 1 * 0.3) / 3, 0, 0.1 / 3], atol=1e-15)
    # inertia about the merged COM by hand: each part's own tensor (d's rotated by 90° about z) + parallel axes
    c = np.array(inert.com)
    parts = [
        (2.0, np.array([0.2, 0, 0]), np.diag([0.001, 0.002, 0.002])),
        (1.0, np.array([0.3, 0, 0.1]), np.diag([0.001, 0.003, 0.003])),
    ]
    I = sum(Ic + m * ((p - c) @ (p - c) * np.eye(3) - np.outer(p - c, p - c)) for m, p, Ic in parts)
    np.testing.assert_allclose(inertia_matrix(inert.inertia), I, atol=1e-15)


def test_combine_inertials_keeps_the_ten_parameters():
    a = Inertial(mass=1.5, com=(0.1, -0.2, 0.05), inertia=(0.02, 0.001, 0.0, 0.03, 0.002, 0.025))
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    b = combine_inertials([(R, np.array([0.3, 0, 0]), a)])
    # first moment and inertia about the origin transform as R h + m p and R I Rᵀ + parallel axes
    pa, pb = np.array(a.origin_parameters()), np.array(b.origin_parameters())
    assert pb[0] == pytest.approx(pa[0])
    np.testing.assert_allclose(pb[1:4], R @ pa[1:4] + pa[0] * np.array([0.3, 0, 0]), atol=1e-15)


def test_urdf_toml_wrapper_adds_armature_and_friction(tmp_path):
    path = tmp_path / "ur5-drive.toml"
    path.write_text(
        'kind = "urdf"\nurdf = "ur5"\nname = "ur5-drive"\ngravity = [0.0, 0.0, 0.0]\n'
        "[joints.shoulder_pan_joint]\narmature = 0.2\nviscous = 1.5\ncoulomb = 0.7\n"
    )
    spec = load_robot(str(path))
    j = spec.bodies[0].joint
    assert (j.armature, j.viscous, j.coulomb) == (0.2, 1.5, 0.7) and spec.gravity == (0.0, 0.0, 0.0)
    path.write_text('kind = "urdf"\nurdf = "ur5"\n[joints.not_a_joint]\narmature = 0.2\n')
    with pytest.raises(InputError, match="joints.not_a_joint"):
        load_robot(str(path))
    path.write_text('kind = "urdf"\nurdf = "missing.urdf"\n')
    with pytest.raises(InputError) as exc:
        load_robot(str(path))
    assert exc.value.field == "urdf"


def test_base_and_tip_only_for_urdf_robots():
    with pytest.raises(InputError) as exc:
        load_robot("paper-master", tip="x")
    assert exc.value.field == "tip"
    with pytest.raises(InputError) as exc:
        load_robot("ur5", tip="no_such_link")
    assert exc.value.field == "tip"

"""Guaranteed bounds: interval arithmetic is sound, bounds hold at random states, singular M is never certified."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cac_design.spec import LinkSpec, RobotSpec, load_robot
from cac_design.spec.urdf import spec_from_urdf_text
from cac_design.symbolic.certify import certify, inertia_bounds
from cac_design.symbolic.intervals import INTERVAL_OPS, Interval
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import coriolis_bound, eigenvalue_bound, kinetic_energy_ceiling
from cac_design.symbolic.spatial_certify import certify_spatial

sys.path.insert(0, str(Path(__file__).resolve().parent))
from golden_robots import ROBOTS  # noqa: E402

finite = st.floats(-20, 20, allow_nan=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(finite, finite, finite, finite, st.floats(0, 1), st.floats(0, 1))
def test_interval_operations_contain_every_point_result(a, b, c, d, s, t):
    x = Interval(min(a, b), max(a, b))
    y = Interval(min(c, d), max(c, d))
    px = x.lo + s * (x.hi - x.lo)
    py = y.lo + t * (y.hi - y.lo)
    for iv, val in ((x + y, px + py), (x - y, px - py), (x * y, px * py), (x * 0.37, px * 0.37), (-x, -px),
                    (INTERVAL_OPS.sin(x), math.sin(px)), (INTERVAL_OPS.cos(x), math.cos(px))):
        assert iv.lo <= val <= iv.hi


def test_trigonometric_ranges_find_interior_extrema():
    iv = INTERVAL_OPS.cos(Interval(np.array([-0.1, 3.0, 1.0]), np.array([0.1, 3.3, 1.2])))
    assert iv.hi[0] == 1.0 and iv.lo[1] == -1.0 and iv.hi[2] < math.cos(1.0) + 1e-14


def _sampled(model, n=3000, seed=9):
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (n, model.dof))
    return np.linalg.eigvalsh(model.batch(Q)["M"])


@pytest.fixture(scope="module")
def scara():
    return derive("scara")


def test_scara_eigenvalue_bounds_are_guaranteed_and_tight(scara):
    lo = eigenvalue_bound(scara, "min")
    hi = eigenvalue_bound(scara, "max")
    ev = _sampled(scara)
    assert lo.guaranteed and hi.guaranteed
    assert lo.value <= ev[:, 0].min() and ev[:, -1].max() <= hi.value
    assert lo.value >= 0.8 * lo.attained and hi.value <= hi.attained / 0.8


def test_scara_coriolis_bound_holds_at_random_states(scara):
    c = coriolis_bound(scara, time_limit=5.0)
    rng = np.random.default_rng(2)
    R = scara.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (2000, 4))
    X, Y = rng.normal(size=(2000, 4)), rng.normal(size=(2000, 4))
    C = scara.coriolis_batch(Q, X)
    ratio = np.linalg.norm(np.einsum("nij,nj->ni", C, Y), axis=1) / (np.linalg.norm(X, axis=1) * np.linalg.norm(Y, axis=1))
    assert c.guaranteed and ratio.max() <= c.value and c.attained <= c.value


@pytest.mark.parametrize("robot", ["ur5", "panda", "so101", "scara"])
def test_kinetic_energy_ceiling_bounds_the_sampled_maximum(robot):
    model = derive(robot)
    ceiling, _ = kinetic_energy_ceiling(model)
    assert _sampled(model, 2000)[:, -1].max() <= ceiling


SINGULAR = """<?xml version="1.0"?><robot name="singular">
<link name="a"/>
<link name="b"><inertial><mass value="2"/><origin xyz="0.3 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="c"><inertial><mass value="0.5"/><origin xyz="0 0 0.1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"""


def test_a_link_with_neither_mass_offset_nor_inertia_is_not_certified():
    # the last body's mass sits on its own joint axis and it has no inertia: M is singular everywhere
    model = derive(spec_from_urdf_text(SINGULAR))
    cert = certify_spatial(model, time_limit=2.0)
    assert not cert.all_hold and not cert.rho_min.guaranteed
    planar = RobotSpec(name="p", links=(LinkSpec(length=0.5, mass=1.0), LinkSpec(length=0.3, mass=0.5, com=0.0, inertia=0.0)))
    assert not certify(derive(planar)).all_hold


def test_planar_three_link_rho_min_is_now_tight():
    model = derive(ROBOTS["arm3-distributed"])
    lo, _ = inertia_bounds(model)
    assert lo.guaranteed and lo.value >= 0.9 * lo.attained
    ev = np.array([np.linalg.eigvalsh(np.array(model.numeric(model.M).subs(dict(zip(model.q, q))), dtype=float))[0]
                   for q in np.random.default_rng(3).uniform(-np.pi, np.pi, (200, 3))])
    assert lo.value <= ev.min()


def test_builtin_certification_reports_what_it_proves():
    cert = certify(derive("scara"))
    assert cert.all_hold and cert.rho_min.guaranteed and cert.rho_max.guaranteed
    assert load_robot("scara").dof == 4

"""The MuJoCo validation: MuJoCo's M and bias forces against ours, the channel, free motion against our model."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import cac_design as cd  # noqa: E402
from cac_design.spec.delays import SinusoidDelay  # noqa: E402
from cac_design.spec.robot import load_robot  # noqa: E402
from cac_design.spec.spatial import planar_as_spatial  # noqa: E402
from cac_design.validate.channel import DelayChannel  # noqa: E402
from cac_design.validate.mjcf import full_mass_matrix, load_pair, pair_xml  # noqa: E402


def _geared():
    """The paper's master as a spatial chain with armature and viscous damping on both joints."""
    s = planar_as_spatial(load_robot("paper-master"))
    bodies = tuple(
        dataclasses.replace(b, joint=dataclasses.replace(b.joint, armature=0.05 * (i + 1), viscous=0.3 * (i + 1)))
        for i, b in enumerate(s.bodies)
    )
    return dataclasses.replace(s, bodies=bodies, name="paper-master-geared")


@pytest.mark.parametrize("robot", ["paper-master", "paper-slave", "so101", "geared"])
def test_mass_matrix_and_bias_forces_match_ours(robot):
    spec = _geared() if robot == "geared" else load_robot(robot)
    mf = cd.build_model(spec)
    model = load_pair(pair_xml(spec, spec, wall=None, timestep=1e-3))
    data = mujoco.MjData(model)
    n = mf.dof
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)
        data.qpos[:] = np.r_[q, -q]
        data.qvel[:] = np.r_[dq, -dq]
        mujoco.mj_forward(model, data)
        M = full_mass_matrix(model, data)
        Mo = np.asarray(mf.M(q), float)
        assert np.abs(M[:n, :n] - Mo).max() <= 1e-8 * np.abs(Mo).max()
        assert np.abs(M[:n, n:]).max() == 0.0  # the two arms are independent bodies
        # MuJoCo: qfrc_bias = C dq + G, joint damping in qfrc_passive = -D dq; ours: ID(q, dq, 0) = C dq + G + D dq
        ours = np.asarray(mf.ID(q, dq, np.zeros(n)), float).ravel()
        theirs = data.qfrc_bias[:n] - data.qfrc_passive[:n]
        assert np.abs(theirs - ours).max() <= 1e-8 * np.abs(ours).max()
        tip = data.site_xpos[model.site("m_tip").id] - model.body("m_base").pos
        assert np.allclose(tip[: mf.task_dim], np.asarray(mf.fk(q), float).ravel(), atol=1e-12)


def test_geared_joint_parameters_reach_mujoco():
    model = load_pair(pair_xml(_geared(), _geared(), wall=None, timestep=1e-3))
    assert np.allclose(model.dof_armature[:2], [0.05, 0.1]) and np.allclose(model.dof_damping[:2], [0.3, 0.6])


def test_channel_delivers_what_the_delay_allows_in_order():
    prof = SinusoidDelay(offset=0.3, amplitudes=(0.2,), frequencies=(2.0,), phases=(0.0,))
    ch = DelayChannel(prof)
    dt = 1e-3
    got = []
    for k in range(3000):
        t = k * dt
        ch.send(t, [t], [0.0])
        p = ch.receive(t)
        got.append(np.nan if p is None else p[0])
    got = np.array(got)
    t = np.arange(3000) * dt
    ok = ~np.isnan(got)
    assert np.all(np.diff(got[ok]) >= 0)  # in order
    lag = t[ok] - got[ok]
    # the newest deliverable packet: t - T(t) - dt < t_send <= t - T(t)
    assert np.all(lag >= prof.value(t[ok]) - 1e-9) and np.all(lag < prof.value(t[ok]) + dt + 1e-9)
    assert np.all(t[~ok] < prof.value(t[~ok]) + 1e-12)  # nothing before the first packet can arrive


def test_free_motion_mujoco_agrees_with_our_model_reference_law():
    res = cd.validate_mujoco("A", rate=4000.0, horizon=0.25, controllers="reference")
    s = res.summary
    assert s["complete"] and s["controllers"]["stand_in"]
    assert s["free_motion"]["first_contact_s"] is None
    assert s["free_motion"]["max_abs_dq"] <= 1e-9
    assert np.abs(res.mujoco.qm[-1] - res.mujoco.qm[0]).max() > 1e-4  # the arms did move


@pytest.mark.slow
@pytest.mark.needs_compiler
def test_free_motion_mujoco_agrees_with_our_model_exported(tmp_path):
    res = cd.validate_mujoco("A", rate=4000.0, horizon=0.4, controllers="exported", export_dir=tmp_path / "exp")
    s = res.summary
    assert s["complete"] and not s["controllers"]["stand_in"]
    assert "exported C controller" in s["controllers"]["master"]
    assert s["free_motion"]["max_abs_dq"] <= 1e-9


@pytest.mark.slow
@pytest.mark.needs_compiler
def test_free_motion_on_mujoco_follows_the_continuous_simulation(tmp_path):
    """MuJoCo with the exported controllers at 4 kHz against ``cd.simulate`` (the continuous-time engine, the law in
    continuous time) over Scenario A's first 3 s, the operator's push from 2 s included, both with the simulator's
    history before t = 0 (each side at rest at its start): the gap is the export's sampled-data error (6.7e-5 rad at
    4 kHz), far inside its 1e-3 rad tolerance.  Without that history the controllers run their no-packet fallback
    until the first packets arrive, and the runs part by 0.03 rad in the first second."""
    sc = cd.scenario("A", horizon=3.0)
    run = cd.simulate(sc)
    gaps = {}
    for pre in ("rest", "none"):
        res = cd.validate_mujoco(sc, rate=4000.0, controllers="exported", export_dir=tmp_path / "exp", prehistory=pre)
        assert res.summary["complete"] and res.summary["free_motion"]["first_contact_s"] is None
        rec = res.mujoco
        X = run.history.evaluate(rec.t)
        gaps[pre] = max(
            float(np.abs(rec.qm - X[:, run.slices["q_m"]]).max()), float(np.abs(rec.qs - X[:, run.slices["q_s"]]).max())
        )
        assert float(np.abs(rec.qm - rec.qm[0]).max()) > 0.1  # the arms did move
    assert gaps["rest"] <= 1e-3 < gaps["none"], gaps


@pytest.mark.slow
def test_cli_writes_the_report(tmp_path):
    from cac_design.cli import main

    out = tmp_path / "v"
    rc = main(
        [
            "validate",
            "--engine",
            "mujoco",
            "--scenario",
            "B",
            "--rate",
            "4000",
            "--horizon",
            "0.2",
            "--controllers",
            "reference",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["controllers"]["stand_in"] and s["mujoco"]["contact"]["stiffness"] > 0
    md = (out / "report.md").read_text()
    assert "stand-in" in md and "Free motion" in md
    assert (out / "report.tex").is_file() and (out / "validation.png").is_file() and (out / "validation.pdf").is_file()
    assert "validation.pdf" in (out / "report.tex").read_text() and "(validation.png)" in md
    assert (out / "scene.gif").is_file() or "unavailable" in s["render"]
    rc = main(["validate", "--scenario", "B", "--horizon", "0.2", "--out", str(out)])
    assert rc == 2  # existing results are not clobbered without --force


def test_bad_rate_is_named():
    with pytest.raises(cd.InputError, match="rate"):
        cd.validate_mujoco("A", rate=-5.0)


def test_recorded_delay_trace_through_the_loop(tmp_path):
    """A recorded (t, T) trace drives the channel: every packet used is as old as the trace allows, no older."""
    from scipy.interpolate import PchipInterpolator

    from cac_design.spec.scenario import DelaySpec

    rng = np.random.default_rng(3)
    tt = np.arange(0.0, 0.32, 0.01)
    TT = 0.05 + 0.02 * np.sin(20 * tt) + rng.uniform(-0.0005, 0.0005, tt.size)
    f = tmp_path / "trace.csv"
    f.write_text("t,T\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(tt, TT)))
    sc = dataclasses.replace(cd.scenario("A"), delay_master=DelaySpec(kind="recorded", file=str(f)), horizon=0.2)
    rate = 4000.0
    res = cd.validate_mujoco(sc, rate=rate, controllers="reference")
    s = res.summary
    assert s["complete"] and s["free_motion"]["max_abs_dq"] <= 1e-9
    rec = res.mujoco
    ok = ~np.isnan(rec.Tm)
    T = PchipInterpolator(tt, TT)(rec.t[ok])  # the trace, interpolated independently
    assert ok.sum() > 0.5 * rec.t.size  # the first packet arrives after T(0) = 0.05 s
    assert np.all(rec.Tm[ok] >= T - 1e-9) and np.all(rec.Tm[ok] < T + 1.0 / rate + 1e-9)
    assert np.all(rec.t[~ok] < PchipInterpolator(tt, TT)(rec.t[~ok]) + 1e-12)
    assert np.ptp(rec.Tm[ok]) > 0.03  # the trace's variation reached the loop


_URDF = """<robot name="syn">
  <link name="base_link"><collision><geometry><mesh filename="base.stl"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="link1"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.4"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="link2"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial>
    <collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.04 0.04"/></geometry></collision>
    <collision><geometry><mesh filename="link2.stl"/></geometry></collision></link>
  <joint name="tipj" type="fixed"><parent link="link2"/><child link="tool"/><origin xyz="0.3 0 0"/></joint>
  <link name="tool"><collision><geometry><sphere radius="0.03"/></geometry></collision></link>
</robot>"""


def test_urdf_collision_primitives_become_the_geoms():
    from cac_design.spec.urdf import spec_from_urdf_text
    from cac_design.validate.mjcf import collision_geoms

    spec = spec_from_urdf_text(_URDF, tip="tool")
    col = collision_geoms(_URDF, spec, "m_")
    assert sorted(col.geoms) == [0, 1] and len(col.geoms[1]) == 2  # the tool's sphere merged into link2's body
    assert any("link2: mesh" in x for x in col.skipped) and any("base_link" in x for x in col.skipped)
    model = load_pair(pair_xml(spec, spec, wall=None, timestep=1e-3, collisions=(col, None)))
    data = mujoco.MjData(model)
    base = model.body("m_base").pos
    cyl, box, sph = (model.geom(f"m_c_{nm}").id for nm in ("link1_0", "link2_0", "tool_0"))
    assert np.allclose(model.geom_size[cyl][:2], [0.02, 0.2]) and np.allclose(model.geom_size[box], [0.15, 0.02, 0.02])
    assert "s_c_link1_0" not in [model.geom(i).name for i in range(model.ngeom)]  # the slave keeps capsules
    for q1, q2 in ((0.0, 0.0), (0.7, -1.1), (-2.0, 2.5)):
        data.qpos[:2] = [q1, q2]
        mujoco.mj_forward(model, data)
        u1 = np.array([np.cos(q1), np.sin(q1), 0.0])
        u12 = np.array([np.cos(q1 + q2), np.sin(q1 + q2), 0.0])
        j2 = base + [0, 0, 0.1] + 0.4 * u1
        assert np.allclose(data.geom_xpos[cyl], base + [0, 0, 0.1] + 0.2 * u1, atol=1e-12)
        assert np.allclose(data.geom_xmat[cyl].reshape(3, 3)[:, 2], u1, atol=1e-12)  # the cylinder along link 1
        assert np.allclose(data.geom_xpos[box], j2 + 0.15 * u12, atol=1e-12)
        assert np.allclose(data.geom_xmat[box].reshape(3, 3)[:, 0], u12, atol=1e-12)
        assert np.allclose(data.geom_xpos[sph], j2 + 0.3 * u12, atol=1e-12)
        assert np.allclose(data.geom_xpos[sph], data.site_xpos[model.site("m_tip").id], atol=1e-12)


@pytest.mark.parametrize("q", [(0.4, 0.9), (1.2, -0.6)])
def test_matched_contact_is_the_wall_stiffness_in_any_pose(q):
    """A static push of F along n settles at penetration F / k_wall in MuJoCo, whatever the pose (the matching)."""
    from cac_design.validate.mjcf import WallGeom, contact_inverse_weight, matched_contact

    spec = load_robot("paper-slave")
    mf = cd.build_model(spec)
    q = np.asarray(q, float)
    normal, k_wall, F = np.array([0.0, 1.0]), 1e4, 40.0
    position = float(normal @ np.asarray(mf.fk(q), float).ravel())  # the tip just touches the wall at q
    probe = load_pair(pair_xml(spec, spec, wall=None, timestep=5e-4))
    contact = matched_contact(k_wall, contact_inverse_weight(probe))
    model = load_pair(
        pair_xml(spec, spec, wall=WallGeom(normal=(0.0, 1.0, 0.0), position=position, contact=contact), timestep=5e-4)
    )
    data = mujoco.MjData(model)
    n = mf.dof
    data.qpos[:] = np.r_[q, q]
    site, jac = model.site("s_tip").id, np.zeros((3, model.nv))
    for _ in range(6000):  # gravity compensated, damped: the push alone presses the tip into the wall
        mujoco.mj_forward(model, data)
        mujoco.mj_jacSite(model, data, jac, None, site)
        data.qfrc_applied[:] = data.qfrc_bias - 2.0 * data.qvel
        data.qfrc_applied[n:] += jac[:2, n:].T @ (F * normal)
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    assert np.abs(data.qvel).max() < 1e-6
    gap = float(normal @ (data.site_xpos[site] - model.body("s_base").pos)[:2] - position)
    assert gap == pytest.approx(F / k_wall, rel=2e-3)
    assert data.ncon == 1
    buf = np.zeros(6)
    mujoco.mj_contactForce(model, data, 0, buf)
    assert buf[0] == pytest.approx(F, rel=1e-6)


def test_mujoco_blow_up_is_reported_and_writes_no_log_file(tmp_path, monkeypatch):
    """A state MuJoCo rejects (bad qacc) ends the plant with its message, and MuJoCo's default handler (which
    appends to MUJOCO_LOG.TXT in the working directory) is not used; the handler in place before is restored."""
    from cac_design.validate.plants import MujocoPlant

    monkeypatch.chdir(tmp_path)
    spec = load_robot("paper-master")
    model = load_pair(pair_xml(spec, spec, wall=None, timestep=1e-3))
    plant = MujocoPlant(model, 2, 2, substeps=4)
    plant.set_state(np.zeros(2), np.zeros(2))
    plant.advance(0.0, np.full(2, 1e300), np.zeros(2), lambda t: np.zeros(2))
    assert plant.failed.startswith("MuJoCo: unstable (bad qacc) at t = 0 s (") and "QACC" in plant.failed
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert mujoco.get_mju_user_warning() is None

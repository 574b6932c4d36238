"""The MuJoCo validation: MuJoCo's M and bias forces against ours, the channel, free motion against our model."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import cac_design as cd  # noqa: E402
from cac_design.sim.delays import SinusoidDelay  # noqa: E402
from cac_design.spec.robot import load_robot  # noqa: E402
from cac_design.spec.spatial import planar_as_spatial  # noqa: E402
from cac_design.validate.channel import DelayChannel  # noqa: E402
from cac_design.validate.mjcf import full_mass_matrix, load_pair, pair_xml  # noqa: E402


def _geared():
    """The paper's master as a spatial chain with armature and viscous damping on both joints."""
    s = planar_as_spatial(load_robot("paper-master"))
    bodies = tuple(dataclasses.replace(b, joint=dataclasses.replace(b.joint, armature=0.05 * (i + 1),
                                                                     viscous=0.3 * (i + 1)))
                   for i, b in enumerate(s.bodies))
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
    res = cd.validate_mujoco("A", rate=4000.0, horizon=0.4, controllers="reference")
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
def test_cli_writes_the_report(tmp_path):
    from cac_design.cli import main

    out = tmp_path / "v"
    rc = main(["validate", "--engine", "mujoco", "--scenario", "B", "--rate", "4000", "--horizon", "0.2",
               "--controllers", "reference", "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["controllers"]["stand_in"] and s["mujoco"]["contact"]["stiffness"] > 0
    md = (out / "report.md").read_text()
    assert "stand-in" in md and "Free motion" in md
    assert (out / "report.tex").is_file() and (out / "validation.png").is_file()
    assert (out / "scene.gif").is_file() or "unavailable" in s["render"]
    rc = main(["validate", "--scenario", "B", "--horizon", "0.2", "--out", str(out)])
    assert rc == 2  # existing results are not clobbered without --force


def test_bad_rate_is_named():
    with pytest.raises(cd.InputError, match="rate"):
        cd.validate_mujoco("A", rate=-5.0)

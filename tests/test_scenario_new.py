"""A scenario from two robots (scenario new), joint limits respected, and the verdict of scenario validate."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import cac_design as cd
from cac_design.cli import main
from cac_design.sim.joint_ranges import JointRangeWarning, check_start, excursions, range_report
from cac_design.sim.template import template

#: a three-link arm in a vertical plane, effort limits 20, 10, 5 N m (a URDF of its own: no bounds to wait for)
ARM = Path(__file__).parent / "data" / "arm3_vertical.urdf"
EFFORT = np.array([20.0, 10.0, 5.0])


@pytest.fixture(scope="module")
def arm():
    return cd.build_model(ARM)


def test_template_posture_force_and_wall_from_the_robots(arm):
    sc, ch = template(ARM, ARM, wall_ahead=0.04, horizon=10.0, models=(arm, arm))
    q0 = np.asarray(sc.initial.qs)
    lim = arm.joint_limits
    assert np.all(q0 > lim[:, 0]) and np.all(q0 < lim[:, 1])
    # away from singularities (the arm moves in the xz plane: J has rank 2, its 2nd singular value counts):
    # better than 90 % of fresh postures from the inner 80 % of the limits (away from them), and within 10 % of
    # the best of fresh postures over the whole joint box
    rng = np.random.default_rng(7)

    def sigma(q):
        return np.linalg.svd(np.asarray(arm.J(q)), compute_uv=False)[1]

    inner = [sigma(rng.uniform(0.8 * lim[:, 0], 0.8 * lim[:, 1])) for _ in range(300)]
    whole = [sigma(rng.uniform(lim[:, 0], lim[:, 1])) for _ in range(300)]
    assert sigma(q0) >= np.quantile(inner, 0.9) and sigma(q0) >= 0.9 * max(whole)
    assert np.all(np.abs(q0) <= 0.8 * lim[:, 1] + 1e-9)
    # the wall: 4 cm beyond the follower's tip along the force direction, recomputed from fk
    d = np.asarray(sc.operator.direction)
    tip = np.asarray(arm.fk(q0)).ravel()
    assert sc.environment.kind == "wall" and sc.environment.position == pytest.approx(d @ tip + 0.04, abs=1e-6)
    # the push is in the arm's plane, its joint torques within half the effort limits (two-digit rounding)
    assert d[1] == 0.0
    tau = np.abs(np.asarray(arm.J(np.asarray(sc.initial.qm))).T @ d) * sc.operator.amplitude
    assert np.all(tau <= 0.5 * EFFORT * 1.02)
    # gains from the inertia at q0: K = 60 lambda_max(M(q0)) to two digits
    lam = np.linalg.eigvalsh(np.asarray(arm.M(q0))).max()
    assert pytest.approx(60 * lam, rel=0.05) == sc.cac.slave.K
    assert sc.operator.onset == 1.0 and sc.operator.onset + sc.operator.duration == 4.0


def test_direction_the_arm_cannot_follow_is_refused(tmp_path):
    assert (
        main(
            [
                "scenario",
                "new",
                "--master",
                "paper-master",
                "--slave",
                "paper-slave",
                "--direction",
                "1,0,0",
                "--out",
                str(tmp_path / "s.toml"),
            ]
        )
        == 2
    )


def test_start_outside_the_limits_is_an_error_unless_allowed(arm, tmp_path, capsys):
    q = np.array([0.5, 2.7, 0.0])  # the elbow's limits are ±2.5
    check_start("scenario.initial.qm", (0.5, 2.4, 0.0), arm)  # inside: silent
    with pytest.raises(cd.InputError) as e:
        check_start("scenario.initial.qm", tuple(q), arm)
    assert e.value.field == "scenario.initial.qm" and "joint 2 (elbow)" in e.value.reason
    with pytest.warns(JointRangeWarning, match="elbow"):
        check_start("scenario.initial.qm", tuple(q), arm, allow=True)
    f = tmp_path / "s.toml"
    f.write_text(f'master = "{ARM}"\nslave = "{ARM}"\n[initial]\nqs = [0.5, 2.7, 0.0]\n')
    assert main(["scenario", "validate", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "initial.qs" in err and "elbow" in err and "--allow-outside-limits" in err
    assert main(["scenario", "validate", str(f), "--quiet", "--allow"]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("# valid: ") and "warning" in cap.err and "elbow" in cap.err


def test_a_run_leaving_the_ranges_says_when_and_which_joint(arm):
    t = np.linspace(0.0, 2.0, 201)
    Q = np.zeros((t.size, 3))
    Q[:, 2] = 2.0 * t + 0.3  # the wrist (limits ±2.5) leaves at t = 1.1
    with pytest.warns(JointRangeWarning, match="slave's joint 3"):
        rep = range_report(t, np.zeros_like(Q), Q, (arm, arm))
    assert not rep["inside"] and len(rep["left"]) == 1
    e = rep["left"][0]
    assert (e["side"], e["joint"], e["name"]) == ("slave", 3, arm.joint_names[2])
    assert e["t_first"] == pytest.approx(1.11) and e["worst"] == pytest.approx(4.3)
    assert excursions(t, np.zeros_like(Q), arm, "master") == []
    json.dumps(rep, allow_nan=False)


def test_new_validate_and_simulate_a_template(tmp_path, capsys):
    out = tmp_path / "pair.toml"
    assert (
        main(
            [
                "scenario",
                "new",
                "--master",
                "paper-master",
                "--slave",
                "paper-slave",
                "--horizon",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = out.read_text()
    assert text.startswith("# cac-design scenario") and "# start posture:" in text and "# wall:" in text
    assert main(["scenario", "new", "--master", "paper-master", "--slave", "paper-slave", "--out", str(out)]) == 2
    capsys.readouterr()
    assert main(["scenario", "validate", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("# valid: ") and "paper-master" in lines[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("error", JointRangeWarning)
        res = cd.simulate(out)
    assert res.status.value == "ok" and res.summary["joint_ranges"]["inside"]

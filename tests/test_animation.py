"""Animations and figures of a run: link positions, forces from joint torques, a few rendered frames."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from cac_design.errors import InputError
from cac_design.reporting import animation as an
from cac_design.reporting.kinematics import planar_jacobian, planar_link_positions, tip_force_scalar

L_M = (0.5, 0.3)  # the paper robots' link lengths


@dataclasses.dataclass
class FakeResult:
    """What a :class:`~cac_design.sim.run.SimResult` offers the writers (the DESIGN.md columns)."""

    t: np.ndarray
    columns: tuple
    data: np.ndarray
    summary: dict

    def column(self, name):
        return self.data[:, self.columns.index(name)]

    def columns_like(self, prefix):
        idx = [i for i, c in enumerate(self.columns) if c.startswith(prefix) and c[len(prefix) :].isdigit()]
        return self.data[:, idx]


def fake_run(*, wall: bool = True, horizon: float = 4.0, dt: float = 0.01) -> FakeResult:
    """A run of the paper's robots with a known F_h (pulse, +y) and a known wall force."""
    t = np.arange(0.0, horizon + 1e-9, dt)
    qm = np.stack([0.8 * np.sin(0.5 * t), 0.3 + 0.2 * np.sin(t)], axis=1)
    qs = np.stack([0.8 * np.sin(0.5 * (t - 0.4)), 0.3 + 0.2 * np.sin(t - 0.4)], axis=1)
    fh = np.where((t >= 1.0) & (t < 3.0), 100.0, 0.0)
    Jm, Js = planar_jacobian(L_M, qm), planar_jacobian(L_M, qs)
    Fm = np.einsum("fwn,w->fn", Jm, [0.0, 1.0]) * fh[:, None]  # J_m^T F_h
    ys = planar_link_positions(L_M, qs)[:, 1, -1]
    gap = ys - 0.6
    fe = np.where(gap > 0, -1e4 * gap, 0.0) if wall else np.zeros_like(t)
    Fs = np.einsum("fwn,w->fn", Js, [0.0, 1.0]) * fe[:, None]  # J_s^T F_e
    Tm = 0.3 + 0.2 * np.sin(2 * t)
    Ts = 0.8 + 0.3 * np.sin(1.5 * t)
    cols = ["t", "qm1", "qm2", "qs1", "qs2", "Fm1", "Fm2", "Fs1", "Fs2", "Tm", "Ts", "wall_gap", "contact"]
    data = np.column_stack([t, qm, qs, Fm, Fs, Tm, Ts, gap, (gap > 0).astype(float)])
    summary = {
        "controller": "cac",
        "scenario": {
            "name": "B" if wall else "A",
            "master": "paper-master",
            "slave": "paper-slave",
            "force_scale": 1.0,
            "operator": {"kind": "pulse", "direction": [0.0, 1.0]},
            "environment": {"kind": "wall" if wall else "free", "axis": "y", "position": 0.6, "stiffness": 1e4},
            "cac": {"variant": "printed", "prediction": "ideal", "master": {"kappa0": 0.1}},
        },
        "models": {
            "master": {"theta": [0.63, 0.1125, 0.0675, 0.225, 1.125]},
            "slave": {"theta": [1.135, 0.225, 0.135, 0.45, 2.0]},
        },
    }
    return FakeResult(t=t, columns=tuple(cols), data=data, summary=summary), fh, fe


def test_planar_link_positions_and_jacobian():
    p = planar_link_positions(L_M, [[0.0, np.pi / 2]])[0]
    np.testing.assert_allclose(p, [[0.0, 0.5, 0.5], [0.0, 0.0, 0.3]], atol=1e-15)
    q = np.array([[0.3, -1.1], [1.2, 0.4]])
    J = planar_jacobian(L_M, q)
    h = 1e-7
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        fd = (planar_link_positions(L_M, q + dq)[:, :, -1] - planar_link_positions(L_M, q - dq)[:, :, -1]) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, rtol=1e-7, atol=1e-9)


def test_tip_force_recovered_from_joint_torques():
    run, fh, fe = fake_run()
    scene = an.scene_from_result(run, fps=25)
    # frames fall on the output grid: the recovered forces are the ones that made the torques
    k = np.searchsorted(run.t, scene.t)
    np.testing.assert_allclose(scene.force_h[:, 1], np.interp(scene.t, run.t, fh), atol=1e-9)
    np.testing.assert_allclose(scene.force_h[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(scene.force_e[:, 1], np.interp(scene.t, run.t, fe), atol=1e-6)
    assert scene.wall == (1, 0.6) and k.size == scene.t.size
    assert tip_force_scalar(np.zeros((1, 2, 2)), np.array([0.0, 1.0]), np.ones((1, 2)))[0] == 0.0  # singular: 0


def test_delayed_reference_is_the_master_at_t_minus_Tm():
    run, _, _ = fake_run(wall=False)
    scene = an.scene_from_result(run, fps=10)
    assert scene.force_e is None and scene.wall is None
    k = 30  # t = 3 s
    tk = scene.t[k]
    back = tk - (0.3 + 0.2 * np.sin(2 * tk))
    qm_back = [0.8 * np.sin(0.5 * back), 0.3 + 0.2 * np.sin(back)]
    np.testing.assert_allclose(scene.reference[k], planar_link_positions(L_M, [qm_back])[0], atol=2e-4)
    np.testing.assert_allclose(scene.reference[0], scene.master[0])  # before t = 0 the master rests at q(0)


def test_frame_times_follow_fps_and_duration():
    assert an.frame_times(0.0, 20.0, fps=10).size == 201  # real time
    assert an.frame_times(0.0, 20.0, fps=10, duration=5).size == 51
    for kw, field in (({"fps": 0}, "fps"), ({"duration": -1}, "duration")):
        with pytest.raises(InputError) as ei:
            an.frame_times(0.0, 1.0, **kw)
        assert ei.value.field == field


def test_gif_of_a_few_frames_is_written_atomically_and_reproducibly(tmp_path):
    from PIL import Image

    run, _, _ = fake_run()
    scene = an.scene_from_result(run, fps=10)
    a = an.render_animation(scene, tmp_path / "a.gif", frames=slice(10, 13), fps=10, dpi=60)
    b = an.render_animation(scene, tmp_path / "b.gif", frames=slice(10, 13), fps=10, dpi=60)
    with Image.open(a) as im:
        assert im.n_frames == 3 and im.size == (390, 186)
        im.seek(1)
        px = np.asarray(im.convert("RGB"))
    assert a.read_bytes() == b.read_bytes()
    # the master's colour and the slave's are both drawn
    assert _has_colour(px, "#0072B2") and _has_colour(px, "#D55E00")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "b.gif"]  # no temporary left


def _has_colour(px: np.ndarray, hexcol: str, tol: int = 40) -> bool:
    rgb = np.array([int(hexcol[i : i + 2], 16) for i in (1, 3, 5)])
    return bool(np.any(np.all(np.abs(px.astype(int) - rgb) < tol, axis=2)))


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not installed: MP4 not tested")
def test_mp4_where_ffmpeg_exists(tmp_path):
    run, _, _ = fake_run()
    scene = an.scene_from_result(run, fps=10, duration=1.0)
    p = an.render_animation(scene, tmp_path / "a.mp4", layout="overlay", fps=10, dpi=50)
    assert p.read_bytes()[4:8] == b"ftyp"


def test_bad_requests_name_their_field(tmp_path):
    run, _, _ = fake_run()
    scene = an.scene_from_result(run, fps=5)
    for kw, field in (
        ({"path": tmp_path / "a.avi"}, "path"),
        ({"path": tmp_path / "a.gif", "layout": "grid"}, "layout"),
        ({"path": tmp_path / "a.gif", "fps": -2}, "fps"),
    ):
        with pytest.raises(InputError) as ei:
            an.render_animation(scene, frames=[0], **kw)
        assert ei.value.field == field
    assert not list(tmp_path.iterdir())
    with pytest.raises(InputError) as ei:
        an.scene_from_result(run, t_range=(3.0, 9.0))
    assert ei.value.field == "t_range"


def test_still_frame_and_spatial_view(tmp_path):
    run, _, _ = fake_run()
    p = an.render_frame(an.scene_from_result(run, fps=5), tmp_path / "f.png", t=2.0, dpi=60)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    def fk3(q):  # a spatial 2-link arm: yaw then pitch, links 0.4 m and 0.3 m
        q = np.atleast_2d(q)
        out = np.zeros((q.shape[0], 3, 3))
        d1 = np.stack([np.cos(q[:, 0]), np.sin(q[:, 0]), 0 * q[:, 0]], axis=1)
        d2 = np.stack([np.cos(q[:, 0]) * np.cos(q[:, 1]), np.sin(q[:, 0]) * np.cos(q[:, 1]), np.sin(q[:, 1])], axis=1)
        out[:, :, 1] = 0.4 * d1
        out[:, :, 2] = 0.4 * d1 + 0.3 * d2
        return out

    t = np.linspace(0, 2, 201)
    q = np.stack([np.sin(t), 0.5 * t], axis=1)
    f = np.zeros((t.size, 3))
    f[:, 2] = 5.0
    scene = an.scene_from_trajectory(
        t, q, q, master=fk3, slave=fk3, Tm=0.2 + 0 * t, Ts=0.3 + 0 * t, force_h=f, wall=(2, 0.5), title="spatial", fps=5
    )
    assert scene.spatial and scene.reference.shape == (11, 3, 3)
    g = an.render_animation(scene, tmp_path / "s.gif", frames=[0, 5], dpi=50)
    assert g.stat().st_size > 1000


def test_simulate_figures_in_the_shared_style(tmp_path):
    from cac_design.reporting.figures import FIGURE_NAMES, make_figures

    run, _, _ = fake_run()
    run.data = np.column_stack([run.data] + [np.ones((run.t.size, 10)), np.full((run.t.size, 2), 0.1)])
    run.columns = (
        run.columns
        + tuple(f"thm{k}" for k in range(1, 6))
        + tuple(f"ths{k}" for k in range(1, 6))
        + ("lminPm", "lminPs")
    )
    paths = make_figures(run, tmp_path, formats=("png", "pdf"))
    assert {p.name for p in paths} == set(FIGURE_NAMES) | {n.replace(".png", ".pdf") for n in FIGURE_NAMES}
    from PIL import Image

    with Image.open(tmp_path / "delays.png") as im:  # a column figure: 3.5 in at 200 dpi
        assert im.size[0] == 700
    with Image.open(tmp_path / "joints.png") as im:  # a page figure: 6.5 in
        assert im.size[0] == 1300
    assert (tmp_path / "joints.pdf").read_bytes()[:4] == b"%PDF"

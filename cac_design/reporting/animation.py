"""Animations of a teleoperation run: master and slave moving, the slave's delayed reference, the wall, the forces.

:func:`animate` writes a GIF (Pillow) or an MP4 (ffmpeg, where installed) of a
:class:`~cac_design.sim.run.SimResult`: the master with the operator force F_h at its tip, the
slave with the contact force F_e, and — ghosted on the slave's side — the master's configuration
at t − T_m(t), which is what the slave receives and tracks; a wall where the scenario has one; a
time stamp with both delays.  Side by side (master | slave) or overlaid in one view.

The drawing works on link positions only (:class:`ArmScene`: per frame and arm an array
``(w, n + 1)`` of base, joints and tip), so planar arms (w = 2, computed from the robot spec's
link lengths) and spatial arms (w = 3, a 3D view; positions from the caller's
``link_positions``) share it.  :func:`scene_from_result` builds the scene from a run;
:func:`scene_from_trajectory` from plain arrays.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..errors import CacError, InputError
from .kinematics import (
    LinkPositions,
    link_positions_function,
    model_kinematics,
    planar_jacobian,
    robot_lengths,
    tip_force_scalar,
)
from .style import COLORS, LINESTYLES, PAGE_WIDTH, figure_style

if TYPE_CHECKING:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL.Image import Image as PILImage

    from ..sim.run import SimResult
    from ..sim.summary import SimSummary

#: frames per second of animations unless asked otherwise
FPS = 20
LAYOUTS = ("side-by-side", "overlay")
#: the longest force arrow, as a fraction of the arm's reach
ARROW_FRACTION = 0.3


@dataclass(frozen=True, kw_only=True)
class ArmScene:
    """Everything an animation draws, on the frame times.

    Attributes
    ----------
    t
        Frame times (s), shape (F,).
    master, slave
        Link positions (base, joints, tip) per frame, shape (F, w, n + 1); w = 2 planar, 3 spatial.
    reference
        The master's configuration at t − T_m(t), drawn ghosted on the slave's side; (F, w, n + 1) or None.
    force_h, force_e
        Operator force at the master's tip and environment force at the slave's tip (N), (F, w) or None.
    wall
        ``(axis, position)`` of the slave's wall (axis 0 = x, 1 = y, 2 = z; m), or None.
    delays
        T_m, T_s at the frame times (s), shape (F, 2), or None.
    title
        What is shown: scenario, controller, settings.
    """

    t: np.ndarray
    master: np.ndarray
    slave: np.ndarray
    reference: np.ndarray | None = None
    force_h: np.ndarray | None = None
    force_e: np.ndarray | None = None
    wall: tuple[int, float] | None = None
    delays: np.ndarray | None = None
    title: str = ""
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        f = len(self.t)
        for name in ("master", "slave", "reference"):
            a = getattr(self, name)
            if a is None:
                continue
            if a.ndim != 3 or a.shape[0] != f or a.shape[1] not in (2, 3):
                raise InputError(name, a.shape, f"must be (frames={f}, w=2 or 3, joints + 1)")
        for name in ("force_h", "force_e"):
            a = getattr(self, name)
            if a is not None and a.shape != (f, self.master.shape[1]):
                raise InputError(name, a.shape, f"must be (frames={f}, w={self.master.shape[1]})")

    @property
    def spatial(self) -> bool:
        return self.master.shape[1] == 3


def frame_times(t0: float, t1: float, *, fps: float = FPS, duration: float | None = None) -> np.ndarray:
    """Frame times covering [t0, t1]: ``fps`` frames per second of video, ``duration`` s of video.

    ``duration=None`` plays in real time (one second of video per simulated second).
    """
    if not (fps > 0 and np.isfinite(fps)):
        raise InputError("fps", fps, "must be a positive number")
    if duration is not None and not (duration > 0 and np.isfinite(duration)):
        raise InputError("duration", duration, "must be a positive number of seconds")
    if not t1 > t0:
        raise InputError("t", (t0, t1), "the run has no time span to animate")
    from ..limits import MAX_FRAMES

    video = (t1 - t0) if duration is None else float(duration)
    frames = video * fps
    if not frames <= MAX_FRAMES:
        raise InputError(
            "duration" if duration is not None else "fps",
            duration if duration is not None else fps,
            f"gives {frames:.3g} frames (limit {MAX_FRAMES})",
        )
    n = max(2, int(round(frames)) + 1)
    return np.linspace(t0, t1, n)


def _interp_columns(t_new: np.ndarray, t: np.ndarray, data: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t_new, t, data[:, k]) for k in range(data.shape[1])], axis=1)


def scene_from_trajectory(
    t: np.ndarray,
    qm: np.ndarray,
    qs: np.ndarray,
    *,
    master: LinkPositions,
    slave: LinkPositions,
    Tm: np.ndarray | None = None,
    Ts: np.ndarray | None = None,
    force_h: np.ndarray | None = None,
    force_e: np.ndarray | None = None,
    wall: tuple[int, float] | None = None,
    title: str = "",
    fps: float = FPS,
    duration: float | None = None,
    t_range: tuple[float, float] | None = None,
) -> ArmScene:
    """An :class:`ArmScene` from trajectories on a time grid ``t``.

    ``qm``, ``qs`` (N, n) joint positions; ``master``, ``slave`` map joint positions (F, n) to link
    positions (F, w, n + 1); ``Tm``, ``Ts`` (N,) delays; ``force_h``, ``force_e`` (N, w) tip forces.
    The delayed reference q_m(t − T_m) is interpolated on ``t`` (the robots rest at q(0) before t = 0).
    """
    t = np.asarray(t, dtype=float)
    lo, hi = (float(t[0]), float(t[-1])) if t_range is None else (float(t_range[0]), float(t_range[1]))
    if t_range is not None and not (t[0] - 1e-9 <= lo < hi <= t[-1] + 1e-9):
        raise InputError("t_range", t_range, f"must lie within the run, [{t[0]:g}, {t[-1]:g}] s")
    tf = frame_times(lo, hi, fps=fps, duration=duration)
    qm_f = _interp_columns(tf, t, np.asarray(qm, dtype=float))
    qs_f = _interp_columns(tf, t, np.asarray(qs, dtype=float))
    ref = None
    delays = None
    if Tm is not None:
        tm_f = np.interp(tf, t, np.asarray(Tm, dtype=float))
        back = np.clip(tf - tm_f, t[0], t[-1])  # before t = 0: at rest at q(0)
        ref = master(_interp_columns(back, t, np.asarray(qm, dtype=float)))
        ts_f = np.interp(tf, t, np.asarray(Ts, dtype=float)) if Ts is not None else np.full_like(tf, np.nan)
        delays = np.stack([tm_f, ts_f], axis=1)
    fh = _interp_columns(tf, t, np.asarray(force_h, dtype=float)) if force_h is not None else None
    fe = _interp_columns(tf, t, np.asarray(force_e, dtype=float)) if force_e is not None else None
    return ArmScene(
        t=tf,
        master=master(qm_f),
        slave=slave(qs_f),
        reference=ref,
        force_h=fh,
        force_e=fe,
        wall=wall,
        delays=delays,
        title=title,
    )


def _columns(result: SimResult, prefix: str) -> np.ndarray:
    return result.columns_like(prefix)


def scene_from_result(
    result: SimResult,
    *,
    fps: float = FPS,
    duration: float | None = None,
    t_range: tuple[float, float] | None = None,
    link_positions: tuple[LinkPositions, LinkPositions] | None = None,
) -> ArmScene:
    """The :class:`ArmScene` of a :class:`~cac_design.sim.run.SimResult`.

    Robots, wall, operator direction and labels come from ``result.summary["scenario"]``; the
    forces from the trajectory: F_h from the master's external joint torques ``Fm*`` = J_mᵀF_h along
    the operator's direction (or from columns ``Fhx``, ``Fhy`` (``Fhz``) where the run has them), F_e
    from ``Fs*`` = J_sᵀF_e along the wall's normal.  Planar robots are drawn from their link lengths;
    other robots need ``link_positions=(master, slave)``, functions q (F, n) → (F, w, n + 1).
    """
    s = result.summary
    sc = s.get("scenario", {})
    t = np.asarray(result.t, dtype=float)
    if t.size < 2:
        raise InputError("result", t.size, "has fewer than two output times: nothing to animate")
    qm, qs = _columns(result, "qm"), _columns(result, "qs")
    jm: np.ndarray | None  # tip Jacobians, known for built-in kinematics only
    js: np.ndarray | None
    if link_positions is None:
        mname, sname = sc.get("master", "paper-master"), sc.get("slave", "paper-slave")
        try:
            lm, ls = robot_lengths(mname), robot_lengths(sname)
            fm_pos, fs_pos = link_positions_function(mname), link_positions_function(sname)
            jm = planar_jacobian(lm, qm)
            js = planar_jacobian(ls, qs)
        except InputError:  # spatial arms: their models' joint positions and tip Jacobians
            (fm_pos, jfm), (fs_pos, jfs) = model_kinematics(mname), model_kinematics(sname)
            jm, js = jfm(qm), jfs(qs)
    else:
        fm_pos, fs_pos = link_positions
        jm = js = None
    w = fm_pos(qm[:1]).shape[1]
    op = sc.get("operator", {})
    force_h = None
    hcols = [c for c in ("Fhx", "Fhy", "Fhz")[:w] if c in result.columns]
    if len(hcols) == w:
        force_h = np.stack([result.column(c) for c in hcols], axis=1)
    elif jm is not None and op.get("kind", "none") != "none" and "Fm1" in result.columns:
        d = np.asarray(op.get("direction", [0.0] * w), dtype=float)
        f = tip_force_scalar(jm, d, _columns(result, "Fm"))
        force_h = f[:, None] * d[None, :]
    env = sc.get("environment", {})
    wall = None
    force_e = None
    if env.get("kind") == "wall":
        axis = {"x": 0, "y": 1, "z": 2}[env.get("axis", "y")]
        wall = (axis, float(env.get("position", 0.0)))
        if js is not None and "Fs1" in result.columns:
            e = np.zeros(w)
            e[axis] = 1.0
            if env.get("normal") and len(env["normal"]) == w:
                e = np.asarray(env["normal"], dtype=float)
            f = tip_force_scalar(js, e, _columns(result, "Fs"))
            force_e = f[:, None] * e[None, :]
    title = run_title(s)
    return scene_from_trajectory(
        t,
        qm,
        qs,
        master=fm_pos,
        slave=fs_pos,
        Tm=result.column("Tm"),
        Ts=result.column("Ts"),
        force_h=force_h,
        force_e=force_e,
        wall=wall,
        title=title,
        fps=fps,
        duration=duration,
        t_range=t_range,
    )


def run_title(summary: SimSummary | Mapping[str, Any]) -> str:
    """What a run is, in words: scenario, controller, law, force scale (running text)."""
    sc = summary.get("scenario", {})
    name = sc.get("name", "")
    ctl = summary.get("controller", sc.get("controller", ""))
    if ctl == "cac":
        cac = sc.get("cac", {})
        what = f"proposed controller, law {cac.get('variant', 'printed')}"
        if cac.get("prediction") == "filtered":
            what += ", filtered prediction error"
    elif ctl == "baseline":
        what = "baseline (reconstruction)"
    else:
        what = str(ctl)
    scale = sc.get("force_scale", 1.0)
    if scale not in (None, 1, 1.0):
        what += f", {scale:g} F_h"
    env = sc.get("environment", {})
    where = (
        f"wall at {'xyz'[{'x': 0, 'y': 1, 'z': 2}[env.get('axis', 'y')]]} = {env.get('position'):g} m"
        if env.get("kind") == "wall"
        else "free motion"
    )
    return f"Scenario {name} ({where}): {what}".replace("Scenario  (", "(")


# ----------------------------------------------------------------------------- drawing


class _View:
    """Draws arms, ghosts, forces and a wall on one axes (planar or 3D); ``update`` moves them."""

    def __init__(self, ax: Any, scene: ArmScene, lim: list[tuple[float, float]], *, arrows_scale: float) -> None:
        # ax: a 2D Axes or an Axes3D (projection="3d"), by scene.spatial; the drawing calls differ between them
        self.ax = ax
        self.scene = scene
        self.spatial = scene.spatial
        self.scale = arrows_scale
        self.lim = lim
        self.items: list[tuple] = []
        if self.spatial:
            ax.set_xlim(*lim[0])
            ax.set_ylim(*lim[1])
            ax.set_zlim(*lim[2])
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_zlabel("z (m)")
        else:
            ax.set_xlim(*lim[0])
            ax.set_ylim(*lim[1])
            ax.set_aspect("equal")
            ax.set_xlabel(r"$x$ (m)")
            ax.set_ylabel(r"$y$ (m)")

    def arm(
        self,
        data: np.ndarray,
        *,
        color: str,
        ls: str = "-",
        alpha: float = 1.0,
        lw: float = 2.2,
        label: str = "",
        joints: bool = True,
    ) -> None:
        pos = data[0]
        kw = dict(color=color, ls=ls, alpha=alpha, lw=lw, label=label, solid_capstyle="round", animated=True)
        (line,) = self.ax.plot(*pos, **kw)
        dots = None
        if joints:
            (dots,) = self.ax.plot(
                *pos[:, :-1], "o", ms=3.2, mfc="white", mec=color, alpha=alpha, mew=1.0, ls="none", animated=True
            )
        self.items.append(("arm", data, line, dots))

    def base(self, pos: np.ndarray) -> None:
        if self.spatial:
            self.ax.plot([pos[0]], [pos[1]], [pos[2]], "s", color="k", ms=5)
        else:
            self.ax.plot([pos[0]], [pos[1]], marker=(3, 0, 0), color="k", ms=9, ls="none")

    def force(self, tips: np.ndarray, forces: np.ndarray, *, color: str, label: str) -> None:
        if self.spatial:
            q = self.ax.quiver(*tips[0], *(forces[0] * self.scale), color=color, lw=1.5, label=label, animated=True)
        else:
            q = self.ax.quiver(
                [tips[0, 0]],
                [tips[0, 1]],
                [forces[0, 0] * self.scale],
                [forces[0, 1] * self.scale],
                color=color,
                angles="xy",
                scale_units="xy",
                scale=1.0,
                width=0.008,
                headwidth=3.5,
                headlength=4.0,
                headaxislength=3.5,
                label=label,
                zorder=5,
                animated=True,
            )
        self.items.append(("force", (tips, forces), q, None))

    def artists(self) -> list:
        out = []
        for _kind, _data, art, dots in self.items:
            out.append(art)
            if dots is not None:
                out.append(dots)
        return out

    def wall(self, axis: int, position: float) -> None:
        if self.spatial:
            (x0, x1), (y0, y1), (z0, z1) = self.lim
            grids = {
                0: ([position, position], [y0, y1], [z0, z1]),
                1: ([x0, x1], [position, position], [z0, z1]),
                2: ([x0, x1], [y0, y1], [position, position]),
            }[axis]
            a, b = np.meshgrid(grids[(axis + 1) % 3], grids[(axis + 2) % 3])
            xyz: list[np.ndarray | None] = [None, None, None]
            xyz[axis] = np.full_like(a, position)
            xyz[(axis + 1) % 3], xyz[(axis + 2) % 3] = a, b
            self.ax.plot_surface(*xyz, color=COLORS["wall"], alpha=0.15)
            return
        (x0, x1), (y0, y1) = self.lim
        if axis == 1:
            self.ax.axhspan(position, y1 + 10, color=COLORS["wall"], alpha=0.12, lw=0)
            self.ax.axhline(position, color=COLORS["wall"], lw=1.2)
        else:
            self.ax.axvspan(position, x1 + 10, color=COLORS["wall"], alpha=0.12, lw=0)
            self.ax.axvline(position, color=COLORS["wall"], lw=1.2)

    def update(self, k: int) -> None:
        for kind, data, art, dots in self.items:
            if kind == "arm":
                pos = data[k]
                if self.spatial:
                    art.set_data_3d(*pos)
                    if dots is not None:
                        dots.set_data_3d(*pos[:, :-1])
                else:
                    art.set_data(*pos)
                    if dots is not None:
                        dots.set_data(*pos[:, :-1])
            else:
                tips, forces = data
                if self.spatial:
                    color = art.get_edgecolor()[0]
                    art.remove()
                    new = self.ax.quiver(*tips[k], *(forces[k] * self.scale), color=color, lw=1.5, animated=True)
                    self.items = [(kd, dt, new if a is art else a, dd) for kd, dt, a, dd in self.items]
                else:
                    art.set_offsets([tips[k, :2]])
                    art.set_UVC([forces[k, 0] * self.scale], [forces[k, 1] * self.scale])


def _limits(scene: ArmScene) -> list[tuple[float, float]]:
    arrays = [scene.master, scene.slave] + ([scene.reference] if scene.reference is not None else [])
    pts = np.concatenate([a.transpose(1, 0, 2).reshape(a.shape[1], -1) for a in arrays], axis=1)
    scale = _arrow_scale(scene)
    for arm, f in ((scene.master, scene.force_h), (scene.slave, scene.force_e)):
        if f is not None and scale > 0:
            pts = np.concatenate([pts, (arm[:, :, -1] + scale * f).T], axis=1)
    reach = float(np.max(np.linalg.norm(scene.master[:, :, -1] - scene.master[:, :, 0], axis=1))) or 1.0
    lim = []
    for k in range(pts.shape[0]):
        lo, hi = float(pts[k].min()), float(pts[k].max())
        if scene.wall is not None and scene.wall[0] == k:
            hi = max(hi, scene.wall[1] + 0.08 * reach)
        pad = 0.12 * reach
        lim.append((lo - pad, hi + pad))
    if not scene.spatial:  # square-ish panels: equal extents keep the aspect of the arm
        span = max(h - l for l, h in lim)
        lim = [((l + h - span) / 2, (l + h + span) / 2) if (h - l) < 0.6 * span else (l, h) for l, h in lim]
    return lim


def _arrow_scale(scene: ArmScene) -> float:
    fmax = 0.0
    for f in (scene.force_h, scene.force_e):
        if f is not None and f.size:
            fmax = max(fmax, float(np.max(np.linalg.norm(f, axis=1))))
    reach = float(np.max(np.linalg.norm(scene.master[:, :, -1] - scene.master[:, :, 0], axis=1))) or 1.0
    return (ARROW_FRACTION * reach / fmax) if fmax > 0 else 0.0


class _Drawing:
    """The figure of an animation and its per-frame update."""

    def __init__(self, scene: ArmScene, layout: str, *, width: float = PAGE_WIDTH):
        import matplotlib.pyplot as plt

        from .prose import to_mathtext

        if layout not in LAYOUTS:
            raise InputError("layout", layout, f"must be one of {', '.join(LAYOUTS)}")
        self.scene = scene
        panels = 2 if layout == "side-by-side" else 1
        height = 3.1 if panels == 2 else 3.6
        fig, grid = plt.subplots(
            1,
            panels,
            figsize=(width if panels == 2 else width * 0.62, height),
            squeeze=False,
            subplot_kw={"projection": "3d"} if scene.spatial else None,
        )
        self.fig = fig
        axes = list(grid[0])
        lim = _limits(scene)
        scale = _arrow_scale(scene)
        views = [_View(ax, scene, lim, arrows_scale=scale) for ax in axes]
        vm, vs = views[0], views[-1]
        if scene.wall is not None:
            vs.wall(*scene.wall)
        for v in views:
            v.base(scene.master[0, :, 0] if v is vm else scene.slave[0, :, 0])
        if scene.reference is not None:
            vs.arm(
                scene.reference,
                color=COLORS["reference"],
                ls=LINESTYLES["reference"],
                alpha=0.9,
                lw=1.6,
                label=r"master at $t - T_m$ (slave's reference)",
                joints=False,
            )
        vm.arm(scene.master, color=COLORS["master"], label="master")
        vs.arm(scene.slave, color=COLORS["slave"], ls="-", label="slave")
        if scene.force_h is not None and scale > 0:
            vm.force(scene.master[:, :, -1], scene.force_h, color=COLORS["operator_force"], label=r"$F_h$")
        if scene.force_e is not None and scale > 0:
            vs.force(scene.slave[:, :, -1], scene.force_e, color=COLORS["contact_force"], label=r"$F_e$")
        if panels == 2:
            axes[0].set_title("master", fontsize=8)
            axes[1].set_title("slave", fontsize=8)
        handles, labels = [], []
        for ax in axes:
            h, lb = ax.get_legend_handles_labels()
            handles += h
            labels += lb
        if handles:
            fig.legend(
                handles,
                labels,
                loc="upper center",
                bbox_to_anchor=(0.5, 0.935),
                ncol=len(handles),
                fontsize=7,
                handlelength=1.8,
                columnspacing=1.2,
            )
        if scale > 0:
            unit_len = 0.1  # m of arrow
            fig.text(
                0.99,
                0.005,
                f"arrows: {unit_len / scale:.3g} N per {unit_len:g} m",
                ha="right",
                va="bottom",
                fontsize=6.5,
            )
        fig.suptitle(to_mathtext(scene.title), fontsize=8, y=0.995)
        self.stamp = fig.text(0.01, 0.005, "", ha="left", va="bottom", fontsize=7.5, animated=True)
        self.views = views
        fig.subplots_adjust(left=0.07, right=0.99, top=0.80, bottom=0.16, wspace=0.22)

    def artists(self) -> list:
        return [a for v in self.views for a in v.artists()] + [self.stamp]

    def update(self, k: int) -> None:
        for v in self.views:
            v.update(k)
        sc = self.scene
        txt = f"$t$ = {sc.t[k]:6.2f} s"
        if sc.delays is not None:
            txt += f"      $T_m$ = {sc.delays[k, 0]:.3f} s"
            if np.isfinite(sc.delays[k, 1]):
                txt += f",  $T_s$ = {sc.delays[k, 1]:.3f} s"
        if sc.force_h is not None:
            txt += f"      $|F_h|$ = {np.linalg.norm(sc.force_h[k]):.1f} N"
        if sc.force_e is not None:
            txt += f",  $|F_e|$ = {np.linalg.norm(sc.force_e[k]):.1f} N"
        self.stamp.set_text(txt)


class _Frames:
    """Frames of a drawing rendered by blitting: the static figure once, the moving artists per frame."""

    def __init__(self, scene: ArmScene, layout: str, dpi: float):
        import matplotlib

        self._ctx = figure_style()
        self._ctx.__enter__()
        self._rc = matplotlib.rc_context(
            {"figure.constrained_layout.use": False, "axes.grid": False, "figure.dpi": dpi, "savefig.dpi": dpi}
        )
        self._rc.__enter__()
        try:
            self.d = _Drawing(scene, layout)
            # figure_style() selects the Agg backend, whose canvas blits; Figure.canvas is typed as the base class
            canvas = cast("FigureCanvasAgg", self.d.fig.canvas)
            canvas.draw()
            self.background = canvas.copy_from_bbox(self.d.fig.bbox)
        except BaseException:
            self._rc.__exit__(None, None, None)
            self._ctx.__exit__(None, None, None)
            raise

    def image(self, k: int) -> PILImage:
        """Frame ``k`` as an RGB :class:`PIL.Image.Image`."""
        from PIL import Image

        fig = self.d.fig
        canvas = cast("FigureCanvasAgg", fig.canvas)  # the Agg canvas (see __init__)
        canvas.restore_region(self.background)
        self.d.update(k)
        for a in self.d.artists():
            fig.draw_artist(a)
        buf = np.asarray(canvas.buffer_rgba())
        return Image.fromarray(buf[:, :, :3].copy())

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.close(self.d.fig)
        self._rc.__exit__(None, None, None)
        self._ctx.__exit__(None, None, None)


def render_animation(
    scene: ArmScene,
    path: str | Path,
    *,
    layout: str = "side-by-side",
    fps: float = FPS,
    dpi: float = 100,
    frames: slice | list[int] | None = None,
) -> Path:
    """Write ``scene`` to ``path`` (``.gif`` with Pillow, ``.mp4`` with ffmpeg/H.264), atomically.

    ``fps`` is the playback rate (the scene's frame times fix what is shown); ``frames`` restricts
    the rendering to some frames (for tests and previews).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise InputError("path", str(path), "must end in .gif or .mp4")
    if ext == ".mp4" and not have_ffmpeg():
        raise CacError("ffmpeg not found on PATH: cannot write MP4 (write a .gif instead)")
    if not (fps > 0 and np.isfinite(fps)):
        raise InputError("fps", fps, "must be a positive number")
    all_idx = list(range(len(scene.t)))
    idx = all_idx[frames] if isinstance(frames, slice) else (list(frames) if frames is not None else all_idx)
    if not idx:
        raise InputError("frames", frames, "selects no frame")
    if layout not in LAYOUTS:
        raise InputError("layout", layout, f"must be one of {', '.join(LAYOUTS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=ext, dir=path.parent)
    os.close(fd)
    fr = None
    try:
        fr = _Frames(scene, layout, dpi)
        if ext == ".gif":
            _write_gif(fr, idx, tmp, fps)
        else:
            _write_mp4(fr, idx, tmp, fps)
        from ..io import _file_mode

        os.chmod(tmp, _file_mode(path))  # the mode a plain open() would give (the umask), not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        if fr is not None:
            fr.close()
    return path


def _write_gif(fr: _Frames, idx: list[int], tmp: str, fps: float) -> None:
    from PIL import Image

    first = fr.image(idx[0]).quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    rest = [fr.image(k).quantize(palette=first, dither=Image.Dither.NONE) for k in idx[1:]]
    first.save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=rest,
        duration=int(round(1000 / fps)),
        loop=0,
        optimize=False,
        disposal=1,
    )


def _write_mp4(fr: _Frames, idx: list[int], tmp: str, fps: float) -> None:
    import subprocess

    im = fr.image(idx[0])
    w, h = im.size
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:  # render_animation checked have_ffmpeg(); PATH changed since
        raise CacError("ffmpeg not found on PATH: cannot write MP4 (write a .gif instead)")
    cmd = [
        ffmpeg,
        "-loglevel",
        "error",
        "-y",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{w}x{h}",
        "-r",
        f"{fps:g}",
        "-i",
        "-",
        "-vf",
        "pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white",
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-threads",
        "1",
        "-bitexact",
        "-map_metadata",
        "-1",
        "-f",
        "mp4",
        tmp,
    ]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert proc.stdin is not None and proc.stderr is not None  # both opened as pipes
        proc.stdin.write(im.tobytes())
        for k in idx[1:]:
            proc.stdin.write(fr.image(k).tobytes())
        proc.stdin.close()
        err = proc.stderr.read().decode("utf-8", "replace")
        if proc.wait(timeout=600) != 0:
            raise CacError(
                f"ffmpeg failed writing {Path(tmp).name}: {err.strip().splitlines()[-1] if err.strip() else proc.returncode}"
            )
    finally:
        if proc.poll() is None:
            proc.kill()


def render_frame(
    scene: ArmScene, path: str | Path, *, t: float | None = None, layout: str = "side-by-side", dpi: float = 150
) -> Path:
    """A still of the animation at time ``t`` (default: the middle), as PNG or PDF (atomic)."""
    import io

    from ..io import atomic_write_bytes

    k = len(scene.t) // 2 if t is None else int(np.argmin(np.abs(scene.t - t)))
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "pdf"):
        raise InputError("path", str(path), "must end in .png or .pdf")
    with figure_style():
        import matplotlib
        import matplotlib.pyplot as plt

        with matplotlib.rc_context({"figure.constrained_layout.use": False, "axes.grid": False}):
            d = _Drawing(scene, layout)
            for a in d.artists():
                a.set_animated(False)
            d.update(k)
            buf = io.BytesIO()
            meta = {"png": {"Software": None}, "pdf": {"Creator": None, "Producer": None, "CreationDate": None}}[fmt]
            d.fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
            plt.close(d.fig)
    return atomic_write_bytes(path, buf.getvalue())


def animate(
    result: SimResult,
    path: str | Path,
    *,
    fps: float = FPS,
    duration: float | None = None,
    layout: str = "side-by-side",
    dpi: float = 100,
    t_range: tuple[float, float] | None = None,
    link_positions: tuple[LinkPositions, LinkPositions] | None = None,
) -> Path:
    """Write an animation of a simulated run (GIF, or MP4 where ffmpeg exists) and return its path.

    Parameters
    ----------
    result
        A :class:`~cac_design.sim.run.SimResult`.
    path
        ``….gif`` (Pillow) or ``….mp4`` (ffmpeg, H.264).
    fps
        Frames per second of the video.
    duration
        Length of the video in seconds; ``None`` plays in real time (simulated seconds = video seconds).
    layout
        ``"side-by-side"`` (master | slave with its delayed reference) or ``"overlay"`` (one view).
    dpi
        Resolution: the figure is :data:`~cac_design.reporting.style.PAGE_WIDTH` inches wide.
    t_range
        Animate only ``(start, stop)`` seconds of the run.
    link_positions
        ``(master, slave)`` functions q (F, n) → (F, w, n + 1) for robots that are not planar chains.

    Examples
    --------
    >>> import tempfile, pathlib, cac_design as cd
    >>> run = cd.simulate(cd.scenario("B", horizon=1.0))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     gif = cd.animate(run, pathlib.Path(d) / "b.gif", fps=5)
    ...     gif.name, gif.stat().st_size > 1000
    ('b.gif', True)
    """
    scene = scene_from_result(result, fps=fps, duration=duration, t_range=t_range, link_positions=link_positions)
    return render_animation(scene, path, layout=layout, fps=fps, dpi=dpi)


def have_ffmpeg() -> bool:
    return shutil.which("ffmpeg") is not None

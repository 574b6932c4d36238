"""The report of a MuJoCo validation: report.md/.tex, the figure, both runs' trajectories, the model, a rendering."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .._version import __version__
from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from .doc import Doc

FIGURE = "validation.png"
FIGURE_PDF = "validation.pdf"  # the LaTeX report's (vector) copy
RENDER = "scene.gif"


def output_names(render: bool = True) -> list[str]:
    """Every file :func:`write_validation` may write."""
    names = [
        "summary.json",
        "report.md",
        "report.tex",
        "mujoco_model.xml",
        "trajectory_mujoco.csv",
        "trajectory_model.csv",
        FIGURE,
        FIGURE_PDF,
    ]
    return names + ([RENDER] if render else [])


def _csv(rec) -> str:
    cols, blocks = ["t"], [rec.t[:, None]]
    for key in ("qm", "dqm", "qs", "dqs", "taum", "taus", "Fm", "Fs", "fe", "thm", "ths"):
        a = np.atleast_2d(getattr(rec, key))
        a = a.reshape(rec.t.size, -1)
        cols += [f"{key}{i + 1}" for i in range(a.shape[1])]
        blocks.append(a)
    for key in ("depth", "gap", "status_m", "status_s", "Tm", "Ts"):
        cols.append(key)
        blocks.append(getattr(rec, key)[:, None])
    data = np.hstack(blocks)
    lines = [",".join(cols)] + [",".join(f"{v:.12g}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


def _figure(res, path: Path) -> None:
    from .style import figure_style, new_figure

    mj, mo = res.mujoco, res.model
    normal = np.asarray(res.scenario.environment.normal, float)
    with figure_style(quick=True):
        fig, ax = new_figure("page", nrows=2, ncols=2, aspect=0.8)
        a = ax.ravel()
        for rec, style, lab in ((mo, "-", "model"), (mj, "--", "MuJoCo")):
            a[0].plot(rec.t, rec.qm[:, 0], style, label=f"$q_{{m1}}$ {lab}")
            a[0].plot(rec.t, rec.qs[:, 0], style, label=f"$q_{{s1}}$ {lab}")
            a[1].plot(rec.t, -(rec.fe @ normal), style, label=lab)
            a[2].plot(rec.t, np.maximum(rec.gap, 0.0) * 1e3, style, label=lab)
            a[3].step(rec.t, rec.status_s, style, where="post", label=f"slave {lab}")
            a[3].step(rec.t, rec.status_m, style, where="post", label=f"master {lab}")
        for k, (yl, t) in enumerate(
            (
                ("rad", "joint 1: ours vs MuJoCo"),
                ("N", "contact force along -n"),
                ("mm", "penetration max($n^T p - c$, 0)"),
                ("bits", "guard status"),
            )
        ):
            a[k].set_ylabel(yl)
            a[k].set_title(t)
            a[k].set_xlabel("t (s)")
            a[k].legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        fig.savefig(path.with_suffix(".pdf"))
        import matplotlib.pyplot as plt

        plt.close(fig)


def render_scene(res, path: Path, *, fps: float = 10.0, width: int = 320, height: int = 240) -> str:
    """Replay the MuJoCo run's joint trajectories into a GIF; '' when written, else why not (the reason is shown)."""
    try:
        import mujoco

        from ..validate.mjcf import load_pair

        model = load_pair(res.xml)
        data = mujoco.MjData(model)
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # no EGL/OSMesa/GLX context on this machine
        return (
            f"offscreen rendering unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!s}): "
            f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        )
    rec = res.mujoco
    step = max(1, int(round(1.0 / (fps * (rec.t[1] - rec.t[0]))))) if rec.t.size > 1 else 1
    frames = []
    for i in range(0, rec.t.size, step):
        data.qpos[:] = np.r_[rec.qm[i], rec.qs[i]]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="overview")
        frames.append(renderer.render().copy())
    renderer.close()
    from PIL import Image

    imgs = [Image.fromarray(f) for f in frames]
    import io

    buf = io.BytesIO()
    imgs[0].save(buf, format="GIF", save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
    atomic_write_bytes(path, buf.getvalue())
    return ""


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def report_doc(s: dict, *, figure: str, render_note: str) -> Doc:
    """The report's blocks (Markdown and LaTeX render the same)."""
    c = s["controllers"]
    doc = Doc(title=f"MuJoCo validation: scenario {s['scenario']}")
    stand = " These are the Python reference law, a stand-in for the exported code." if c["stand_in"] else ""
    doc.text(
        f"Controllers: {c['master']}; {c['slave']}.{stand} Control at {s['rate_hz']:g} Hz through the "
        f"scenario's delay channels; MuJoCo {s['mujoco']['version']} ({s['mujoco']['integrator']}, step "
        f"{s['mujoco']['timestep']:g} s) beside our model (RK4, the same step, the spring wall). Generated by "
        f"cac-design validate (cac-design {__version__})."
    )
    fm = s["free_motion"]
    doc.section("Free motion")
    doc.text(
        f"Until the first contact ({_fmt(fm['first_contact_s'])} s) the two plants integrate the same equations "
        f"by the same method: max |q_MuJoCo - q_model| = {fm['max_abs_dq']:.3g} rad over both arms."
    )
    doc.section("Both runs")
    rows = [[lab, _fmt(s["model_run"][k]), _fmt(s["mujoco_run"][k])] for k, lab in _RUN_MEASURES]
    doc.table(["measure", "model", "MuJoCo"], rows, caption="Measures of both runs.", align="lrr")
    _contact(doc, s)
    _guard(doc, s)
    doc.figure(
        figure, "Joint 1, contact force, penetration and the guard's status: our model (solid) and MuJoCo (dashed)."
    )
    doc.text(f"Rendering: {render_note or 'scene.gif (MuJoCo offscreen).'}")
    return doc


#: the measures of both runs: (key of a run's summary, label)
_RUN_MEASURES = [
    ("tracking_rms", "tracking RMS ‖q_s − q_m(t − T_m)‖ (rad)"),
    ("tracking_max", "tracking max (rad)"),
    ("transparency_weighted", "weighted force transparency"),
    ("first_contact_s", "first contact (s)"),
    ("max_gap_m", "largest tip gap (m)"),
    ("max_depth_m", "plant's penetration depth (m)"),
    ("peak_normal_force", "peak normal force (N)"),
    ("mean_normal_force_in_contact", "mean normal force (N)"),
    ("effective_stiffness", "force / gap (N/m)"),
    ("real_time_factor", "simulated s per wall s"),
]


def _contact(doc: Doc, s: dict) -> None:
    """How MuJoCo's contact differs from our spring wall, and the contact phase measured in both runs."""
    ct = s["mujoco"]["contact"]
    doc.section("Contact: the differences")
    if ct is None:
        doc.text("The scenario has no wall.")
    else:
        doc.text(
            f"MuJoCo's contact: {ct['source']}; solref = (-{ct['stiffness']:.4g}, -{ct['damping']:.4g}), "
            f"impedance {ct['impedance']:g}. Ours is an undamped spring on the tip point (k = "
            f"{s['model_run'].get('effective_stiffness') or 0:.4g} N/m measured; MuJoCo's force / gap "
            f"{s['mujoco_run'].get('effective_stiffness') or 0:.4g} N/m). MuJoCo's is a soft constraint "
            "whose static stiffness is matched to ours in every pose, but it is damped (critically, by "
            "default) and its transient stiffness is not a spring's: the reference acceleration acts through "
            "the arm's true inertia along n, which changes with the pose, and its force acts through the "
            "tip sphere's surface. So the two agree where the push is quasi-static and differ in impacts "
            "and fast transients (MuJoCo's damping removes the bouncing our spring allows)."
        )
    cp = s.get("contact_phase")
    if cp is not None:
        _contact_phase(doc, cp)


def _contact_phase(doc: Doc, cp: dict) -> None:
    rows = [
        ["mean normal force (N)", _fmt(cp["mean_force_model"]), _fmt(cp["mean_force_mujoco"])],
        ["mean gap (m)", _fmt(cp["mean_gap_model"]), _fmt(cp["mean_gap_mujoco"])],
    ]
    if "steady_force_model" in cp:
        rows += [
            ["quasi-static force (N)", _fmt(cp["steady_force_model"]), _fmt(cp["steady_force_mujoco"])],
            ["quasi-static gap (m)", _fmt(cp["steady_gap_model"]), _fmt(cp["steady_gap_mujoco"])],
        ]
    doc.table(
        ["while both tips are in the wall", "model", "MuJoCo"],
        rows,
        caption=f"Contact phase, {cp['from_s']:.4g}–{cp['to_s']:.4g} s ({cp['samples']} samples, "
        f"{cp['steady_samples']} quasi-static).",
        align="lrr",
    )
    doc.text(
        f"Force difference MuJoCo − model: RMS {cp['rms_force_difference']:.3g} N, max "
        f"{cp['max_force_difference']:.3g} N; joint angles differ by up to {cp['max_abs_dq']:.3g} rad "
        "in contact."
    )
    if "mujoco_minus_spring_rms" in cp:
        doc.text(
            f"Quasi-static samples: MuJoCo's force less the spring k·gap, RMS "
            f"{cp['mujoco_minus_spring_rms']:.3g} N; less its contact damping at rest too (c = "
            f"damping/(w(1 − d)) = {cp['c_mujoco']:.4g} N s/m times d gap/dt), RMS "
            f"{cp['mujoco_minus_spring_damper_rms']:.3g} N."
        )


def _guard(doc: Doc, s: dict) -> None:
    """The controllers' status bits, and the sampled-data damping condition on the lightest mode."""
    doc.section("Guard")
    rows = [
        [
            plant,
            side,
            _fmt(g["fraction_nonzero"]),
            str(g["bits_seen"]),
            _fmt(g["first_nonzero_s"]),
            _fmt(g["last_nonzero_s"]),
        ]
        for plant, gs in s["guard"].items()
        for side, g in gs.items()
    ]
    doc.table(
        ["plant", "side", "fraction of steps", "bits seen", "first (s)", "last (s)"],
        rows,
        caption="Status bits returned by the controllers.",
        align="llrrrr",
    )
    st = s["sampled_stability"]
    doc.text(
        "Sampled-data damping: K dt / lambda_min(M(q0)) = "
        + ", ".join(f"{k} {v['K_dt_over_lambda_min_M']:.3g}" for k, v in st.items())
        + " (the held -K dq on the lightest mode is stable below 2)."
    )
    over = [k for k, v in st.items() if v["K_dt_over_lambda_min_M"] >= 2.0]
    if over:
        doc.text(
            f"Above 2 on the {' and '.join(over)}: at {s['rate_hz']:g} Hz the sampled loop is unstable by "
            "this necessary condition whatever the plant (torques then ride their limits, the guard's "
            "TORQUE_LIMIT bit); the export's sampling-rate floor says which rate is needed."
        )


def write_validation(res, out: str | os.PathLike, *, render: bool = True) -> list[Path]:
    """Write the files of :func:`output_names` into ``out`` (each atomically)."""
    d = Path(out)
    written = []
    note = "not requested (--no-render)"
    if render:
        note = render_scene(res, d / RENDER)
        if not note:
            written.append(d / RENDER)
    summary = dict(res.summary, render=note or RENDER)
    _figure(res, d / FIGURE)
    doc = report_doc(summary, figure=Path(FIGURE).stem, render_note=note)
    for name, text in (
        ("report.md", doc.render_markdown()),
        ("report.tex", doc.render_latex()),
        ("mujoco_model.xml", res.xml),
        ("trajectory_mujoco.csv", _csv(res.mujoco)),
        ("trajectory_model.csv", _csv(res.model)),
    ):
        written.append(atomic_write_text(d / name, text))
    written.append(atomic_write_json(d / "summary.json", json.loads(json.dumps(summary, default=float))))
    return written + [d / FIGURE, d / FIGURE_PDF]

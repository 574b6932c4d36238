"""Figures of a simulated run like the paper's (joint positions, end-effector x/y, θ̂ vs θ, forces, delays, λ_min(P))."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..io import atomic_write_bytes

FIGURE_NAMES = ("joints.png", "endeffector.png", "theta_m.png", "theta_s.png", "forces.png", "delays.png",
                "excitation.png")


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return atomic_write_bytes(path, buf.getvalue())


def _fk2(q, l1=0.5, l2=0.3):
    return (l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1]),
            l1 * np.sin(q[:, 0]) + l2 * np.sin(q[:, 0] + q[:, 1]))


def make_figures(result, out: Path) -> list[Path]:
    """Write the PNG figures of ``result`` into ``out`` (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.t
    s = result.summary
    label = s.get("controller", "")
    qm, qs = result.columns_like("qm"), result.columns_like("qs")
    n = qm.shape[1]
    written = []
    fig, axs = plt.subplots(n, 1, figsize=(7, 2.4 * n), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axs)):
        ax.plot(t, qm[:, i], label=f"q_m{i+1}")
        ax.plot(t, qs[:, i], "--", label=f"q_s{i+1}")
        ax.set_ylabel("rad")
        ax.legend(loc="best")
    np.atleast_1d(axs)[-1].set_xlabel("t (s)")
    fig.suptitle(f"Joint positions ({label})")
    written.append(_save(fig, out / "joints.png"))
    plt.close(fig)
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.8), sharex=True)
    if n == 2:
        pm, ps = _fk2(qm), _fk2(qs)
        for k, (ax, nm) in enumerate(zip(axs, "xy")):
            ax.plot(t, pm[k], label=f"{nm}_m")
            ax.plot(t, ps[k], "--", label=f"{nm}_s")
            ax.set_ylabel(f"{nm} (m)")
            ax.legend(loc="best")
        if s.get("scenario", {}).get("environment", {}).get("kind") == "wall":
            axs[1].axhline(s["scenario"]["environment"]["position"], color="k", lw=0.8, ls=":")
    axs[-1].set_xlabel("t (s)")
    fig.suptitle("End-effector positions (paper's link lengths 0.5 m, 0.3 m)")
    written.append(_save(fig, out / "endeffector.png"))
    plt.close(fig)
    for tag, key in (("m", "master"), ("s", "slave")):
        th = result.columns_like(f"th{tag}")
        true = s["models"][key]["theta"]
        fig, ax = plt.subplots(figsize=(7, 3.6))
        for j in range(th.shape[1]):
            line, = ax.plot(t, th[:, j], label=f"θ̂{j+1}")
            ax.axhline(true[j], color=line.get_color(), ls=":", lw=1)
        ax.set_xlabel("t (s)")
        ax.legend(loc="best", ncol=3)
        ax.set_title(f"θ̂_{tag} (solid) and θ_{tag} (dotted), {label}")
        written.append(_save(fig, out / f"theta_{tag}.png"))
        plt.close(fig)
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.8), sharex=True)
    for ax, pre in zip(axs, ("Fm", "Fs")):
        F = result.columns_like(pre)
        for j in range(F.shape[1]):
            ax.plot(t, F[:, j], label=f"{pre}{j+1}")
        ax.set_ylabel("N m")
        ax.legend(loc="best")
    axs[-1].set_xlabel("t (s)")
    fig.suptitle("External joint torques J_mᵀF_h, J_sᵀF_e")
    written.append(_save(fig, out / "forces.png"))
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, result.column("Tm"), label="T_m")
    ax.plot(t, result.column("Ts"), label="T_s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("s")
    ax.legend()
    written.append(_save(fig, out / "delays.png"))
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3))
    if "lminPm" in result.columns:
        for tag in "ms":
            ax.semilogy(t, result.column(f"lminP{tag}"), label=f"λ_min(P_{tag})")
            ax.semilogy(t, result.column(f"lmaxP{tag}"), "--", label=f"λ_max(P_{tag})")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no P (baseline controller)", ha="center", transform=ax.transAxes)
    ax.set_xlabel("t (s)")
    written.append(_save(fig, out / "excitation.png"))
    plt.close(fig)
    return written

"""Figures of a simulated run (joint positions, end effector, θ̂, forces, delays, λ_min(P)) in the shared style.

The ``plot_*`` functions draw one kind of panel from plain arrays and are shared by
:func:`make_figures` (the figures ``cac-design simulate`` writes) and the reproduction report
(:mod:`.paper_report`): the same quantity looks the same everywhere — master solid in the
master's colour, slave dashed in the slave's, units on every axis (:mod:`.style`).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .notation import column_symbol
from .style import COLORS, LINESTYLES, PARAMETER_COLORS, axis_label, figure_style, new_figure, save_figure

FIGURE_NAMES = (
    "joints.png",
    "endeffector.png",
    "theta_m.png",
    "theta_s.png",
    "forces.png",
    "delays.png",
    "excitation.png",
)
#: the figures by stem, in the order :func:`make_figures` draws them
FIGURE_STEMS = tuple(n.rsplit(".", 1)[0] for n in FIGURE_NAMES)

_T_LABEL = axis_label("$t$", "s")


def plot_joints(axes, t, qm: np.ndarray, qs: np.ndarray) -> None:
    """One panel per joint: q_m,i (master, solid) and q_s,i (slave, dashed), in rad."""
    for i, ax in enumerate(axes):
        lm, ls = column_symbol(f"qm{i + 1}")[0], column_symbol(f"qs{i + 1}")[0]
        ax.plot(t, qm[:, i], color=COLORS["master"], ls=LINESTYLES["master"], label=f"${lm}$")
        ax.plot(t, qs[:, i], color=COLORS["slave"], ls=LINESTYLES["slave"], label=f"${ls}$")
        ax.set_ylabel(axis_label(f"joint {i + 1}", "rad"))
        ax.set_xlabel(_T_LABEL)
        ax.legend(loc="best")


def plot_endeffector(axes, t, pm: np.ndarray, ps: np.ndarray, *, wall: tuple[int, float] | None = None) -> None:
    """End-effector x and y of master (solid) and slave (dashed), in m; the wall dotted where there is one."""
    for k, (ax, c) in enumerate(zip(axes, "xyz")):
        ax.plot(t, pm[:, k], color=COLORS["master"], ls=LINESTYLES["master"], label=f"master ${c}_m$")
        ax.plot(t, ps[:, k], color=COLORS["slave"], ls=LINESTYLES["slave"], label=f"slave ${c}_s$")
        if wall is not None and wall[0] == k:
            ax.axhline(wall[1], color=COLORS["wall"], lw=0.9, ls=":", label=f"wall ${c} = {wall[1]:g}$ m")
        ax.set_ylabel(axis_label(f"${c}$", "m"))
        ax.set_xlabel(_T_LABEL)
        ax.legend(loc="best")


def plot_estimates(ax, t, theta_hat: np.ndarray, theta: np.ndarray, *, side: str, legend: bool = True) -> None:
    """θ̂_k/θ_k for every parameter (true value: 1, dotted), dimensionless so all entries share one axis.

    A base parameter whose true value is zero (``|θ_k| ≤ 1e-12 ‖θ‖``, e.g. 19 of the UR5's 36) has no ratio: it is
    not drawn, and a note on the axes says how many were left out (their θ̂_k are in ``trajectory.csv``).
    """
    theta = np.asarray(theta, dtype=float)
    zero = np.abs(theta) <= 1e-12 * max(float(np.linalg.norm(theta)), 1e-300)
    for k in range(theta_hat.shape[1]):
        if zero[k]:
            continue
        color = PARAMETER_COLORS[k % len(PARAMETER_COLORS)]
        ax.plot(
            t,
            theta_hat[:, k] / theta[k],
            color=color,
            label=rf"$\hat\theta_{{{side}{k + 1}}}/\theta_{{{side}{k + 1}}}$",
        )
    if zero.any():
        ax.text(
            0.01,
            0.02,
            rf"{int(zero.sum())} parameters with $\theta_k = 0$ not drawn",
            transform=ax.transAxes,
            fontsize=6,
            va="bottom",
        )
    ax.axhline(1.0, color=COLORS["true_value"], ls=":", lw=0.9)
    ax.set_ylabel(axis_label(rf"$\hat\theta_{{{side}k}}/\theta_{{{side}k}}$", ""))
    ax.set_xlabel(_T_LABEL)
    if legend:
        ax.legend(loc="best", ncol=min(3, theta_hat.shape[1]), fontsize=6.5)


def plot_estimates_absolute(ax, t, theta_hat: np.ndarray, theta: np.ndarray, *, side: str, legend: bool = True) -> None:
    """θ̂_k (solid) with θ_k (dotted, same colour) in θ's own units, as the paper's figures of θ and θ̂ draw them."""
    theta = np.asarray(theta, dtype=float)
    for k in range(theta_hat.shape[1]):
        color = PARAMETER_COLORS[k % len(PARAMETER_COLORS)]
        ax.plot(t, theta_hat[:, k], color=color, label=rf"$\hat\theta_{{{side}{k + 1}}}$")
        ax.axhline(theta[k], color=color, ls=":", lw=0.9)
    ax.set_ylabel(
        rf"$\hat\theta_{{{side}k}}$, $\theta_{{{side}k}}$ ($\mathrm{{kg\,m^2}}$; $\theta_{{{side}4}}, "
        rf"\theta_{{{side}5}}$: $\mathrm{{kg\,m}}$)"
    )
    ax.set_xlabel(_T_LABEL)
    if legend:
        ax.legend(loc="best", ncol=min(3, theta_hat.shape[1]), fontsize=6.5)


def plot_excitation(ax, t, curves: list[tuple[np.ndarray, str, str, str]], *, floor: float | None = None) -> None:
    """λ_min(P) (log scale): ``curves`` of (values, label, colour, line style); the κ₀ floor dotted."""
    for y, label, color, ls in curves:
        ax.semilogy(t, np.maximum(y, 1e-16), color=color, ls=ls, label=label)
    if floor is not None:
        ax.axhline(floor, color=COLORS["true_value"], ls=":", lw=0.9, label=rf"$\kappa_0 = {floor:g}$")
    ax.set_ylabel(r"$\lambda_{\min}(P)$ (entries in $\mathrm{1/s^3}$ to $\mathrm{m^2/s^3}$)")
    ax.set_xlabel(_T_LABEL)
    ax.legend(loc="best", fontsize=6.5)


def plot_delays(ax, t, Tm: np.ndarray, Ts: np.ndarray) -> None:
    """T_m (master → slave) and T_s (slave → master), in s."""
    ax.plot(t, Tm, color=COLORS["master"], ls=LINESTYLES["master"], label=r"$T_m$")
    ax.plot(t, Ts, color=COLORS["slave"], ls=LINESTYLES["slave"], label=r"$T_s$")
    ax.set_ylabel(axis_label("delay", "s"))
    ax.set_xlabel(_T_LABEL)
    ax.legend(loc="best")


def plot_force(ax, t, f: np.ndarray, *, label: str = r"$F_{h,y}$") -> None:
    """An operator force component, in N."""
    ax.plot(t, f, color=COLORS["operator_force"], label=label)
    ax.set_ylabel(axis_label(label, "N"))
    ax.set_xlabel(_T_LABEL)


def _grid(n: int, width: str = "page"):
    """Panels for n joints: two per row at page width (one panel: a column figure)."""
    if n == 1:
        fig, axes = new_figure("column")
        return fig, [axes[0, 0]]
    rows = (n + 1) // 2
    fig, axes = new_figure(width, nrows=rows, ncols=2, sharex=True)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def make_figures(
    result, out: Path, *, formats: tuple[str, ...] = ("png",), quick: bool = False, only: Collection[str] | None = None
) -> list[Path]:
    """Write the figures of ``result`` into ``out`` (``FIGURE_NAMES``; ``formats`` png and/or pdf).

    ``quick``: previews (fixed margins, screen resolution; see :data:`~.style.QUICK_RC`), as ``cac-design
    simulate`` writes them; documents use the full style.  ``only``: the figures to draw, by stem
    (``"joints"``, ``"theta_m"`` …; default all), in their usual order.
    """
    want = set(FIGURE_STEMS if only is None else only)
    unknown = want - set(FIGURE_STEMS)
    if unknown:
        raise ValueError(f"unknown figures {sorted(unknown)} (known: {', '.join(FIGURE_STEMS)})")
    from .animation import run_title
    from .prose import to_mathtext

    out = Path(out)
    s = result.summary
    qm, qs = result.columns_like("qm"), result.columns_like("qs")
    run = _Run(result, result.t, s, s.get("scenario", {}), to_mathtext(run_title(s)), qm, qs)
    written: list[Path] = []
    with figure_style(quick=quick):
        for stem in FIGURE_STEMS:
            if stem in want:
                written += save_figure(_DRAW[stem](run), out / stem, formats)
    return written


@dataclass(frozen=True)
class _Run:
    """What the figures of one simulation read: the result, its time grid, summary, scenario and title."""

    result: Any
    t: np.ndarray
    summary: dict
    scenario: dict
    title: str
    qm: np.ndarray
    qs: np.ndarray


def _joints_figure(run: _Run):
    fig, axes = _grid(run.qm.shape[1])
    plot_joints(axes, run.t, run.qm, run.qs)
    fig.suptitle(run.title)
    return fig


def _endeffector_figure(run: _Run):
    """Tip positions from the joint data (planar robots; an empty figure for a robot without link lengths)."""
    from .kinematics import link_positions_function

    sc = run.scenario
    env = sc.get("environment", {})
    wall = (
        ({"x": 0, "y": 1, "z": 2}[env.get("axis", "y")], float(env["position"])) if env.get("kind") == "wall" else None
    )
    pm: np.ndarray | None  # tip positions of master and slave, both or neither
    ps: np.ndarray | None
    try:
        pm = link_positions_function(sc.get("master", "paper-master"))(run.qm)[:, :, -1]
        ps = link_positions_function(sc.get("slave", "paper-slave"))(run.qs)[:, :, -1]
    except Exception:  # a robot without planar link lengths: no end-effector figure from joint data
        pm = ps = None
    fig, axes = new_figure("page", ncols=2)
    if pm is not None and ps is not None:
        plot_endeffector(list(axes[0]), run.t, pm, ps, wall=wall)
    fig.suptitle(run.title)
    return fig


def _theta_figure(run: _Run, tag: str, key: str):
    th = run.result.columns_like(f"th{tag}")
    fig, axes = new_figure("column")
    plot_estimates(axes[0, 0], run.t, th, run.summary["models"][key]["theta"], side=tag)
    axes[0, 0].set_title(f"{key}: estimates relative to the true parameters", fontsize=8)
    return fig


def _forces_figure(run: _Run):
    fig, axes = new_figure("page", ncols=2)
    for ax, pre, who in zip(axes[0], ("Fm", "Fs"), ("master: $J_m^T F_h$", "slave: $J_s^T F_e$")):
        F = run.result.columns_like(pre)
        for j in range(F.shape[1]):
            ax.plot(
                run.t,
                F[:, j],
                color=PARAMETER_COLORS[j % len(PARAMETER_COLORS)],
                label=f"${column_symbol(f'{pre}{j + 1}')[0]}$",
            )
        ax.set_ylabel(axis_label("external torque", "N m"))
        ax.set_xlabel(_T_LABEL)
        ax.set_title(who, fontsize=8)
        ax.legend(loc="best")
    return fig


def _delays_figure(run: _Run):
    fig, axes = new_figure("column")
    plot_delays(axes[0, 0], run.t, run.result.column("Tm"), run.result.column("Ts"))
    return fig


def _excitation_figure(run: _Run):
    fig, axes = new_figure("column")
    ax = axes[0, 0]
    result = run.result
    if "lminPm" in result.columns:
        curves = [
            (result.column(f"lminP{tag}"), f"{who}", COLORS[who], LINESTYLES[who])
            for tag, who in (("m", "master"), ("s", "slave"))
        ]
        kappa = run.scenario.get("cac", {}).get("master", {}).get("kappa0")
        plot_excitation(ax, run.t, curves, floor=kappa)
    else:
        ax.text(0.5, 0.5, "no P (baseline controller)", ha="center", transform=ax.transAxes)
        ax.set_xlabel(_T_LABEL)
    return fig


#: the drawer of each figure, by stem (drawn in the order of :data:`FIGURE_STEMS`)
_DRAW = {
    "joints": _joints_figure,
    "endeffector": _endeffector_figure,
    "theta_m": lambda run: _theta_figure(run, "m", "master"),
    "theta_s": lambda run: _theta_figure(run, "s", "slave"),
    "forces": _forces_figure,
    "delays": _delays_figure,
    "excitation": _excitation_figure,
}

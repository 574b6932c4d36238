"""The reproduction report (``reports/paper``): figures, animations, Markdown and LaTeX from the results dict.

Every number printed here is read from the ``results`` dict that :func:`cac_design.reproduce.reproduce`
builds and writes as ``results.json``; nothing is computed in the renderer but formatting (and the
drawing of what the trajectories show).  The LaTeX document is laid out for a journal: portrait
A4, booktabs tables with units, vector figures at the two-column sizes of :mod:`.style` with
captions that say what is shown (scenario, controller, settings), the paper's notation and
equation labels (:mod:`.notation`).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .._version import __version__
from ..io import atomic_write_bytes, atomic_write_text
from .doc import Doc
from .figures import (
    plot_delays,
    plot_endeffector,
    plot_estimates,
    plot_estimates_absolute,
    plot_excitation,
    plot_force,
    plot_joints,
)
from .prose import code_latex, to_latex, to_unicode
from .style import COLORS, VARIANT_LINESTYLES, figure_style, new_figure, save_figure
from .tables import fmt

#: animations the reproduction writes (run id → file), one per scenario
ANIMATIONS = {"A-cac": "animations/A.gif", "B-cac": "animations/B.gif"}
#: frames per second and resolution of those animations (20 s of motion: 201 frames, about 1 MB each)
ANIMATION_FPS = 10
ANIMATION_DPI = 100
#: the page of report.pdf shown in the README, and its resolution
README_PAGE = 1
README_PAGE_DPI = 90


def _cols(tr: dict, prefix: str) -> list[np.ndarray]:
    k = 1
    out = []
    while f"{prefix}{k}" in tr:
        out.append(tr[f"{prefix}{k}"])
        k += 1
    return out


def _stack(tr: dict, prefix: str) -> np.ndarray:
    return np.stack(_cols(tr, prefix), axis=1)


def _setting(results: dict, key: str, default=None):
    v = results.get("settings", {}).get(key, {})
    return v.get("value", default) if isinstance(v, dict) else default


def _run_short(r: dict) -> str:
    """A run in a few words (running text)."""
    if r["controller"] == "baseline":
        return "baseline" + (f", {r['force_scale']:g} F_h" if r["force_scale"] != 1 else "")
    s = f"proposed, law {r['variant']}"
    return s + (", filtered prediction error" if r.get("prediction") == "filtered" else "")


# ----------------------------------------------------------------------------- captions


def _op_phrase(results: dict) -> str:
    amp, on, dur = (_setting(results, k) for k in ("operator.amplitude", "operator.onset", "operator.duration"))
    if amp is None:
        return "operator force of the scenario"
    return f"operator force F_h: {amp:g} N pulse in y from {on:g} s to {on + dur:g} s"


def _cac_phrase(results: dict) -> str:
    g = {
        k: _setting(results, f"cac.master.{k}") for k in ("K", "lam", "Gamma", "delta", "alpha", "mu0", "kappa0", "P0")
    }
    if g["K"] is None:
        return "gains of the scenario"
    return (
        f"K = {g['K']:g} I N m s/rad, λ = {g['lam']:g} 1/s, μ_0 = {g['mu0']:g} 1/s; Γ = {g['Gamma']:g} I, "
        f"δ = {g['delta']:g}, α = {g['alpha']:g}, κ_0 = {g['kappa0']:g}, P_0 = {g['P0']:g} I, numbers in the SI "
        "units that θ's mixed units (kg m², kg m) give them through eqs. (updatelaw_m)-(update_lambda)"
    )


def _scenario_phrase(results: dict, scen: str) -> str:
    if scen == "B":
        pos, k = _setting(results, "environment.position", 0.6), _setting(results, "environment.stiffness", 1e4)
        return f"Scenario B (slave against a wall at y = {pos:g} m of stiffness {k:.0f} N/m)"
    return "Scenario A (slave in free motion)"


def _controller_phrase(results: dict, rid: str) -> str:
    r = results["runs"][rid]
    if r["controller"] == "baseline":
        scale = f", driven with {r['force_scale']:g} F_h" if r["force_scale"] != 1 else ""
        return f"the baseline{scale}"
    law = {"printed": "law as printed", "exact": "exact variant"}.get(r["variant"], r["variant"])
    pred = ", filtered prediction error" if r.get("prediction") == "filtered" else ""
    return f"the proposed controller ({law}{pred})"


def gains_text(results: dict) -> str:
    """The controllers' gains, said once for every figure (the captions name only the controller and its law)."""
    return (
        f"Gains of every figure: the proposed controller (eqs. (taum)-(update_lambda)) with {_cac_phrase(results)}; "
        f"the baseline (a reconstruction of Sarras et al.) with K = {_setting(results, 'baseline.master.K', 100):g} "
        f"I N m s/rad, λ = {_setting(results, 'baseline.master.lam', 0.5):g} 1/s, Γ = "
        f"{_setting(results, 'baseline.master.Gamma', 1):g} I; delays T_m, T_s of Section 5."
    )


def captions(results: dict) -> dict[str, str]:
    """Figure name → caption (running text): what is shown, scenario, controller, settings."""
    op = _op_phrase(results)
    c = {
        "force_delays": f"Inputs of both scenarios. Left: the {op} (the paper's Fig. fhy_free leaves amplitude and "
        f"timing open). Right: the communication delays T_m (master to slave) and T_s (slave to master) "
        "of Section 5, with h_m = 0.6 s, h_s = 1.2 s, d_m = 0.9, d_s = 0.95.",
        "B_snapshot": "",
    }
    for scen in ("A", "B"):
        c.update(_scenario_captions(results, scen, op))
    c.update(_baseline_captions(results, op))
    if "B-cac" in results["runs"]:
        c.update(_snapshot_captions(results))
    from .verdict_report import judgement_captions

    c.update(judgement_captions(results))
    return c


def _scenario_captions(results: dict, scen: str, op: str) -> dict[str, str]:
    """The captions of one scenario's figures: joints, end effector, estimates, excitation."""
    sp = _scenario_phrase(results, scen)
    rid = f"{scen}-cac"
    c = {}
    if rid in results["runs"]:
        ctl = _controller_phrase(results, rid)
        c[f"{scen}_joints"] = (
            f"{sp}: joint positions of the master, q_m (solid), and of the slave, q_s (dashed), "
            f"under {ctl}; {op}; delays T_m, T_s of Section 5."
        )
        c[f"{scen}_endeffector"] = (
            f"{sp}: end-effector positions x and y of the master (solid) and the slave (dashed) under {ctl}; {op}."
        )
    c.update(_theta_captions(results, scen, sp, op))
    c[f"{scen}_excitation"] = (
        f"{sp}: λ_min(P_m) (master) and λ_min(P_s) (slave) of eq. (update_P), for the law "
        "as printed (solid), the exact variant (dashed)"
        + (" and the filtered prediction error (dash-dotted)" if scen == "A" else "")
        + f"; dotted: κ_0 = {_setting(results, 'cac.master.kappa0', 0.1):g}. Both sides settle "
        "at κ_0, where μ = 0 and forgetting stops: λ_min(P) is not a measure of excitation "
        "(the Gram matrix is: see the section on excitation)."
    )
    return c


def _theta_captions(results: dict, scen: str, sp: str, op: str) -> dict[str, str]:
    """The captions of the estimate figures of one scenario, relative and (where both runs exist) as the paper."""
    base = f"{scen}-baseline-10Fh" if scen == "B" else f"{scen}-baseline"
    candidates = (f"{scen}-cac", f"{scen}-cac-exact", f"{scen}-cac-filtered", base)
    side_rids = [r for r in candidates if r in results["runs"]]
    c = {}
    for side, who in (("m", "master"), ("s", "slave")):
        c[f"{scen}_theta_{side}"] = (
            f"{sp}: the {who}'s parameter estimates relative to the true values, θ̂_{side}k/θ_{side}k (1 = converged), "
            f"one panel per run: "
            + "; ".join(f"({chr(97 + k)}) {_controller_phrase(results, r)}" for k, r in enumerate(side_rids))
            + f"; {op}."
        )
        if f"{scen}-cac" in results["runs"] and base in results["runs"]:
            c[f"{scen}_theta_{side}_paper"] = (
                f"{sp}: the {who}'s parameter estimates θ̂_{side}k (solid) and the true values θ_{side}k (dotted, "
                f"same colour), as the paper's figure of θ_{side} draws them: (a) "
                f"{_controller_phrase(results, f'{scen}-cac')}, (b) {_controller_phrase(results, base)}; {op}."
            )
    return c


def _baseline_captions(results: dict, op: str) -> dict[str, str]:
    c = {}
    if "B-baseline" in results["runs"]:
        c["B_baseline_Fh_endeffector"] = (
            f"{_scenario_phrase(results, 'B')}: end-effector positions under "
            f"{_controller_phrase(results, 'B-baseline')} with the same {op} as the "
            "proposed controller: the slave stays far from the wall (the paper's "
            "Fig. noparaconverge_pos_y_free)."
        )
    if "A-baseline" in results["runs"]:
        c["A_baseline_endeffector"] = (
            f"{_scenario_phrase(results, 'A')}: end-effector positions under "
            f"{_controller_phrase(results, 'A-baseline')}; {op}."
        )
    return c


def _snapshot_captions(results: dict) -> dict[str, str]:
    """The two stills of Scenario B (during the push, after the release)."""
    ts = _snapshot_times(results)
    return {
        "B_snapshot": (
            f"{_scenario_phrase(results, 'B')}, proposed controller (law as printed), at "
            f"t = {ts['B_snapshot']:g} s, while the operator pushes: master (left) with the operator force "
            "F_h, slave (right) and, dotted, the master's configuration at t − T_m(t) that the slave "
            "receives as its reference. A frame of animations/B.gif."
        ),
        "B_snapshot_release": (
            f"As the previous figure, at t = {ts['B_snapshot_release']:g} s, one second after the "
            "operator lets go: the slave at the wall with the wall force F_e."
        ),
    }


def _snapshot_times(results: dict) -> dict[str, float]:
    """Times of the two stills of Scenario B: during the push, and one second after the operator lets go."""
    on = float(_setting(results, "operator.onset", 2.0))
    dur = float(_setting(results, "operator.duration", 4.0))
    return {"B_snapshot": on + 0.75 * dur, "B_snapshot_release": on + dur + 1.0}


# ----------------------------------------------------------------------------- figures


def figures(
    out: Path, results: dict, traj: dict[str, dict[str, np.ndarray]], *, animations: bool = True
) -> dict[str, str]:
    """All figures of the report (PNG for Markdown, PDF for LaTeX) and the animations; name → PNG path.

    ``traj`` maps a run id to its arrays on the output grid (``t``, ``qm1``…, ``qs1``…, ``thm1``…,
    ``ths1``…, ``pm_x``, ``pm_y``, ``ps_x``, ``ps_y``, ``Tm``, ``Ts``, ``lminPm``, ``lminPs``; the first
    run also ``F_h_y`` on a uniform grid of the horizon).  Animations of ``ANIMATIONS`` are written
    under ``animations/`` when ``animations`` is true.
    """
    out = Path(out)
    runs = results["runs"]
    made: dict[str, str] = {}
    theta = {"m": results["derivations"]["paper-master"]["theta"], "s": results["derivations"]["paper-slave"]["theta"]}

    def save(fig, name):
        save_figure(fig, out / "figures" / name, ("png", "pdf"))
        made[name] = f"figures/{name}.png"

    with figure_style():
        _input_figure(save, traj)
        _motion_figures(save, traj, results)
        for scen in ("A", "B"):
            base = f"{scen}-baseline-10Fh" if scen == "B" else f"{scen}-baseline"
            rids = [r for r in (f"{scen}-cac", f"{scen}-cac-exact", f"{scen}-cac-filtered", base) if r in traj]
            _theta_figures(save, traj, runs, theta, scen, rids, base)
            cac = [r for r in rids if runs[r]["controller"] == "cac"]
            if cac:
                save(_excitation_figure(traj, results, cac), f"{scen}_excitation")

        from .verdict_report import judgement_figures

        for name, fig in judgement_figures(results, traj):
            save(fig, name)

    scene_b = _scene(traj, runs, "B-cac", results) if "B-cac" in traj else None
    if scene_b is not None:
        made.update(_stills(out, results, scene_b))
    if animations:
        _animations(out, traj, results, scene_b)
    return made


def _input_figure(save, traj: dict) -> None:
    """The operator force and the two delays (of the first run; they are the same in every run)."""
    first = traj.get("A-cac") or next(iter(traj.values()), None)
    if first is not None:
        fig, axes = new_figure("page", ncols=2)
        if "F_h_y" in first:
            plot_force(axes[0, 0], np.linspace(0.0, first["t"][-1], first["F_h_y"].size), first["F_h_y"])
        plot_delays(axes[0, 1], first["t"], first["Tm"], first["Ts"])
        save(fig, "force_delays")


def _motion_figures(save, traj: dict, results: dict) -> None:
    """Joint and end-effector positions of the proposed controller in each scenario, then of the baselines."""
    for scen in ("A", "B"):
        rid = f"{scen}-cac"
        if rid in traj:
            tr = traj[rid]
            fig, axes = new_figure("page", ncols=2)
            plot_joints(list(axes[0]), tr["t"], _stack(tr, "qm"), _stack(tr, "qs"))
            save(fig, f"{scen}_joints")
            save(_endeffector_figure(tr, scen, results), f"{scen}_endeffector")
    for rid, name in (("B-baseline", "B_baseline_Fh_endeffector"), ("A-baseline", "A_baseline_endeffector")):
        if rid in traj:
            save(_endeffector_figure(traj[rid], results["runs"][rid]["scenario"], results), name)


def _excitation_figure(traj: dict, results: dict, cac: list[str]):
    """λ_min(P_m), λ_min(P_s) of the proposed controller's runs ``cac`` of one scenario, and the floor κ_0."""
    runs = results["runs"]
    fig, axes = new_figure("column", aspect=0.7)
    curves = []
    for r in cac:
        ls = VARIANT_LINESTYLES["filtered" if runs[r].get("prediction") == "filtered" else runs[r]["variant"]]
        for side, who in (("m", "master"), ("s", "slave")):
            if f"lminP{side}" in traj[r]:
                curves.append(
                    (traj[r][f"lminP{side}"], f"{who}, {_run_short(runs[r]).split(', ', 1)[1]}", COLORS[who], ls)
                )
    plot_excitation(axes[0, 0], traj[cac[0]]["t"], curves, floor=_setting(results, "cac.master.kappa0"))
    return fig


def _stills(out: Path, results: dict, scene_b) -> dict[str, str]:
    """The stills of Scenario B (PNG and PDF); name → PNG path."""
    from .animation import render_frame

    made = {}
    for name, when in _snapshot_times(results).items():
        still = out / "figures" / name
        for ext in ("png", "pdf"):
            render_frame(scene_b, f"{still}.{ext}", t=when, dpi=200)
        made[name] = f"figures/{name}.png"
    return made


def _animations(out: Path, traj: dict, results: dict, scene_b) -> None:
    """The animations of :data:`ANIMATIONS` (Scenario B's scene drawn once for its still and its animation)."""
    from .animation import render_animation

    runs = results["runs"]
    for rid, rel in ANIMATIONS.items():
        sc = (
            scene_b
            if rid == "B-cac" and scene_b is not None
            else (_scene(traj, runs, rid, results) if rid in traj else None)
        )
        if sc is not None:
            render_animation(sc, out / rel, fps=ANIMATION_FPS, dpi=ANIMATION_DPI)


def _endeffector_figure(tr: dict, scen: str, results: dict):
    fig, axes = new_figure("page", ncols=2)
    pm = np.stack([tr["pm_x"], tr["pm_y"]], axis=1)
    ps = np.stack([tr["ps_x"], tr["ps_y"]], axis=1)
    wall = (1, float(_setting(results, "environment.position", 0.6))) if scen == "B" else None
    plot_endeffector(list(axes[0]), tr["t"], pm, ps, wall=wall)
    return fig


def _theta_figures(save, traj, runs, theta, scen, rids, base) -> None:
    """The estimates of each side: all runs relative to the true values, and as the paper draws them (θ̂ and θ,
    proposed beside baseline)."""
    for side in ("m", "s"):
        if rids:
            save(_theta_figure(traj, runs, rids, side, theta[side]), f"{scen}_theta_{side}")
        pair = [r for r in (f"{scen}-cac", base) if r in traj]
        if len(pair) == 2:
            save(_theta_figure(traj, runs, pair, side, theta[side], absolute=True), f"{scen}_theta_{side}_paper")


def _theta_figure(traj, runs, rids, side, theta, *, absolute: bool = False):
    n = len(rids)
    ncols = 2 if n > 1 else 1
    nrows = (n + 1) // 2
    fig, axes = new_figure("page" if n > 1 else "column", nrows=nrows, ncols=ncols, sharex=True)
    flat = list(axes.ravel())
    for k, (ax, rid) in enumerate(zip(flat, rids)):
        tr = traj[rid]
        draw = plot_estimates_absolute if absolute else plot_estimates
        draw(ax, tr["t"], _stack(tr, f"th{side}"), theta, side=side, legend=(k == 0))
        ax.set_title(f"({chr(97 + k)}) {to_mathtext_short(_run_short(runs[rid]))}", fontsize=8)
        if k + ncols < n:  # a panel below shows the time axis
            ax.set_xlabel("")
        else:  # the lowest panel of its column: its own tick labels, even where the panel below is empty
            ax.tick_params(labelbottom=True)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig


def to_mathtext_short(text: str) -> str:
    from .prose import to_mathtext

    return to_mathtext(text)


def _scene(traj, runs, rid, results):
    """The animation scene of a reproduction run, from its trajectory arrays and the scenario settings."""
    from .animation import scene_from_trajectory
    from .kinematics import link_positions_function

    tr = traj[rid]
    r = runs[rid]
    t = tr["t"]
    qm, qs = _stack(tr, "qm"), _stack(tr, "qs")
    # the operator pushes along the task space's y axis (the scenario's empty default is resolved to it)
    direction = np.asarray(_setting(results, "operator.direction", None) or [0.0, 1.0], dtype=float)
    fh_src = next((v for v in traj.values() if "F_h_y" in v), None)
    force_h = None
    if fh_src is not None and r.get("force_scale") is not None:
        f = np.interp(t, np.linspace(0.0, fh_src["t"][-1], fh_src["F_h_y"].size), fh_src["F_h_y"])
        scale0 = runs[next(k for k, v in traj.items() if "F_h_y" in v)]["force_scale"] or 1.0
        force_h = (f * r["force_scale"] / scale0)[:, None] * (direction / max(np.linalg.norm(direction), 1e-300))[
            None, :
        ]
    wall = None
    force_e = None
    if r["scenario"] == "B":
        pos = float(_setting(results, "environment.position", 0.6))
        k = float(_setting(results, "environment.stiffness", 1e4))
        wall = (1, pos)
        gap = tr["ps_y"] - pos
        force_e = np.stack([np.zeros_like(t), np.where(gap > 0, -k * gap, 0.0)], axis=1)
    title = f"{_scenario_phrase(results, r['scenario'])}: " + (
        "proposed controller, law as printed"
        if r["controller"] == "cac" and r["variant"] == "printed"
        else _run_short(r)
    )
    return scene_from_trajectory(
        t,
        qm,
        qs,
        master=link_positions_function("paper-master"),
        slave=link_positions_function("paper-slave"),
        Tm=tr["Tm"],
        Ts=tr["Ts"],
        force_h=force_h,
        force_e=force_e,
        wall=wall,
        title=title,
        fps=ANIMATION_FPS,
    )


# ----------------------------------------------------------------------------- text


def _f(x, digits=4):
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(x)
    x = float(x)
    if not np.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def _model_table(doc: Doc, results: dict) -> None:
    d = results["derivations"]
    m, s = d["paper-master"], d["paper-slave"]
    rows = []
    for k, (name, expr) in enumerate(zip(m["theta_names"], m["theta_expressions"])):
        rows.append([name, m["theta"][k], s["theta"][k], _theta_unit(expr), expr.replace("**", "^")])
    for key, lab, what in (
        ("rho_min", "ρ^m", "λ_min(M(q)) ≥ ρ^m, property P1"),
        ("rho_max", "ρ^M", "λ_max(M(q)) ≤ ρ^M, property P1"),
        ("c", "c", "||C(q, x) y|| ≤ c ||x|| ||y||, property P3"),
    ):
        rows.append([lab, m["bounds"][key], s["bounds"][key], "kg m²", what])
    rows.append(
        [
            "certificates",
            "all hold" if all(m["certificates"].values()) else "FAIL",
            "all hold" if all(s["certificates"].values()) else "FAIL",
            "",
            "P2, P4, minimality (derivations/)",
        ]
    )
    doc.table(
        ["quantity", "master", "slave", "unit", "definition"],
        rows,
        caption="The derived models: θ in the paper's order (with θ_2 = l_1 l_2 m_2) and the bounds of P1 and P3.",
        align="lrrlL{7cm}",
    )


def _theta_unit(expr: str) -> str:
    """SI unit of a θ entry from its expression in m_i (kg), l_i, c_i (m) and I_i (kg m²) (the symbolic
    layer reads the expression: :func:`cac_design.symbolic.printing.theta_unit_by_name`)."""
    from ..symbolic.printing import theta_unit_by_name

    return theta_unit_by_name(expr)


def _lmi_tables(doc: Doc, results: dict) -> None:
    dl, lmi = results["delays"], results["lmi"]
    doc.text(
        f"Delays measured from the paper's profiles: T_m ∈ [{_f(dl['master']['T_min'])}, {_f(dl['master']['h'])}] s "
        f"over the horizon (bound for all t: h_m = {_f(dl['master']['h_global_bound'])} s), |Ṫ_m| ≤ d_m = "
        f"{_f(dl['master']['d'])}; T_s ∈ [{_f(dl['slave']['T_min'])}, {_f(dl['slave']['h'])}] s (h_s = "
        f"{_f(dl['slave']['h_global_bound'])} s), d_s = {_f(dl['slave']['d'])}. The LMIs use the bounds valid for "
        "all t (Assumption 1, eqs. (BoundofDelay)-(BoundofDelaysderivative)), K = 100 I, λ = 0.5 and ρ^M from the "
        "derivation."
    )
    th, pr = lmi["theorem"], lmi["proposition"]
    rows = []
    for lab, get, how in (
        ("feasible", lambda x: _f(x["result"]["feasible"]), "status feasible and certificate verified"),
        (
            "margin t* (closed form)",
            lambda x: _f(x["result"]["margin_closed_form"], 8),
            "exact optimum of the two 2n×2n blocks",
        ),
        (
            "margin t* (SDP)",
            lambda x: _f(x["result"]["margin_sdp"], 8),
            f"{th['result']['solver']} via cvxpy, decision tolerance {th['result']['tolerance']:g}",
        ),
        ("λ_max(Π(R))", lambda x: _f((x["result"]["certificate"] or {}).get("max_eig"), 8), "numpy, Π rebuilt from R"),
        ("certificate verified", lambda x: _f((x["result"]["certificate"] or {}).get("verified")), "numpy eigenvalues"),
        ("largest h_m = h_s (s)", lambda x: _f(x["delay_margin_equal"]["h_m"], 8), "closed form, SDP bisection agrees"),
        (
            "largest h_m, h_s at h_s = 2 h_m (s)",
            lambda x: f"{_f(x['delay_margin_paper_ratio']['h_m'], 6)}, {_f(x['delay_margin_paper_ratio']['h_s'], 6)}",
            "along the paper's ratio h_s/h_m",
        ),
    ):
        rows.append([lab, get(th), get(pr), how])
    doc.table(
        ["quantity", "Theorem, Π", "Proposition, Ξ", "how obtained"],
        rows,
        caption="The LMIs at the paper's operating point: Π of eq. (LMI_PI) (free motion) and Ξ of eq. (LMI_XI) "
        "(external forces). Margins t* = min_R λ_max (negative: strictly feasible).",
        align="L{3.9cm}rrL{5.6cm}",
    )


def _run_tables(doc: Doc, results: dict) -> None:
    runs = results["runs"]

    def what(rid: str, r: dict) -> str:
        if rid == "B-baseline" and r.get("first_contact") is None and "A-baseline" in runs:
            return (
                r["label"] + "; its slave never reaches the wall, so this run is A-baseline's and its rows below "
                "repeat A-baseline's"
            )
        return r["label"]

    rows = [
        [(code_latex(rid), f"`{rid}`"), what(rid, r), r["status"], r["integrator_summary"]] for rid, r in runs.items()
    ]
    doc.table(
        ["run", "what", "status", "integrator"],
        rows,
        caption="The simulations of the reproduction.",
        align="lL{6.6cm}lL{3.6cm}",
    )
    nd = int((results.get("tolerance") or {}).get("digits_robust", 3))
    rows = []
    for rid, r in runs.items():
        lam = r.get("lambda_min_P_final", {}) or {}
        rob = (r.get("robust") or {}).get("position") or {"value": [None, None]}
        rows.append(
            [
                (code_latex(rid), f"`{rid}`"),
                _f(r.get("t_sync")),
                _f(r["theta_err_final"]["m"], 3),
                _f(r["theta_err_final"]["s"], 3),
                _f(r["t_conv"]["m"]),
                _f(r["t_conv"]["s"]),
                _f(lam.get("m"), 3),
                _f(lam.get("s"), 3),
                _f(r["max_y_slave"], 4),
                _f(rob["value"][0], nd),
                _f(rob["value"][1], nd),
            ]
        )
    doc.table(
        ["run", "sync (s)", "m", "s", "m", "s", "m", "s", "max y_s (m)", "q_1", "q_2"],
        rows,
        caption="Tracking and estimation: synchronisation time, final relative parameter errors ||θ̃||/||θ||, "
        "convergence times (s), final λ_min(P), the slave's highest end-effector y and the weighted position "
        "measure R_p per joint.",
        align="lrrrrrrrrrr",
        size="footnotesize",
        groups=[("", 2), ("||θ̃||/||θ||", 2), ("conv. time (s)", 2), ("λ_min(P)", 2), ("", 1), ("R_p", 2)],
    )
    doc.text(results.get("definitions", ""))


def _figures(doc: Doc, results: dict) -> None:
    caps = captions(results)
    order = [
        "force_delays",
        "A_joints",
        "A_endeffector",
        "A_baseline_endeffector",
        "A_theta_m_paper",
        "A_theta_s_paper",
        "A_theta_m",
        "A_theta_s",
        "A_excitation",
        "B_joints",
        "B_endeffector",
        "B_snapshot",
        "B_snapshot_release",
        "B_baseline_Fh_endeffector",
        "B_theta_m_paper",
        "B_theta_s_paper",
        "B_theta_m",
        "B_theta_s",
        "B_excitation",
    ]
    judgement = ("verdicts_force", "verdicts_gains", "delta_j_convergence", "A_diagnostics", "gain_sensitivity")
    figs = results.get("figures", {})
    names = [n for n in order if n in figs] + [n for n in figs if n not in order and n not in judgement]
    refs_tex = ", ".join(rf"\ref{{fig:{n}}}" for n in names)
    doc.both(
        rf"Figures {refs_tex} show the runs; each caption names the scenario, the controller and its settings. "
        r"Animations of both scenarios: \texttt{animations/A.gif} and \texttt{animations/B.gif}.",
        "Each caption names the scenario, the controller and its settings. Animations of both scenarios: "
        "[animations/A.gif](animations/A.gif), [animations/B.gif](animations/B.gif).",
    )
    doc.text(gains_text(results))
    for n in names:
        rel = figs[n]
        base = rel[:-4] if rel.endswith(".png") else rel
        width = "column" if n.endswith("excitation") else "page"
        doc.figure(base, caps.get(n) or n.replace("_", " "), width=width, label=f"fig:{n}")
    doc.raw(r"\clearpage" + "\n", "")


#: the paper's simulation figures (label, caption, what it plots) and the figures of this report that show the same
#: signals on the same axes; the paper's figure files are empty, so its axes are read from its captions
PAPER_FIGURES: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("fhy_free", "The rectangle human input force", "F_hy against t", ("force_delays",)),
    (
        "pos_link_free",
        "Scenario A: the master and slave robots joint positions",
        "q_m^i, q_s^i against t, one panel per joint",
        ("A_joints",),
    ),
    (
        "pos_link_contact",
        "Scenario B: the master and slave robots joint positions",
        "q_m^i, q_s^i against t, one panel per joint",
        ("B_joints",),
    ),
    (
        "pos_xy_contact",
        "Scenario B: the master and slave robots end-effector positions",
        "x and y of both tips against t, panels (a) x, (b) y",
        ("B_endeffector",),
    ),
    (
        "noparaconverge_pos_y_free",
        "Scenario A: end-effector positions by using the method in [Sarras]",
        "tip positions against t (cited in the text for Scenario B)",
        ("A_baseline_endeffector", "B_baseline_Fh_endeffector"),
    ),
    (
        "theta_m_free_CAC / _17",
        "Scenario A: theta_m and theta_hat_m",
        "theta_hat_mk with theta_mk, (a) proposed, (b) baseline",
        ("A_theta_m_paper", "A_theta_m"),
    ),
    (
        "theta_s_free_CAC / _17",
        "Scenario A: theta_s and theta_hat_s",
        "theta_hat_sk with theta_sk, (a) proposed, (b) baseline",
        ("A_theta_s_paper", "A_theta_s"),
    ),
    (
        "theta_m_contact_CAC / _17",
        "Scenario B: theta_m and theta_hat_m",
        "as for Scenario A",
        ("B_theta_m_paper", "B_theta_m"),
    ),
    (
        "theta_s_contact_CAC / _17",
        "Scenario B: theta_s and theta_hat_s",
        "as for Scenario A",
        ("B_theta_s_paper", "B_theta_s"),
    ),
)


def _paper_figure_numbers() -> dict[str, str]:
    from .paper_numbers import FIGURES

    return {k: v.split("(")[0] for k, v in FIGURES.items()}


PAPER_FIGURES_NUMBERS = _paper_figure_numbers()


def _figure_map(doc: Doc, results: dict) -> None:
    figs = results.get("figures", {})
    rows = []
    for label, cap, axes, ours in PAPER_FIGURES:
        have = [n for n in ours if n in figs]
        first = label.split(" ")[0]
        num = PAPER_FIGURES_NUMBERS.get(first, first)
        rows.append(
            [
                f"Fig. {num}",
                cap,
                axes,
                (
                    ", ".join(rf"Fig.~\ref{{fig:{n}}}" for n in have) or "none",
                    ", ".join(f"`{n}`" for n in have) or "none",
                ),
            ]
        )
    doc.table(
        ["the paper's figure", "its caption (Scenario as printed)", "signals and axes", "this report"],
        rows,
        caption="The paper's simulation figures and the figures of this report that show the same signals on "
        "the same axes (time in s on every x axis). The first figure named for the paper's figures of theta "
        "draws them as the paper does (theta_hat_k and theta_k, (a) proposed, (b) baseline); the second adds "
        "the exact variant and the filtered law, relative to the true values theta_hat_k/theta_k so that "
        "parameters of different scale share one axis.",
        align="L{3.2cm}L{4.2cm}L{4.0cm}L{3.3cm}",
        size="footnotesize",
    )


def _model_erratum(e: dict) -> tuple[str, str]:
    """(LaTeX, Markdown) of a model erratum, its expressions typeset from their SymPy strings (printed by the
    symbolic layer, :func:`cac_design.symbolic.printing.erratum_strings`)."""
    from ..symbolic.printing import erratum_strings
    from .notation import symbol_latex, symbol_unicode

    def ex(s: str) -> tuple[str, str] | None:
        printed = erratum_strings(s, symbol_latex, symbol_unicode)
        if printed is None:
            return None
        return "$" + printed[0] + "$", to_unicode(printed[1].replace("**", "^"))

    p, c = ex(e["printed"]), ex(e["corrected"])
    head_l, head_u = to_latex(f"model: {e['item']}"), to_unicode(f"model: {e['item']}", markdown=True)
    note_l, note_u = to_latex(e["note"]), to_unicode(e["note"], markdown=True)
    if p and c:
        return (
            rf"\textbf{{{head_l}}} --- {note_l}: printed \[ {p[0][1:-1]} \] derived \[ {c[0][1:-1]} \]",
            f"**{head_u}** — {note_u}: printed {p[1]}; derived {c[1]}.",
        )
    m = re.fullmatch(r"(\w+) = (\[.*\]) with (.*)", e["corrected"], flags=re.S)
    if m:
        return (
            rf"\textbf{{{head_l}}} --- {to_latex(e['printed'])}; derived in the derivation documents "
            rf"(\texttt{{derivations/}}), with {to_latex(m.group(3))} ({note_l}).",
            f"**{head_u}** — {to_unicode(e['printed'], markdown=True)}; derived in the derivation documents "
            f"(`derivations/`), with {to_unicode(m.group(3), markdown=True)} ({note_u}).",
        )
    if e["corrected"].startswith("residual"):
        return (
            rf"\textbf{{{head_l}}} --- {to_latex(e['printed'])} fails: the residual is non-zero (see the derivation "
            rf"documents) ({note_l}).",
            f"**{head_u}** — {to_unicode(e['printed'], markdown=True)} fails: the residual is non-zero (see the "
            f"derivation documents) ({note_u}).",
        )
    return (
        rf"\textbf{{{head_l}}} --- printed {to_latex(e['printed'])}; derived {to_latex(e['corrected'])} ({note_l}).",
        f"**{head_u}** — printed {to_unicode(e['printed'], markdown=True)}; derived "
        f"{to_unicode(e['corrected'], markdown=True)} ({note_u}).",
    )


def _errata(doc: Doc, results: dict, only: str = "error") -> None:
    model: dict[str, dict] = {}
    for robot in ("paper-master", "paper-slave"):
        for e in results["derivations"][robot]["errata"]:
            model.setdefault(e["item"], e)
    merged = next((e for k, e in model.items() if k.endswith("(printed)")), None)
    lists: dict[str, tuple[list[str], list[str]]] = {"error": ([], []), "note": ([], [])}
    for e in results["errata"]:
        tex, md = lists[e.get("class", "error")]
        if e["item"].startswith("model: ") and e["item"][7:] in model:
            lx, mk = _model_erratum(model[e["item"][7:]])
            if merged is not None and e["item"] == "model: theta_2":
                extra = (
                    "Hence the printed regression identity Y_o theta = M q_ddot + C q_dot + G (P4) fails; with "
                    "theta_2 = l1 l2 m2 it holds."
                )
                lx += " " + to_latex(extra)
                mk += " " + to_unicode(extra, markdown=True)
        else:
            lx = rf"\textbf{{{to_latex(e['item'])}}} --- {to_latex(e['text'])}"
            mk = f"**{to_unicode(e['item'], markdown=True)}** — {to_unicode(e['text'], markdown=True)}"
        tex.append(lx)
        md.append(mk)
    n_err, n_note = len(lists["error"][0]), len(lists["note"][0])
    if only == "error":
        doc.text(
            f"{n_err} errors of the paper (its equations, proofs, notation and Table) follow; {n_note} notes "
            "(choices, observations and implementation details of this reproduction, and what the paper leaves "
            "open) are in the appendix."
        )
    tex, md = lists[only]
    doc.raw(
        r"\begin{enumerate}" + "\n" + "\n".join(rf"\item {x}" for x in tex) + "\n" + r"\end{enumerate}" + "\n",
        "\n".join(f"{k}. {x}" for k, x in enumerate(md, 1)) + "\n",
    )


#: units of the open settings (by the last part of their key)
_SETTING_UNITS = {
    "horizon": "s",
    "amplitude": "N",
    "onset": "s",
    "duration": "s",
    "position": "m",
    "stiffness": "N/m",
    "filter_pole": "1/s",
    "K": "N m s/rad",
    "lam": "1/s",
    "mu0": "1/s",
    "hmax": "s",
    "dt": "s",
    "metrics_dt": "s",
}


def _merged_settings(settings: dict) -> list[tuple[str, dict]]:
    """The settings with a master and a slave row of equal value and reason merged into one row naming both."""
    out, done = [], set()
    for k, v in settings.items():
        if k in done:
            continue
        parts = k.split(".")
        if len(parts) == 3 and parts[1] == "master":
            twin = f"{parts[0]}.slave.{parts[2]}"
            if settings.get(twin) == v:
                done.add(twin)
                out.append((f"{k}, {twin}", v))
                continue
        out.append((k, v))
    return out


#: units of the adaptation settings: numbers in SI units fixed by θ's mixed units through the laws
_ADAPTATION_UNIT = "SI units set by theta's through eqs. (updatelaw_m)-(update_lambda)"


def _settings(doc: Doc, results: dict) -> None:
    rows = []
    for k, v in _merged_settings(results["settings"]):
        val = v["value"]
        val_s = ", ".join(fmt(x) for x in val) if isinstance(val, list) else fmt(val)
        last = k.rsplit(".", 1)[-1]
        unit = _SETTING_UNITS.get(last)
        if unit and isinstance(val, (int, float)) and not isinstance(val, bool):
            val_s = f"{val_s} {unit}"
        reason = v["reason"]
        if last in ("Gamma", "delta", "alpha", "kappa0", "P0") and k.startswith("cac."):
            reason += f" [unit: {_ADAPTATION_UNIT}]"
        rows.append([(code_latex(k), f"`{k}`"), val_s, reason])
    doc.table(
        ["setting", "value", "reason"],
        rows,
        caption="Every setting the paper leaves open, with its reason "
        "(cac_design/spec/scenario.py; the reproduction's own choices in cac_design/reproduction/runs.py); a "
        "master and a slave setting of equal value share a row.",
        align="L{3.6cm}L{2.1cm}L{9.3cm}",
        long=True,
        size="footnotesize",
    )


def _judgement_figure(doc: Doc, results: dict, name: str, width: str = "page") -> None:
    figs = results.get("figures", {})
    if name in figs:
        rel = figs[name]
        doc.figure(
            rel[:-4] if rel.endswith(".png") else rel,
            captions(results).get(name, name),
            width=width,
            label=f"fig:{name}",
        )


def document(results: dict) -> Doc:
    """The report as a :class:`~.doc.Doc` (rendered to LaTeX and Markdown by :func:`write`): the verdicts, their
    sensitivity, the Table and the errors of the paper first; the details (criteria, models, LMIs, the analysis of
    Δ_J, the runs and their figures, the notes and every setting) in the appendix."""
    from . import verdict_report as vr

    doc = Doc(title="Reproduction: composite adaptive control for bilateral teleoperation with time-varying delays")
    doc.text(
        f"Generated by `cac-design reproduce` (cac-design {__version__}) from the paper by Li, Yin, Zhang, Dong and "
        "Johansson, Composite adaptive control for bilateral teleoperation systems without persistency of excitation "
        "(J. Franklin Inst.). Every number below is in results.json; derivation documents are in derivations/, each "
        "simulation's trajectory and summary in runs/<id>/. Symbols are the paper's; equation and figure numbers "
        "are the paper's, counted in its source."
    )
    vr.summary(doc, results)
    vr.lacks(doc, results)
    doc.section("The paper's claims")
    vr.claims(doc, results)
    doc.section("Settings that follow the paper's text")
    vr.settings_text(doc, results)
    doc.section("Sensitivity of the verdicts to the open settings")
    vr.sensitivity(doc, results)
    _judgement_figure(doc, results, "verdicts_force")
    doc.section("Δ_J: the paper's Table against this reproduction")
    vr.delta_j(doc, results)
    doc.section("Excitation and the convergence of the estimates")
    vr.diagnostics(doc, results)
    _judgement_figure(doc, results, "A_diagnostics")
    doc.section("Errata")
    _errata(doc, results, "error")
    doc.raw(r"\clearpage" + "\n" + r"\appendix" + "\n", "# Appendix\n")
    doc.section("The criteria")
    vr.criteria(doc, results)
    _judgement_figure(doc, results, "verdicts_gains")
    _judgement_figure(doc, results, "gain_sensitivity")
    doc.section("Notes")
    _errata(doc, results, "note")
    doc.section("Models")
    doc.text("Derived from the Lagrangian (derivations/); θ in the paper's order.")
    _model_table(doc, results)
    doc.section("Stability conditions (LMIs)")
    _lmi_tables(doc, results)
    doc.section("Convergence of Δ_J on finer grids")
    vr.delta_j_convergence(doc, results)
    _judgement_figure(doc, results, "delta_j_convergence")
    doc.section("Simulations")
    doc.text(results.get("sim_method", ""))
    vr.tolerance(doc, results)
    _run_tables(doc, results)
    doc.section("Figures")
    _figure_map(doc, results)
    _figures(doc, results)
    doc.section("Settings chosen where the paper is silent")
    _settings(doc, results)
    return doc


def markdown(results: dict) -> str:
    return document(results).render_markdown()


def latex(results: dict) -> str:
    """The same report as a stand-alone LaTeX document (booktabs tables, vector figures)."""
    return document(results).render_latex()


def write(out: Path, results: dict, *, compile_pdf: bool = True) -> None:
    """Write ``report.md`` and ``report.tex`` (and ``report.pdf`` plus its first page as PNG where pdflatex exists)."""
    out = Path(out)
    atomic_write_text(out / "report.md", markdown(results))
    atomic_write_text(out / "report.tex", latex(results))
    if compile_pdf:
        from .latex import compile_pdf as _compile, have_pdflatex

        if have_pdflatex():
            pdf = _compile(out / "report.tex")
            page_image(pdf, out / "report-page1.png", page=README_PAGE, dpi=README_PAGE_DPI)


def page_image(pdf: Path, png: Path, *, page: int = 1, dpi: int = README_PAGE_DPI) -> Path | None:
    """One page of ``pdf`` as a PNG (pdftoppm; None where poppler is missing), written atomically."""
    import tempfile

    exe = shutil.which("pdftoppm")
    if exe is None:
        return None
    with tempfile.TemporaryDirectory(prefix="cac-page-") as tmp:
        subprocess.run(
            [
                exe,
                "-f",
                str(page),
                "-l",
                str(page),
                "-r",
                str(dpi),
                "-png",
                "-singlefile",
                str(pdf),
                str(Path(tmp) / "page"),
            ],
            capture_output=True,
            timeout=120,
            check=True,
        )
        return atomic_write_bytes(png, (Path(tmp) / "page.png").read_bytes())

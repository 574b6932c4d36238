"""The reproduction report (``reports/paper``): figures, Markdown and LaTeX from the results dict.

Every number printed here is read from the ``results`` dict that :func:`cac_design.reproduce.reproduce`
builds and writes as ``results.json``; nothing is computed in the renderer but formatting.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import __version__
from ..io import atomic_write_text
from .tables import booktabs_table, latex_escape, markdown_table

_FIG_META = {"Software": None}  # no version/time stamps in PNGs: bit-for-bit reruns


def _cols(tr: dict, prefix: str) -> list[np.ndarray]:
    k = 1
    out = []
    while f"{prefix}{k}" in tr:
        out.append(tr[f"{prefix}{k}"])
        k += 1
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3,
                         "svg.hashsalt": "cac-design", "pdf.compression": 6})
    return plt


def _save(fig, out: Path, name: str) -> str:
    from ..io import atomic_write_bytes
    import io as _io

    rel = f"figures/{name}.png"
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", metadata=_FIG_META, bbox_inches="tight")
    atomic_write_bytes(out / rel, buf.getvalue())
    import matplotlib.pyplot as plt

    plt.close(fig)
    return rel


def figures(out: Path, results: dict, traj: dict[str, dict[str, np.ndarray]]) -> dict[str, str]:
    """All figures of the report (the paper's and more); returns name → path relative to ``out``.

    ``traj`` maps a run id to its arrays on the output grid (``t``, ``qm1``…, ``qs1``…, ``thm1``…,
    ``ths1``…, ``pm_x``, ``pm_y``, ``ps_x``, ``ps_y``, ``Tm``, ``Ts``, ``lminPm``, ``lminPs``).
    """
    plt = _plt()
    runs = results["runs"]
    made: dict[str, str] = {}
    theta = {"m": results["derivations"]["paper-master"]["theta"], "s": results["derivations"]["paper-slave"]["theta"]}

    # human force (the paper's Figure 1) and the delays
    if "A-cac" in traj:
        tr = traj["A-cac"]
        fig, ax = plt.subplots(1, 2, figsize=(9, 2.8))
        if "F_h_y" in tr:
            ax[0].plot(np.linspace(0.0, tr["t"][-1], tr["F_h_y"].size), tr["F_h_y"], color="k")
            ax[0].set_ylabel("$F_{h,y}$ [N]")
        ax[0].set_xlabel("t [s]"); ax[0].set_title("human force (y direction)")
        ax[1].plot(tr["t"], tr["Tm"], label="$T_m$"); ax[1].plot(tr["t"], tr["Ts"], label="$T_s$")
        ax[1].set_xlabel("t [s]"); ax[1].set_ylabel("delay [s]"); ax[1].legend(); ax[1].set_title("communication delays")
        made["force_delays"] = _save(fig, out, "force_delays")

    def joints(rid, name, title):
        tr = traj[rid]
        qm, qs = _cols(tr, "qm"), _cols(tr, "qs")
        fig, axs = plt.subplots(len(qm), 1, figsize=(7, 2.3 * len(qm)), sharex=True)
        for i, ax in enumerate(np.atleast_1d(axs)):
            ax.plot(tr["t"], qm[i], label=f"$q_{{m{i + 1}}}$"); ax.plot(tr["t"], qs[i], "--", label=f"$q_{{s{i + 1}}}$")
            ax.set_ylabel(f"joint {i + 1} [rad]"); ax.legend(loc="best")
        np.atleast_1d(axs)[-1].set_xlabel("t [s]")
        fig.suptitle(title)
        made[name] = _save(fig, out, name)

    def endeff(rid, name, title):
        tr = traj[rid]
        fig, axs = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True)
        for ax, c in zip(axs, ("x", "y")):
            ax.plot(tr["t"], tr[f"pm_{c}"], label=f"master {c}"); ax.plot(tr["t"], tr[f"ps_{c}"], "--", label=f"slave {c}")
            if c == "y" and runs[rid]["scenario"] == "B":
                ax.axhline(0.6, color="r", lw=0.8, label="wall y = 0.6 m")
            ax.set_ylabel(f"{c} [m]"); ax.legend(loc="best")
        axs[-1].set_xlabel("t [s]")
        fig.suptitle(title)
        made[name] = _save(fig, out, name)

    def thetas(rids, side, name, title):
        fig, axs = plt.subplots(1, len(rids), figsize=(4.6 * len(rids), 3.4), sharey=False)
        for ax, rid in zip(np.atleast_1d(axs), rids):
            tr = traj[rid]
            est = _cols(tr, f"th{side}")
            for k, e in enumerate(est):
                line, = ax.plot(tr["t"], e, label=f"$\\hat\\theta_{{{k + 1}}}$")
                ax.axhline(theta[side][k], color=line.get_color(), ls=":", lw=1)
            r = runs[rid]
            short = ("baseline" + (f", {r['force_scale']:g} F_h" if r["force_scale"] != 1 else "") if r["controller"] == "baseline"
                     else f"proposed: {r['variant']} law" + (", filtered e_o" if r["prediction"] == "filtered" else ""))
            ax.set_title(f"{rid} ({short})", fontsize=8); ax.set_xlabel("t [s]")
        np.atleast_1d(axs)[0].set_ylabel(f"$\\theta_{side}$ (dotted: true)")
        np.atleast_1d(axs)[0].legend(fontsize=7, ncol=2)
        fig.suptitle(title)
        made[name] = _save(fig, out, name)

    def excitation(rids, name, title):
        fig, ax = plt.subplots(figsize=(7, 3))
        for rid in rids:
            tr = traj[rid]
            for side in ("m", "s"):
                key = f"lminP{side}"
                if key in tr:
                    ax.semilogy(tr["t"], np.maximum(tr[key], 1e-16), label=f"{runs[rid]['label'].split(',')[0]}: $\\lambda_{{min}}(P_{side})$")
        ax.set_xlabel("t [s]"); ax.legend(fontsize=7); ax.set_title(title)
        made[name] = _save(fig, out, name)

    if "A-cac" in traj:
        joints("A-cac", "A_joints", "Scenario A: joint positions (proposed controller)")
        endeff("A-cac", "A_endeffector", "Scenario A: end-effector positions (proposed controller)")
    if "B-cac" in traj:
        joints("B-cac", "B_joints", "Scenario B: joint positions (proposed controller)")
        endeff("B-cac", "B_endeffector", "Scenario B: end-effector positions (proposed controller)")
    if "B-baseline" in traj:
        endeff("B-baseline", "B_baseline_Fh_endeffector", "Scenario B: baseline with F_h (does it reach the wall?)")
    if "A-baseline" in traj:
        endeff("A-baseline", "A_baseline_endeffector", "Scenario A: end-effector positions (baseline)")
    for scen in ("A", "B"):
        base = f"{scen}-baseline-10Fh" if scen == "B" else f"{scen}-baseline"
        rids = [r for r in (f"{scen}-cac", f"{scen}-cac-exact", f"{scen}-cac-filtered", base) if r in traj]
        for side, who in (("m", "master"), ("s", "slave")):
            thetas(rids, side, f"{scen}_theta_{side}", f"Scenario {scen}: {who} parameters and estimates")
        excitation([r for r in rids if runs[r]["controller"] == "cac"], f"{scen}_excitation",
                   f"Scenario {scen}: excitation of the composite law")
    return made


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


def _table_rows(results: dict) -> tuple[list[str], list[list[str]]]:
    t = results["table"]
    head = ["measure", "paper: proposed A", "ours A", "ratio", "paper: proposed B", "ours B", "ratio",
            "paper: baseline A", "ours A", "ratio", "paper: baseline B (10 F_h)", "ours B (10 F_h)", "ratio", "ours B (F_h)"]
    rows = []
    for key, label in (("dp1", "Δ_p^1"), ("dp2", "Δ_p^2"), ("df1", "Δ_f^1"), ("df2", "Δ_f^2")):
        r = [label]
        for ctrl, scen in (("cac", "A"), ("cac", "B"), ("baseline", "A"), ("baseline", "B")):
            cell = t[ctrl][scen].get(key)
            if cell is None:
                r += ["–", "–", "–"]
            else:
                r += [_f(cell["paper"], 6), _f(cell["ours"], 6), _f(cell["ratio"], 3)]
        like = t["baseline_Fh"]["B"].get(key)
        r.append(_f(like["ours"], 6) if like else "–")
        rows.append(r)
    return head, rows


def markdown(results: dict) -> str:
    L = ["# Reproduction: composite adaptive control for bilateral teleoperation with time-varying delays", "",
         f"Generated by `cac-design reproduce` (cac-design {__version__}); every number below is in `results.json`. "
         "Derivation documents are in `derivations/`, each simulation's trajectory, summary and figures in `runs/<id>/`.", ""]
    L += ["## The paper's claims", "", markdown_table(["claim", "verdict", "evidence"],
          [[c["claim"], f"**{c['verdict']}**", c["evidence"]] for c in results["claims"]]), ""]
    L += _md_models(results) + _md_lmi(results) + _md_table(results) + _md_runs(results) + _md_figures(results)
    L += ["## Errata", "", "What the paper gets wrong or leaves open, as found by this reproduction:", ""]
    L += [f"{k}. **{e['item']}** — {e['text']}" for k, e in enumerate(results["errata"], 1)] + [""]
    L += ["## Settings chosen where the paper is silent", "",
          markdown_table(["setting", "value", "reason"], [[k, f"`{v['value']}`", v["reason"]] for k, v in results["settings"].items()]), ""]
    return "\n".join(L)


def _md_models(results: dict) -> list[str]:
    d = results["derivations"]
    rows = []
    for robot in ("paper-master", "paper-slave"):
        r = d[robot]
        rows.append([robot] + [_f(v, 6) for v in r["theta"]] + [_f(r["bounds"]["rho_min"], 6), _f(r["bounds"]["rho_max"], 6),
                                                                 _f(r["bounds"]["c"], 6), "all hold" if all(r["certificates"].values()) else "FAIL"])
    names = d["paper-master"]["theta_names"]
    return ["## Models", "", "Derived from the Lagrangian (`derivations/`); θ in the paper's order with θ₂ = l₁l₂m₂.", "",
            markdown_table(["robot"] + names + ["ρ^m", "ρ^M", "c", "certificates"], rows), ""]


def _md_lmi(results: dict) -> list[str]:
    dl, lmi = results["delays"], results["lmi"]
    L = ["## Stability conditions (LMIs)", "",
         f"Delays measured from the paper's profiles: T_m ∈ [{_f(dl['master']['T_min'])}, {_f(dl['master']['h'])}] s over the horizon "
         f"(bound for all t: h_m = {_f(dl['master']['h_global_bound'])}), |Ṫ_m| ≤ d_m = {_f(dl['master']['d'])}; "
         f"T_s ∈ [{_f(dl['slave']['T_min'])}, {_f(dl['slave']['h'])}] s (h_s = {_f(dl['slave']['h_global_bound'])}), "
         f"d_s = {_f(dl['slave']['d'])}. The LMIs use the bounds valid for all t.", ""]
    rows = []
    for form in ("theorem", "proposition"):
        r = lmi[form]["result"]
        dm, dr = lmi[form]["delay_margin_equal"], lmi[form]["delay_margin_paper_ratio"]
        rows.append([form, _f(r["feasible"]), _f(r["margin_closed_form"], 8), _f(r["margin_sdp"], 8),
                     _f(r["certificate"]["max_eig"] if r["certificate"] else None, 8),
                     _f(r["certificate"]["verified"] if r["certificate"] else None),
                     _f(dm["h_m"], 8), f"{_f(dr['h_m'], 8)} / {_f(dr['h_s'], 8)}"])
    r0 = lmi["theorem"]["result"]
    L += [markdown_table(["LMI", "feasible", "margin t* (closed form)", "margin t* (SDP)", "λ_max(Π(R)) numpy check", "certificate verified",
                          "delay margin h_m = h_s", "delay margin h_m / h_s at the paper's ratio"], rows), "",
          f"Solver: {r0['solver']} via cvxpy ({r0['solver_status']}), decision tolerance {r0['tolerance']:g} on |t*|; "
          "closed form: the exact optimum of the two 2n×2n blocks (see `cac_design.analysis.closed_form`). "
          "Margins are min over R of λ_max (negative ⇔ strictly feasible).", ""]
    return L


def _md_table(results: dict) -> list[str]:
    head, rows = _table_rows(results)
    meta = results["table"]["method"]
    return ["## Δ_J: the paper's Table against this reproduction", "", markdown_table(head, rows), "",
            f"Ratio = ours / paper. {meta}", ""]


def _runs_table(results: dict) -> tuple[list[str], list[list[str]]]:
    rows = []
    for rid, r in results["runs"].items():
        lam = r.get("lambda_min_P_final", {})
        rows.append([rid, r["label"], r["status"], _f(r.get("t_sync")), _f(r["theta_err_final"]["m"], 3), _f(r["theta_err_final"]["s"], 3),
                     _f(r["t_conv"]["m"]), _f(r["t_conv"]["s"]), _f(lam.get("m"), 3), _f(lam.get("s"), 3), _f(r["max_y_slave"], 4),
                     _f(r.get("robust", {}).get("q1"), 4), _f(r.get("robust", {}).get("q2"), 4), r["integrator_summary"]])
    head = ["run", "what", "status", "sync time [s]", "‖θ̃_m‖/‖θ_m‖ final", "‖θ̃_s‖/‖θ_s‖ final", "θ_m conv. time [s]",
            "θ_s conv. time [s]", "λ_min(P_m) final", "λ_min(P_s) final", "max slave y [m]", "robust Δ q1", "robust Δ q2", "integrator"]
    return head, rows


def _md_runs(results: dict) -> list[str]:
    head, rows = _runs_table(results)
    return ["## Simulations", "", results.get("sim_method", ""), "", markdown_table(head, rows), "",
            results.get("definitions", ""), ""]


def _md_figures(results: dict) -> list[str]:
    L = ["## Figures", ""]
    for name, rel in results["figures"].items():
        L += [f"![{name}]({rel})", ""]
    return L


def latex(results: dict) -> str:
    """The same report as a stand-alone LaTeX document (booktabs tables, figures)."""
    def tab(headers, rows, caption, align=None, fit=False):
        return booktabs_table(headers, rows, caption=caption, align=align, fit=fit)

    L = [r"\ifdefined\pdftrailerid\pdftrailerid{}\fi", r"\documentclass[10pt]{article}", r"\usepackage[margin=1.6cm,landscape]{geometry}",
         r"\usepackage{booktabs,longtable,graphicx,amsmath,amssymb}", r"\usepackage[T1]{fontenc}", r"\usepackage[utf8]{inputenc}",
         r"\title{Reproduction: composite adaptive control for bilateral teleoperation with time-varying delays}", r"\date{}",
         r"\begin{document}", r"\maketitle",
         latex_escape(f"Generated by cac-design reproduce (cac-design {__version__}); every number is in results.json."),
         r"\section*{Claims}",
         tab(["claim", "verdict", "evidence"], [[c["claim"], c["verdict"], c["evidence"]] for c in results["claims"]],
             "The paper's claims", align="p{6.5cm}p{2.8cm}p{14.5cm}"),
         r"\section*{Table $\Delta_J$}"]
    head, rows = _table_rows(results)
    L.append(tab(head, rows, "Delta_J: paper vs. this reproduction (ratio = ours / paper)", fit=True))
    L.append(latex_escape(results["table"]["method"]))
    L.append(r"\section*{Simulations}")
    L.append(latex_escape(results.get("sim_method", "")))
    head, rows = _runs_table(results)
    L.append(tab(head, rows, "Simulations", fit=True))
    L.append(latex_escape(results.get("definitions", "")))
    L.append(r"\section*{LMIs}")
    lmi = results["lmi"]
    lrows = []
    for form in ("theorem", "proposition"):
        r = lmi[form]["result"]
        lrows.append([form, _f(r["feasible"]), _f(r["margin_closed_form"], 8), _f(r["margin_sdp"], 8),
                      _f(lmi[form]["delay_margin_equal"]["h_m"], 8), _f(lmi[form]["delay_margin_paper_ratio"]["h_m"], 8)])
    L.append(tab(["LMI", "feasible", "t* closed form", "t* SDP", "delay margin (h_m=h_s)", "delay margin h_m (paper ratio)"], lrows, "LMI margins"))
    L.append(r"\section*{Figures}")
    for name, rel in results["figures"].items():
        L += [r"\begin{figure}[h]\centering", rf"\includegraphics[width=0.8\linewidth,height=0.42\textheight,keepaspectratio]{{{rel}}}",
              rf"\caption{{{latex_escape(name)}}}\end{{figure}}", r"\clearpage" if name.endswith("excitation") else ""]
    L.append(r"\section*{Errata}")
    L.append(r"\begin{enumerate}")
    L += [rf"\item \textbf{{{latex_escape(e['item'])}}} --- {latex_escape(e['text'])}" for e in results["errata"]]
    L.append(r"\end{enumerate}")
    L.append(r"\section*{Settings chosen where the paper is silent}")
    L += [r"{\small\begin{longtable}{p{4.5cm}p{3cm}p{16cm}}", r"\toprule", r"setting & value & reason \\", r"\midrule", r"\endhead"]
    L += [f"{latex_escape(k)} & {latex_escape(v['value'])} & {latex_escape(v['reason'])} \\\\" for k, v in results["settings"].items()]
    L += [r"\bottomrule", r"\end{longtable}}"]
    L += [r"\end{document}", ""]
    return "\n".join(L)


def write(out: Path, results: dict, *, compile_pdf: bool = True) -> None:
    atomic_write_text(out / "report.md", markdown(results))
    atomic_write_text(out / "report.tex", latex(results))
    if compile_pdf:
        from .tables import compile_pdf as _compile, have_pdflatex

        if have_pdflatex():
            _compile(out / "report.tex")

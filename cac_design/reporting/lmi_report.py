"""Markdown and LaTeX reports of an LMI check (Theorem Π / Proposition Ξ) and of LMI sweeps."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from ..analysis.lmi_inputs import ERRATA
from ..io import atomic_write_json, atomic_write_text, prepare_out_dir
from .tables import booktabs_table, fmt, latex_document, latex_escape, markdown_table

_FORM_NAME = {"theorem": "Theorem (free motion), LMI Π of eq. (LMI_PI)",
              "proposition": "Proposition (external forces), LMI Ξ (ν-terms doubled)"}
MAP_CAPTION = ("Margin t* = min_R λ_max(Π); black curve: margin = 0 (boundary of the feasible region); star: the "
               "paper operating point when on these axes.")
CONDITION = ("Exact condition (closed form, derived from the 2n×2n block structure of Π): strictly feasible "
             "⇔ α_m > 0, α_s > 0 and (h_m + h_s)² < α_m α_s, with α_i = 1/λ_i − ν_i.")


def _how(res: dict) -> str:
    """How the margin of ``res`` (an :meth:`LmiResult.as_dict`) was obtained."""
    from ..analysis.sdp import SOLVER_TOL  # no cvxpy import at module level there

    sdp = f"SDP, {res.get('solver')} (gap/feas tol {SOLVER_TOL:g}), decision tolerance |t| > {res.get('tolerance'):g}"
    return {
        "closed-form": "closed form (exact formula, floating point)",
        "sdp": sdp,
        "both": "closed form; SDP certification: " + sdp,
    }[res["method"]]


def _input_rows(inputs: dict, sources: dict[str, str]) -> list[list]:
    keys = [("h_m", "h_m"), ("h_s", "h_s"), ("d_m", "d_m"), ("d_s", "d_s"), ("λ_m", "lam_m"), ("λ_s", "lam_s"),
            ("k_m = λ_min(K_m)", "k_m"), ("k_s = λ_min(K_s)", "k_s"), ("ρ_m^M", "rho_m"), ("ρ_s^M", "rho_s"),
            ("n (dof)", "dof")]
    rows = [[label, inputs[k], sources.get(k, "given")] for label, k in keys]
    rows += [["ν_m", inputs["nu_m"], "derived: c λ_s (ρ_s^M)² d_m² / ((1 − d_m) k_s²)"],
             ["ν_s", inputs["nu_s"], "derived: c λ_m (ρ_m^M)² d_s² / ((1 − d_s) k_m²)"],
             ["α_m", inputs["alpha_m"], "derived: 1/λ_m − ν_m"], ["α_s", inputs["alpha_s"], "derived: 1/λ_s − ν_s"]]
    return rows


def _result_rows(res: dict, how: str, h_max: dict | None) -> list[list]:
    cert = res["certificate"] or {}
    rows = [["verdict", res["status"], how],
            ["feasible", res["feasible"], "status = feasible and certificate verified"],
            ["margin t* = min_R λ_max(Π)", res["margin"], how.split(";")[0]]]
    if res.get("margin_sdp") is not None:
        rows.append(["margin (SDP)", res["margin_sdp"], f"{res['solver']}, status {res['solver_status']}"])
    if res.get("margin_closed_form") is not None:
        rows.append(["margin (closed form)", res["margin_closed_form"], "exact formula"])
    rows += [["certificate max eig Π(R)", cert.get("max_eig"), "numpy eigvalsh of Π rebuilt from the returned R"],
             ["certificate min eig R_i", cert.get("min_eig_R"), "numpy eigvalsh"],
             ["certificate verified", cert.get("verified"), cert.get("basis", "")]]
    if cert.get("dual_bound") is not None:
        rows.append(["dual bound", cert["dual_bound"], "numpy, from the solver's dual Z (≥ 0 refutes Π ≺ 0)"])
    if h_max:
        rows.append([f"largest h_m (h_s = {fmt(h_max['ratio'])} h_m)", h_max["h_m"], _hmax_how(h_max)])
        rows.append(["corresponding h_s", h_max["h_s"], "ratio × h_m"])
        if h_max.get("sdp_bracket"):
            lo, hi = h_max["sdp_bracket"]
            rows.append(["SDP bisection bracket", f"[{fmt(lo, 9)}, {fmt(hi, 9)}]", f"{h_max['n_solves']} SDP solves"])
    return rows


def _hmax_how(h: dict) -> str:
    if h["method"] == "sdp":
        return f"bisection on the SDP margin sign, bracket width {fmt(h['tolerance'], 2)}"
    s = "closed form √(α_m α_s)/(1 + ratio) (supremum, not attained)"
    return s + ("; SDP bisection agrees" if h["method"] == "both" else "")


def _matrix(R) -> str:
    return "—" if R is None else "[" + "; ".join(" ".join(fmt(x, 6) for x in row) for row in R) + "]"


def lmi_report_text(res: dict, sources: dict[str, str] | None = None, h_max: dict | None = None) -> tuple[str, str]:
    """(Markdown, LaTeX) of one check; ``res`` is :meth:`LmiResult.as_dict` (plus optional ``h_max``)."""
    sources = sources or {}
    inputs = res["inputs"]
    how = _how(res)
    form = _FORM_NAME[inputs["form"]]
    in_rows, out_rows = _input_rows(inputs, sources), _result_rows(res, how, h_max)
    lhs, rhs = (inputs["h_m"] + inputs["h_s"]) ** 2, inputs["alpha_m"] * inputs["alpha_s"]
    cond = f"{CONDITION} Here (h_m + h_s)² = {fmt(lhs)} and α_m α_s = {fmt(rhs)}."
    md = [f"# LMI check: {form}", "", f"Verdict: **{res['status']}** (margin {fmt(res['margin'])}; {how}).", ""]
    if res.get("detail"):
        md += [f"Note: {res['detail']}", ""]
    md += ["## Inputs", "", markdown_table(["quantity", "value", "source"], in_rows), "",
           "## Result", "", markdown_table(["quantity", "value", "how obtained"], out_rows), "",
           f"R_m = {_matrix(res['R_m'])}, R_s = {_matrix(res['R_s'])} (ε = {fmt(res.get('eps_R'))} in R_i ⪰ εI).", "",
           cond, "", "## Errata of the paper's stability section", ""] + [f"- {e}" for e in ERRATA] + [""]
    tex = [f"\\section*{{{latex_escape('LMI check: ' + form)}}}",
           latex_escape(f"Verdict: {res['status']} (margin {fmt(res['margin'])}; {how})."), ""]
    if res.get("detail"):
        tex += [latex_escape("Note: " + res["detail"]), ""]
    tex += [booktabs_table(["quantity", "value", "source"], in_rows, caption="Inputs of the LMI.",
                           label="tab:lmi-inputs",
                           align="llp{8cm}"),
            booktabs_table(["quantity", "value", "how obtained"], out_rows,
                           caption="Result and how each number was obtained.",
                           label="tab:lmi-result", align="llp{8cm}"),
            latex_escape(f"R_m = {_matrix(res['R_m'])}, R_s = {_matrix(res['R_s'])}."), "",
            latex_escape(cond), "", "\\subsection*{Errata}", "\\begin{itemize}"]
    tex += [f"\\item {latex_escape(e)}" for e in ERRATA] + ["\\end{itemize}"]
    return "\n".join(md), latex_document("\n".join(tex), title="cac-design: LMI stability check")


def write_lmi_report(out_dir: str | Path, res: dict, sources: dict[str, str] | None = None,
                     h_max: dict | None = None) -> list[Path]:
    """Write ``report.md`` and ``report.tex`` of one check into ``out_dir`` (atomic writes)."""
    md, tex = lmi_report_text(res, sources, h_max)
    out = Path(out_dir)
    return [atomic_write_text(out / "report.md", md), atomic_write_text(out / "report.tex", tex)]


def sweep_report_text(sweep, figure: str | None = "map", sources: dict[str, str] | None = None) -> tuple[str, str]:
    """(Markdown, LaTeX) of a :class:`~cac_design.analysis.sweep.SweepResult`; ``figure`` is the map's base name."""
    from ..analysis.sweep import AXES

    sources = sources or {}
    swept = {c for n, _ in sweep.axes for c in AXES[n]}
    axes_rows = [[n, len(v), fmt(float(np.min(v))), fmt(float(np.max(v)))] for n, v in sweep.axes]
    counts = sweep.counts()
    n = sweep.n_points
    meta = sweep.meta
    method = {"closed-form": "closed form (exact, vectorised)",
              "sdp": f"SDP ({meta.get('solver')}, tol {meta.get('solver_tol')}, "
                     f"decision |t| > {meta.get('sdp_tol')}), numpy-certified",
              "both": f"closed form everywhere; SDP certification ({meta.get('solver')}, "
                      f"decision |t| > {meta.get('sdp_tol')})"}[sweep.method]
    count_rows = [[k, v, fmt(100.0 * v / n, 4)] for k, v in sorted(counts.items())]
    margin = sweep.margin()
    base = sweep.base
    fixed = [[k, base[k], sources.get(k, "given")]
             for k in ("h_m", "h_s", "d_m", "d_s", "lam_m", "lam_s", "k_m", "k_s", "rho_m", "rho_s")
             if k not in swept]
    summary = [["points", n, ""],
               ["margin min", float(np.nanmin(margin)),
                "closed form" if "margin_closed_form" in sweep.columns else "SDP"],
               ["margin max", float(np.nanmax(margin)), ""]]
    if "margin_sdp" in sweep.columns and "margin_closed_form" in sweep.columns:
        diff = np.abs(sweep.columns["margin_sdp"] - sweep.columns["margin_closed_form"])
        summary.append(["max |SDP − closed form|", float(np.nanmax(diff)), "agreement of the two paths"])
    if "verified" in sweep.columns:
        summary.append(["certificates verified", int(np.sum(sweep.columns["verified"])), "numpy check per point"])
    form = _FORM_NAME[sweep.form]
    md = [f"# LMI sweep: {form}", "", f"Method: {method}. ε = {meta.get('eps_R')} in R_i ⪰ εI.", "",
          "## Swept axes", "", markdown_table(["axis", "points", "min", "max"], axes_rows, "lrrr"), "",
          "## Fixed values (where not swept)", "", markdown_table(["quantity", "value", "source"], fixed), "",
          "## Verdicts", "", markdown_table(["status", "points", "%"], count_rows, "lrr"), "",
          markdown_table(["quantity", "value", "how obtained"], summary), "", CONDITION, ""]
    if figure:
        md += [f"![feasibility map]({figure}.png)", ""]
    md += ["## Errata of the paper's stability section", ""] + [f"- {e}" for e in ERRATA] + [""]
    tex = [f"\\section*{{{latex_escape('LMI sweep: ' + form)}}}", latex_escape(f"Method: {method}."), "",
           booktabs_table(["axis", "points", "min", "max"], axes_rows, caption="Swept axes.",
                          label="tab:sweep-axes", align="lrrr"),
           booktabs_table(["quantity", "value", "source"], fixed, caption="Fixed values where not swept.",
                          label="tab:sweep-fixed",
                          align="lrp{7cm}"),
           booktabs_table(["status", "points", "%"], count_rows, caption="Verdicts.",
                          label="tab:sweep-verdicts", align="lrr"),
           booktabs_table(["quantity", "value", "how obtained"], summary, caption="Summary.",
                          label="tab:sweep-summary", align="lrl"),
           latex_escape(CONDITION), ""]
    if figure:
        tex += ["\\begin{figure}[htbp]", "\\centering", f"\\includegraphics[width=0.85\\linewidth]{{{figure}.pdf}}",
                f"\\caption{{{latex_escape(MAP_CAPTION)}}}",
                "\\label{fig:lmi-map}", "\\end{figure}"]
    tex += (["\\subsection*{Errata}", "\\begin{itemize}"] + [f"\\item {latex_escape(e)}" for e in ERRATA]
            + ["\\end{itemize}"])
    return "\n".join(md), latex_document("\n".join(tex), title="cac-design: LMI sweep")


def write_sweep_report(out_dir: str | Path, sweep, figure: str | None = "map",
                       sources: dict[str, str] | None = None) -> list[Path]:
    """Write ``report.md`` and ``report.tex`` of a sweep into ``out_dir`` (the map written separately)."""
    md, tex = sweep_report_text(sweep, figure, sources)
    out = Path(out_dir)
    return [atomic_write_text(out / "report.md", md), atomic_write_text(out / "report.tex", tex)]


SINGLE_FILES = ("report.md", "report.tex", "result.json")
SWEEP_FILES = ("sweep.csv", "sweep.json", "map.png", "map.pdf", "report.md", "report.tex")


def write_lmi_check(out_dir: str | Path, record: dict, force: bool = False) -> list[Path]:
    """Write ``result.json``, ``report.md``, ``report.tex`` of a :func:`cac_design.analysis.lmi.lmi_record`.

    Refuses (``InputError`` naming ``out``) to overwrite existing files unless ``force``.
    """
    out = prepare_out_dir(out_dir, SINGLE_FILES, force)
    paths = write_lmi_report(out, record, record.get("sources"), record.get("h_max_detail"))
    return paths + [atomic_write_json(out / "result.json", record)]


def sweep_csv(sweep) -> str:
    """CSV text of a sweep: one row per point, the point's inputs first, then margins and statuses."""
    buf = io.StringIO()
    keys = list(sweep.columns)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    cols = [sweep.columns[k].tolist() for k in keys]
    for row in zip(*cols):
        w.writerow(["true" if v is True else "false" if v is False else
                    repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue()


def sweep_json(sweep) -> dict:
    """JSON-ready dict of a sweep: metadata, axes, counts and one list per column (non-finite → null)."""
    def col(a):
        return [None if isinstance(x, float) and not math.isfinite(x) else x for x in a.tolist()]

    return {"method": sweep.method, "form": sweep.form, "n_points": sweep.n_points, "shape": list(sweep.shape),
            "axes": {n: [float(x) for x in v] for n, v in sweep.axes}, "base": sweep.base, "meta": sweep.meta,
            "counts": sweep.counts(), "errata": list(ERRATA), "columns": {k: col(v) for k, v in sweep.columns.items()}}


def write_sweep(out_dir: str | Path, sweep, map_axes: tuple[str, ...] | list[str] = (),
                sources: dict[str, str] | None = None, force: bool = False) -> list[Path]:
    """Write ``sweep.csv``, ``sweep.json``, ``map.png``/``map.pdf`` and ``report.md``/``report.tex``.

    ``map_axes``: one or two swept axes for the map (default: the first two).
    """
    from ..analysis.lmi_plot import plot_map

    out = prepare_out_dir(out_dir, SWEEP_FILES, force)
    paths = [atomic_write_text(out / "sweep.csv", sweep_csv(sweep)),
             atomic_write_json(out / "sweep.json", sweep_json(sweep))]
    paths += plot_map(sweep, out / "map", *map_axes)
    return paths + write_sweep_report(out, sweep, sources=sources)

"""Markdown and LaTeX reports of an LMI check (Theorem Π / Proposition Ξ) and of LMI sweeps."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from .._version import __version__
from ..analysis.lmi_inputs import ERRATA
from ..io import atomic_write_json, atomic_write_text, write_output_set
from .prose import to_latex, to_unicode
from .tables import fmt

_FORM_NAME = {
    "theorem": "Theorem (free motion), LMI Π of eq. (LMI_PI)",
    "proposition": "Proposition (external forces), LMI Ξ of eq. (LMI_XI) (ν-terms doubled)",
}
CONDITION = (
    "Exact condition (closed form, derived from the 2n×2n block structure of Π): strictly feasible "
    "⇔ α_m > 0, α_s > 0 and (h_m + h_s)² < α_m α_s, with α_i = 1/λ_i − ν_i."
)

#: (symbol as running text, key of the inputs, unit, where the paper defines it)
_INPUTS = (
    ("h_m", "h_m", "s", "bound of T_m, eq. (BoundofDelay)"),
    ("h_s", "h_s", "s", "bound of T_s, eq. (BoundofDelay)"),
    ("d_m", "d_m", "", "bound of |Ṫ_m|, eq. (BoundofDelaysderivative)"),
    ("d_s", "d_s", "", "bound of |Ṫ_s|, eq. (BoundofDelaysderivative)"),
    ("λ_m", "lam_m", "1/s", "error gain, eq. (eta_m)"),
    ("λ_s", "lam_s", "1/s", "error gain, eq. (eta_s)"),
    ("k_m = λ_min(K_m)", "k_m", "N m s/rad", "damping gain, eq. (taum)"),
    ("k_s = λ_min(K_s)", "k_s", "N m s/rad", "damping gain, eq. (taus)"),
    ("ρ_m^M", "rho_m", "kg m²", "λ_max(M_m) ≤ ρ_m^M, property P1"),
    ("ρ_s^M", "rho_s", "kg m²", "λ_max(M_s) ≤ ρ_s^M, property P1"),
    ("n", "dof", "", "degrees of freedom"),
)


def _how(res: dict) -> str:
    """How the margin of ``res`` (an :meth:`LmiResult.as_dict`) was obtained."""
    from ..analysis.sdp import SOLVER_TOL  # no cvxpy import at module level there

    sdp = f"SDP, {res.get('solver')} (gap/feas tol {SOLVER_TOL:g}), decision tolerance |t| > {res.get('tolerance'):g}"
    return {
        "closed-form": "closed form (exact formula, floating point)",
        "sdp": sdp,
        "both": "closed form; SDP certification: " + sdp,
    }[res["method"]]


def _unit(u: str):
    from .prose import unit_latex

    return (unit_latex(u), u) if u else ("–", "–")


def _input_rows(inputs: dict, sources: dict[str, str]) -> list[list]:
    rows = [[label, inputs[k], _unit(unit), what, sources.get(k, "given")] for label, k, unit, what in _INPUTS]
    rows += [
        ["ν_m", inputs["nu_m"], _unit("s"), "c λ_s (ρ_s^M)² d_m² / ((1 − d_m) k_s²), c = 1 (Π) or 2 (Ξ)", "derived"],
        ["ν_s", inputs["nu_s"], _unit("s"), "c λ_m (ρ_m^M)² d_s² / ((1 − d_s) k_m²)", "derived"],
        ["α_m", inputs["alpha_m"], _unit("s"), "1/λ_m − ν_m", "derived"],
        ["α_s", inputs["alpha_s"], _unit("s"), "1/λ_s − ν_s", "derived"],
    ]
    return rows


def _result_rows(res: dict, how: str, h_max: dict | None) -> list[list]:
    cert = res["certificate"] or {}
    rows = [
        ["verdict", res["status"], how],
        ["feasible", res["feasible"], "status = feasible and certificate verified"],
        ["margin t* = min_R λ_max(Π)", res["margin"], how.split(";")[0]],
    ]
    if res.get("margin_sdp") is not None:
        rows.append(["margin (SDP)", res["margin_sdp"], f"{res['solver']}, status {res['solver_status']}"])
    if res.get("margin_closed_form") is not None:
        rows.append(["margin (closed form)", res["margin_closed_form"], "exact formula"])
    rows += [
        ["certificate λ_max(Π(R))", cert.get("max_eig"), "numpy eigvalsh of Π rebuilt from the returned R"],
        ["certificate min eig R_i", cert.get("min_eig_R"), "numpy eigvalsh"],
        ["certificate verified", cert.get("verified"), cert.get("basis", "")],
    ]
    if cert.get("dual_bound") is not None:
        rows.append(["dual bound", cert["dual_bound"], "numpy, from the solver's dual Z (≥ 0 refutes Π ≺ 0)"])
    if h_max:
        rows.append([f"largest h_m (h_s = {fmt(h_max['ratio'])} h_m), s", h_max["h_m"], _hmax_how(h_max)])
        rows.append(["corresponding h_s, s", h_max["h_s"], "ratio × h_m"])
        if h_max.get("sdp_bracket"):
            lo, hi = h_max["sdp_bracket"]
            rows.append(
                ["SDP bisection bracket, s", f"[{fmt(lo, 9)}, {fmt(hi, 9)}]", f"{h_max['n_solves']} SDP solves"]
            )
    return rows


def _hmax_how(h: dict) -> str:
    if h["method"] == "sdp":
        return f"bisection on the SDP margin sign, bracket width {fmt(h['tolerance'], 2)}"
    s = "closed form √(α_m α_s)/(1 + ratio) (supremum, not attained)"
    return s + ("; SDP bisection agrees" if h["method"] == "both" else "")


def _matrix(R) -> str:
    return "—" if R is None else "[" + "; ".join(" ".join(fmt(x, 6) for x in row) for row in R) + "]"


def _matrix_display(name: str, R):
    """(LaTeX, Markdown) of an LMI variable R as a bmatrix."""
    if R is None:
        return "", ""
    body = r"\begin{bmatrix}" + r" \\ ".join(" & ".join(_num(x) for x in row) for row in R) + r"\end{bmatrix}"
    return rf"{name} = {body}", rf"{name} = {body}"


def _num(x: float) -> str:
    from .prose import to_latex_math

    return to_latex_math(fmt(x, 6))


def _errata(doc) -> None:
    doc.section("Errata of the paper's stability section")
    doc.items(list(ERRATA))


def _check_doc(res: dict, sources: dict[str, str], h_max: dict | None):
    from .doc import Doc

    inputs = res["inputs"]
    how = _how(res)
    form = _FORM_NAME[inputs["form"]]
    lhs, rhs = (inputs["h_m"] + inputs["h_s"]) ** 2, inputs["alpha_m"] * inputs["alpha_s"]
    doc = Doc(title=f"LMI check: {form}")
    doc.text(
        f"Verdict: {res['status']} (margin {fmt(res['margin'])}; {how}). Generated by cac-design lmi "
        f"(cac-design {__version__})."
    )
    if res.get("detail"):
        doc.text(f"Note: {res['detail']}")
    doc.section("Inputs")
    doc.table(
        ["quantity", "value", "unit", "meaning", "source"],
        _input_rows(inputs, sources),
        caption="Inputs of the LMI, with the paper's definitions.",
        align="lrlL{5.2cm}L{2.6cm}",
    )
    doc.section("Result")
    doc.table(
        ["quantity", "value", "how obtained"],
        _result_rows(res, how, h_max),
        caption="Result and how each number was obtained.",
        align="L{4.4cm}lL{8.2cm}",
    )
    rm, rs = _matrix_display("R_m", res["R_m"]), _matrix_display("R_s", res["R_s"])
    if rm[0]:
        eps = f" (ε = {fmt(res.get('eps_R'))} in R_i ⪰ εI)"
        doc.raw(
            rf"\noindent The LMI variables{to_latex(eps)}:" + "\n" + rf"\[ {rm[0]}, \qquad {rs[0]} \]" + "\n",
            f"The LMI variables{to_unicode(eps, markdown=True)}:\n\n$$ {rm[1]}, \\qquad {rs[1]} $$\n",
        )
    doc.text(f"{CONDITION} Here (h_m + h_s)² = {fmt(lhs)} and α_m α_s = {fmt(rhs)}.")
    _errata(doc)
    return doc


def lmi_report_text(res: dict, sources: dict[str, str] | None = None, h_max: dict | None = None) -> tuple[str, str]:
    """(Markdown, LaTeX) of one check; ``res`` is :meth:`LmiResult.as_dict` (plus optional ``h_max``)."""
    doc = _check_doc(res, sources or {}, h_max)
    return doc.render_markdown(), doc.render_latex()


def write_lmi_report(
    out_dir: str | Path, res: dict, sources: dict[str, str] | None = None, h_max: dict | None = None
) -> list[Path]:
    """Write ``report.md`` and ``report.tex`` of one check into ``out_dir`` (atomic writes)."""
    md, tex = lmi_report_text(res, sources, h_max)
    out = Path(out_dir)
    return [atomic_write_text(out / "report.md", md), atomic_write_text(out / "report.tex", tex)]


_AXIS_TEXT = {
    "h": "h_m = h_s",
    "hm": "h_m",
    "hs": "h_s",
    "d": "d_m = d_s",
    "dm": "d_m",
    "ds": "d_s",
    "k": "k_m = k_s",
    "km": "k_m",
    "ks": "k_s",
    "lam": "λ_m = λ_s",
    "lam_m": "λ_m",
    "lam_s": "λ_s",
    "rho_m": "ρ_m^M",
    "rho_s": "ρ_s^M",
}
_AXIS_UNIT = {
    "h": "s",
    "hm": "s",
    "hs": "s",
    "d": "",
    "dm": "",
    "ds": "",
    "k": "N m s/rad",
    "km": "N m s/rad",
    "ks": "N m s/rad",
    "lam": "1/s",
    "lam_m": "1/s",
    "lam_s": "1/s",
    "rho_m": "kg m²",
    "rho_s": "kg m²",
}
_BASE_UNIT = {
    "h_m": "s",
    "h_s": "s",
    "d_m": "",
    "d_s": "",
    "lam_m": "1/s",
    "lam_s": "1/s",
    "k_m": "N m s/rad",
    "k_s": "N m s/rad",
    "rho_m": "kg m²",
    "rho_s": "kg m²",
}
_BASE_TEXT = {
    "h_m": "h_m",
    "h_s": "h_s",
    "d_m": "d_m",
    "d_s": "d_s",
    "lam_m": "λ_m",
    "lam_s": "λ_s",
    "k_m": "k_m",
    "k_s": "k_s",
    "rho_m": "ρ_m^M",
    "rho_s": "ρ_s^M",
}


def _sweep_doc(sweep, figure: str | None, sources: dict[str, str]):
    from ..analysis.sweep import AXES
    from .doc import Doc

    swept = {c for n, _ in sweep.axes for c in AXES[n]}
    axes_rows = [
        [_AXIS_TEXT.get(n, n), _unit(_AXIS_UNIT.get(n, "")), len(v), fmt(float(np.min(v))), fmt(float(np.max(v)))]
        for n, v in sweep.axes
    ]
    counts = sweep.counts()
    n = sweep.n_points
    meta = sweep.meta
    method = {
        "closed-form": "closed form (exact, vectorised)",
        "sdp": f"SDP ({meta.get('solver')}, tol {meta.get('solver_tol')}, decision |t| > {meta.get('sdp_tol')}), numpy-certified",
        "both": f"closed form everywhere; SDP certification ({meta.get('solver')}, decision |t| > {meta.get('sdp_tol')})",
    }[sweep.method]
    count_rows = [[k, v, fmt(100.0 * v / n, 4)] for k, v in sorted(counts.items())]
    margin = sweep.margin()
    base = sweep.base
    fixed = [
        [_BASE_TEXT[k], base[k], _unit(_BASE_UNIT[k]), sources.get(k, "given")]
        for k in ("h_m", "h_s", "d_m", "d_s", "lam_m", "lam_s", "k_m", "k_s", "rho_m", "rho_s")
        if k not in swept
    ]
    summary = [
        ["points", n, ""],
        ["margin min", float(np.nanmin(margin)), "closed form" if "margin_closed_form" in sweep.columns else "SDP"],
        ["margin max", float(np.nanmax(margin)), ""],
    ]
    if "margin_sdp" in sweep.columns and "margin_closed_form" in sweep.columns:
        diff = np.abs(sweep.columns["margin_sdp"] - sweep.columns["margin_closed_form"])
        summary.append(["max |SDP − closed form|", float(np.nanmax(diff)), "agreement of the two paths"])
    if "verified" in sweep.columns:
        summary.append(["certificates verified", int(np.sum(sweep.columns["verified"])), "numpy check per point"])
    form = _FORM_NAME[sweep.form]
    doc = Doc(title=f"LMI sweep: {form}")
    doc.text(
        f"Method: {method}. ε = {meta.get('eps_R')} in R_i ⪰ εI. Generated by cac-design lmi --sweep "
        f"(cac-design {__version__})."
    )
    doc.section("Swept axes")
    doc.table(["axis", "unit", "points", "min", "max"], axes_rows, caption="Swept axes.", align="llrrr")
    if fixed:
        doc.section("Fixed values")
        doc.table(
            ["quantity", "value", "unit", "source"], fixed, caption="Values that are not swept.", align="lrlL{6cm}"
        )
    doc.section("Verdicts")
    doc.table(["status", "points", "%"], count_rows, caption="Verdicts over the grid.", align="lrr")
    doc.table(
        ["quantity", "value", "how obtained"],
        summary,
        caption="Summary of the margin t* = min_R λ_max(Π).",
        align="lrL{7cm}",
    )
    doc.text(CONDITION)
    if figure:
        names = [nm for nm, _ in sweep.axes]
        on = " and ".join(_AXIS_TEXT.get(nm, nm) for nm in names[:2])
        doc.figure(
            figure,
            f"LMI margin t* = min_R λ_max(Π) over {on} ({form}; {method}); black curve: margin = 0, "
            "the boundary of the feasible region (margin < 0); star: the paper's operating point where it "
            "lies on these axes.",
            width="natural",
        )
    _errata(doc)
    return doc


def sweep_report_text(sweep, figure: str | None = "map", sources: dict[str, str] | None = None) -> tuple[str, str]:
    """(Markdown, LaTeX) of a :class:`~cac_design.analysis.sweep.SweepResult`; ``figure`` is the map's base name."""
    doc = _sweep_doc(sweep, figure, sources or {})
    return doc.render_markdown(), doc.render_latex()


def write_sweep_report(
    out_dir: str | Path, sweep, figure: str | None = "map", sources: dict[str, str] | None = None
) -> list[Path]:
    """Write ``report.md`` and ``report.tex`` of a sweep into ``out_dir`` (the map written separately)."""
    md, tex = sweep_report_text(sweep, figure, sources)
    out = Path(out_dir)
    return [atomic_write_text(out / "report.md", md), atomic_write_text(out / "report.tex", tex)]


SINGLE_FILES = ("report.md", "report.tex", "result.json")
SWEEP_FILES = ("sweep.csv", "sweep.json", "map.png", "map.pdf", "report.md", "report.tex")


def write_lmi_check(out_dir: str | Path, record: dict, force: bool = False) -> list[Path]:
    """Write ``result.json``, ``report.md``, ``report.tex`` of a :func:`cac_design.analysis.lmi.lmi_record`.

    Refuses (``InputError`` naming ``--out``) to overwrite existing files unless ``force``; the files are one
    output set (:class:`~cac_design.io.OutputSet`).
    """
    return write_output_set(out_dir, SINGLE_FILES, force, lambda out: lmi_check_files(out, record))


def lmi_check_files(out: Path, record: dict) -> list[Path]:
    """The files of :func:`write_lmi_check`, written into ``out`` without collision checks (an output set's stage)."""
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
        w.writerow(
            ["true" if v is True else "false" if v is False else repr(v) if isinstance(v, float) else v for v in row]
        )
    return buf.getvalue()


def sweep_json(sweep) -> dict:
    """JSON-ready dict of a sweep: metadata, axes, counts and one list per column (non-finite → null)."""

    def col(a):
        return [None if isinstance(x, float) and not math.isfinite(x) else x for x in a.tolist()]

    return {
        "method": sweep.method,
        "form": sweep.form,
        "n_points": sweep.n_points,
        "shape": list(sweep.shape),
        "axes": {n: [float(x) for x in v] for n, v in sweep.axes},
        "base": sweep.base,
        "meta": sweep.meta,
        "counts": sweep.counts(),
        "errata": list(ERRATA),
        "columns": {k: col(v) for k, v in sweep.columns.items()},
    }


def write_sweep(
    out_dir: str | Path,
    sweep,
    map_axes: tuple[str, ...] | list[str] = (),
    sources: dict[str, str] | None = None,
    force: bool = False,
) -> list[Path]:
    """Write ``sweep.csv``, ``sweep.json``, ``map.png``/``map.pdf`` and ``report.md``/``report.tex``.

    ``map_axes``: one or two swept axes for the map (default: the first two).  One output set
    (:class:`~cac_design.io.OutputSet`).
    """
    return write_output_set(out_dir, SWEEP_FILES, force, lambda out: sweep_files(out, sweep, map_axes, sources))


def sweep_files(
    out: Path, sweep, map_axes: tuple[str, ...] | list[str] = (), sources: dict[str, str] | None = None
) -> list[Path]:
    """The files of :func:`write_sweep`, written into ``out`` without collision checks (an output set's stage)."""
    from ..analysis.lmi_plot import plot_map

    paths = [
        atomic_write_text(out / "sweep.csv", sweep_csv(sweep)),
        atomic_write_json(out / "sweep.json", sweep_json(sweep)),
    ]
    paths += plot_map(sweep, out / "map", *map_axes)
    return paths + write_sweep_report(out, sweep, sources=sources)

"""Sweep grids, table helpers, and the LMI reports (LaTeX compiled when pdflatex is present)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from cac_design.analysis.lmi import check_lmi
from cac_design.analysis.lmi_inputs import LmiInputs
from cac_design.analysis.lmi_plot import map_field, plot_map
from cac_design.analysis.margin import delay_margin
from cac_design.analysis.sweep import parse_axis, run_sweep
from cac_design.errors import InputError
from cac_design.reporting.lmi_report import write_lmi_report, write_sweep_report
from cac_design.reporting.tables import booktabs_table, compile_pdf, latex_escape, markdown_table

X = LmiInputs(
    h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, K_m=100.0, K_s=100.0, rho_m=0.89419233, rho_s=1.6694597
)


def test_parse_axis():
    name, v = parse_axis("hm=0.1:2:40")
    assert name == "hm" and len(v) == 40 and v[0] == 0.1 and v[-1] == 2.0
    assert parse_axis("lam-m=0.5,1, 2")[0] == "lam_m"
    assert np.array_equal(parse_axis("d=0.5")[1], [0.5])
    for bad in ("hm", "hm=", "hm=1:2", "hm=1:2:x", "hm=1:2:0", "foo=1", "hm=1,2,__import__", "hm=inf"):
        with pytest.raises(InputError) as ei:
            parse_axis(bad)
        assert ei.value.field == "sweep"  # the library field; the CLI prints --sweep


def test_sweep_both_paths_agree_and_map_reduces_worst_case(tmp_path):
    axes = [parse_axis("hm=0.2:1.6:6"), parse_axis("dm=0:0.99:3"), parse_axis("k=5,100")]
    sw = run_sweep(X, axes, method="both", jobs=2)
    assert sw.n_points == 36 and set(sw.counts()) <= {"feasible", "infeasible", "boundary"}
    assert np.nanmax(np.abs(sw.columns["margin_sdp"] - sw.columns["margin_closed_form"])) < 1e-6
    f, reduced = map_field(sw, "dm", "hm")
    assert f.shape == (3, 6) and reduced == ["k"]
    full = sw.margin().reshape(sw.shape)
    assert np.allclose(f, np.max(full, axis=2).T)
    paths = plot_map(sw, tmp_path / "map", "hm", "dm")
    assert all(p.stat().st_size > 1000 for p in paths)
    cf = run_sweep(X, axes, method="closed-form")
    assert np.array_equal(cf.columns["status"], sw.columns["status"])


def test_tables():
    md = markdown_table(["a", "b|c"], [[1.0, "x"], [True, None]])
    assert md.splitlines()[0] == r"| a | b\|c |" and "| yes | — |" in md
    tex = booktabs_table(["q", "v"], [["λ_m & 50%", 0.5]], caption="c_1", label="tab:x")
    assert r"\toprule" in tex and r"\bottomrule" in tex and r"$\lambda_{m}$ \& 50\%" in tex
    assert latex_escape("ξᵀΠξ") == r"$\xi^{T}\Pi\xi$" and latex_escape("#$") == r"\#\$"


def _reports(tmp_path):
    res = check_lmi(X, "both").as_dict()
    hm = delay_margin(X, method="closed-form").as_dict()
    single = tmp_path / "single"
    single.mkdir()
    write_lmi_report(single, res, {"h_m": "paper default"}, hm)
    sw = run_sweep(X, [parse_axis("hm=0.1:2:8"), parse_axis("dm=0:0.95:5")], method="closed-form")
    swd = tmp_path / "sweep"
    swd.mkdir()
    plot_map(sw, swd / "map")
    write_sweep_report(swd, sw)
    return single, swd


def test_reports_say_how_numbers_were_obtained(tmp_path):
    single, swd = _reports(tmp_path)
    md = (single / "report.md").read_text()
    assert "CLARABEL" in md and "numpy eigvalsh" in md and "closed form" in md and "Errata" in md
    assert "(hₘ + hₛ)² = 3.24" in md and "eq. (4)" in md and "BoundofDelay" not in md and "N m s/rad" in md
    tex = (single / "report.tex").read_text()
    assert r"$(h_{m} + h_{s})^{2} = 3.24$" in tex and r"eq.~(27)" in tex
    smd = (swd / "report.md").read_text()
    assert "closed form (exact, vectorised)" in smd and "map.png" in smd
    assert r"\includegraphics" in (swd / "report.tex").read_text()


@pytest.mark.needs_latex
def test_latex_reports_compile(tmp_path):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex not on PATH: LaTeX compilation not tested")
    from doccheck import check_document

    single, swd = _reports(tmp_path)
    for d in (single, swd):
        pdf = compile_pdf(d / "report.tex", timeout=120)
        assert pdf.exists() and pdf.read_bytes()[:4] == b"%PDF"
        check_document(d / "report.tex")  # layout, page size, margins, no ASCII stand-ins

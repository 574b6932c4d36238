"""The committed documents as a reader sees them: compiled, rendered, read back; and the derivation layout.

Every ``.tex`` under ``derivations/`` and ``reports/`` is compiled (where pdflatex exists) and must
lay out as a journal page: no overfull box beyond 1 pt, no undefined reference, no missing figure,
A4 portrait pages with nothing in the side margins (rendered with pdftoppm), and no ASCII
stand-in for mathematics in the text pdftotext extracts.  The Markdown twins must carry no
stand-ins in their prose either.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from doccheck import STAND_INS, check_document, figure_defects, stand_ins, text_defects

ROOT = Path(__file__).resolve().parent.parent
COMMITTED_TEX = sorted(
    p for d in ("derivations", "reports") for p in (ROOT / d).rglob("*.tex") if "runs" not in p.parts
)
COMMITTED_MD = sorted(p for d in ("derivations", "reports") for p in (ROOT / d).rglob("*.md") if "runs" not in p.parts)

needs_tools = pytest.mark.skipif(
    shutil.which("pdflatex") is None or shutil.which("pdftotext") is None,
    reason="pdflatex or pdftotext missing (texlive-latex-base/-recommended, poppler-utils)",
)


def test_documents_are_committed():
    names = {p.relative_to(ROOT).as_posix() for p in COMMITTED_TEX}
    assert {"derivations/paper-master.tex", "derivations/paper-slave.tex", "reports/paper/report.tex"} <= names


@pytest.mark.needs_latex
@needs_tools
@pytest.mark.parametrize("tex", COMMITTED_TEX, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_committed_document_lays_out_as_a_journal_page(tex, tmp_path):
    # compile a copy with its figures so that nothing is written into the repository
    work = tmp_path / tex.parent.name
    shutil.copytree(tex.parent, work, ignore=shutil.ignore_patterns("runs", "*.gif", ".check"))
    pdf = check_document(work / tex.name)
    assert pdf.stat().st_size > 10_000


def _prose(md: str) -> str:
    """Markdown without code spans, code blocks and math (what a reader sees as prose)."""
    md = re.sub(r"```.*?```", "", md, flags=re.S)
    md = re.sub(r"\$\$.*?\$\$", "", md, flags=re.S)
    md = re.sub(r"`[^`]*`", "", md)
    md = re.sub(r"!\[[^\]]*\]\([^)]*\)", "", md)  # image links: file names
    md = re.sub(r"\]\([^)]*\)", "]", md)
    md = md.replace("**", "")  # bold
    return md.replace(r"\_", "_").replace(r"\*", "*").replace(r"\|", "|")


@pytest.mark.parametrize("md", COMMITTED_MD, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_committed_markdown_has_no_ascii_stand_ins(md):
    found = stand_ins(_prose(md.read_text()), allow=("||",))  # '||' is a Markdown table row boundary there
    assert not found, found[:5]


def test_committed_report_has_every_figure_as_vector_pdf_and_png():
    rep = ROOT / "reports" / "paper"
    tex = (rep / "report.tex").read_text()
    included = re.findall(r"\\includegraphics(?:\[[^\]]*\])?\{([^}]+)\}", tex)
    assert included and all(p.endswith(".pdf") for p in included)
    for p in included:
        assert (rep / p).is_file() and (rep / p.replace(".pdf", ".png")).is_file(), p
    captions = re.findall(r"\\caption\{(.*?)\}\n", tex)
    assert all("Scenario" in c or "Inputs" in c or "As the previous" in c for c in captions if "Figure" not in c)
    assert not any(re.fullmatch(r"[A-Za-z_]+", c) for c in captions)  # no file names as captions
    md = (rep / "report.md").read_text()
    assert all(f"]({p.replace('.pdf', '.png')})" in md for p in included)


def test_docs_show_a_report_page_and_an_animation_frame():
    page = ROOT / "docs" / "howto" / "documents.md"
    imgs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page.read_text())
    assert any("report-page" in p for p in imgs) and any("snapshot" in p for p in imgs), imgs
    for p in imgs:
        assert (page.parent / p).resolve().is_file(), p
    readme = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (ROOT / "README.md").read_text())
    assert readme and all((ROOT / p).is_file() for p in readme), readme


def test_stand_in_patterns_catch_what_the_issue_lists():
    text = "||theta~_m||/||theta_m||, max_i |q_m^i - q_s^i|, Delta_p^2, dq_1, ddq_2, lambda = 0.5"
    names = {f.split("'")[1] for f in stand_ins(text)}
    assert {"theta~", "_m^i", "Delta_", "||", "dq_", "ddq_", "lambda ="} <= names
    assert not stand_ins("‖θ̃ₘ‖/‖θₘ‖, maxᵢ |qₘⁱ − qₛⁱ|, Δₚ², q̇₁, q̈₂, λ = 0.5")
    assert set(STAND_INS) >= {"theta~", "_m^i", "Delta_", "||"}


@pytest.mark.needs_latex
@needs_tools
def test_derivation_of_a_larger_arm_breaks_long_entries_and_omits_huge_ones(tmp_path):
    from cac_design.reporting.derivation import EXPRESSION_LIMIT, expression_size, latex, markdown
    from cac_design.spec import LinkSpec, RobotSpec
    from cac_design.symbolic.certify import certify
    from cac_design.symbolic.model import derive

    arm3 = RobotSpec(
        name="arm3",
        links=(
            LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01),
            LinkSpec(length=0.3, mass=0.8),
            LinkSpec(length=0.2, mass=0.3, com=0.1, inertia=0.001),
        ),
    )
    model = derive(arm3)
    cert = certify(model)
    assert expression_size(model) <= EXPRESSION_LIMIT
    tex = latex(model, cert, [], "cac-design derive arm3")
    assert r"&\quad" in tex and "entry by entry" in tex  # long entries listed and broken
    (tmp_path / "arm3.tex").write_text(tex)
    check_document(tmp_path / "arm3.tex")
    short = latex(model, cert, [], "cac-design derive arm3", expressions=False)
    assert "entry by entry" not in short and "Sparsity" in short and r"arm3.\allowbreak{}json" in short
    (tmp_path / "arm3-short.tex").write_text(short)
    check_document(tmp_path / "arm3-short.tex")
    assert "Sparsity" in markdown(model, cert, [], "x", expressions=False)


def test_text_defect_patterns_catch_what_the_referee_listed():
    bad = (
        "certificates verified: True / True",
        "stays below 0.05 from never",
        "like |t - t0|ˆ{-p} with",
        "den != 0",
        "eqs. (taum)-(update_lambda) and",
        "the paper's Fig. fhy_free leaves",
        "the Remark after eq. update_lambda.",
    )
    for text in bad:
        assert text_defects(text), text
    assert not text_defects("eqs. (15)–(21) and eq. (35), the unnumbered display after eq. (37); Fig. 1 shows")


def test_committed_report_figures_have_readable_units():
    figs = sorted((ROOT / "reports" / "paper" / "figures").glob("*.pdf"))
    if shutil.which("pdftotext") is None:
        pytest.skip("pdftotext missing")
    assert figs
    bad = [d for f in figs for d in figure_defects(f)]
    assert not bad, bad


def _axes_without_time_ticks(fig) -> list[str]:
    """Visible axes with no visible axes below them in their column whose x tick labels are hidden."""
    fig.canvas.draw()
    axes = [a for a in fig.axes if a.get_visible() and a.get_subplotspec() is not None]
    out = []
    for a in axes:
        ss = a.get_subplotspec()
        below = [
            b
            for b in axes
            if b is not a
            and b.get_subplotspec().colspan.start == ss.colspan.start
            and b.get_subplotspec().rowspan.start > ss.rowspan.start
        ]
        shown = [t for t in a.get_xticklabels() if t.get_visible() and t.get_text()]
        if not below and not shown:
            out.append(a.get_title())
    return out


def test_panels_of_the_estimate_figures_each_show_their_time_axis():
    """Three runs on a 2 x 2 grid: the top-right panel has nothing below it and must carry its own tick labels."""
    import numpy as np

    from cac_design.reporting.paper_report import _theta_figure
    from cac_design.reporting.style import figure_style

    t = np.linspace(0.0, 20.0, 201)
    tr = {"t": t, **{f"thm{k}": np.ones_like(t) for k in range(1, 6)}}
    runs = {
        r: {"controller": "cac", "variant": "printed", "prediction": "ideal", "force_scale": 1.0}
        for r in ("a", "b", "c")
    }
    with figure_style():
        fig = _theta_figure(dict.fromkeys(runs, tr), runs, list(runs), "m", np.ones(5))
        assert not _axes_without_time_ticks(fig)

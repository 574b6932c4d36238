"""The study reports compile with pdflatex without layout faults, and their Markdown twins say the same things."""

from __future__ import annotations

import shutil

import pytest

import cac_design as cd
from cac_design.reporting.latex import compile_latex, layout_problems
from cac_design.spec.scenario import OperatorSpec
from cac_design.study import ParameterVariation, parse_grid, run_batch, stability_map, worst_case_delays
from cac_design.study.search import SearchSettings

pytestmark = [
    pytest.mark.needs_latex,
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not on PATH"),
]


@pytest.fixture(scope="module")
def scenario():
    return cd.scenario("A", horizon=8.0, operator=OperatorSpec(onset=1.0, duration=2.0))


def check(out):
    c = compile_latex(out / "report.tex")
    assert c.pdf.stat().st_size > 10_000
    assert layout_problems(c.log) == []
    return (out / "report.md").read_text(encoding="utf-8")


def test_batch_report_compiles(tmp_path, scenario):
    res = run_batch(scenario, runs=3, seed=1, parameters=ParameterVariation(), gains=(parse_grid("k=80,100,120"),))
    from cac_design.reporting.batch_report import write_batch

    write_batch(tmp_path, res)
    md = check(tmp_path)
    assert "Grid point 2" in md and "decaying" in md


def test_worst_case_report_compiles(tmp_path, scenario):
    wc = worst_case_delays(scenario, settings=SearchSettings(restarts=2, local=1, local_starts=1))
    wc.write(tmp_path)
    md = check(tmp_path)
    assert "recorded trace" in md


def test_map_report_compiles(tmp_path, scenario):
    m = stability_map(
        scenario, [("h", (0.4, 1.2, 2.4)), ("d", (0.2, 0.9))], settings=SearchSettings(restarts=1, local=0, harmonics=1)
    )
    m.write(tmp_path)
    md = check(tmp_path)
    assert "Conservatism" in md

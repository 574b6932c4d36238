"""The committed reproduction report is what the code renders from its committed results, byte for byte.

``cac-design reproduce`` writes ``results.json`` and renders ``report.md`` and ``report.tex`` from it; rendering
again from the committed ``results.json`` must give the committed files exactly (a change to the typesetter or
to a report section that changes a character shows here, and the report is then regenerated with it).
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path

import pytest

from cac_design.reporting import paper_report

COMMITTED = Path(__file__).resolve().parent.parent / "reports" / "paper"


@pytest.fixture(scope="module")
def results():
    return json.loads((COMMITTED / "results.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("name, render", [("report.md", paper_report.markdown), ("report.tex", paper_report.latex)])
def test_committed_report_renders_from_its_results_byte_for_byte(results, name, render):
    want = (COMMITTED / name).read_text(encoding="utf-8")
    got = render(results)
    if got != want:
        diff = "".join(difflib.unified_diff(want.splitlines(True), got.splitlines(True), "committed", "rendered", n=1))
        pytest.fail(f"{name} differs from its rendering:\n{diff[:3000]}")

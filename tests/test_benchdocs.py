"""The documentation's benchmark blocks: every registered block has its markers, and rewriting one is exact."""

from pathlib import Path

import benchdocs
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", sorted(benchdocs.BLOCKS))
def test_every_block_has_its_markers_on_its_page(name):
    page, command = benchdocs.BLOCKS[name]
    text = (ROOT / page).read_text(encoding="utf-8")
    start, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
    assert text.count(start) == 1 and text.count(end) == 1 and text.index(start) < text.index(end)
    assert (ROOT / command[1]).is_file()  # the benchmark script it runs exists


def test_replace_block_rewrites_only_its_block_and_refuses_a_missing_one():
    text = "a\n<!-- bench:x -->\nold\n<!-- /bench:x -->\nb\n<!-- bench:y -->\nkeep\n<!-- /bench:y -->\n"
    out = benchdocs.replace_block(text, "x", "new\n")
    assert out == "a\n<!-- bench:x -->\nnew\n<!-- /bench:x -->\nb\n<!-- bench:y -->\nkeep\n<!-- /bench:y -->\n"
    with pytest.raises(ValueError, match="no block 'z'"):
        benchdocs.replace_block(text, "z", "")


def test_render_keeps_the_table_and_the_other_lines_as_notes():
    out = "load 0.5\n| a | b |\n|---|---|\n| 1 | 2 |\nwarning: slow\n"
    body = benchdocs.render("x", ["python", "tests/bench_x.py"], out, "2026-01-01", "0.50 0.40 0.30")
    assert "| a | b |\n|---|---|\n| 1 | 2 |" in body
    assert "```text\nload 0.5\nwarning: slow\n```" in body and "load average 0.50 0.40 0.30" in body

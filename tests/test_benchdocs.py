"""The documentation's benchmark blocks: every registered block has its markers and names its command, every
benchmark table in the docs is inside a registered block, and rewriting one is exact."""

import re
from pathlib import Path

import benchdocs
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: the tables in docs/ that are not benchmarks (page, header row): what they describe, not what a run measured
NOT_BENCHMARKS = {
    ("howto/batch.md", "| behaviour | meaning |"),  # the behaviour classes of a batch's rows: definitions
    # one validation run's comparison of two plants (the command above it, cac-design validate), not a timing
    ("howto/validate.md", "| measure | our model (spring wall) | MuJoCo |"),
    # the bound settings' provenance: the measurements (from the runs that chose each value) behind the settings
    ("explanation/bounds.md", "| setting | value | measured |"),
}

_BLOCK = re.compile(r"<!-- bench:([\w-]+) -->\n(.*?)<!-- /bench:\1 -->", re.S)


def _pages():
    return sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)


def _tables(text: str):
    """(line index, header row) of every Markdown table: a row of cells followed by a separator row."""
    lines = text.splitlines()
    for k in range(len(lines) - 1):
        head, sep = lines[k].strip(), lines[k + 1].strip()
        if head.startswith("|") and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", sep) and not lines[k - 1].startswith("|"):
            yield k, head


@pytest.mark.parametrize("name", sorted(benchdocs.BLOCKS))
def test_every_block_has_its_markers_on_its_page_and_names_its_command(name):
    block = benchdocs.BLOCKS[name]
    text = (ROOT / block.page).read_text(encoding="utf-8")
    start, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
    assert text.count(start) == 1 and text.count(end) == 1 and text.index(start) < text.index(end)
    for command in [block.command] + ([block.light] if block.light else []):
        assert (ROOT / command[1]).is_file()  # the benchmark script it runs exists
    body = text[text.index(start) + len(start) : text.index(end)]
    head = body.strip().splitlines()[0]
    # the block says which command made it (the full one, or its lighter variant), so a reader can rerun it
    commands = [block.command] + ([block.light] if block.light else [])
    assert any(f"`{benchdocs.shown(c)}`" in head for c in commands), head
    assert f"`python tests/benchdocs.py {name}" in head


def test_every_benchmark_script_is_registered():
    scripts = {p.name for p in (ROOT / "tests").glob("bench_*.py")}
    registered = {Path(b.command[1]).name for b in benchdocs.BLOCKS.values()}
    assert scripts <= registered, scripts - registered


def test_every_table_in_the_docs_is_in_a_registered_block_or_listed_as_not_a_benchmark():
    seen_exempt, stray = set(), []
    for page in _pages():
        text = page.read_text(encoding="utf-8")
        rel = page.relative_to(DOCS).as_posix()
        blocks = [(m.start(), m.end(), m.group(1)) for m in _BLOCK.finditer(text)]
        for name in {b[2] for b in blocks}:
            assert name in benchdocs.BLOCKS and benchdocs.BLOCKS[name].page == f"docs/{rel}", (rel, name)
        offsets = [0]
        for ln in text.splitlines(keepends=True):
            offsets.append(offsets[-1] + len(ln))
        for k, head in _tables(text):
            if any(a <= offsets[k] < b for a, b, _ in blocks):
                continue
            if (rel, head) in NOT_BENCHMARKS:
                seen_exempt.add((rel, head))
                continue
            stray.append(f"{rel}:{k + 1}: {head}")
    assert not stray, "tables outside a bench block (register their benchmark in tests/benchdocs.py):\n" + "\n".join(
        stray
    )
    assert seen_exempt == NOT_BENCHMARKS  # no stale exemption


def test_the_table_check_sees_a_hand_written_table():
    text = "x\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n<!-- bench:y -->\n| c |\n|:--|\n<!-- /bench:y -->\n"
    assert [h for _, h in _tables(text)] == ["| a | b |", "| c |"]


def test_replace_block_rewrites_only_its_block_and_refuses_a_missing_one():
    text = "a\n<!-- bench:x -->\nold\n<!-- /bench:x -->\nb\n<!-- bench:y -->\nkeep\n<!-- /bench:y -->\n"
    out = benchdocs.replace_block(text, "x", "new\n")
    assert out == "a\n<!-- bench:x -->\nnew\n<!-- /bench:x -->\nb\n<!-- bench:y -->\nkeep\n<!-- /bench:y -->\n"
    with pytest.raises(ValueError, match="no block 'z'"):
        benchdocs.replace_block(text, "z", "")


def test_render_keeps_the_output_in_order_tables_as_tables_other_lines_as_notes():
    out = "load 0.5\n| a | b |\n|---|---|\n| 1 | 2 |\nwarning: slow\n\n| c |\n|---|\n| 3 |\n"
    body = benchdocs.render("x", ["python", "tests/bench_x.py"], out, "2026-01-01", "0.50 0.40 0.30")
    assert body.index("```text\nload 0.5\n```") < body.index("| a | b |\n|---|---|\n| 1 | 2 |\n")
    assert body.index("| 1 | 2 |") < body.index("```text\nwarning: slow\n```") < body.index("| c |\n|---|\n| 3 |")
    assert (
        "load average (1, 5, 15 min) 0.50 0.40 0.30 before the run." in body and "`python tests/benchdocs.py x`" in body
    )


def test_render_of_a_lighter_variant_names_both_commands():
    py = benchdocs.sys.executable
    body = benchdocs.render(
        "x", [py, "tests/bench_x.py", "--n", "2"], "| a |\n|---|\n", "d", "1", full=[py, "b.py"], load_after="2"
    )
    head = body.splitlines()[0]
    assert "`python tests/benchdocs.py x --light`" in head and "`python tests/bench_x.py --n 2`" in head
    assert "lighter variant of `python b.py`" in head and head.endswith("1 before the run, 2 after.*")

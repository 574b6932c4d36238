"""The command tour matches the code: its example robot and the JSON fields it lists (now in the documentation's
how-to pages), and the README's own sessions (the Python session runs, the command-line session parses)."""

from __future__ import annotations

import json
import re
import shlex
import tomllib
from pathlib import Path

from cac_design.cli import build_parser, main
from cac_design.spec.robot import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _page(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def _section(text: str, title: str) -> str:
    """From the heading ``title`` to the next heading of the same or a higher level (or the end); lines inside
    fenced code blocks (TOML or shell comments) are not headings."""
    level = len(title) - len(title.lstrip("#"))
    lines = text[text.index(title) :].splitlines()
    fenced = False
    for k, line in enumerate(lines[1:], 1):
        fenced ^= line.startswith("```")
        m = re.match(r"(#+) ", line)
        if m and not fenced and len(m.group(1)) <= level:
            return "\n".join(lines[:k])
    return "\n".join(lines)


def _fields(text: str, first: str, last: str) -> set[str]:
    part = text[text.index(first) : text.index(last, text.index(first)) + len(last)]
    return set(re.findall(r"`([A-Za-z_]+)`", part))


def test_derive_example_robot_is_a_three_link_arm():
    block = re.search(
        r"```toml\n(.*?)```", _section(_page("howto/derive.md"), "# `cac-design derive ROBOT`"), re.S
    ).group(1)
    spec = spec_from_dict(tomllib.loads(block), source="docs/howto/derive.md")
    assert spec.name == "arm3" and spec.dof == 3


def test_derive_json_fields_are_the_printed_ones(capsys):
    assert main(["derive", "paper-master", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    listed = _fields(
        _section(_page("howto/derive.md"), "# `cac-design derive ROBOT`"),
        "`--json` prints the derivation",
        "`--codegen`)",
    )
    printed = set(d) | set(d["symbols"]) | set(d["theta"]) | set(d["bounds"]) | {"codegen"}
    assert listed == printed


def test_lmi_json_fields_are_the_printed_ones(capsys):
    assert main(["lmi", "--json", "--max-delay", "--method", "closed-form"]) == 0
    d = json.loads(capsys.readouterr().out)
    listed = _fields(
        _section(_page("howto/lmi.md"), "# `cac-design lmi`"), "The readable output always shows", "and `errata`."
    )
    assert listed == set(d) | set(d["certificate"])
    assert main(["lmi", "--json", "--method", "closed-form"]) == 0  # and h_max only with --max-delay, as it says
    assert "h_max" not in json.loads(capsys.readouterr().out)


README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_is_a_front_door():
    assert len(README.splitlines()) <= 200
    for target in re.findall(r"\]\(((?:docs|reports|CITATION)[^)#]*)", README):
        assert (ROOT / target).is_file(), target


def test_readme_python_session_runs(tmp_path, monkeypatch):
    block = re.search(r"## In Python\n\n```python\n(.*?)```", README, re.S).group(1)
    assert len(block.strip().splitlines()) <= 10
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})  # the README's own code, nothing from a user
    assert (tmp_path / "runA" / "summary.json").is_file()


def test_readme_command_line_session_parses():
    block = re.search(r"## On the command line\n\n```console\n(.*?)```", README, re.S).group(1)
    lines = [ln[2:].split("#")[0].strip() for ln in block.splitlines() if ln.startswith("$ ")]
    assert len(lines) == 5
    for ln in lines:
        argv = shlex.split(ln)[1:]
        ns = build_parser(only=argv[0]).parse_args(argv)
        assert ns.command == argv[0]


def test_readme_set_up_commands_are_the_ci_ones():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    test_cmd = (
        "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/python -m pytest -m \"not slow\""
    )
    assert test_cmd in README and test_cmd in ci
    docs_cmd = re.search(r"## Documentation.*?```bash\n(.*?)\n```", README, re.S).group(1)
    assert docs_cmd in ci


def _cacdocs():
    import sys

    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import cacdocs
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    return cacdocs


def test_docs_scenario_table_has_every_field_with_unit_and_reason():
    from cac_design.spec.scenario import open_choices

    docs = _cacdocs()
    assert docs.problems() == []
    table = docs.scenario_fields_table()
    rows = {ln.split("|")[1].strip().strip("`"): ln for ln in table.splitlines()[2:]}
    for key, choice in open_choices().items():  # the code's own list of the settings the paper leaves open
        if key in rows:  # a leaf field (sections with a reason, e.g. cac.master, are expanded into their fields)
            assert choice["reason"].replace("|", "\\|") in rows[key], key
    assert {"horizon", "cac.master.K", "integrator.rtol", "delay_slave.frequencies"} <= set(rows)
    assert "_generated/scenario-fields.md" in _page("howto/scenario-file.md")

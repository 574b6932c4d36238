"""The README's tour of derive and lmi matches the code: its example robot, and the JSON fields it lists."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

from cac_design.cli import main
from cac_design.spec.robot import spec_from_dict

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(title)
    return README[start:README.index("\n### ", start + 1)]


def _fields(text: str, first: str, last: str) -> set[str]:
    part = text[text.index(first):text.index(last, text.index(first)) + len(last)]
    return set(re.findall(r"`([A-Za-z_]+)`", part))


def test_derive_example_robot_is_a_three_link_arm():
    block = re.search(r"```toml\n(.*?)```", _section("### `cac-design derive ROBOT`"), re.S).group(1)
    spec = spec_from_dict(tomllib.loads(block), source="README")
    assert spec.name == "arm3" and spec.dof == 3


def test_derive_json_fields_are_the_printed_ones(capsys):
    assert main(["derive", "paper-master", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    listed = _fields(_section("### `cac-design derive ROBOT`"), "`--json` prints the derivation", "`--codegen`)")
    printed = set(d) | set(d["symbols"]) | set(d["theta"]) | set(d["bounds"]) | {"codegen"}
    assert listed == printed


def test_lmi_json_fields_are_the_printed_ones(capsys):
    assert main(["lmi", "--json", "--max-delay", "--method", "closed-form"]) == 0
    d = json.loads(capsys.readouterr().out)
    listed = _fields(_section("### `cac-design lmi`"), "The readable output always shows", "and `errata`.")
    assert listed == set(d) | set(d["certificate"])
    assert main(["lmi", "--json", "--method", "closed-form"]) == 0  # and h_max only with --max-delay, as it says
    assert "h_max" not in json.loads(capsys.readouterr().out)

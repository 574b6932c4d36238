"""``cac-design scenario``: show a built-in scenario as TOML, or validate a scenario file."""

from __future__ import annotations

import sys


def add_parser(p):
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    s = sub.add_parser("show", help="print a preset (A, B) as TOML that --config accepts back")
    s.add_argument("name", help="preset name (A or B)")
    v = sub.add_parser("validate", help="check a scenario TOML file and print it fully resolved")
    v.add_argument("file", help="scenario TOML file")
    sub.add_parser("list", help="list the presets")


def run(args) -> int:
    from ..spec.scenario import PRESETS, get_scenario, load_scenario, scenario_to_toml

    if args.action == "show":
        sys.stdout.write(scenario_to_toml(get_scenario(args.name)))
        return 0
    if args.action == "validate":
        sys.stdout.write(scenario_to_toml(load_scenario(args.file)))
        return 0
    if args.action == "list":
        for k, v in PRESETS.items():
            print(f"{k}\t{v.description}")
        return 0
    print("cac-design scenario: error: give an action (show, validate, list)", file=sys.stderr)
    return 2

"""``cac-design scenario``: show a built-in scenario as TOML, or validate a scenario file against its robots."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(p):
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    s = sub.add_parser("show", help="print a preset (A, B) as TOML that --config accepts back")
    s.add_argument("name", help="preset name (A or B)")
    v = sub.add_parser("validate", help="check a scenario TOML file against its robots (everything 'simulate' would "
                       "reject: sizes, recorded traces, Assumption 1) and print it fully resolved")
    v.add_argument("file", help="scenario TOML file")
    sub.add_parser("list", help="list the presets")


def flag_for(ns, field: str) -> str | None:
    if field == "scenario":
        return getattr(ns, "file", None) or getattr(ns, "name", None) or "scenario"
    if field.startswith("scenario.") and getattr(ns, "file", None):
        return f"{ns.file}: {field[len('scenario.'):]}"
    return None


def run(args) -> int:
    from ..spec.scenario import PRESETS, get_scenario, load_scenario, scenario_to_toml

    if args.action == "show":
        sys.stdout.write(scenario_to_toml(get_scenario(args.name)))
        return 0
    if args.action == "validate":
        from ..sim.resolve import resolve

        sc = load_scenario(args.file)
        r = resolve(sc, base_dir=Path(args.file).resolve().parent)
        head = "".join(f"# derived from the robots: {k} = {v}\n" for k, v in r.derived.items())
        sys.stdout.write(head + scenario_to_toml(r.scenario))
        return 0
    if args.action == "list":
        for k, v in PRESETS.items():
            print(f"{k}\t{v.description}")
        return 0
    print("cac-design scenario: error: give an action (show, validate, list)", file=sys.stderr)
    return 2

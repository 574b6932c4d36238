"""``cac-design scenario``: show a built-in scenario as TOML, or validate a scenario file against its robots."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def add_parser(p):
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    s = sub.add_parser("show", help="print a preset (A, B) as TOML that --config accepts back")
    s.add_argument("name", help="preset name (A or B)")
    v = sub.add_parser(
        "validate",
        help="check a scenario TOML file against its robots (everything 'simulate' would "
        "reject: sizes, recorded traces, Assumption 1) and print it fully resolved",
    )
    v.add_argument("file", help="scenario TOML file")
    v.add_argument(
        "--allow-outside-limits",
        "--allow",
        action="store_true",
        dest="allow_outside_limits",
        help="accept a start posture outside the joint limits (a warning instead of an error)",
    )
    v.add_argument("--quiet", action="store_true", help="print the verdict line only, not the resolved TOML")
    sub.add_parser("list", help="list the presets")
    n = sub.add_parser(
        "new",
        help="write a complete, commented scenario for two robots (start posture, force, "
        "wall and gains sized from the robots; the paper's delays) that 'simulate' runs as it is",
    )
    n.add_argument(
        "--master", required=True, metavar="URDF|NAME", help="the master: a built-in robot or a robot file (URDF, TOML)"
    )
    n.add_argument("--slave", required=True, metavar="URDF|NAME", help="the slave: a built-in robot or a robot file")
    n.add_argument(
        "--wall-ahead",
        type=float,
        default=0.05,
        metavar="M",
        help="distance of the wall beyond the "
        "slave's start tip along the force direction (m, default 0.05; 0: free motion)",
    )
    n.add_argument(
        "--direction",
        default=None,
        metavar="X,Y[,Z]",
        help="the operator force's direction in the task space (default: y, the paper's)",
    )
    n.add_argument(
        "--horizon",
        type=float,
        default=20.0,
        metavar="S",
        help="simulated time (s, default 20; the push lasts from 10 %% to 40 %% of it)",
    )
    n.add_argument("--name", default="", help="scenario name (default MASTER-SLAVE)")
    n.add_argument("--out", required=True, metavar="FILE", help="the scenario TOML file to write")
    n.add_argument("--force", action="store_true", help="overwrite an existing --out")


def flag_for(ns, field: str) -> str | None:
    if field == "scenario":
        return getattr(ns, "file", None) or getattr(ns, "name", None) or "scenario"
    if field.startswith("scenario.") and getattr(ns, "file", None):
        return f"{ns.file}: {field[len('scenario.') :]}"
    return None


def verdict_line(file: str, r) -> str:
    """One line saying the file is valid and what it describes (robots, horizon, delays, force, environment)."""
    from ..spec.prose import environment_phrase, operator_phrase

    sc = r.scenario
    mm, ms = r.models
    bm, bs = r.bounds
    return (
        f"valid: {file}: master {mm.name}, slave {ms.name} ({mm.dof} joints), {sc.horizon:g} s, delays "
        f"h_m = {bm.h:.3g} s, h_s = {bs.h:.3g} s, d_m = {bm.d:.3g}, d_s = {bs.d:.3g}; operator "
        f"{operator_phrase(sc.operator)}; {environment_phrase(sc.environment)}; 'cac-design simulate --config "
        f"{file}' runs it"
    )


def _new(args) -> int:
    from ..errors import InputError
    from ..io import atomic_write_text
    from ..sim.template import template, template_toml

    out = Path(args.out)
    if out.exists() and not args.force:
        raise InputError("--out", args.out, "exists (give --force to overwrite it)")
    direction: tuple[float, ...] = ()
    if args.direction is not None:
        try:
            direction = tuple(float(x) for x in args.direction.split(","))
        except ValueError:
            raise InputError("--direction", args.direction, "must be numbers separated by commas") from None
    refs = []
    for ref in (args.master, args.slave):
        p = Path(ref)
        if p.is_file():  # written relative to the scenario's directory, where simulate looks first
            ref = os.path.relpath(p.resolve(), out.resolve().parent)
        refs.append(ref)
    try:
        sc, ch = template(
            args.master,
            args.slave,
            wall_ahead=args.wall_ahead,
            direction=direction,
            horizon=args.horizon,
            name=args.name,
        )
    except InputError as e:
        field = {
            "direction": "--direction",
            "wall_ahead": "--wall-ahead",
            "horizon": "--horizon",
            "slave": "--slave",
            "ROBOT": "--master",
        }.get(e.field, e.field)
        raise e.with_field(field) from None
    import dataclasses

    sc = dataclasses.replace(sc, master=refs[0], slave=refs[1])
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, template_toml(sc, ch))
    print(
        f"wrote {out}: {sc.master} -> {sc.slave}, K = {ch.k[0]:g}/{ch.k[1]:g}, {sc.operator.amplitude:g} N, "
        + (f"wall at {sc.environment.position:g} m" if sc.environment.kind == "wall" else "free motion")
    )
    return 0


def run(args) -> int:
    from ..spec.scenario import PRESETS, get_scenario, load_scenario, scenario_to_toml

    if args.action == "show":
        sys.stdout.write(scenario_to_toml(get_scenario(args.name)))
        return 0
    if args.action == "validate":
        from ..sim.resolve import resolve

        sc = load_scenario(args.file)
        r = resolve(sc, base_dir=Path(args.file).resolve().parent, allow_outside_limits=args.allow_outside_limits)
        if not args.quiet:
            head = "".join(f"# derived from the robots: {k} = {v}\n" for k, v in r.derived.items())
            sys.stdout.write(head + scenario_to_toml(r.scenario))
        print(f"# {verdict_line(args.file, r)}")
        return 0
    if args.action == "new":
        return _new(args)
    if args.action == "list":
        for k, v in PRESETS.items():
            print(f"{k}\t{v.description}")
        return 0
    print("cac-design scenario: error: give an action (show, validate, list, new)", file=sys.stderr)
    return 2

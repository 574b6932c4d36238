"""The ``cac-design`` command line: parse, build a config, call the library, render.

Each sub-command lives in its own module of this package and provides
``add_parser(subparsers)`` and ``run(args) -> int``.  Exit codes: 0 done, 1 unexpected
failure, 2 bad input (one line naming the field), 3 a ``--check`` that failed.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import CacError, InputError, SolverError

#: sub-command name -> module (imported lazily so that ``cac-design lmi`` never loads SymPy)
COMMANDS: dict[str, tuple[str, str]] = {
    "derive": ("cac_design.cli.derive", "derive M, C, G, J and the regressors of a robot"),
    "lmi": ("cac_design.cli.lmi", "check the LMI of the Theorem / Proposition; delay margins; sweeps"),
    "simulate": ("cac_design.cli.simulate", "simulate the delayed master-slave loop"),
    "scenario": ("cac_design.cli.scenario", "show or validate simulation scenarios"),
    "reproduce": ("cac_design.cli.reproduce", "reproduce the paper end to end"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        self.exit(2, f"{self.prog}: error: {message}\n")



def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    parser = _Parser(prog="cac-design", description="Design and verify composite adaptive bilateral teleoperation "
                     "controllers over networks with time-varying delays.")
    parser.add_argument("--version", action="version", version=f"cac-design {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (modname, help_) in COMMANDS.items():
        if only is not None and name != only:
            continue
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
            continue
        p = sub.add_parser(name, help=help_, description=help_)
        mod.add_parser(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``cac-design``; returns the exit code (also callable from tests)."""
    argv = list(sys.argv[1:] if args is None else args)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(only=first if first in COMMANDS else None)
    try:
        ns = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or usage error (2)
        return int(exc.code or 0)
    if getattr(ns, "_run", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(ns._run(ns) or 0)
    except InputError as exc:
        print(f"cac-design {ns.command}: error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"cac-design {ns.command}: solver failure: {exc}", file=sys.stderr)
        return 1
    except CacError as exc:
        print(f"cac-design {ns.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``cac-design`` command line: parse, build a config, call the library, render.

Each sub-command lives in its own module of this package and provides
``add_parser(subparsers)`` and ``run(args) -> int``, and optionally ``flag_for(args, field)``,
which names the flag behind a library field (``"h_m"`` → ``"--hm"``).  The library raises
:class:`~cac_design.errors.InputError` in its own vocabulary; :func:`main` renames the field
to the command's flag (its ``flag_for``, else :data:`GENERIC_FLAGS`) and prints one line.
Exit codes: 0 done, 1 unexpected failure, 2 bad input (one line naming the field), 3 a
``--check`` that failed.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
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
    "batch": ("cac_design.cli.batch", "Monte-Carlo batches, worst-case delays, certified-vs-observed maps (Dask)"),
}


#: library field -> (flag, {library wording: CLI wording}) shared by every command
GENERIC_FLAGS: dict[str, tuple[str, dict[str, str]]] = {
    "out": ("--out", {"force=True": "--force"}),
    "cache_dir": ("--cache-dir", {}),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def as_cli_error(ns: argparse.Namespace, exc: InputError) -> InputError:
    """``exc`` with its library field renamed to the flag of the command in ``ns`` (unchanged if none)."""
    flag_for = getattr(ns, "_flag_for", None)
    flag = flag_for(ns, exc.field) if flag_for is not None else None
    generic_flag, wording = GENERIC_FLAGS.get(exc.field, (None, {}))
    flag = flag or generic_flag
    if flag is None:
        return exc
    reason = exc.reason
    for lib, cli in wording.items():
        reason = reason.replace(lib, cli)
    return InputError(flag, exc.value, reason)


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
        p.set_defaults(_run=mod.run, _flag_for=getattr(mod, "flag_for", None))
    return parser


class _StderrHandler(logging.Handler):
    """The library's log (e.g. "building ... / built ... in 12 s") on the current stderr, one line each."""

    def __init__(self, command: str):
        super().__init__(logging.INFO)
        self.command = command

    def emit(self, record: logging.LogRecord) -> None:
        print(f"cac-design {self.command}: {record.getMessage()}", file=sys.stderr, flush=True)


def _log_to_stderr(command: str) -> logging.Handler:
    log = logging.getLogger("cac_design")
    handler = _StderrHandler(command)
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler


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
    handler = _log_to_stderr(ns.command)
    try:
        return int(ns._run(ns) or 0)
    except InputError as exc:
        print(f"cac-design {ns.command}: error: {as_cli_error(ns, exc)}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"cac-design {ns.command}: solver failure: {exc}", file=sys.stderr)
        return 1
    except CacError as exc:
        print(f"cac-design {ns.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    finally:
        logging.getLogger("cac_design").removeHandler(handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``cac-design`` command line: parse, build a config, call the library, render.

Each sub-command lives in its own module of this package and provides
``add_parser(subparsers)`` and ``run(args) -> int``, and optionally ``flag_for(args, field)``,
which names the flag behind a library field (``"h_m"`` → ``"--hm"``).  The library raises
:class:`~cac_design.errors.InputError` in its own vocabulary; :func:`main` renames the field
to the command's flag (its ``flag_for``, else :data:`GENERIC_FLAGS`) and prints one line.
Exit codes: 0 done, 1 unexpected failure, 2 bad input (one line naming the field), 3 a
``--check`` that failed.  Nothing escapes :func:`main` as a traceback: an unexpected exception is one
line ``internal error: ...`` (exit 1; ``CAC_DESIGN_DEBUG=1`` adds the traceback), running out of memory
is one line too, and Python warnings are printed one line each.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import traceback
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from .._version import __version__
from ..errors import CacError, InputError, SolverError

#: sub-command name -> module (imported lazily so that ``cac-design lmi`` never loads SymPy)
COMMANDS: dict[str, tuple[str, str]] = {
    "derive": ("cac_design.cli.derive", "derive M, C, G, J and the regressors of a robot"),
    "lmi": ("cac_design.cli.lmi", "check the LMI of the Theorem / Proposition; delay margins; sweeps"),
    "simulate": ("cac_design.cli.simulate", "simulate the delayed master-slave loop"),
    "scenario": ("cac_design.cli.scenario", "show or validate simulation scenarios"),
    "reproduce": ("cac_design.cli.reproduce", "reproduce the paper end to end"),
    "batch": ("cac_design.cli.batch", "Monte-Carlo batches, worst-case delays, certified-vs-observed maps (Dask)"),
    "validate": ("cac_design.cli.validate", "run the controllers against MuJoCo arms through the delayed channel"),
    "design": ("cac_design.cli.design", "design the gains through the delayed loop: certified, within the limits"),
    "export": ("cac_design.cli.export", "export the proposed controller as self-contained C (per side, with a guard)"),
}


#: library field -> (flag, {library wording: CLI wording}) shared by every command
GENERIC_FLAGS: dict[str, tuple[str, dict[str, str]]] = {
    "out": ("--out", {"force=True": "--force"}),
    "cache_dir": ("--cache-dir", {}),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line naming the argument, exit code 2
        self.exit(2, f"{self.prog}: error: {_usage_message(message)}\n")


def _usage_message(message: str) -> str:
    """argparse's usage errors with the offending argument first, like every other error (``FIELD: reason``)."""
    message = " ".join(message.splitlines())
    for head, reason in (
        ("unrecognized arguments: ", "not an argument of this command"),
        ("the following arguments are required: ", "required"),
    ):
        if message.startswith(head):
            return f"{message[len(head) :]}: {reason}"
    if message.startswith("one of the arguments ") and message.endswith(" is required"):
        return f"{message[len('one of the arguments ') : -len(' is required')]}: one of them is required"
    return message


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
    parser = _Parser(
        prog="cac-design",
        description="Design and verify composite adaptive bilateral teleoperation "
        "controllers over networks with time-varying delays.",
    )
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


def _one_line(text: object, limit: int = 1000) -> str:
    """``text`` on one line (line breaks folded into spaces), at most ``limit`` characters."""
    line = " ".join(str(text).splitlines()).strip()
    return line if len(line) <= limit else line[: limit - 1] + "…"


def debug() -> bool:
    """``$CAC_DESIGN_DEBUG`` set to a true value: unexpected errors also print their traceback."""
    return os.environ.get("CAC_DESIGN_DEBUG", "").strip().lower() not in ("", "0", "false", "no")


@contextmanager
def _warnings_one_line(command: str) -> Iterator[None]:
    """Python warnings (e.g. numpy's RuntimeWarning) as one line each on stderr, each text once."""
    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        text = _one_line(f"{category.__name__}: {message}", 200)
        if text not in seen:
            seen.add(text)
            print(f"cac-design {command}: warning: {text}", file=sys.stderr, flush=True)

    old = warnings.showwarning
    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = old


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``cac-design``; returns the exit code (also callable from tests)."""
    argv = list(sys.argv[1:] if args is None else args)
    first = next((a for a in argv if not a.startswith("-")), None)
    command = first if first in COMMANDS else None
    try:
        parser = build_parser(only=command)
        try:
            ns = parser.parse_args(argv)
        except SystemExit as exc:  # argparse: --help (0) or usage error (2)
            return int(exc.code or 0) if isinstance(exc.code, (int, type(None))) else 2
    except Exception as exc:  # pragma: no cover - an import of the package itself failed
        return _internal(command or "", exc)
    if getattr(ns, "_run", None) is None:
        print(
            f"cac-design: error: COMMAND: required, one of {', '.join(COMMANDS)} (cac-design --help describes them)",
            file=sys.stderr,
        )
        return 2
    handler = _log_to_stderr(ns.command)
    try:
        with _warnings_one_line(ns.command):
            return int(ns._run(ns) or 0)
    except InputError as exc:
        print(f"cac-design {ns.command}: error: {_one_line(as_cli_error(ns, exc))}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"cac-design {ns.command}: solver failure: {_one_line(exc)}", file=sys.stderr)
        return 1
    except CacError as exc:
        print(f"cac-design {ns.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"cac-design {ns.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error of ours
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except MemoryError:
        print(
            f"cac-design {ns.command}: error: out of memory (the input asks for more than this machine has; "
            "see the README's limits)",
            file=sys.stderr,
        )
        return 1
    except OSError as exc:  # a file operation no check anticipated (e.g. a disk that filled up)
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"cac-design {ns.command}: error: {_one_line(exc.strerror or exc)}{where}", file=sys.stderr)
        if debug():
            traceback.print_exc()
        return 1
    except Exception as exc:
        return _internal(ns.command, exc)
    finally:
        logging.getLogger("cac_design").removeHandler(handler)


def _internal(command: str, exc: BaseException) -> int:
    """One line for an exception nothing anticipated (exit 1); the traceback only with ``CAC_DESIGN_DEBUG=1``."""
    prog = f"cac-design {command}".rstrip()
    print(
        f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc, 300)} (please report it; "
        "CAC_DESIGN_DEBUG=1 shows the traceback)",
        file=sys.stderr,
    )
    if debug():
        traceback.print_exception(exc)
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

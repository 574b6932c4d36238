"""Check the size of the package's functions: cyclomatic complexity ≤ 25 and ≤ 80 lines each.

Complexity is radon's (McCabe's count per function or method, ``radon.complexity.cc_visit``); length counts the
lines from the ``def`` to the function's last line, less its docstring (a numpydoc docstring with its Examples is
documentation, not code to hold in the head). Generated code and tests are not scanned.

Functions above either limit today are listed in ``known_complexity.json`` beside this script with their figures;
the check fails on a function above a limit that is not listed, on a listed one that grew, and on a listed one that
is gone or back within the limits (so the list only shrinks). Run::

    python tests/check_complexity.py            # the violations; exit 1 on a new, grown or stale one
    python tests/check_complexity.py --all      # every function above a limit, listed or not
    python tests/check_complexity.py --write    # rewrite the list from the code (after a function shrank)

``tests/test_layers.py`` runs the same check in the suite.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

from radon.complexity import cc_visit
from radon.visitors import Class, Function

ROOT = Path(__file__).resolve().parents[1] / "cac_design"
KNOWN_FILE = Path(__file__).resolve().parent / "known_complexity.json"

MAX_CC = 25
MAX_LINES = 80


def _functions(blocks: list) -> list[Function]:
    """Functions and methods of radon's blocks, classes (also nested ones) opened up, closures counted apart."""
    out: list[Function] = []
    for block in blocks:
        if isinstance(block, Class):
            out.extend(_functions([*block.methods, *block.inner_classes]))
        else:
            out.append(block)
            out.extend(_functions(list(block.closures)))
    return out


def _docstring_lines(text: str) -> dict[int, int]:
    """``{line of the def: lines of its docstring}`` for every function of a module."""
    out: dict[int, int] = {}
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                line = node.decorator_list[0].lineno if node.decorator_list else node.lineno
                out[node.lineno] = out[line] = (first.end_lineno or first.lineno) - first.lineno + 1
    return out


def measure(root: Path = ROOT) -> dict[str, tuple[int, int]]:
    """``{"path:Class.function": (complexity, lines)}`` of every function above a limit."""
    out: dict[str, tuple[int, int]] = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        text = path.read_text(encoding="utf-8")
        doc = _docstring_lines(text)
        for fn in _functions(cc_visit(text)):
            name = f"{fn.classname}.{fn.name}" if fn.classname else fn.name
            lines = fn.endline - fn.lineno + 1 - doc.get(fn.lineno, 0)
            if fn.complexity > MAX_CC or lines > MAX_LINES:
                out[f"{rel}:{name}"] = (fn.complexity, lines)
    return out


def load_known() -> dict[str, tuple[int, int]]:
    if not KNOWN_FILE.exists():
        return {}
    return {k: (int(v[0]), int(v[1])) for k, v in json.loads(KNOWN_FILE.read_text(encoding="utf-8")).items()}


def check(root: Path = ROOT) -> tuple[list[str], list[str]]:
    """``(problems, known)``: messages for new, grown and stale entries, and the listed functions still above."""
    found = measure(root)
    known = load_known()
    problems: list[str] = []
    for name, (cc, lines) in sorted(found.items()):
        if name not in known:
            problems.append(f"NEW    {name}: complexity {cc}, {lines} lines (limits {MAX_CC}, {MAX_LINES})")
        elif cc > known[name][0] or lines > known[name][1]:
            problems.append(f"GREW   {name}: complexity {known[name][0]} → {cc}, lines {known[name][1]} → {lines}")
    for name in sorted(set(known) - set(found)):
        problems.append(f"STALE  {name}: within the limits or gone; remove it (--write)")
    return problems, [f"known  {n}: complexity {v[0]}, {v[1]} lines" for n, v in sorted(found.items()) if n in known]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="print the listed functions too")
    parser.add_argument("--write", action="store_true", help="rewrite the list from the code")
    args = parser.parse_args(argv)
    if args.write:
        found = measure()
        rows = [f"  {json.dumps(k)}: [{v[0]}, {v[1]}]" for k, v in sorted(found.items())]
        KNOWN_FILE.write_text("{\n" + ",\n".join(rows) + "\n}\n", encoding="utf-8")
        print(f"complexity: {len(found)} function(s) above the limits written to {KNOWN_FILE.name}")
        return 0
    problems, known = check()
    for line in problems:
        print(line)
    if args.all:
        for line in known:
            print(line)
    print(f"complexity: {len(problems)} problem(s), {len(known)} listed function(s) above the limits")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

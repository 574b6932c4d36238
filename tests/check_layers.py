"""Check the package's layers at every import, module level and function level alike.

The order (DESIGN.md, "Third stage"), lowest first::

    errors/limits → io/progress/executors → spec → symbolic → codegen → analysis → sim → study/reproduction
    → design → deploy → validate → reporting → cli/reproduce → the package face (__init__, api)

A module may import from its own layer or below; SymPy only in spec, symbolic and codegen. The scan reads every
``import`` statement of ``cac_design/`` with :mod:`ast` (so imports inside functions count), resolves relative
imports, and compares the layers of importer and imported.

Imports that break the order today are listed in ``KNOWN`` with the reason they are still there; the check fails on
any violation not in the list, *and* on a listed one that has gone (so the list only shrinks). Run::

    python tests/check_layers.py            # prints the violations, exit 1 on a new or a stale one
    python tests/check_layers.py --all      # also prints the known ones

``tests/test_layers.py`` runs the same check in the suite.
"""

from __future__ import annotations

import argparse
import ast
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "cac_design"

#: layer rank of each top-level module or sub-package of ``cac_design`` (higher may import lower)
RANK: dict[str, int] = {
    "errors": 0,
    "limits": 0,
    "_lazy": 0,
    "_version": 0,
    "io": 1,
    "progress": 1,
    "executors": 1,
    "spec": 2,
    "symbolic": 3,
    "codegen": 4,
    "analysis": 5,
    "sim": 6,
    "study": 7,
    "reproduction": 7,
    "design": 8,
    "deploy": 9,
    "validate": 10,
    "reporting": 11,
    "cli": 12,
    "reproduce": 12,
    "__init__": 13,
    "api": 13,
}

#: the layers allowed to import SymPy
SYMPY_LAYERS = {"spec", "symbolic", "codegen"}


@dataclass(frozen=True, order=True)
class Violation:
    """One import that breaks the order: importer module, line, imported module and the rule."""

    module: str
    line: int
    target: str
    rule: str
    path: str = ""

    def key(self) -> tuple[str, str]:
        """Identity that survives line moves: importer and target (one entry covers repeats in that module)."""
        return (self.module, self.target)

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.rule}: imports {self.target}"


#: upward imports still present, keyed by (importer, imported top-level unit) with the reason; shrink only
KNOWN: dict[tuple[str, str], str] = {}


def _module_name(path: Path, root: Path = ROOT) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts)


def _unit(module: str) -> str:
    """The layer unit of a dotted module name inside the package (its first component)."""
    return module.split(".")[0]


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str | None:
    """The absolute dotted name (inside ``cac_design``, without the prefix) an ``ImportFrom`` refers to."""
    if node.level == 0:
        name = node.module or ""
        if name == "cac_design":
            return "__init__"
        if name.startswith("cac_design."):
            return name[len("cac_design.") :]
        return None
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    up = node.level - 1
    if up > len(base):
        return None
    base = base[: len(base) - up] if up else base
    tail = [node.module] if node.module else []
    full = ".".join([*base, *tail])
    return full or "__init__"


def _targets(module: str, is_package: bool, node: ast.AST) -> list[str]:
    """Package-internal modules one import statement refers to (``from . import x`` names ``x``)."""
    out: list[str] = []
    if isinstance(node, ast.Import):
        for alias in node.names:
            if alias.name == "cac_design":
                out.append("__init__")
            elif alias.name.startswith("cac_design."):
                out.append(alias.name[len("cac_design.") :])
    elif isinstance(node, ast.ImportFrom):
        full = _resolve(module, is_package, node)
        if full is None:
            return out
        if full == "__init__":
            # `from cac_design import x` / `from .. import x` at the top: x is a unit of its own when it is one
            for alias in node.names:
                out.append(alias.name if alias.name in RANK else "__init__")
        else:
            out.append(full)
    return out


def _imports_sympy(node: ast.AST) -> bool:
    if isinstance(node, ast.Import):
        return any(a.name == "sympy" or a.name.startswith("sympy.") for a in node.names)
    if isinstance(node, ast.ImportFrom):
        return node.level == 0 and (node.module or "").split(".")[0] == "sympy"
    return False


def scan(root: Path = ROOT) -> list[Violation]:
    """Every import in the package that breaks the layer order or the SymPy rule."""
    found: list[Violation] = []
    for path in sorted(root.rglob("*.py")):
        module = _module_name(path, root)
        is_package = path.name == "__init__.py"
        if is_package:
            module = module[: -len(".__init__")] if module.endswith(".__init__") else module
        unit = _unit(module)
        rel = f"cac_design/{path.relative_to(root).as_posix()}"
        if unit not in RANK:
            found.append(Violation(module, 1, unit, "module outside the layer table", rel))
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            if _imports_sympy(node) and unit not in SYMPY_LAYERS:
                found.append(Violation(module, node.lineno, "sympy", "SymPy outside spec/symbolic/codegen", rel))
            for target in _targets(module, is_package, node):
                tunit = _unit(target)
                if tunit not in RANK:
                    continue
                if RANK[tunit] > RANK[unit]:
                    found.append(Violation(module, node.lineno, tunit, f"upward ({unit} → {tunit})", rel))
    return found


def check(root: Path = ROOT) -> tuple[list[Violation], list[tuple[str, str]], list[Violation]]:
    """``(new, stale, known)``: violations not in ``KNOWN``, ``KNOWN`` entries no longer found, the known ones."""
    found = scan(root)
    keys = {v.key() for v in found}
    new = [v for v in found if v.key() not in KNOWN]
    known = [v for v in found if v.key() in KNOWN]
    stale = sorted(k for k in KNOWN if k not in keys)
    return new, stale, known


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="print the known violations too")
    args = parser.parse_args(argv)
    new, stale, known = check()
    for v in new:
        print(f"NEW    {v}")
    for mod, target in stale:
        print(f"STALE  KNOWN entry ({mod!r}, {target!r}) no longer occurs: remove it")
    if args.all:
        for v in known:
            print(f"known  {v}  [{KNOWN[v.key()]}]")
    print(f"layers: {len(new)} new, {len(stale)} stale, {len(known)} known violation(s)")
    return 1 if new or stale else 0


if __name__ == "__main__":
    sys.exit(main())

"""Write a benchmark's printed figures into the documentation, between markers, so the tables cannot drift.

A page holds a block per benchmark::

    <!-- bench:export-step -->
    ... (written by this script: the command, when and at what load, then the table it printed) ...
    <!-- /bench:export-step -->

and ``BLOCKS`` below says which command fills it. Run::

    python tests/benchdocs.py export-step        # one block: runs its command, rewrites the block
    python tests/benchdocs.py --all              # every block (minutes: each runs its benchmark)
    python tests/benchdocs.py --list             # the blocks, their pages and commands

The command's Markdown table rows (lines starting with ``|``) become the block's table; its other lines are kept
under it as notes. The page is rewritten atomically; a page without the block's markers is an error.
"""

from __future__ import annotations

import argparse
import datetime
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: block name -> (page, command run from the repository root)
BLOCKS: dict[str, tuple[str, list[str]]] = {
    "export-step": (
        "docs/howto/export.md",
        [sys.executable, "tests/bench_export.py", "step", "--scenarios", "A", "so101", "ur5"],
    ),
    "cold-A": ("docs/benchmarks.md", [sys.executable, "tests/bench_cold.py", "--runs", "7", "--second", "scenario A"]),
}


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"


def render(name: str, command: list[str], output: str, when: str, load: str) -> str:
    """The block's Markdown: provenance, the table rows, the other lines as notes."""
    shown = " ".join(["python", *command[1:]]) if command and command[0] == sys.executable else " ".join(command)
    rows = [ln for ln in output.splitlines() if ln.startswith("|")]
    notes = [ln.strip() for ln in output.splitlines() if ln.strip() and not ln.startswith("|")]
    head = f"*Written by `python tests/benchdocs.py {name}`: `{shown}`, {when}, load average {load} before the run.*"
    parts = [head, ""]
    if rows:
        parts += [*rows, ""]
    if notes:
        parts += ["```text", *notes, "```", ""]
    return "\n".join(parts)


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block ``name``'s content replaced by ``body`` (markers kept); ValueError without them."""
    start, end = _markers(name)
    pat = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    if not pat.search(text):
        raise ValueError(f"no block {name!r}: the page needs the lines {start} and {end}")
    return pat.sub(lambda _: f"{start}\n{body.rstrip()}\n{end}", text, count=1)


def write_page(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def update(name: str) -> None:
    page, command = BLOCKS[name]
    path = ROOT / page
    text = path.read_text(encoding="utf-8")
    replace_block(text, name, "")  # the markers exist before minutes of benchmarking
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    when = datetime.date.today().isoformat()
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, check=True).stdout
    write_page(path, replace_block(path.read_text(encoding="utf-8"), name, render(name, command, out, when, load)))
    print(f"{page}: block {name} rewritten")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="blocks to rewrite")
    ap.add_argument("--all", action="store_true", help="rewrite every block")
    ap.add_argument("--list", action="store_true", help="list the blocks")
    args = ap.parse_args(argv)
    if args.list:
        for n, (page, cmd) in BLOCKS.items():
            print(f"{n}: {page}: {' '.join(cmd[1:])}")
        return 0
    names = list(BLOCKS) if args.all else args.names
    unknown = [n for n in names if n not in BLOCKS]
    if unknown or not names:
        print(f"benchdocs: name blocks to rewrite ({', '.join(BLOCKS)}) or --all", file=sys.stderr)
        return 2
    for n in names:
        update(n)
    return 0


if __name__ == "__main__":
    sys.exit(main())

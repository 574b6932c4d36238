"""Write a benchmark's printed figures into the documentation, between markers, so the tables cannot drift.

A page holds a block per benchmark::

    <!-- bench:export-step -->
    ... (written by this script: the command, when and at what load, then the table it printed) ...
    <!-- /bench:export-step -->

and ``BLOCKS`` below says which command fills it. Run::

    python tests/benchdocs.py export-step        # one block: runs its command, rewrites the block
    python tests/benchdocs.py --all              # every block (minutes: each runs its benchmark)
    python tests/benchdocs.py --list             # the blocks, their pages and commands
    python tests/benchdocs.py design --light     # the lighter variant of an expensive block (named in the block)

The command's output is written in order: its Markdown tables (lines starting with ``|``) as tables, its other
lines as notes between them.  The block starts with the command that wrote it, the date and the load average. The page is rewritten atomically; a page without the block's markers is an error.
"""

from __future__ import annotations

import argparse
import datetime
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Block:
    """A benchmark's block: its page, the command that writes it, and (for the expensive ones) a lighter variant."""

    page: str
    command: list[str]
    light: list[str] | None = None  # ``--light``: what to run when the full command is too slow for now


def _bench(script: str, *args: str) -> list[str]:
    return [sys.executable, f"tests/{script}", *args]


_B = "docs/benchmarks.md"
#: block name -> its page and commands (run from the repository root, ``PYTHONPATH`` set to it)
BLOCKS: dict[str, Block] = {
    "derive": Block(_B, _bench("bench_derive.py", "--runs", "3"), _bench("bench_derive.py", "--runs", "1")),
    "pinocchio": Block(
        _B, _bench("bench_pinocchio.py", "--repeat", "5"), _bench("bench_pinocchio.py", "--repeat", "3", "--no-cpp")
    ),
    "lmi": Block(_B, _bench("bench_lmi.py", "--runs", "3"), _bench("bench_lmi.py", "--quick")),
    "study-batch": Block(
        _B,
        _bench("bench_study.py", "batch", "--runs", "256", "--workers", "2", "--repeats", "3"),
        _bench("bench_study.py", "batch", "--runs", "256", "--workers", "2", "--repeats", "1"),
    ),
    "study-scaling": Block(
        _B,
        _bench("bench_study.py", "scaling", "--runs", "128", "--workers", "1", "2", "--repeats", "3"),
        _bench("bench_study.py", "scaling", "--runs", "128", "--workers", "1", "2", "--repeats", "1"),
    ),
    "study-map": Block(
        _B,
        _bench("bench_study.py", "map", "--n", "20", "--workers", "2"),
        _bench("bench_study.py", "map", "--n", "8", "--workers", "2"),
    ),
    "sim-table": Block(
        _B,
        _bench("bench_sim.py", "table", "--n", "2", "3", "4", "6", "--repeats", "3"),
        _bench("bench_sim.py", "table", "--n", "2", "3", "4", "--repeats", "3"),
    ),
    "sim-robots": Block(_B, _bench("bench_sim.py", "robots", "--scenarios", "so101", "ur5", "--repeats", "3")),
    "sim-accuracy": Block(_B, _bench("bench_sim.py", "accuracy")),
    "sim-paper": Block(_B, _bench("bench_sim.py", "paper", "--repeats", "5", "--jitcdde")),
    "sim-command": Block(_B, _bench("bench_sim.py", "command", "--repeats", "5")),
    "sim-warm": Block(_B, _bench("bench_sim.py", "warm", "--repeats", "5")),
    "cold": Block(
        _B, _bench("bench_cold.py", "--runs", "3", "--second"), _bench("bench_cold.py", "--runs", "1", "--second")
    ),
    "cold-A": Block(_B, _bench("bench_cold.py", "--runs", "7", "--second", "scenario A")),
    "bounds": Block("docs/explanation/bounds.md", _bench("bench_bounds.py")),
    "design": Block(
        "docs/howto/design.md", _bench("bench_design.py", "A", "B", "--force-weight"), _bench("bench_design.py", "A")
    ),
    "export-step": Block("docs/howto/export.md", _bench("bench_export.py", "step", "--scenarios", "A", "so101", "ur5")),
    "export-rates": Block(
        "docs/howto/export.md",
        _bench("bench_export.py", "rates", "--scenarios", "A", "--rates", "250", "500", "1000", "2000", "4000"),
    ),
    "export-rates-b": Block(
        "docs/howto/export.md",
        _bench("bench_export.py", "rates", "--scenarios", "B", "--rates", "2000", "4000", "8000", "--horizon", "10"),
    ),
    "export-rates-k20": Block(
        "docs/howto/export.md",
        _bench(
            "bench_export.py", "rates", "--scenarios", "A", "--k", "20", "--rates", "250", "500", "1000", "2000", "4000"
        ),
    ),
    "export-rates-ur5": Block(
        "docs/howto/export.md",
        _bench("bench_export.py", "rates", "--scenarios", "ur5", "--rates", "4000", "8000", "--horizon", "1.5"),
    ),
    "validate": Block(
        "docs/howto/validate.md",
        _bench("bench_validate.py", "--rate", "1000", "4000", "--repeat", "3"),
        _bench("bench_validate.py", "--rate", "1000", "4000", "--repeat", "1"),
    ),
}


def shown(command: list[str]) -> str:
    """``command`` as a reader types it (``python`` for this interpreter)."""
    return " ".join(["python", *command[1:]]) if command and command[0] == sys.executable else " ".join(command)


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"


def render(
    name: str,
    command: list[str],
    output: str,
    when: str,
    load: str,
    full: list[str] | None = None,
    load_after: str | None = None,
) -> str:
    """The block's Markdown: provenance, then the output in order — its tables as tables, its other lines as notes.

    ``full``: the block's full command when ``command`` is its lighter variant (the provenance names both);
    ``load_after``: the load average when it finished (other work on the machine inflates the seconds).
    """
    if full is None:
        head = f"*Written by `python tests/benchdocs.py {name}`: `{shown(command)}`"
    else:
        head = (
            f"*Written by `python tests/benchdocs.py {name} --light`: `{shown(command)}`, a lighter variant of "
            f"`{shown(full)}` (which `python tests/benchdocs.py {name}` runs)"
        )
    after = "" if load_after is None else f", {load_after} after"
    parts = [f"{head}, {when}, load average (1, 5, 15 min) {load} before the run{after}.*", ""]
    lines = [ln.rstrip() for ln in output.splitlines() if ln.strip()]
    k = 0
    while k < len(lines):
        table = lines[k].startswith("|")
        run = []
        while k < len(lines) and lines[k].startswith("|") == table:
            run.append(lines[k] if table else lines[k].strip())
            k += 1
        parts += [*run, ""] if table else ["```text", *run, "```", ""]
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


def update(name: str, light: bool = False) -> None:
    block = BLOCKS[name]
    if light and block.light is None:
        raise SystemExit(f"benchdocs: block {name} has no lighter variant")
    command = block.light if light else block.command
    path = ROOT / block.page
    text = path.read_text(encoding="utf-8")
    replace_block(text, name, "")  # the markers exist before minutes of benchmarking
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    when = datetime.date.today().isoformat()
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(f"benchdocs: {shown(command)}: exit {run.returncode}\n{run.stderr[-3000:]}")
    after = " ".join(f"{x:.2f}" for x in os.getloadavg())
    body = render(name, command, run.stdout, when, load, full=block.command if light else None, load_after=after)
    write_page(path, replace_block(path.read_text(encoding="utf-8"), name, body))
    print(f"{block.page}: block {name} rewritten", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="blocks to rewrite")
    ap.add_argument("--all", action="store_true", help="rewrite every block")
    ap.add_argument("--list", action="store_true", help="list the blocks")
    ap.add_argument("--light", action="store_true", help="run the lighter variant where a block has one")
    args = ap.parse_args(argv)
    if args.list:
        for n, b in BLOCKS.items():
            print(f"{n}: {b.page}: {shown(b.command)}" + (f" (--light: {shown(b.light)})" if b.light else ""))
        return 0
    names = list(BLOCKS) if args.all else args.names
    unknown = [n for n in names if n not in BLOCKS]
    if unknown or not names:
        print(f"benchdocs: name blocks to rewrite ({', '.join(BLOCKS)}) or --all", file=sys.stderr)
        return 2
    for n in names:
        update(n, light=args.light and BLOCKS[n].light is not None)
    return 0


if __name__ == "__main__":
    sys.exit(main())

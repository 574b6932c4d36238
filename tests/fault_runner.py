"""The command line with a run held at a known point: ``python fault_runner.py POINT GATE ARGS...``.

tests/test_faults.py starts its held runs through this script instead of ``cac-design ARGS...``.  Before it calls
:func:`cac_design.cli.main` with ``ARGS``, it wraps one library function so that the run waits (at most ten
minutes) at ``POINT`` until the file ``GATE`` exists; the test kills the run there (SIGKILL) or releases it by
creating the file.  The library itself carries no test hook.  The points:

``staged``
    An output set's staging directory holds the whole set and its commit has not begun (the wait follows
    :func:`cac_design.io._files_below` in :meth:`cac_design.io.OutputSet.commit`, before the commit takes the
    output directory's lock).
``commit``
    After each file a commit moves into the output directory (the commit's :func:`cac_design.io._move_into` is
    run one file at a time, with the wait after each; the roll-forward of another run's commit does not wait).
``build``
    A cache build directory exists and holds its owner's lock (the wait follows
    :func:`cac_design.codegen.cache.begin` when it returns a cache directory).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

POINTS = ("staged", "commit", "build")
#: the longest a held run waits for its gate (then it goes on)
WAIT_S = 600.0


def wait_for(gate: str) -> None:
    """Return once the file ``gate`` exists (or after :data:`WAIT_S` seconds)."""
    t_end = time.monotonic() + WAIT_S
    while not os.path.exists(gate) and time.monotonic() < t_end:
        time.sleep(0.01)


def hold(point: str, gate: str) -> None:
    """Wrap the library function of ``point`` (one of :data:`POINTS`) so that the run waits there for ``gate``."""
    from cac_design import io
    from cac_design.codegen import cache

    if point == "staged":
        files_below = io._files_below

        def staged(root: Path) -> list[str]:
            files = files_below(root)
            wait_for(gate)
            return files

        io._files_below = staged  # called by OutputSet.commit only, once the staging directory is written
    elif point == "commit":
        files_below, move_into = io._files_below, io._move_into
        committing: list[Path] = []

        def listed(root: Path) -> list[str]:
            committing.append(root)  # the staging directory that this run's commit moves from
            return files_below(root)

        def moved(src_root: Path, rel: Sequence[str], dst_root: Path) -> None:
            if src_root not in committing:
                move_into(src_root, rel, dst_root)
                return
            for name in rel:
                move_into(src_root, [name], dst_root)
                wait_for(gate)

        io._files_below, io._move_into = listed, moved
    elif point == "build":
        begin: Callable[..., tuple[Path, bool]] = cache.begin

        def begun(*args: Any, **kwargs: Any) -> tuple[Path, bool]:
            tmp, cached = begin(*args, **kwargs)
            if cached:
                wait_for(gate)
            return tmp, cached

        cache.begin = begun  # looked up on the module by its callers (the cache's own entry builder, sim.blocks)
    else:
        raise SystemExit(f"fault_runner: unknown point {point!r} (one of {', '.join(POINTS)})")


def main(argv: Sequence[str]) -> int:
    if len(argv) < 2:
        raise SystemExit("usage: fault_runner.py POINT GATE ARGS...")
    hold(argv[0], argv[1])
    from cac_design.cli import main as cli_main

    return cli_main(list(argv[2:]))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

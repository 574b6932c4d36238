"""Regenerate the certificates shipped for the built-in arms: ``python tests/regen_bounds.py [ROBOT ...]``.

For each robot (default: scara, so101, ur5, panda) the three guaranteed bounds are searched afresh with the
default effort and settings (:func:`cac_design.symbolic.spatial_certify.spatial_bound` with
:data:`cac_design.symbolic.spatial_bounds.SETTINGS`, no cache, no time cap) and written to
``cac_design/data/bounds/ROBOT.json`` with the SHA-256 of the canonical spec they hold for, the package version and
the seconds each took.  The box counts (in each method text) are deterministic, so a regenerated file differs
from the committed one only in its seconds unless the search or the robot changed; ``--check`` compares the
values and methods with the committed files instead of writing them (exit 1 on a difference).

Each bound's record carries the partition that proved it (:mod:`cac_design.symbolic.partition`), which the
package re-checks at load instead of searching (:func:`cac_design.codegen.bounds.verify_shipped`).  ``--workers N``
evaluates the boxes on N processes (the same numbers).  Measured with ``--workers 2`` on the shared 2-core machine
(load 6–8): the UR5's three bounds 215 s CPU (ρ^m 20 s, ρ^M 5 s, c 190 s); the Panda's ρ^m 550 s CPU, ρ^M 57 s.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from cac_design import __version__
from cac_design.codegen.bounds import QUANTITIES, spec_digest
from cac_design.spec.robot import load_robot
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_certify import spatial_bound

OUT = Path(__file__).resolve().parent.parent / "cac_design" / "data" / "bounds"
ROBOTS = ("scara", "so101", "ur5", "panda")


def shipped_record(name: str, bounds: dict, seconds: dict) -> dict:
    """The JSON object of one shipped file (what :func:`cac_design.codegen.bounds.shipped_bounds` reads)."""
    spec = load_robot(name)
    return {
        "robot": name,
        "spec_sha256": spec_digest(spec.canonical()),
        "version": __version__,
        "command": f"python tests/regen_bounds.py {name}",
        "bounds": {
            q: {
                "value": b.value,
                "exact": b.exact,
                "method": b.method,
                "attained": b.attained,
                "guaranteed": b.guaranteed,
                "version": __version__,
                "effort": "default effort",
                "seconds": round(seconds[q], 1),
                "proof": b.proof,
            }
            for q, b in bounds.items()
        },
    }


def cpu_seconds() -> float:
    """CPU seconds of this process and its finished children (the box workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def search(name: str, workers: int | None = None) -> tuple[dict, dict]:
    model = derive(name)
    bounds, seconds = {}, {}
    for q in QUANTITIES:
        t, c = time.perf_counter(), cpu_seconds()
        bounds[q] = spatial_bound(model, q, workers=workers)
        seconds[q] = time.perf_counter() - t
        print(
            f"{name} {q} = {bounds[q].value:.6g} ({'guaranteed' if bounds[q].guaranteed else 'NOT guaranteed'}) "
            f"in {seconds[q]:.1f} s wall, {cpu_seconds() - c:.1f} s CPU",
            flush=True,
        )
    return bounds, seconds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=list(ROBOTS))
    ap.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    ap.add_argument("--workers", type=int, default=None, help="processes for the boxes (the same numbers as serial)")
    args = ap.parse_args(argv)
    bad = 0
    for name in args.robots:
        rec = shipped_record(name, *search(name, args.workers))
        path = OUT / f"{name}.json"
        if args.check:
            old = json.loads(path.read_text(encoding="utf-8"))
            for q in QUANTITIES:
                a, b = old["bounds"][q], rec["bounds"][q]
                same = all(a[k] == b[k] for k in ("value", "method", "attained", "guaranteed"))
                print(f"{name} {q}: {'same' if same else 'CHANGED'}")
                bad += not same
            continue
        OUT.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8")
        tmp.replace(path)
        print(f"wrote {path.name}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

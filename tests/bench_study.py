"""Study benchmarks: a 256-run Monte-Carlo batch from an empty cache, scaling with workers, a 20 × 20 map.

Run (each prints a table; wall times are medians over ``--repeats`` runs; a quiet machine is recommended —
other work on the machine inflates them)::

    python tests/bench_study.py batch   [--runs 256] [--workers 2] [--repeats 3]
    python tests/bench_study.py scaling [--runs 128] [--workers 1 2] [--repeats 3]
    python tests/bench_study.py map     [--n 20] [--workers 2]

``batch``: ``cac-design batch runs --scenario A --runs 256 --params 0.2`` (random smooth delays in the paper's
box (h_i, d_i) and ±20 % masses) in a fresh process with an empty code cache, so the wall time includes
Python's start, deriving the models, generating and compiling the kernels and the engine, starting the Dask
LocalCluster, the runs and writing the outputs.  Goal: ≤ 30 s on a 2-core machine.
``scaling``: the same batch with a warm cache, serial and on 1, 2, … workers: the whole command's wall time and
the runs alone (from ``batch.json``), with the speed-up over one worker.
``map``: ``cac-design batch map --scenario A --sweep h=0.1:3:N --sweep d=0:0.95:N`` (the paper pair, the map's
default search) from a warm cache.  Goal for N = 20: ≤ 10 minutes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = [sys.executable, "-c", "import sys; from cac_design.cli import main; sys.exit(main())"]


def run_cli(args: list[str], cache: str) -> tuple[float, dict]:
    """Wall time of one command in a fresh process, and its --json summary."""
    env = dict(os.environ, CAC_DESIGN_CACHE=cache)
    t0 = time.perf_counter()
    p = subprocess.run(CLI + args + ["--json"], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(args)}\n{p.stderr}")
    return wall, json.loads(p.stdout)


def batch_args(runs: int, out: str, workers: int | None) -> list[str]:
    ex = ["--serial"] if workers is None else ["--workers", str(workers)]
    return [
        "batch",
        "runs",
        "--scenario",
        "A",
        "--runs",
        str(runs),
        "--params",
        "0.2",
        "--no-figures",
        "--out",
        out,
        "--force",
        *ex,
    ]


def bench_batch(a: argparse.Namespace) -> None:
    walls = []
    print(f"batch: {a.runs} runs of Scenario A, random delays + ±20 % masses, {a.workers} workers, empty cache")
    print("| run | wall (s) | plan (s) | build (s) | cluster start (s) | runs (s) | behaviour |")
    print("|---|---|---|---|---|---|---|")
    for k in range(a.repeats):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            wall, summary = run_cli(batch_args(a.runs, out, a.workers), cache)
            meta = json.loads((Path(out) / "batch.json").read_text())["meta"]
        walls.append(wall)
        ts = meta["timing_s"]
        behaviour = ", ".join(f"{key} {v}" for key, v in summary["behaviour"].items())
        print(
            f"| {k + 1} | {wall:.2f} | {ts['plan']:.2f} | {ts['build']:.2f} | {ts['executor_start']:.2f} "
            f"| {ts['runs']:.2f} | {behaviour} |",
            flush=True,
        )
    print(f"| **median** | **{statistics.median(walls):.2f}** (goal ≤ 30 s) | | | | | |")


def burn(seconds: float) -> int:
    """Spin for ``seconds`` of CPU time (a calibration task)."""
    t, x = time.process_time(), 0
    while time.process_time() - t < seconds:
        x += 1
    return x


def calibrate(workers: list[int]) -> dict[int, float]:
    """Wall time of 8 tasks of 0.5 s CPU on each number of workers: what the machine gives right now (a quiet
    2-core machine: 4 s on one worker, 2 s on two)."""
    from cac_design.executors import DaskExecutor

    out = {}
    for w in workers:
        with DaskExecutor(workers=w) as ex:
            ex.map(burn, [(0.01,)] * 4)
            t0 = time.perf_counter()
            ex.map(burn, [(0.5,)] * 8)
            out[w] = time.perf_counter() - t0
    return out


def _executor_name(workers: int | None) -> str:
    return "serial, in process" if workers is None else f"Dask, {workers} worker{'s' if workers > 1 else ''}"


def bench_scaling(a: argparse.Namespace) -> None:
    cal = calibrate(list(a.workers))
    print(
        "calibration (8 tasks x 0.5 s CPU): " + ", ".join(f"{w} worker(s) {t:.2f} s" for w, t in cal.items()),
        flush=True,
    )
    print(f"scaling: {a.runs} runs of Scenario A (random delays, ±20 % masses), warm cache, medians of {a.repeats}")
    with tempfile.TemporaryDirectory() as cache:
        with tempfile.TemporaryDirectory() as out:  # warm the cache once
            run_cli(batch_args(4, out, None), cache)
        rows = []
        for w in [None] + list(a.workers):
            walls, runs = [], []
            for _ in range(a.repeats):
                with tempfile.TemporaryDirectory() as out:
                    wall, _ = run_cli(batch_args(a.runs, out, w), cache)
                    meta = json.loads((Path(out) / "batch.json").read_text())["meta"]
                walls.append(wall)
                runs.append(meta["timing_s"]["runs"])
            rows.append((_executor_name(w), statistics.median(walls), statistics.median(runs)))
    one = next((r for r in rows if r[0] == "Dask, 1 worker"), rows[0])
    print("| executor | wall (s) | runs (s) | runs/s | speed-up over one worker |")
    print("|---|---|---|---|---|")
    for name, wall, r in rows:
        print(f"| {name} | {wall:.2f} | {r:.2f} | {a.runs / r:.1f} | {one[2] / r:.2f} |")


def bench_map(a: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory() as cache:
        with tempfile.TemporaryDirectory() as out:  # warm the cache once
            run_cli(batch_args(2, out, None), cache)
        with tempfile.TemporaryDirectory() as out:
            args = [
                "batch",
                "map",
                "--scenario",
                "A",
                "--sweep",
                f"h=0.1:3:{a.n}",
                "--sweep",
                f"d=0:0.95:{a.n}",
                "--workers",
                str(a.workers),
                "--no-figures",
                "--out",
                out,
                "--force",
            ]
            wall, summary = run_cli(args, cache)
    counts = ", ".join(f"{k} {v}" for k, v in summary["counts"].items())
    print("| map | workers | wall (s) | simulations | points | goal |")
    print("|---|---|---|---|---|---|")
    print(
        f"| {a.n} × {a.n}, h = 0.1…3, d = 0…0.95 | {a.workers} | {wall:.1f} | {summary['evaluations']} | {counts} "
        "| ≤ 600 s for 20 × 20 |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    b = sub.add_parser("batch")
    b.add_argument("--runs", type=int, default=256)
    b.add_argument("--workers", type=int, default=2)
    b.add_argument("--repeats", type=int, default=3)
    s = sub.add_parser("scaling")
    s.add_argument("--runs", type=int, default=128)
    s.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    s.add_argument("--repeats", type=int, default=3)
    m = sub.add_parser("map")
    m.add_argument("--n", type=int, default=20)
    m.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    {"batch": bench_batch, "scaling": bench_scaling, "map": bench_map}[a.what](a)


if __name__ == "__main__":
    main()

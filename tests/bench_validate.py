"""Benchmark: 20 s of the UR5 pair at 1 kHz control (exported controllers, MuJoCo at 0.5 ms) against real time.

Run: ``python tests/bench_validate.py [--horizon 20] [--rate 1000 4000] [--repeat 3] [--controllers exported|reference]``;
prints a Markdown table, a row per control rate: the medians over the runs of the wall time and the CPU time of the
MuJoCo loop and its real-time factors (simulated seconds per wall or CPU second; > 1 is faster than real time; the
loop is single-threaded, so its CPU time is its time on one core), the sampled loop's stability number, and whether
the run stayed finite.  The controllers are exported once per rate (into a temporary directory, or under
``--export-dir``) and reused by the repeats; each run also integrates our model plant, which is not timed here.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import cac_design as cd


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="ur5")
    ap.add_argument("--horizon", type=float, default=20.0)
    ap.add_argument("--rate", type=float, nargs="+", default=[1000.0], help="control rates (Hz), a row each")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--controllers", default="exported")
    ap.add_argument("--export-dir", default=None)
    a = ap.parse_args()
    print(
        f"{a.scenario} pair, {a.horizon:g} s simulated ({a.controllers} controllers); the MuJoCo loop's time, "
        f"medians of {a.repeat} run(s); real-time factor = simulated s per wall or CPU s"
    )
    print(
        "| control rate | MuJoCo step (ms) | MuJoCo loop, wall (s) | MuJoCo loop, CPU (s) | real-time factor, CPU | real-time factor, wall "
        "| K Δt/λ_min(M) (stable below 2) | tracking RMS (rad) | simulated to (s) | failure |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bench-validate-") as tmp:
        for rate in a.rate:
            runs = []
            for _ in range(a.repeat):
                exp = str(Path(a.export_dir or tmp) / f"r{rate:g}")
                res = cd.validate_mujoco(
                    a.scenario, rate=rate, horizon=a.horizon, controllers=a.controllers, export_dir=exp
                )
                runs.append(res)
            med = statistics.median
            ms = [r.summary["mujoco_run"] for r in runs]
            last = runs[-1].summary
            kdt = last["sampled_stability"]["slave"]["K_dt_over_lambda_min_M"]
            print(
                f"| {rate:g} Hz | {1e3 * last['mujoco']['timestep']:g} | {med(m['wall_s'] for m in ms):.2f} | {med(m['cpu_s'] for m in ms):.2f} "
                f"| {med(m['real_time_factor_cpu'] for m in ms):.2f} | {med(m['real_time_factor'] for m in ms):.2f} "
                f"| {kdt:.3g} | {ms[-1]['tracking_rms']:.3g} | {ms[-1]['t_final']:.4g} | {ms[-1]['failure'] or 'none'} |",
                flush=True,
            )


if __name__ == "__main__":
    main()

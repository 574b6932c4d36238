"""Benchmark: 20 s of the UR5 pair at 1 kHz control (exported controllers, MuJoCo at 0.5 ms) against real time.

Run: ``python tests/bench_validate.py [--horizon 20] [--rate 1000] [--repeat 3] [--controllers exported|reference]``;
prints, per run and as medians, the wall time and the CPU time of the MuJoCo loop and its real-time factors
(simulated seconds per wall or CPU second; > 1 is faster than real time; the loop is single-threaded, so its CPU
time is its time on one core), and whether the run stayed finite.  The controllers are exported once (into a
temporary directory, or ``--export-dir``) and reused by the repeats; each run also integrates our model plant,
which is not timed here.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import cac_design as cd


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="ur5")
    ap.add_argument("--horizon", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--controllers", default="exported")
    ap.add_argument("--export-dir", default=None)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-validate-") as tmp:
        exp = a.export_dir or tmp
        walls, cpus = [], []
        for i in range(a.repeat):
            t0 = time.perf_counter()
            res = cd.validate_mujoco(
                a.scenario, rate=a.rate, horizon=a.horizon, controllers=a.controllers, export_dir=exp
            )
            m = res.summary["mujoco_run"]
            walls.append(m["real_time_factor"])
            cpus.append(m["real_time_factor_cpu"])
            print(
                f"run {i + 1}: {a.scenario}, {a.horizon:g} s at {a.rate:g} Hz ({a.controllers}): MuJoCo loop "
                f"{m['wall_s']:.2f} s wall, {m['cpu_s']:.2f} s CPU (real-time factor {m['real_time_factor']:.2f} "
                f"wall, {m['real_time_factor_cpu']:.2f} CPU); simulated to {m['t_final']:.4g} s, failure: "
                f"{m['failure'] or 'none'}; tracking RMS {m['tracking_rms']:.3g} rad; "
                f"K dt/lambda_min(M) = {res.summary['sampled_stability']['slave']['K_dt_over_lambda_min_M']:.3g} "
                f"(stable below 2); whole call {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
        print(
            f"median real-time factor over {a.repeat} run(s): {statistics.median(walls):.2f} wall, "
            f"{statistics.median(cpus):.2f} CPU"
        )


if __name__ == "__main__":
    main()

"""Benchmark: 20 s of the UR5 pair at 1 kHz control (exported controllers, MuJoCo at 0.5 ms) against real time.

Run: ``python tests/bench_validate.py [--horizon 20] [--controllers exported|reference]``; prints the wall time
and the CPU time of the MuJoCo loop and its real-time factors (simulated seconds per wall or CPU second; > 1 is
faster than real time; the loop is single-threaded, so its CPU time is its time on one core).
"""

from __future__ import annotations

import argparse
import time

import cac_design as cd


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="ur5")
    ap.add_argument("--horizon", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--controllers", default="exported")
    a = ap.parse_args()
    t0 = time.perf_counter()
    res = cd.validate_mujoco(a.scenario, rate=a.rate, horizon=a.horizon, controllers=a.controllers)
    m = res.summary["mujoco_run"]
    print(f"{a.scenario}: {a.horizon:g} s at {a.rate:g} Hz ({a.controllers}): MuJoCo loop {m['wall_s']:.2f} s wall, "
          f"{m['cpu_s']:.2f} s CPU (real-time factor {m['real_time_factor']:.2f} wall, "
          f"{m['real_time_factor_cpu']:.2f} CPU; simulated to {m['t_final']:.4g} s, failure: {m['failure'] or 'none'}); "
          f"tracking RMS {m['tracking_rms']:.3g} rad; whole call {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()

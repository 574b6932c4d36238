"""Benchmarks of the LMI analysis (a script, not a test): ``python tests/bench_lmi.py [--runs N] [--quick]``.

Prints medians of several runs of
1. one check at the paper operating point after warm-up (SDP + numpy certificate; closed form);
2. a 10,000-point sweep with SDP certification (``method="both"``) on 2 processes, problem compiled once
   per process;
3. the closed-form path on 10^6 points (the formula alone, and the whole sweep with grid and statuses).
Floors (project issue 3): 1 < 50 ms, 2 < 60 s, 3 ≥ 10^6 points/s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from cac_design.analysis.closed_form import margin_closed_form
from cac_design.analysis.lmi import check_lmi
from cac_design.analysis.lmi_inputs import LmiInputs
from cac_design.analysis.sweep import parse_axis, run_sweep

X = LmiInputs(
    h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, K_m=100.0, K_s=100.0, rho_m=0.89419233, rho_s=1.6694597
)


def median_time(fn, runs: int) -> tuple[float, list[float]]:
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of the 10^4-point SDP sweep (default 3)")
    ap.add_argument("--quick", action="store_true", help="one SDP sweep run of 2,000 points")
    a = ap.parse_args()
    print(f"cores available: {os.cpu_count()}")
    print("| what | median | goal |")
    print("|---|---|---|")

    for m in ("sdp", "both", "closed-form"):
        check_lmi(X, m)  # warm-up: builds and compiles the problem
        med, _ = median_time(lambda m=m: check_lmi(X, m), 200)
        print(f"| single check at the paper point, method={m} | {med * 1e3:.3f} ms | < 50 ms |")

    n_side = 45 if a.quick else 100
    axes = [parse_axis(f"hm=0.05:2.5:{n_side}"), parse_axis(f"dm=0:0.99:{n_side}")]
    runs = 1 if a.quick else a.runs
    med, ts = median_time(lambda: run_sweep(X, axes, method="both", jobs=2), runs)
    n = n_side * n_side
    sw = run_sweep(X, axes, method="both", jobs=2) if a.quick else None
    print(
        f"| {n:,}-point sweep, closed form + SDP certification, 2 workers (cluster start included), {runs} run(s) "
        f"| {med:.2f} s ({n / med:,.0f} points/s; runs {', '.join(f'{t:.2f}' for t in ts)} s) | < 60 s for 10^4 |"
    )

    rng = np.random.default_rng(0)
    N = 1_000_000
    args = [rng.uniform(0.05, 2.0, N), rng.uniform(0.05, 2.0, N), rng.uniform(0.2, 3.0, N), rng.uniform(0.2, 3.0, N)]
    margin_closed_form(*args)
    med, _ = median_time(lambda: margin_closed_form(*args), 7)
    print(f"| closed form, formula on 10^6 random points | {med * 1e3:.1f} ms ({N / med:,.0f} points/s) | |")
    axes = [parse_axis("hm=0.05:2.5:1000"), parse_axis("dm=0:0.99:1000")]
    med, _ = median_time(lambda: run_sweep(X, axes, method="closed-form"), 5)
    print(
        f"| closed form, run_sweep on a 1000 × 1000 grid | {med * 1e3:.1f} ms ({N / med:,.0f} points/s) | ≥ 10^6 points/s |"
    )
    if sw is not None:
        print(f"statuses of the sweep: {sw.counts()}")


if __name__ == "__main__":
    main()

"""Benchmark: Scenario A, 20 s, proposed controller — RODAS4 (compiled C) vs SciPy BDF with a dense history.

Run:  python tests/bench_sim.py [--repeats 3] [--cache-dir DIR]
Prints medians; the q error is measured against a tight-tolerance RODAS4 reference (rtol 1e-10).
Code generation/compilation is done once before timing (it is cached on disk by content hash).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from cac_design.sim import simulate
from cac_design.spec.scenario import PRESETS, IntegratorSpec


def qerr(r, ref):
    cols = [c for c in r.columns if c[:2] in ("qm", "qs") and c[2:].isdigit()]
    n = min(r.t.size, ref.t.size)
    return max(float(np.abs(r.column(c)[:n] - ref.column(c)[:n]).max()) for c in cols)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--rtol", type=float, default=1e-7)
    ap.add_argument("--skip-scipy", action="store_true")
    a = ap.parse_args()
    A = PRESETS["A"]
    ref = simulate(dataclasses.replace(A, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)), cache_dir=a.cache_dir)
    rows = []
    sc = dataclasses.replace(A, integrator=IntegratorSpec(rtol=a.rtol, atol=a.rtol * 1e-2))
    simulate(sc, cache_dir=a.cache_dir)  # warm: code generation + compile (cached)
    ti, tt, res = [], [], None
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        res = simulate(sc, cache_dir=a.cache_dir)
        tt.append(time.perf_counter() - t0)
        ti.append(res.summary["timing"]["integration_s"])
    rows.append(("rodas4 (compiled C)", statistics.median(ti), statistics.median(tt), res.summary["integrator"]["steps"],
                 qerr(res, ref)))
    if not a.skip_scipy:
        scs = dataclasses.replace(A, integrator=IntegratorSpec(method="scipy-bdf", rtol=a.rtol, atol=a.rtol * 1e-2))
        t0 = time.perf_counter()
        rs = simulate(scs, cache_dir=a.cache_dir)
        rows.append(("scipy BDF + dense history", rs.summary["timing"]["integration_s"], time.perf_counter() - t0,
                     rs.summary["integrator"]["steps"], qerr(rs, ref)))
    print(f"Scenario A, 20 s simulated, rtol = {a.rtol:g}; q error vs RODAS4 rtol 1e-10 reference")
    print(f"{'method':28s} {'integrate (s)':>14s} {'command (s)':>12s} {'x real time':>12s} {'steps':>7s} {'max |q err|':>12s}")
    for name, ti_, tt_, steps, e in rows:
        print(f"{name:28s} {ti_:14.3f} {tt_:12.3f} {20.0 / ti_:12.1f} {steps:7d} {e:12.2e}")


if __name__ == "__main__":
    main()

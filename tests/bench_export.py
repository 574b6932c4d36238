"""Exported-controller benchmarks: one step in a C loop (-O2) and through the Python binding; the sampled loop's
deviation from the continuous-time simulation over the export rate.

Run (each prints a table; medians over ``--repeats`` runs, at least 5; quiet machine recommended)::

    python tests/bench_export.py step [--scenarios A so101 ur5] [--repeats 5] [--opt -O2]
    python tests/bench_export.py rates [--scenarios A B] [--rates 250 500 1000 2000 4000] [--horizon 4]

``step``: each side is exported at 1 kHz and timed in a C loop of 20,000 steps (varying state, a new packet every
step, so the delay-rate filter and the held packet are exercised), compiled with ``gcc -O2`` (``--opt``); then
``Controller.step`` through ctypes on the same inputs (20,000 calls, precomputed arrays).  Each row gives the
median (and the minimum) over the runs of the wall-clock and the process-CPU time per step, and the number of
steps that took the QL method for λ_min(P) (the slow path); the load average is printed before and after, since
on a shared machine the wall-clock time counts the time the process waited for a core.  Targets (issue 25):
paper pair ≤ 2 µs, SO-101 ≤ 15 µs, UR5 ≤ 20 µs per step in C; ≤ 30 µs through the binding for the UR5.
``rates``: max |q_sampled − q_continuous| over both robots, to the horizon and before the operator's force
(t < 2 s), and whether the sampled loop stayed bounded.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "@P@.h"
int main(void) {
    @P@_params par; @P@_state st; @P@_packet pkt; double q[@U@_N], dq[@U@_N], tau[@U@_N], f[@U@_N] = {0};
    struct timespec a, b, ca, cb; long k, steps = 20000; int i; double sink = 0.0;
    @P@_default_params(&par);
    if (@P@_init(&st, &par)) return 1;
    clock_gettime(CLOCK_MONOTONIC, &a);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ca);
    for (k = 0; k < steps; ++k) {
        double t = 1e-3 * (double)k;
        for (i = 0; i < @U@_N; ++i) {
            q[i] = 0.3 * sin(t + i); dq[i] = 0.3 * cos(t + i);
            pkt.q[i] = 0.3 * sin(t - 0.3 + i); pkt.dq[i] = 0.3 * cos(t - 0.3 + i);
        }
        pkt.t_send = t - 0.3;
        @P@_step(&st, t, q, dq, &pkt, f, NULL, tau);
        sink += tau[0];
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cb);
    clock_gettime(CLOCK_MONOTONIC, &b);
    {
        @P@_diagnostics dg;
        @P@_get_diagnostics(&st, &dg);
        printf("%.6f %.6f %g %g\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / (double)steps / 1e3,
               ((cb.tv_sec - ca.tv_sec) * 1e9 + (cb.tv_nsec - ca.tv_nsec)) / (double)steps / 1e3, sink,
               dg.full_eig_count);
    }
    return 0;
}
"""


def _stats(xs: list[float]) -> tuple[float, float]:
    return statistics.median(xs), min(xs)


def _c_step_us(d: Path, prefix: str, repeats: int, opt: str = "-O2") -> dict:
    """Wall-clock and process-CPU time of one step (µs: median, min over the runs) and the QL steps of a run."""
    src = d / "bench_step.c"
    src.write_text(
        BENCH_C.replace("@P@", prefix)
        .replace("@U@", prefix.upper())
        .replace("#include <time.h>", "#include <time.h>\n#include <math.h>")
    )
    exe = d / "bench_step"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            opt,
            "-o",
            str(exe),
            str(src),
            str(d / f"{prefix}.c"),
            str(d / f"{prefix}_kernels.c"),
            "-lm",
        ],
        check=True,
    )
    runs = [
        subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split() for _ in range(repeats)
    ]
    return {
        "wall": _stats([float(r[0]) for r in runs]),
        "cpu": _stats([float(r[1]) for r in runs]),
        "ql": int(float(runs[0][3])),
    }


def _inputs(n: int, steps: int = 20000) -> list[tuple]:
    """The C loop's inputs: q = 0.3 sin(t + i), dq = 0.3 cos(t + i), the packet of t - 0.3 s, sent at t - 0.3 s."""
    out = []
    i = np.arange(n)
    for k in range(steps):
        t = 1e-3 * k
        out.append(
            (
                t,
                0.3 * np.sin(t + i),
                0.3 * np.cos(t + i),
                (t - 0.3, 0.3 * np.sin(t - 0.3 + i), 0.3 * np.cos(t - 0.3 + i)),
            )
        )
    return out


def _py_step_us(d: Path, repeats: int) -> dict:
    """``Controller.step`` on the C loop's inputs: wall-clock and process-CPU µs per call (median, min)."""
    from cac_design.deploy import load

    ctl = load(d)
    inputs = _inputs(ctl.n)
    wall, cpu = [], []
    for _ in range(repeats):
        ctl.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        for t, q, dq, pkt in inputs:
            ctl.step(t, q, dq, pkt)
        wall.append((time.perf_counter() - t0) / len(inputs) * 1e6)
        cpu.append((time.process_time() - c0) / len(inputs) * 1e6)
    return {"wall": _stats(wall), "cpu": _stats(cpu), "ql": int(ctl.diagnostics()["full_eig_count"])}


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def step(args) -> None:
    from cac_design.deploy import export_controller, load

    if args.repeats < 5:
        raise SystemExit("--repeats: at least 5 (the table gives medians)")
    print(
        f"load average (1, 5, 15 min) before: {_load()}; {os.cpu_count()} cores; C built with gcc {args.opt}; "
        f"median (min) of {args.repeats} runs of 20,000 steps"
    )
    print(
        "| scenario | side | n | p | C step, wall (µs) | C step, CPU (µs) | binding, wall (µs) | binding, CPU (µs) "
        "| QL steps (C, binding) | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenarios:
        with tempfile.TemporaryDirectory() as tmp:
            dirs = export_controller(name, side=args.side, out=Path(tmp), rate=1000.0)
            for side, d in dirs.items():
                ctl = load(d)
                c = _c_step_us(d, f"cac_{side}", args.repeats, args.opt)
                py = _py_step_us(d, args.repeats)
                cells = [f"{v[0]:.2f} ({v[1]:.2f})" for v in (c["wall"], c["cpu"], py["wall"], py["cpu"])]
                print(
                    f"| {name} | {side} | {ctl.n} | {ctl.p} | {' | '.join(cells)} | {c['ql']}, {py['ql']} | "
                    f"{_load()} |",
                    flush=True,
                )
    print(f"load average after: {_load()}")


def rates(args) -> None:
    import cac_design as cd
    from cac_design.deploy import export_controller, sampled_loop
    from cac_design.deploy.sampled import max_deviation

    label = "" if args.k is None else f" (K = {args.k:g})"
    print(f"sampled loop against the simulator, 0–{args.horizon:g} s, integrator {args.integrator}")
    print("| scenario | rate (Hz) | max dev, t < 2 s (rad) | max dev, to the horizon (rad) | bounded |")
    print("|---|---|---|---|---|")
    for name in args.scenarios:
        sc = cd.scenario(name, horizon=args.horizon)
        if args.k is not None:  # both sides' K (the rate a design needs scales with it)
            gains = {side: dataclasses.replace(getattr(sc.cac, side), K=args.k) for side in ("master", "slave")}
            sc = cd.scenario(sc, cac=dataclasses.replace(sc.cac, **gains))
        sim = cd.simulate(sc)
        for rate in args.rates:
            with tempfile.TemporaryDirectory() as tmp:
                export_controller(sc, out=Path(tmp), rate=float(rate), integrator=args.integrator)
                res = sampled_loop(sc, tmp)
                ok = res.t[-1] >= sc.horizon - 1e-9
                pre = max_deviation(res, sim, t_max=min(2.0, res.t[-1]))
                full = max_deviation(res, sim) if ok else float("nan")
                print(
                    f"| {name}{label} | {rate:g} | {pre:.3g} | {full:.3g} | {'yes' if ok else f'no (t = {res.t[-1]:.3f} s)'} |",
                    flush=True,
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("step")
    s.add_argument("--scenarios", nargs="+", default=["A", "so101", "ur5"])
    s.add_argument("--side", default="slave")
    s.add_argument("--repeats", type=int, default=5)
    s.add_argument("--opt", default="-O2", help="gcc optimisation flag of the C loop (default -O2)")
    r = sub.add_parser("rates")
    r.add_argument("--scenarios", nargs="+", default=["A", "B"])
    r.add_argument("--rates", nargs="+", type=float, default=[250, 500, 1000, 2000, 4000])
    r.add_argument("--horizon", type=float, default=4.0)
    r.add_argument("--integrator", default="implicit")
    r.add_argument("--k", type=float, default=None, help="K of both sides (default: the scenario's)")
    args = ap.parse_args()
    {"step": step, "rates": rates}[args.cmd](args)


if __name__ == "__main__":
    main()

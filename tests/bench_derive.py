"""Benchmark: derivation + certification + code generation (``python tests/bench_derive.py``).

Prints, side by side, the median over several runs (no cache) of each stage and of the
total for the planar path (the paper's 2-DOF master and a planar 6-link arm with
distributed links: Lagrangian in SymPy) and the spatial path (UR5, Panda, SO-101: recursive
Newton–Euler, base parameters by QR, Functions built on CasADi SX).

Planar stages: dynamics (M, C, G, J), base parameters (numerical rank + exact verification),
regressors (Y_o, Y, Y_Mdq, Y_CtG), certificates (exact identities), bounds (ρ^m, ρ^M, c),
CasADi Functions, C generation + gcc compilation.  Spatial stages: base parameters
(sampling, QR, grouping, θ), CasADi Functions, C generation + gcc compilation; then, not in
"total" (they are the guaranteed bounds, capped here at 10 s each; their full cost is
``tests/bench_bounds.py``'s), certificates (numerical identities at 200 states) and bounds.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from cac_design.codegen.generate import casadi_functions, compile_library, compiler
from cac_design.spec import LinkSpec, RobotSpec
from cac_design.symbolic import certify as cert
from cac_design.symbolic.model import derive


def six_link() -> RobotSpec:
    return RobotSpec(
        name="arm6",
        links=tuple(LinkSpec(length=0.3 + 0.05 * k, mass=1.0 + 0.2 * k, com=0.15, inertia=0.01) for k in range(6)),
    )


def one_run_spatial(spec) -> dict[str, float]:
    from cac_design.symbolic.spatial_certify import certify_spatial

    t = {}
    t0 = time.perf_counter()
    model = derive(spec)
    t.update(model.timings)
    t1 = time.perf_counter()
    funcs = casadi_functions(model)
    t["casadi"] = time.perf_counter() - t1
    if compiler():
        t1 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            compile_library(funcs, Path(tmp), "libbench")
        t["compile_c"] = time.perf_counter() - t1
    t["total"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    cert = certify_spatial(model, time_limit=10.0)  # the bounds themselves: tests/bench_bounds.py
    t["certify+bounds"] = time.perf_counter() - t1
    t["(all_hold)"] = float(cert.all_hold)
    return t


def one_run(spec) -> dict[str, float]:
    t = {}
    t0 = time.perf_counter()
    model = derive(spec)
    t.update(model.timings)
    t1 = time.perf_counter()
    cert.structural_certificates(model)
    t["certificates"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    cert.inertia_bounds(model)
    cert.coriolis_bound(model)
    t["bounds"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    funcs = casadi_functions(model)
    t["casadi"] = time.perf_counter() - t1
    if compiler():
        t1 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            compile_library(funcs, Path(tmp), "libbench")
        t["compile_c"] = time.perf_counter() - t1
    t["total"] = time.perf_counter() - t0
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--spatial", nargs="*", default=["ur5", "panda", "so101"], help="spatial robots to time")
    ap.add_argument("--no-planar", action="store_true")
    args = ap.parse_args()
    from cac_design.spec import PRESETS, load_robot

    jobs = [] if args.no_planar else [(one_run, PRESETS["paper-master"]), (one_run, six_link())]
    jobs += [(one_run_spatial, load_robot(r)) for r in args.spatial]
    tables: dict[tuple[str, ...], list[tuple[str, dict[str, float]]]] = {}
    for fn, spec in jobs:
        runs = [fn(spec) for _ in range(args.runs)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        tables.setdefault(tuple(med), []).append((f"{spec.name} ({spec.dof} DOF)", med))
    print(
        f"seconds, medians of {args.runs} runs, no cache; spatial: certify+bounds capped at 10 s a bound, not in total"
    )
    for keys, rows in tables.items():
        print()
        print("| robot | " + " | ".join(k for k in keys) + " |")
        print("|---" * (len(keys) + 1) + "|")
        for name, med in rows:
            cells = [("yes" if v else "no") if k == "(all_hold)" else f"{v:.2f}" for k, v in med.items()]
            print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""Benchmark: derivation + certification + code generation (``python tests/bench_derive.py``).

Prints, for the paper's 2-DOF master and a planar 6-link arm with distributed links, the
median over several runs (fresh process state, no cache) of each stage and of the total.
Stages: dynamics (M, C, G, J), base parameters (numerical rank + exact verification),
regressors (Y_o, Y, Y_Mdq, Y_CtG), certificates (exact identities), bounds (ρ^m, ρ^M, c),
CasADi Functions, C generation + gcc compilation.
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
    return RobotSpec(name="arm6",
                     links=tuple(LinkSpec(length=0.3 + 0.05 * k, mass=1.0 + 0.2 * k, com=0.15, inertia=0.01)
                                              for k in range(6)))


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
    args = ap.parse_args()
    from cac_design.spec import PRESETS

    for spec in (PRESETS["paper-master"], six_link()):
        runs = [one_run(spec) for _ in range(args.runs)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(f"{spec.name} ({spec.dof} DOF), median of {args.runs} runs:")
        for k, v in med.items():
            print(f"  {k:18s} {v:8.2f} s")


if __name__ == "__main__":
    main()

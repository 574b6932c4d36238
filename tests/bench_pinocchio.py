"""Benchmark: generated code against Pinocchio, side by side in one run (``python tests/bench_pinocchio.py``).

For each robot (default ur5, panda, so101), per call:

- C level: the CasADi-generated C of ``M`` and ``ID`` (inverse dynamics) called in a C loop,
  against Pinocchio's ``crba`` and ``rnea`` called in a C++ loop (header-only templates, the
  same flags ``-O3 -march=native``); the C++ harness needs Pinocchio's headers (the ``pin``
  wheel ships them) and compiles for a few minutes; ``--no-cpp`` skips it;
- from Python: one call of ``pin.crba`` / ``pin.rnea`` against one call of the compiled
  CasADi Function (dominated by CasADi's call overhead, ≈ 15 µs), and batched evaluation
  with ``Function.map(N)`` (compiled and SX), per state, with the inputs as CasADi ``DM``
  (and once with numpy arrays, whose conversion inside the call costs about as much as the
  evaluation itself: keep batches in ``DM`` when speed matters).

Prints one table; timings are medians of ``--repeat`` runs.  Not part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sysconfig
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from cac_design.codegen.generate import casadi_functions, compile_library, compiler
from cac_design.spec import load_robot
from cac_design.spec.robot import builtin_urdf_path
from cac_design.symbolic.model import derive

C_HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "GEN"
#define K 256
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(int argc, char **argv) {
  long N = atol(argv[1]);
  static double q[K][NDOF], dq[K][NDOF], ddq[K][NDOF], Mo[NDOF * NDOF], tau[NDOF];
  srand(1);
  for (int k = 0; k < K; ++k) for (int i = 0; i < NDOF; ++i) {
    q[k][i] = 6.0 * rand() / RAND_MAX - 3.0; dq[k][i] = 2.0 * rand() / RAND_MAX - 1.0; ddq[k][i] = 2.0 * rand() / RAND_MAX - 1.0; }
  casadi_int a1, r1, i1, w1, a2, r2, i2, w2;
  M_work(&a1, &r1, &i1, &w1); ID_work(&a2, &r2, &i2, &w2);
  casadi_int *iw = malloc(sizeof(casadi_int) * (i1 > i2 ? i1 : i2) + 8);
  double *w = malloc(sizeof(double) * (w1 > w2 ? w1 : w2) + 8);
  const double *arg[3]; double *res[1]; double acc = 0;
  double t0 = now();
  for (long i = 0; i < N; ++i) { arg[0] = q[i % K]; res[0] = Mo; M(arg, res, iw, w, 0); acc += Mo[0]; }
  double t1 = now();
  for (long i = 0; i < N; ++i) { arg[0] = q[i % K]; arg[1] = dq[i % K]; arg[2] = ddq[i % K]; res[0] = tau; ID(arg, res, iw, w, 0); acc += tau[0]; }
  double t2 = now();
  printf("%.1f %.1f %g\n", 1e9 * (t1 - t0) / N, 1e9 * (t2 - t1) / N, acc);
  return 0;
}
"""

CPP_HARNESS = r"""
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <chrono>
#include <cstdio>
#include <vector>
int main(int argc, char **argv) {
  pinocchio::Model model; model.loadFromText(argv[1]);
  long N = atol(argv[2]);
  pinocchio::Data data(model);
  const int K = 256;
  std::vector<Eigen::VectorXd> q(K), v(K), a(K);
  for (int k = 0; k < K; ++k) {
    q[k] = pinocchio::randomConfiguration(model, -3.0 * Eigen::VectorXd::Ones(model.nq), 3.0 * Eigen::VectorXd::Ones(model.nq));
    v[k] = Eigen::VectorXd::Random(model.nv); a[k] = Eigen::VectorXd::Random(model.nv); }
  double acc = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < N; ++i) { pinocchio::crba(model, data, q[i % K]); acc += data.M(0, 0); }
  auto t1 = std::chrono::steady_clock::now();
  for (long i = 0; i < N; ++i) { pinocchio::rnea(model, data, q[i % K], v[i % K], a[i % K]); acc += data.tau[0]; }
  auto t2 = std::chrono::steady_clock::now();
  printf("%.1f %.1f %g\n", std::chrono::duration<double, std::nano>(t1 - t0).count() / N,
         std::chrono::duration<double, std::nano>(t2 - t1).count() / N, acc);
}
"""


def _pin_model(robot: str, spec):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(builtin_urdf_path(robot)))
    lock = [model.getJointId(n) for n in model.names[1:] if n not in set(spec.joint_names)]
    return pin.buildReducedModel(model, lock, pin.neutral(model)) if lock else model


def _run(cmd, repeat):
    outs = [subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.split() for _ in range(repeat)]
    return [statistics.median(float(o[i]) for o in outs) for i in range(2)]


def _cpp_binary(where: Path) -> Path | None:
    purelib = Path(sysconfig.get_paths()["purelib"])
    prefix = purelib / "cmeel.prefix"
    eigen = purelib / "casadi" / "include" / "eigen3"
    if not (prefix / "include" / "pinocchio").is_dir() or not eigen.is_dir():
        return None
    src = where / "pin_bench.cpp"
    src.write_text(CPP_HARNESS)
    exe = where / "pin_bench"
    defs = [
        "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
        "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
    ]
    cmd = [
        "g++",
        "-O3",
        "-DNDEBUG",
        "-std=c++17",
        "-march=native",
        *defs,
        f"-I{prefix / 'include'}",
        f"-I{eigen}",
        str(src),
        "-o",
        str(exe),
        f"-L{prefix / 'lib'}",
        "-lpinocchio_default",
        "-lboost_serialization",
        f"-Wl,-rpath,{prefix / 'lib'}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    return exe if proc.returncode == 0 else None


def _per_state_map(f: ca.Function, args, N: int, repeat: int, *, dm: bool = True) -> float:
    """Per-state time of ``f.map(N)``; ``dm``: inputs already CasADi DM (else numpy, converted in the call)."""
    F = f.map(N)
    A = [np.tile(a[:, None], (1, N)) for a in args]
    if dm:
        A = [ca.DM(a) for a in A]
    F(*A)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        F(*A)
        ts.append(time.perf_counter() - t0)
    return 1e9 * statistics.median(ts) / N


def _per_call_py(fn, repeat: int, n_calls: int = 2000) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn()
        ts.append(time.perf_counter() - t0)
    return 1e9 * statistics.median(ts) / n_calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["ur5", "panda", "so101"])
    ap.add_argument("--calls", type=int, default=500_000, help="calls per C timing loop")
    ap.add_argument("--batch", type=int, default=10_000, help="states per CasADi map call")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--no-cpp", action="store_true", help="skip the Pinocchio C++ harness (its compilation takes minutes)"
    )
    args = ap.parse_args()
    import pinocchio as pin

    if compiler() is None:
        raise SystemExit("no C compiler")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cpp = None if args.no_cpp else _cpp_binary(tmp)
        for robot in args.robots:
            spec = load_robot(robot)
            n = spec.dof
            funcs = casadi_functions(derive(spec))
            so = compile_library(funcs, tmp, f"lib{robot}")
            harness = tmp / f"h_{robot}.c"
            harness.write_text(C_HARNESS.replace("GEN", str(tmp / f"lib{robot}.c")).replace("NDOF", str(n)))
            exe = tmp / f"h_{robot}"
            subprocess.run(
                [compiler(), "-O3", "-march=native", f"-DNDOF={n}", str(harness), "-o", str(exe), "-lm"],
                check=True,
                capture_output=True,
            )
            ours_M, ours_ID = _run([str(exe), str(args.calls)], args.repeat)
            pm = _pin_model(robot, spec)
            pin_M = pin_ID = float("nan")
            if cpp is not None:
                model_txt = tmp / f"{robot}.txt"
                pm.saveToText(str(model_txt))
                pin_M, pin_ID = _run([str(cpp), str(model_txt), str(args.calls)], args.repeat)
            pd = pm.createData()
            rng = np.random.default_rng(0)
            q, dq, ddq = rng.uniform(-1, 1, n), rng.normal(size=n), rng.normal(size=n)
            qp = pin.integrate(pm, pin.neutral(pm), q)
            extM, extID = ca.external("M", str(so)), ca.external("ID", str(so))
            rows.append(
                {
                    "robot": f"{robot} ({n})",
                    "C: ours M": ours_M,
                    "C++: pin crba": pin_M,
                    "C: ours ID": ours_ID,
                    "C++: pin rnea": pin_ID,
                    "py: pin crba": _per_call_py(lambda: pin.crba(pm, pd, qp), args.repeat),
                    "py: pin rnea": _per_call_py(lambda: pin.rnea(pm, pd, qp, dq, ddq), args.repeat),
                    "py: ours ID (1 call)": _per_call_py(lambda: extID(q, dq, ddq), args.repeat),
                    "map: ours ID compiled": _per_state_map(extID, (q, dq, ddq), args.batch, args.repeat),
                    "map: ID, numpy in+out": _per_state_map(extID, (q, dq, ddq), args.batch, args.repeat, dm=False),
                    "map: ours M compiled": _per_state_map(extM, (q,), args.batch, args.repeat),
                    "map: ours ID sx": _per_state_map(funcs["ID"], (q, dq, ddq), args.batch, args.repeat),
                    "map: ours Yo compiled": _per_state_map(
                        ca.external("Yo", str(so)), (q, dq, ddq), args.batch, args.repeat
                    ),
                }
            )
    keys = list(rows[0])
    print(
        f"time per call or per state [ns] on {os.cpu_count()} cores (median of {args.repeat}); "
        "C/C++ = compiled loops, py = one call from Python, map = CasADi map over states"
    )
    print("| " + " | ".join(keys) + " |")
    print("|---" * len(keys) + "|")
    for r in rows:
        print("| " + " | ".join(r[k] if isinstance(r[k], str) else f"{r[k]:.0f}" for k in keys) + " |")


if __name__ == "__main__":
    main()

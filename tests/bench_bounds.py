"""Benchmark: the guaranteed bounds ρ^m, ρ^M and c of the example robots (``python tests/bench_bounds.py``).

For each robot: the certified value, the extreme found by sampling beside it, the tightness
(the ratio, ≤ 1), the number of boxes the branch and bound evaluated and the seconds it took,
with the default effort (:data:`~cac_design.symbolic.spatial_bounds.EIGEN_BUDGET`,
:data:`~cac_design.symbolic.spatial_bounds.CORIOLIS_BUDGET`) unless ``--budget`` is given.
The box counts are deterministic; the seconds are this machine's.

    python tests/bench_bounds.py                   # so101 ur5 panda scara arm3 arm4
    python tests/bench_bounds.py ur5 --budget 200000
    python tests/bench_bounds.py ur5 --no-hull     # without the arc hulls, for comparison
"""

from __future__ import annotations

import argparse
import time

from cac_design.spec import LinkSpec, RobotSpec
from cac_design.spec.spatial import planar_as_spatial
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import coriolis_bound, eigenvalue_bound
from cac_design.symbolic.spatial_model import derive_spatial


def planar(n: int) -> RobotSpec:
    return RobotSpec(name=f"arm{n}", links=tuple(LinkSpec(length=0.4 - 0.05 * k, mass=1.2 - 0.15 * k, com=0.15,
                                                          inertia=0.01) for k in range(n)))


def model_of(name: str):
    if name.startswith("arm"):
        return derive_spatial(planar_as_spatial(planar(int(name[3:]))))
    return derive(name)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["so101", "ur5", "panda", "scara", "arm3", "arm4"])
    ap.add_argument("--budget", type=int, default=None, help="boxes per bound (default: the library's)")
    ap.add_argument("--only", choices=["min", "max", "c"], nargs="*", default=["min", "max", "c"])
    ap.add_argument("--no-hull", action="store_true", help="the local expansion alone (no arc hull)")
    args = ap.parse_args(argv)
    kw = {} if args.budget is None else {"budget": args.budget}
    print("| robot | bound | certified | sampled | tightness | guaranteed | boxes | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        model = model_of(name)
        for what in args.only:
            t0 = time.perf_counter()
            r = coriolis_bound(model, use_hull=not args.no_hull, **kw) if what == "c" else eigenvalue_bound(model, what, use_hull=not args.no_hull, **kw)
            label = {"min": "rho_m", "max": "rho_M", "c": "c"}[what]
            print(f"| {name} | {label} | {r.value:.6g} | {r.attained:.6g} | {r.tightness:.3f} | {'yes' if r.guaranteed else 'NO'} "
                  f"| {r.boxes} | {time.perf_counter() - t0:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

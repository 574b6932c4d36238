"""Benchmark of the gain design's floors: the paper pair on Scenarios A and B (limits 80 N m master, 40 N m slave).

Prints, per scenario: wall time of ``design_gains`` at the default budget (serial), the RMS of
q_s(t) − q_m(t − T_m(t)) at the paper's delays with the paper's gains (K = 100 I, λ = 0.5) and with the designed
ones, the robust force-reflection measure (B), the peak torques, the LMI margins and the SDP's verdict.

    PYTHONPATH=. python tests/bench_design.py [A B] [--so101] [--so101-default]

``--force-weight`` adds Scenario B with the force term weighted 4 (the default weights trade the force measure
for tracking).  ``--so101`` runs the SO-101 pair (its URDF effort limits) at a small budget, ``--so101-default`` at
the default budget on a two-worker Dask cluster (the 20-minute floor; ``cac-design design --scenario so101 --jobs 2``
is the same run).
"""

from __future__ import annotations

import os
import sys
import time

import cac_design as cd
from cac_design.design import Budget, Weights, design_gains


def floor(
    name: str,
    budget: Budget | None = None,
    max_torque=(80.0, 40.0),
    weights: Weights | None = None,
    jobs: int | None = None,
) -> None:
    from cac_design.executors import make_executor

    t0 = time.perf_counter()
    with make_executor(workers=jobs, serial=jobs is None) as ex:
        res = design_gains(cd.scenario(name), max_torque=max_torque, budget=budget, weights=weights, executor=ex)
    dt = time.perf_counter() - t0
    b, a = res.before, res.after
    nb = next(r for r in b["runs"] if r["member"] == "nominal")
    na = next(r for r in a["runs"] if r["member"] == "nominal")
    print(
        f"scenario {name} (weights {res.problem.weights.as_dict()}): {dt:.1f} s wall, {len(res.evaluations)} evaluations, load {os.getloadavg()[0]:.1f}"
    )
    print(f"  gains  {b['gains']}\n      -> {a['gains']}")
    print(
        f"  robust tracking at the paper's delays: {nb['position']:.4f} -> {na['position']:.4f}; master motion "
        f"RMS |q_m| {nb['motion']:.4f} -> {na['motion']:.4f} rad"
    )
    red = 1 - na["rms_tracking"] / nb["rms_tracking"]
    print(
        f"  RMS q_s - q_m(t - T_m) at the paper's delays: {nb['rms_tracking']:.5f} -> {na['rms_tracking']:.5f} rad "
        f"({100 * red:.1f} % lower)"
    )
    if res.problem.wall:
        redf = 1 - na["force"] / nb["force"]
        print(f"  force reflection (robust): {nb['force']:.4f} -> {na['force']:.4f} ({100 * redf:.1f} % lower)")
    print(
        f"  ensemble mean RMS {b['terms']['rms_tracking']:.5f} -> {a['terms']['rms_tracking']:.5f}; worst case at the "
        f"design {res.worst_case['measures']['rms_tracking'] if res.worst_case else float('nan'):.5f}"
    )
    print(f"  peak |tau| master {b['peak_torque']['master']} -> {a['peak_torque']['master']}")
    print(f"  peak |tau| slave  {b['peak_torque']['slave']} -> {a['peak_torque']['slave']}")
    print(f"  LMI margin {b['lmi_margin']:.4f} -> {a['lmi_margin']:.4f}; SDP {res.certificate['status']}")


if __name__ == "__main__":
    names = [a for a in sys.argv[1:] if not a.startswith("--")] or ["A", "B"]
    for n in names:
        floor(n)
    if "--force-weight" in sys.argv:  # Scenario B with the force term weighted 4x (see the README)
        floor("B", weights=Weights(force=4.0))
    if "--so101" in sys.argv:
        floor("so101", budget=Budget(popsize=4, generations=3), max_torque=None)
    if "--so101-default" in sys.argv:  # the floor: the SO-101 pair at the default budget on two workers
        floor("so101", max_torque=None, jobs=2)

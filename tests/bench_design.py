"""Benchmark of the gain design's floors: the paper pair on Scenarios A and B (limits 80 N m master, 40 N m slave).

Prints a Markdown table, a row per scenario: wall time of ``design_gains`` at the default budget (serial), the RMS of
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
    red = 1 - na["rms_tracking"] / nb["rms_tracking"]
    force = f"{nb['force']:.3f} → {na['force']:.3f}" if res.problem.wall else "–"
    peak = " → ".join(
        " / ".join(", ".join(f"{v:.1f}" for v in side["peak_torque"][k]) for k in ("master", "slave"))
        for side in (b, a)
    )
    weights = ", ".join(f"{k} {v:g}" for k, v in res.problem.weights.as_dict().items())
    print(
        f"| {name} ({weights}) | {dt:.0f} | {len(res.evaluations)} | {nb['position']:.3f} → {na['position']:.3f} "
        f"| {nb['rms_tracking']:.3f} → {na['rms_tracking']:.3f} rad ({-100 * red:+.1f} %) | {force} | {peak} "
        f"| {b['lmi_margin']:.3f} → {a['lmi_margin']:.3f} ({res.certificate['status']}) | {os.getloadavg()[0]:.1f} |",
        flush=True,
    )
    print(f"{name}: gains {b['gains']} -> {a['gains']}", file=sys.stderr)


HEADER = (
    "| scenario (weights) | wall (s) | evaluations | robust tracking | RMS q_s(t) − q_m(t − T_m(t)) "
    "| force reflection | peak torque master / slave (N m) | LMI t* (SDP) | load |\n"
    "|---|---|---|---|---|---|---|---|---|"
)

if __name__ == "__main__":
    names = [a for a in sys.argv[1:] if not a.startswith("--")] or ["A", "B"]
    print("paper gains → designed; default budget unless said; serial unless --so101-default (2 workers)")
    print(HEADER)
    for n in names:
        floor(n)
    if "--force-weight" in sys.argv:  # Scenario B with the force term weighted 4x (see the README)
        floor("B", weights=Weights(force=4.0))
    if "--so101" in sys.argv:
        floor("so101", budget=Budget(popsize=4, generations=3), max_torque=None)
    if "--so101-default" in sys.argv:  # the floor: the SO-101 pair at the default budget on two workers
        floor("so101", max_torque=None, jobs=2)

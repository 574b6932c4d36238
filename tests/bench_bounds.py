"""Benchmark: the guaranteed bounds ρ^m, ρ^M and c of the example robots (``python tests/bench_bounds.py``).

For each robot, quantity and worker count: the certified value, the extreme found by sampling beside it, the
tightness (the ratio, ≤ 1), the boxes the branch and bound evaluated, and the wall and CPU seconds (the CPU of the
box workers included) — medians over ``--repeat`` runs where a run takes under ``--long`` seconds, one run
otherwise; with the default effort (``eigen_budget``, ``coriolis_budget`` and the work caps of
:class:`cac_design.symbolic.spatial_bounds.BoundSettings`) unless ``--budget`` is given, and with any field of those
settings changed by ``--setting NAME=VALUE`` (repeatable: the effect of one tuning constant, measured).
``--recheck`` times instead what a built-in's shipped certificate costs at load: the spot re-check (the default at
load) and the full one (every leaf).  Box counts and values are deterministic (the same serial and parallel); the seconds are this
machine's, so quote them with its load.  The figures of the default settings, and the measurements behind their
values, are in ``docs/explanation/bounds.md`` ("Measurements").

    python tests/bench_bounds.py                              # so101 ur5 panda scara arm3 arm4, serial and 2 workers
    python tests/bench_bounds.py ur5 --workers 2 --only c
    python tests/bench_bounds.py ur5 --budget 200000
    python tests/bench_bounds.py ur5 --no-hull                # without the arc hulls, for comparison
    python tests/bench_bounds.py so101 --only c --setting hull_margin=0.9 --setting hull_drift=1.5
    python tests/bench_bounds.py scara so101 ur5 --recheck    # load: spot and full re-check of the shipped files
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import statistics
import time

from cac_design.spec import LinkSpec, RobotSpec
from cac_design.spec.spatial import planar_as_spatial
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import SETTINGS, BoundSettings, coriolis_bound, eigenvalue_bound
from cac_design.symbolic.spatial_model import derive_spatial


def planar(n: int) -> RobotSpec:
    return RobotSpec(
        name=f"arm{n}",
        links=tuple(LinkSpec(length=0.4 - 0.05 * k, mass=1.2 - 0.15 * k, com=0.15, inertia=0.01) for k in range(n)),
    )


def model_of(name: str):
    if name.startswith("arm"):
        return derive_spatial(planar_as_spatial(planar(int(name[3:]))))
    return derive(name)


def cpu_seconds() -> float:
    """CPU seconds of this process and its finished children (the box workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(fn, repeat: int, long: float):
    """fn's last result and the medians of its wall and CPU seconds (one run when the first takes ≥ ``long``)."""
    walls, cpus, out = [], [], None
    for k in range(repeat):
        t, c = time.perf_counter(), cpu_seconds()
        out = fn()
        walls.append(time.perf_counter() - t)
        cpus.append(cpu_seconds() - c)
        if k == 0 and walls[0] >= long:
            break
    return out, statistics.median(walls), statistics.median(cpus), len(walls)


def settings_of(pairs: list[str]) -> BoundSettings:
    """:data:`SETTINGS` with the ``NAME=VALUE`` changes (each value converted to the field's type)."""
    changes = {}
    fields = {f.name: f for f in dataclasses.fields(BoundSettings)}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or name not in fields:
            raise SystemExit(
                f"--setting: {pair!r} is not NAME=VALUE for a field of BoundSettings ({', '.join(fields)})"
            )
        old = getattr(SETTINGS, name)
        changes[name] = tuple(float(x) for x in text.split(",")) if isinstance(old, tuple) else type(old)(float(text))
    return SETTINGS.replace(**changes)


def bench_search(args) -> None:
    kw = {"settings": settings_of(args.setting)}
    if args.budget is not None:
        kw["budget"] = args.budget
    print("| robot | bound | workers | certified | sampled | tightness | guaranteed | boxes | wall s | CPU s | runs |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        model = model_of(name)
        for what in args.only:
            for w in args.workers:
                workers = None if w == 1 else w
                if what == "c":
                    fn = functools.partial(coriolis_bound, model, use_hull=not args.no_hull, workers=workers, **kw)
                else:
                    fn = functools.partial(
                        eigenvalue_bound, model, what, use_hull=not args.no_hull, workers=workers, **kw
                    )
                r, wall, cpu, runs = timed(fn, args.repeat, args.long)
                label = {"min": "rho_m", "max": "rho_M", "c": "c"}[what]
                print(
                    f"| {name} | {label} | {w} | {r.value:.6g} | {r.attained:.6g} | {r.tightness:.3f} | "
                    f"{'yes' if r.guaranteed else 'NO'} | {r.boxes} | {wall:.1f} | {cpu:.1f} | {runs} |",
                    flush=True,
                )


def bench_recheck(args) -> None:
    from cac_design.codegen import bounds as bd, build_model

    print("| robot | bound | leaves | spot wall s | spot CPU s | full wall s | full CPU s | verdict |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        mf = build_model(name)
        shipped = bd.shipped_bounds(mf.meta.get("spec"))
        if not shipped:
            print(f"| {name} | (no shipped certificate) | | | | | | |")
            continue
        model = model_of(name)
        from cac_design.symbolic.spatial_recheck import recheck

        for q, b in shipped.items():
            if b.proof is None:
                print(f"| {name} | {q} | (no partition) | | | | | |")
                continue
            spot, sw, sc, _ = timed(
                functools.partial(recheck, model, q, b.value, b.proof, only=bd.SPOT_LEAVES), args.repeat, args.long
            )
            w = None if max(args.workers) == 1 else max(args.workers)
            full, fw, fc, _ = timed(functools.partial(recheck, model, q, b.value, b.proof, workers=w), 1, 0)
            print(
                f"| {name} | {q} | {full.leaves} | {sw:.2f} | {sc:.2f} | {fw:.1f} | {fc:.1f} | "
                f"{'ok' if spot.ok and full.ok else 'REJECTED: ' + (full.message if not full.ok else spot.message)} |",
                flush=True,
            )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["so101", "ur5", "panda", "scara", "arm3", "arm4"])
    ap.add_argument("--budget", type=int, default=None, help="boxes per bound (default: the library's)")
    ap.add_argument("--only", choices=["min", "max", "c"], nargs="*", default=["min", "max", "c"])
    ap.add_argument("--workers", type=int, nargs="*", default=[1, 2], help="worker counts to time (1: serial)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure whose first run is short (median)")
    ap.add_argument("--long", type=float, default=60.0, help="a first run this long (s) is not repeated")
    ap.add_argument("--no-hull", action="store_true", help="the local expansion alone (no arc hull)")
    ap.add_argument(
        "--setting", action="append", default=[], metavar="NAME=VALUE", help="a field of BoundSettings changed"
    )
    ap.add_argument("--recheck", action="store_true", help="time the re-checks of the shipped certificates instead")
    args = ap.parse_args(argv)
    print(
        f"# {time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} CPUs, load average "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"
    )
    if args.setting:
        print(f"# settings changed: {', '.join(args.setting)}")
    (bench_recheck if args.recheck else bench_search)(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

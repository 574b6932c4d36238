"""Benchmark: the cold paths a new user meets, each from an empty cache (``python tests/bench_cold.py``).

Every command runs as its own process with ``CAC_DESIGN_CACHE`` pointing at a fresh, empty directory, so each
figure includes deriving and compiling what the command needs (and nothing a previous run left).  Printed per
case: the median, minimum and maximum wall time over ``--runs`` runs (default 3), and the floor the project sets;
with ``--second``, also the same command run again on the cache the first run filled (what the second run pays).

    python tests/bench_cold.py                 # every case
    python tests/bench_cold.py ur5 --runs 5    # cases whose name contains 'ur5'
    python tests/bench_cold.py --second        # the first run and the second, each case
    python tests/bench_cold.py --caps          # also: derive with --bound-seconds S stops within S + 10 %

The UR5 of the first case is the URDF of example-robot-data (``ur5_robot.urdf``, not the built-in copy), so its
bounds are not shipped: it shows that ``build_model`` of a user's own URDF certifies nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

PY = sys.executable


def _erd(rel: str) -> str | None:
    p = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / rel
    return str(p) if p.is_file() else None


def _cli(*args: str) -> list[str]:
    return [PY, "-m", "cac_design.cli", *args]


def cases() -> list[tuple[str, list[str], float]]:
    """(name, argv with {out} for an output directory, floor in seconds)."""
    ur5 = _erd("ur_description/urdf/ur5_robot.urdf")
    out = []
    if ur5:
        out.append(
            (
                "build_model(ur5 URDF of example-robot-data)",
                [PY, "-c", f"import cac_design as cd; cd.build_model({ur5!r}, tip='tool0')"],
                30.0,
            )
        )
    out += [
        ("build_model('ur5')", [PY, "-c", "import cac_design as cd; cd.build_model('ur5')"], 30.0),
        ("simulate --scenario ur5", _cli("simulate", "--scenario", "ur5", "--out", "{out}"), 60.0),
        ("lmi --scenario ur5", _cli("lmi", "--scenario", "ur5"), 60.0),
        ("build_model('so101')", [PY, "-c", "import cac_design as cd; cd.build_model('so101')"], 30.0),
        ("simulate --scenario so101", _cli("simulate", "--scenario", "so101", "--out", "{out}"), 60.0),
        ("lmi --scenario so101", _cli("lmi", "--scenario", "so101"), 60.0),
        ("simulate --scenario A", _cli("simulate", "--scenario", "A", "--out", "{out}"), 3.0),
        ("lmi --h 0.8 --d 0.5", _cli("lmi", "--h", "0.8", "--d", "0.5"), 3.0),
    ]
    return out


def time_once(argv: list[str], second: bool = False) -> tuple[float, float | None]:
    """Wall seconds of ``argv`` on an empty cache, and (``second``) of the same again on the cache it filled."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
        env = {**os.environ, "CAC_DESIGN_CACHE": cache}
        out = []
        for k in range(2 if second else 1):
            args = [a.replace("{out}", str(Path(work) / f"out{k}")) for a in argv]
            t = time.perf_counter()
            r = subprocess.run(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            out.append(time.perf_counter() - t)
            if r.returncode not in (0, 3):
                raise SystemExit(f"{' '.join(args)}: exit {r.returncode}\n{r.stderr[-2000:]}")
        return out[0], (out[1] if second else None)


def caps(seconds: float) -> None:
    """``derive ROBOT --bound-seconds S``: every bound's time against S (+ 10 %), from the log lines it prints."""
    for robot in ("ur5", "panda"):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "CAC_DESIGN_CACHE": cache, "CAC_DESIGN_NOTICE_AFTER": "0"}
            # a copy of the built-in spec under another name, so that the shipped certificates do not apply
            code = (
                f"import dataclasses, time, cac_design as cd\n"
                f"spec = dataclasses.replace(cd.load_robot({robot!r}), name={robot + '_copy'!r})\n"
                f"mf = cd.build_model(spec)\n"
                f"for q in ('rho_min', 'rho_max', 'c'):\n"
                f"    t = time.perf_counter(); b = mf.bound(q, time_limit={seconds})\n"
                f"    print(q, round(time.perf_counter() - t, 1), b.guaranteed, b.value)\n"
            )
            r = subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True)
            for line in r.stdout.splitlines():
                q, dt, g, v = line.split()
                print(
                    f"  {robot} {q}: {dt} s with a cap of {seconds:g} s (limit {1.1 * seconds:.1f} s), "
                    f"{'guaranteed' if g == 'True' else 'not guaranteed'}, {v}"
                )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="*", help="run the cases whose names contain one of these")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--second", action="store_true", help="also time a second run on the cache the first filled")
    ap.add_argument("--caps", type=float, default=None, metavar="S", help="also measure --bound-seconds S")
    args = ap.parse_args(argv)
    print(f"cold paths, empty cache each run, {args.runs} runs; load average {os.getloadavg()[0]:.1f}")
    print("| command | floor | first run: median (min–max) | verdict | second run: median (min–max) | load after |")
    print("|---|---|---|---|---|---|")
    for name, cmd, floor in cases():
        if args.only and not any(o in name for o in args.only):
            continue
        runs = [time_once(cmd, args.second) for _ in range(args.runs)]
        ts = [a for a, _ in runs]
        med = statistics.median(ts)
        second = "–"
        if args.second:
            t2 = [b for _, b in runs if b is not None]
            second = f"{statistics.median(t2):.2f} s ({min(t2):.2f}–{max(t2):.2f})"
        print(
            f"| `{name}` | {floor:g} s | {med:.2f} s ({min(ts):.2f}–{max(ts):.2f}) | {'ok' if med <= floor else 'OVER'} "
            f"| {second} | {os.getloadavg()[0]:.1f} |",
            flush=True,
        )
    if args.caps is not None:
        caps(args.caps)
    return 0


if __name__ == "__main__":
    sys.exit(main())

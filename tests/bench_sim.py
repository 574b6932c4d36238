"""Simulator benchmarks: build and run cost over DOF, the default tolerance's accuracy study, the paper pair's engines.

Run (each prints a table; medians over ``--repeats`` runs; quiet machine recommended)::

    python tests/bench_sim.py table [--n 2 3 4 6] [--repeats 3] [--jitcdde]
    python tests/bench_sim.py accuracy
    python tests/bench_sim.py paper [--repeats 5] [--jitcdde]
    python tests/bench_sim.py robots [--scenarios so101 ur5]
    python tests/bench_sim.py command [--repeats 5]
    python tests/bench_sim.py warm [--scenarios ur5 kinova] [--repeats 5]

``table``: planar master/slave pairs with distributed links (n = 2 is the paper's pair), Scenario A's settings.
"derive" is the models' symbolic derivation from an empty cache, "build" the simulator's (kernels and engine:
code generation and gcc) from an empty cache, with the peak memory of the process and its compilers; "warm"
is the whole ``simulate()`` call with everything cached; "integrate" the engine alone; "q err" the max
|q − q_ref| on the 5 ms grid against rtol 1e-10, at the default tolerance.
``accuracy``: max q error and Δ_p against rtol 1e-10 over a range of tolerances, Scenarios A and B, both
controllers — the study behind the default ``integrator.rtol``.
``paper``: the paper pair at several tolerances: the compiled engine, SciPy BDF on the same system, jitcdde.
``command``: the whole ``cac-design simulate --scenario A`` process, wall clock: from an empty cache (models,
kernels, engine), warm with ``--no-figures``, warm with figures.
``warm``: the whole ``cac-design simulate --no-figures`` process of 6-DOF pairs with everything cached, against the
integration it contains (``timing.integration_s`` of its summary.json) and its peak resident memory (the largest
of the process and its children, as ``wait4`` reports it); ``kinova`` is the pair that ``cac-design scenario new``
makes of example-robot-data's Kinova j2s6s200 (``kinova_description/robots/kinova.urdf``), a URDF that is not
built in. Goals: ≤ 3× the integration, ≤ 1 GB.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


THETA_HAT_FACTOR = 0.8  # initial estimates of the n >= 3 pairs: 80 % of the true θ (as tests/jitcdde_loop.py)


def planar_specs(n: int):
    """(master, slave) of an n-link pair: the robots of the jitcdde peer (``tests/jitcdde_loop.py``; importing it
    needs no jitcdde), so that both engines integrate the same loop."""
    from jitcdde_loop import planar_pair

    return planar_pair(n)


def planar_pair(n: int, where: Path) -> Path:
    """A Scenario-A file for the n-link pair (robots inline; initial estimates 0.8 θ for n >= 3)."""
    import cac_design as cd
    from cac_design.spec.scenario import OutputSpec, scenario_to_toml

    if n == 2:
        sc = cd.scenario("A", output=OutputSpec(figures=False))
    else:
        m, s = planar_specs(n)
        tm, ts = cd.build_model(m).theta, cd.build_model(s).theta
        ini = cd.Scenario().initial
        import dataclasses

        ini = dataclasses.replace(
            ini, theta_hat_m=tuple(THETA_HAT_FACTOR * tm), theta_hat_s=tuple(THETA_HAT_FACTOR * ts)
        )
        sc = cd.scenario("A", name=f"planar{n}", master=m, slave=s, initial=ini, output=OutputSpec(figures=False))
    path = where / f"pair{n}.toml"
    path.write_text(scenario_to_toml(sc))
    return path


_CHILD = r"""
import json, resource, sys, time
from pathlib import Path
t0 = time.perf_counter()
from cac_design.spec.scenario import load_scenario
mode, path = sys.argv[1], Path(sys.argv[2])
sc = load_scenario(path)
if mode == "derive":
    from cac_design.sim.resolve import resolve
    resolve(sc, base_dir=path.parent)
else:
    from cac_design.sim import simulate
    r = simulate(sc, base_dir=path.parent)
peak = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
print(json.dumps({"wall": time.perf_counter() - t0, "peak_mb": peak / 1024.0}))
"""


def _child(mode: str, scen: Path, cache: Path) -> dict:
    env = dict(os.environ, CAC_DESIGN_CACHE=str(cache))
    p = subprocess.run(
        [sys.executable, "-c", _CHILD, mode, str(scen)], capture_output=True, text=True, env=env, timeout=3600
    )
    if p.returncode:
        raise RuntimeError(p.stderr[-2000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def _qerr(r, ref) -> float:
    cols = [c for c in ref.columns if c[:2] in ("qm", "qs") and c[2:].isdigit()]
    return max(float(np.abs(r.column(c) - ref.column(c)).max()) for c in cols)


def table(ns) -> None:
    from cac_design.sim import simulate
    from cac_design.spec.scenario import IntegratorSpec, load_scenario

    rows = []
    for n in ns.n:
        with tempfile.TemporaryDirectory() as tmpd:
            tmp = Path(tmpd)
            scen = planar_pair(n, tmp)
            cache = tmp / "cache"
            der = _child("derive", scen, cache)  # the models, from an empty cache
            cold = _child("simulate", scen, cache)  # kernels + engine (models cached), plus one run
            os.environ["CAC_DESIGN_CACHE"] = str(cache)
            sc = load_scenario(scen)
            r = simulate(sc, base_dir=scen.parent)
            warm, integ = [], []
            for _ in range(ns.repeats):
                t0 = time.perf_counter()
                r = simulate(sc, base_dir=scen.parent)
                warm.append(time.perf_counter() - t0)
                integ.append(r.summary["timing"]["integration_s"])
            ref = simulate(
                dataclasses.replace(sc, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)), base_dir=scen.parent
            )
            nx = r.states.shape[1]
            row = dict(
                n=n,
                p=r.summary["models"]["master"]["theta"].__len__(),
                states=nx,
                derive=der["wall"],
                build=cold["wall"] - statistics.median(warm),
                peak_mb=cold["peak_mb"],
                warm=statistics.median(warm),
                integrate=statistics.median(integ),
                steps=r.summary["integrator"]["steps"],
                qerr=_qerr(r, ref),
                jit=None,
            )
            if ns.jitcdde:
                row["jit"] = _jitcdde_row(n, scen, ref)
            rows.append(row)
            del os.environ["CAC_DESIGN_CACHE"]
    print("Scenario A settings, 20 s; default rtol; medians of", ns.repeats, "warm runs")
    jit = ns.jitcdde
    print(
        "| n | base parameters a side | states | derive (s) | build (s) | peak (MB) | warm `simulate()` (s) "
        "| integrate (s) | × real time | steps | max \\|q error\\| |" + (" jitcdde |" if jit else "")
    )
    print("|---" * (12 if jit else 11) + "|")
    for r in rows:
        print(
            f"| {r['n']} | {r['p']} | {r['states']} | {r['derive']:.1f} | {r['build']:.1f} | {r['peak_mb']:.0f} "
            f"| {r['warm']:.2f} | {r['integrate']:.3f} | {20.0 / r['integrate']:.0f} | {r['steps']} "
            f"| {r['qerr']:.1e} |" + (f" {r['jit']} |" if jit else "")
        )


def _jitcdde_row(n, scen, ref, rtol=1e-6) -> str:
    """jitcdde on the same loop (tests/jitcdde_loop.py; force jumps stepped onto): build, integration, q error."""
    try:
        import jitcdde_loop
    except ImportError:
        return "jitcdde not installed"
    if n > 3:
        return "not built (> 20 min: quadratic helpers)"
    from cac_design.spec.scenario import load_scenario

    m, s = planar_specs(n)
    row = jitcdde_loop.benchmark(m, s, rtols=(rtol,), repeats=1, scenario=load_scenario(scen))[0]
    cols = [c for c in ref.columns if c[:2] in ("qm", "qs") and c[2:].isdigit()]
    err = jitcdde_loop.max_q_error(row["t"], row["q"], ref.t, np.column_stack([ref.column(c) for c in cols]))
    return f"build {row['build_s']:.0f} s, run {row['integrate_s']:.2f} s, err {err:.1e}"


def accuracy(ns) -> None:
    from cac_design.sim import simulate
    from cac_design.spec.scenario import PRESETS, IntegratorSpec

    print("max |q - q_ref| on the 5 ms grid and max relative Delta_p error against rtol 1e-10 (atol = rtol/100)")
    print("| scenario | controller | rtol | steps | integrate (s) | max \\|q error\\| | max relative Δ_p error |")
    print("|---|---|---|---|---|---|---|")
    for scen in ("A", "B"):
        for ctl in ("cac", "baseline"):
            base = PRESETS[scen]
            ref = simulate(dataclasses.replace(base, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)), controller=ctl)
            for rtol in (1e-2, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6):
                r = simulate(
                    dataclasses.replace(base, integrator=IntegratorSpec(rtol=rtol, atol=rtol * 1e-2)), controller=ctl
                )
                dp = np.max(
                    np.abs(np.array(r.summary["Delta_J"]["Delta_p"]) - ref.summary["Delta_J"]["Delta_p"])
                    / np.abs(ref.summary["Delta_J"]["Delta_p"])
                )
                print(
                    f"| {scen} | {ctl} | {rtol:.0e} | {r.summary['integrator']['steps']} "
                    f"| {r.summary['timing']['integration_s']:.4f} | {_qerr(r, ref):.1e} | {dp:.1e} |"
                )


def paper(ns) -> None:
    from cac_design.sim import simulate
    from cac_design.spec.scenario import PRESETS, IntegratorSpec

    A = PRESETS["A"]
    ref = simulate(dataclasses.replace(A, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)))
    rows = []

    def bench(method, rtol, repeats):
        sc = dataclasses.replace(A, integrator=IntegratorSpec(method=method, rtol=rtol, atol=rtol * 1e-2))
        simulate(sc)
        ti, tt = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = simulate(sc)
            tt.append(time.perf_counter() - t0)
            ti.append(r.summary["timing"]["integration_s"])
        return r, statistics.median(ti), statistics.median(tt)

    for rtol in (1e-3, 1e-4, 1e-5, 1e-6):
        r, ti, tt = bench("rodas4", rtol, ns.repeats)
        rows.append(("RODAS4, compiled engine", rtol, ti, tt, r.summary["integrator"]["steps"], _qerr(r, ref)))
    for rtol in (1e-6, 1e-7):
        r, ti, tt = bench("scipy-bdf", rtol, 1)
        rows.append(("SciPy BDF, same system", rtol, ti, tt, r.summary["integrator"]["steps"], _qerr(r, ref)))
    if ns.jitcdde:
        sys.path.insert(0, str(HERE))
        try:
            import jitcdde_loop
        except ImportError:
            print("jitcdde (tests/jitcdde_loop.py) not available: skipped")
        else:
            cols = [c for c in ref.columns if c[:2] in ("qm", "qs") and c[2:].isdigit()]
            qref = np.column_stack([ref.column(c) for c in cols])
            for row in jitcdde_loop.benchmark(rtols=(1e-4, 1e-6, 1e-8), repeats=max(1, ns.repeats // 2), scenario=A):
                err = jitcdde_loop.max_q_error(row["t"], row["q"], ref.t, qref)
                rows.append(("jitcdde, jumps stepped onto", row["rtol"], row["integrate_s"], row["whole_s"], -1, err))
    print(
        "Scenario A, 20 s, proposed controller; q error against the compiled engine at rtol 1e-10 "
        f"({ref.summary['integrator']['steps']} steps); 'whole' = simulate() (or jitcdde's build + run)"
    )
    print("| method | rtol | integration (s) | whole (s) | × real time | steps | max \\|q error\\| |")
    print("|---|---|---|---|---|---|---|")
    for name, rtol, ti, tt, steps, e in rows:
        shown = "–" if steps < 0 else str(steps)
        print(f"| {name} | {rtol:.0e} | {ti:.4f} | {tt:.3f} | {20.0 / ti:.0f} | {shown} | {e:.1e} |")


def robots(ns) -> None:
    """The built-in real-robot pairs (UR5, SO-101): integration at the default tolerance against rtol 1e-10."""
    from cac_design.sim import simulate
    from cac_design.spec.scenario import PRESETS, IntegratorSpec

    print("built-in robot pairs, 20 s; default rtol; medians of", ns.repeats, "runs; q error against rtol 1e-10")
    print(
        "| scenario | n | base parameters a side | states | integrate (s) | × real time | steps | max \\|q error\\| |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in ns.scenarios:
        sc = PRESETS[name]
        r = simulate(sc)
        integ = []
        for _ in range(ns.repeats):
            r = simulate(sc)
            integ.append(r.summary["timing"]["integration_s"])
        ref = simulate(dataclasses.replace(sc, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)))
        ti = statistics.median(integ)
        n = len(r.summary["final"]["qm"])
        print(
            f"| {name} | {n} | {len(r.summary['models']['master']['theta'])} | {r.states.shape[1]} "
            f"| {ti:.3f} | {20.0 / ti:.1f} | {r.summary['integrator']['steps']} | {_qerr(r, ref):.1e} |"
        )


def _cli_argv() -> list[str]:
    """The installed ``cac-design`` script beside this interpreter, else ``python -m cac_design.cli``."""
    exe = Path(sys.executable).with_name("cac-design")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "cac_design.cli"]


def command(ns) -> None:
    """Wall clock of the whole CLI process (interpreter start, imports, build or cache look-up, run, outputs)."""
    argv = _cli_argv()

    def run(cache: Path, out: Path, *extra: str) -> float:
        env = dict(os.environ, CAC_DESIGN_CACHE=str(cache))
        t0 = time.perf_counter()
        p = subprocess.run(
            [*argv, "simulate", "--scenario", "A", "--out", str(out), "--force", *extra],
            capture_output=True,
            text=True,
            env=env,
            timeout=1800,
        )
        wall = time.perf_counter() - t0
        if p.returncode:
            raise RuntimeError(p.stderr[-2000:])
        return wall

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        cold = [run(d / f"cache{i}", d / "out", "--no-figures") for i in range(ns.repeats)]
        warm_cache = d / "cache0"
        run(warm_cache, d / "out", "--no-figures")  # byte-code and page cache warm
        warm = [run(warm_cache, d / "out", "--no-figures") for _ in range(ns.repeats)]
        figs = [run(warm_cache, d / "out") for _ in range(ns.repeats)]
    med = statistics.median
    print(f"cac-design simulate --scenario A --out DIR, wall clock of the process, medians of {ns.repeats} (min–max):")
    print("| `simulate --scenario A` | wall (s) | goal |")
    print("|---|---|---|")
    for what, xs, goal in (
        ("empty cache, `--no-figures`", cold, "≤ 3 s"),
        ("warm, `--no-figures`", warm, "≤ 0.7 s"),
        ("warm, with figures", figs, ""),
    ):
        print(f"| {what} | {med(xs):.2f} ({min(xs):.2f}–{max(xs):.2f}) | {goal} |")
    print(f"| the figures add | {med(figs) - med(warm):.2f} | ≤ 1 s |")


def _run_measured(argv: list[str], env: dict) -> tuple[float, float]:
    """(wall seconds, peak resident MiB of the process and its waited-for children) of one command (``wait4``)."""
    with tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode:
            err.seek(0)
            raise RuntimeError(f"{' '.join(argv)}: exit {p.returncode}: {err.read()[-2000:]}")
    return wall, usage.ru_maxrss / 1024.0


def warm(ns) -> None:
    """Warm ``simulate --no-figures`` of 6-DOF pairs: the whole process against its integration, and its peak."""
    argv = _cli_argv()
    med = statistics.median
    print(f"cac-design simulate --no-figures, everything cached; medians of {ns.repeats} runs (min–max)")
    print("| pair | wall (s) | integration (s) | wall / integration | peak (MiB) | goal |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        env = dict(os.environ, CAC_DESIGN_CACHE=str(d / "cache"))
        for name in ns.scenarios:
            if name == "kinova":
                from bench_cold import _erd  # example-robot-data's file, or None when not installed

                urdf = _erd("kinova_description/robots/kinova.urdf")
                if urdf is None:
                    raise SystemExit("bench_sim warm: example-robot-data's kinova.urdf is not installed")
                scen = d / "kinova_pair.toml"
                subprocess.run(
                    [*argv, "scenario", "new", "--master", urdf, "--slave", urdf, "--out", str(scen)],
                    env=env,
                    check=True,
                    capture_output=True,
                )
                source = ["--config", str(scen)]
            else:
                source = ["--scenario", name]
            out = d / f"out-{name}"
            cmd = [*argv, "simulate", *source, "--no-figures", "--force", "--out", str(out)]
            subprocess.run(cmd, env=env, check=True, capture_output=True)  # fills the cache (the cold run)
            subprocess.run(cmd, env=env, check=True, capture_output=True)  # byte-code and page cache warm
            walls, integ, peaks = [], [], []
            for _ in range(ns.repeats):
                w, peak = _run_measured(cmd, env)
                walls.append(w)
                peaks.append(peak)
                integ.append(json.loads((out / "summary.json").read_text())["timing"]["integration_s"])
            ratios = [w / i for w, i in zip(walls, integ)]
            print(
                f"| {name} | {med(walls):.2f} ({min(walls):.2f}–{max(walls):.2f}) | {med(integ):.2f} "
                f"| {med(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f}) | {med(peaks):.0f} | ≤ 3×, ≤ 1024 MiB |"
            )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    t = sub.add_parser("table")
    t.add_argument("--n", type=int, nargs="+", default=[2, 3, 4, 6])
    t.add_argument("--repeats", type=int, default=3)
    t.add_argument("--jitcdde", action="store_true")
    sub.add_parser("accuracy")
    rb = sub.add_parser("robots")
    rb.add_argument("--scenarios", nargs="+", default=["so101", "ur5"])
    rb.add_argument("--repeats", type=int, default=3)
    p = sub.add_parser("paper")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--jitcdde", action="store_true")
    c = sub.add_parser("command")
    c.add_argument("--repeats", type=int, default=5)
    w = sub.add_parser("warm")
    w.add_argument("--scenarios", nargs="+", default=["ur5", "kinova"])
    w.add_argument("--repeats", type=int, default=5)
    ns = ap.parse_args()
    run = {"table": table, "accuracy": accuracy, "paper": paper, "robots": robots, "command": command, "warm": warm}
    run[ns.what](ns)


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    main()

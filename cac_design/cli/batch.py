"""``cac-design batch``: Monte-Carlo batches, worst-case delays and certified-versus-observed maps, on Dask.

Sub-commands::

    cac-design batch runs       --scenario A --runs 256 --params 0.2 --out DIR      # random delays in (h_i, d_i)
    cac-design batch worst-case --scenario A --out DIR                              # the worst admissible delays
    cac-design batch map        --scenario A --sweep h=0.1:2:20 --sweep d=0:0.95:20 --out DIR
    cac-design batch replay     DIR --run 17 --out DIR2                             # one run as scenario.toml

Work runs on a Dask LocalCluster of ``--workers`` processes (default: one per CPU), on an existing cluster
(``--scheduler tcp://host:8786``), or in this process (``--serial``); the numbers are the same.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

#: library field → flag
_FLAGS = {
    "runs": "--runs",
    "seed": "--seed",
    "grid": "--grid",
    "measures": "--measures",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "axis": "--sweep",
    "objective": "--objective",
    "restarts": "--restarts",
    "local": "--local",
    "local_starts": "--local-starts",
    "harmonics": "--harmonics",
    "band": "--band",
    "trace_dt": "--trace-dt",
    "run": "--run",
    "floor": "--floor",
    "delays.kind": "--delays",
    "delays.h_m": "--hm",
    "delays.h_s": "--hs",
    "delays.d_m": "--dm",
    "delays.d_s": "--ds",
    "delays.floor": "--floor",
    "delays.harmonics": "--harmonics",
    "delays.band": "--band",
    "delays.traces": "--trace",
    "parameters.spread": "--params",
    "parameters.mode": "--params-mode",
    "parameters.sides": "--params-sides",
    "h_m": "--hm",
    "h_s": "--hs",
    "d_m": "--dm",
    "d_s": "--ds",
    "batch.json": "DIR",
}


def flag_for(ns: argparse.Namespace, field: str) -> str | None:
    if field in _FLAGS:
        return _FLAGS[field]
    if field.startswith("force."):
        return "--force-" + field.split(".", 1)[1].replace("_", "-")
    if field == "scenario":
        return "--config" if getattr(ns, "config", None) else "--scenario"
    if field.startswith("scenario.") and getattr(ns, "config", None):
        return f"{ns.config}: {field[len('scenario.') :]}"
    if field.startswith("criteria."):
        return None
    return None


def _range(text: str) -> float | tuple[float, float]:
    """``V`` or ``LO,HI`` (a uniform range)."""
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or LO,HI (got {text!r})") from None
    if len(vals) == 1:
        return vals[0]
    if len(vals) == 2:
        return (vals[0], vals[1])
    raise argparse.ArgumentTypeError(f"expected a number or LO,HI (got {text!r})")


def _band(text: str) -> tuple[float, float]:
    v = _range(text)
    if not isinstance(v, tuple):
        raise argparse.ArgumentTypeError(f"expected LO,HI in rad/s (got {text!r})")
    return v


def _common(p: argparse.ArgumentParser, *, scenario: bool = True) -> None:
    if scenario:
        src = p.add_mutually_exclusive_group(required=True)
        src.add_argument("--scenario", metavar="NAME", help="built-in scenario preset (A: free motion, B: wall)")
        src.add_argument("--config", metavar="FILE", help="scenario TOML file (its robots and traces found beside it)")
        p.add_argument(
            "--controller",
            choices=("cac", "baseline"),
            default=None,
            help="proposed composite adaptive controller (cac) or the baseline reconstruction",
        )
        p.add_argument("--variant", choices=("printed", "exact"), default=None, help="z-law of the proposed controller")
        p.add_argument("--horizon", type=float, default=None, metavar="S", help="simulated time of every run (s)")
        p.add_argument("--no-compile", action="store_true", help="the Python engine instead of compiled C (slow)")
    ex = p.add_argument_group("where the runs are computed")
    ex.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="Dask LocalCluster of N single-threaded worker processes (default: one per CPU)",
    )
    ex.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="address of a running Dask scheduler (tcp://host:8786) instead of a LocalCluster",
    )
    ex.add_argument("--serial", action="store_true", help="compute every run in this process (no Dask)")
    p.add_argument(
        "--cache-dir",
        default=None,
        help="directory for compiled code (default $CAC_DESIGN_CACHE or the "
        "user cache directory); workers on other machines use their own",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite existing results in --out")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")


def _box_flags(p: argparse.ArgumentParser, what: str) -> None:
    g = p.add_argument_group(f"delay box ({what}; default: the scenario's delays' bounds)")
    g.add_argument("--h", type=float, default=None, help="h_m = h_s: bound of both delays (s)")
    g.add_argument("--d", type=float, default=None, help="d_m = d_s: bound of both delay rates, in [0, 1)")
    g.add_argument("--hm", type=float, default=None, help="h_m: bound of T_m, master to slave (s)")
    g.add_argument("--hs", type=float, default=None, help="h_s: bound of T_s, slave to master (s)")
    g.add_argument("--dm", type=float, default=None, help="d_m: bound of |dT_m/dt|")
    g.add_argument("--ds", type=float, default=None, help="d_s: bound of |dT_s/dt|")
    g.add_argument("--floor", type=float, default=0.0, help="smallest delay of both channels (s; default 0)")


def _search_flags(p: argparse.ArgumentParser, *, restarts: int, local: int, local_starts: int, harmonics: int) -> None:
    g = p.add_argument_group("search")
    g.add_argument(
        "--objective",
        choices=("growth", "tracking"),
        default="growth",
        help="maximise the loop's growth (towards instability; default) or the RMS tracking error",
    )
    g.add_argument(
        "--restarts",
        type=int,
        default=restarts,
        help=f"random restarts (default {restarts}; the constant delays T_i = h_i are one of them)",
    )
    g.add_argument("--local", type=int, default=local, help=f"steps of each local search (default {local})")
    g.add_argument(
        "--local-starts",
        type=int,
        default=local_starts,
        help=f"local searches, from the best restarts (default {local_starts})",
    )
    g.add_argument(
        "--harmonics",
        type=int,
        default=harmonics,
        help=f"sinusoids per channel of the searched profiles (default {harmonics})",
    )
    g.add_argument(
        "--band",
        type=_band,
        default=None,
        metavar="LO,HI",
        help="frequency band of the profiles in rad/s (default 0.2,10)",
    )
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")


def add_parser(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="batch_command", metavar="SUBCOMMAND", parser_class=type(p))
    sub.required = True
    for build in (_runs_parser, _worst_case_parser, _map_parser, _replay_parser):
        build(sub)


def _runs_parser(sub: Any) -> None:
    """``batch runs``: the scenario, the runs, the variations (delays, delay box, model error, force), gains."""
    r = sub.add_parser(
        "runs",
        help="Monte-Carlo batch: N variations of a scenario",
        description="Monte-Carlo batch: N variations of a scenario (random admissible delays, "
        "perturbed physical parameters, random operator forces, gains over a grid).",
    )
    _common(r)
    r.add_argument("--runs", type=int, default=64, help="random variations per grid point (default 64)")
    r.add_argument("--seed", type=int, default=0, help="seed: run i draws from default_rng([seed, i, ...]) (default 0)")
    _delay_variation_flags(r)
    _box_flags(r, "every run's delays stay inside")
    _model_error_flags(r)
    _force_flags(r)
    r.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=GRID",
        help="gains over a grid (k, km, ks, lam, lam_m, lam_s, gamma, delta, alpha, mu0, kappa0 with "
        "_m/_s): NAME=start:stop:num or NAME=v1,v2; repeat for a product",
    )
    r.add_argument(
        "--measures",
        choices=("light", "full"),
        default="light",
        help="light (default) or full (also the force measures of a wall scenario; slower)",
    )
    r.add_argument(
        "--export",
        action="append",
        type=int,
        default=[],
        metavar="RUN",
        help="also write run RUN as runs/RUN/scenario.toml (replayable by cac-design simulate)",
    )


def _delay_variation_flags(r: argparse.ArgumentParser) -> None:
    d = r.add_argument_group("delays")
    d.add_argument(
        "--delays",
        choices=("smooth", "recorded", "scenario"),
        default="smooth",
        help="random smooth profiles (default), random windows of recorded traces (--trace), or the "
        "scenario's own delays",
    )
    d.add_argument(
        "--trace",
        action="append",
        default=[],
        metavar="CSV",
        help="recorded delay trace (t, T): once for both channels, or twice (master, slave)",
    )
    d.add_argument("--harmonics", type=int, default=3, help="sinusoids per smooth profile (default 3)")
    d.add_argument("--band", type=_band, default=None, metavar="LO,HI", help="their frequency band, rad/s (0.2,10)")


def _model_error_flags(r: argparse.ArgumentParser) -> None:
    m = r.add_argument_group("model error")
    m.add_argument(
        "--params",
        type=float,
        nargs="?",
        const=0.2,
        default=None,
        metavar="SPREAD",
        help="perturb the true robots by ±SPREAD (default 0.2 when given without a value)",
    )
    m.add_argument(
        "--params-mode",
        choices=("physical", "theta"),
        default="physical",
        help="perturb the physical parameters (masses, centres of mass, inertias; default) or theta",
    )
    m.add_argument(
        "--params-sides",
        choices=("both", "master", "slave"),
        default="both",
        help="which robots are perturbed (default both)",
    )


def _force_flags(r: argparse.ArgumentParser) -> None:
    f = r.add_argument_group("operator force (each V or LO,HI: fixed or uniform)")
    f.add_argument(
        "--force-kind",
        choices=("pulse", "step", "ramp", "sine"),
        default=None,
        help="the force's shape (default: the scenario's)",
    )
    for name in ("amplitude", "onset", "duration", "frequency", "phase", "rise-time"):
        unit = {"amplitude": "N", "onset": "s", "duration": "s", "frequency": "Hz", "phase": "rad", "rise-time": "s"}[
            name
        ]
        f.add_argument(f"--force-{name}", type=_range, default=None, metavar="V|LO,HI", help=f"{name} ({unit})")


def _worst_case_parser(sub: Any) -> None:
    w = sub.add_parser(
        "worst-case",
        help="the admissible delays that maximise the tracking error or the growth",
        description="Search the admissible delay profiles of a design for the worst one; save it as "
        "recorded traces and a scenario that cac-design simulate replays.",
    )
    _common(w)
    _box_flags(w, "the searched delays stay inside")
    _search_flags(w, restarts=16, local=32, local_starts=2, harmonics=2)
    w.add_argument(
        "--trace-dt", type=float, default=None, metavar="S", help="sampling step of the saved traces (default 0.002 s)"
    )


def _map_parser(sub: Any) -> None:
    mp = sub.add_parser(
        "map",
        help="certified versus observed over an (h, d) grid",
        description="Over an (h, d) grid, the LMI's verdict beside the behaviour observed under the "
        "worst delays found.",
    )
    _common(mp)
    mp.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="NAME=GRID",
        required=True,
        help="an axis of the map (h, hm, hs, d, dm, ds): NAME=start:stop:num or NAME=v1,v2; one or two",
    )
    mp.add_argument("--floor", type=float, default=0.0, help="smallest delay of both channels (s; default 0)")
    _search_flags(mp, restarts=8, local=24, local_starts=1, harmonics=1)


def _replay_parser(sub: Any) -> None:
    rp = sub.add_parser(
        "replay",
        help="write one run of a batch as a scenario that cac-design simulate replays",
        description="Draw the runs of a batch again (from its batch.json) and write one as "
        "scenario.toml (+ its recorded traces).",
    )
    rp.add_argument("batch", metavar="DIR", help="the batch's output directory (with batch.json)")
    rp.add_argument("--run", type=int, required=True, help="the run's index (column 'run' of runs.csv)")
    rp.add_argument("--out", required=True, metavar="DIR", help="output directory")
    rp.add_argument("--force", action="store_true", help="overwrite existing files in --out")


# ------------------------------------------------------------------------------------------------


def _scenario(args: argparse.Namespace) -> tuple[Any, str | None]:
    import dataclasses

    from ..spec.scenario import get_scenario, load_scenario

    base = None
    if args.config:
        sc = load_scenario(args.config)
        base = str(Path(args.config).resolve().parent)
    else:
        sc = get_scenario(args.scenario)
    repl: dict[str, Any] = {}
    if args.controller:
        repl["controller"] = args.controller
    if args.horizon is not None:
        repl["horizon"] = args.horizon
    if args.variant:
        repl["cac"] = dataclasses.replace(sc.cac, variant=args.variant)
    if repl:
        from ..errors import InputError

        try:
            sc = dataclasses.replace(sc, **repl)
        except InputError as e:
            raise InputError(
                "--horizon" if e.field in ("horizon",) or e.field.startswith("delay_") else e.field, e.value, e.reason
            ) from None
    return sc, base


def _box(args: argparse.Namespace) -> dict[str, Any]:
    from ..errors import InputError

    out: dict[str, Any] = {}
    for both, (m, s) in (("h", ("hm", "hs")), ("d", ("dm", "ds"))):
        vb = getattr(args, both)
        for one in (m, s):
            v = getattr(args, one)
            if vb is not None and v is not None:
                raise InputError(f"--{both}", vb, f"sets both channels: give --{both} or --{one}, not both")
            out[f"{one[0]}_{one[1]}"] = vb if vb is not None else v
    return out


def _executor(args: argparse.Namespace) -> Any:
    from ..errors import InputError
    from ..executors import make_executor

    if args.serial and (args.workers is not None or args.scheduler):
        raise InputError("--serial", True, "computes in this process: give no --workers or --scheduler")
    if args.workers is not None and args.scheduler:
        raise InputError(
            "--workers", args.workers, "a scheduler brings its own workers: give one of --workers, --scheduler"
        )
    return make_executor(workers=args.workers, scheduler=args.scheduler, serial=args.serial)


def _progress(total: int, desc: str) -> tuple[Any, Any]:
    if not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="run" if desc != "map" else "pt", file=sys.stderr, desc=f"batch {desc}", leave=False)
    return bar, bar.update


def run(args: argparse.Namespace) -> int:
    return {"runs": _run_batch, "worst-case": _run_worst, "map": _run_map, "replay": _run_replay}[args.batch_command](
        args
    )


def _batch_variations(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """The delay, parameter and force variations of ``batch runs`` from its flags (None where not varied)."""
    from ..study.spec import DelayVariation, ForceVariation, ParameterVariation

    box = _box(args)
    delays = (
        None
        if args.delays == "scenario"
        else DelayVariation(
            kind=args.delays,
            floor=args.floor,
            harmonics=args.harmonics,
            traces=tuple(str(Path(t).resolve()) for t in args.trace),
            **({"band": args.band} if args.band else {}),
            **box,
        )
    )
    params = (
        None
        if args.params is None
        else ParameterVariation(spread=args.params, mode=args.params_mode, sides=args.params_sides)
    )
    fkw = {
        k: getattr(args, f"force_{k}") for k in ("amplitude", "onset", "duration", "frequency", "phase", "rise_time")
    }
    force = (
        ForceVariation(kind=args.force_kind, **fkw)
        if (args.force_kind or any(v is not None for v in fkw.values()))
        else None
    )
    return delays, params, force


def _batch_spec(args: argparse.Namespace) -> tuple[Any, Any]:
    """``(BatchSpec, base directory)`` of ``batch runs``; an ``--export`` outside the runs is refused."""
    from ..study.spec import BatchSpec, parse_grid

    sc, base = _scenario(args)
    delays, params, force = _batch_variations(args)
    spec = BatchSpec(
        scenario=sc,
        runs=args.runs,
        seed=args.seed,
        delays=delays,
        parameters=params,
        force=force,
        gains=tuple(parse_grid(g) for g in args.grid),
        measures=args.measures,
        base_dir=base,
        compile=False if args.no_compile else None,
        cache_dir=args.cache_dir,
    )
    for k in args.export:
        if not 0 <= k < spec.n_runs:
            from ..errors import InputError

            raise InputError("--export", k, f"must lie in [0, {spec.n_runs - 1}]")
    return spec, base


def _print_batch_summary(args: argparse.Namespace, spec: Any, res: Any) -> None:
    """The one-line (or ``--json``) summary of a finished batch on stdout."""
    stats = res.statistics()
    summary = {
        "runs": spec.n_runs,
        "points": spec.n_points,
        "out": args.out,
        "behaviour": {b: sum(s["behaviour"][b] for s in stats) for b in stats[0]["behaviour"]},
        "status": _sum_counts([s["status"] for s in stats]),
        "fraction_stable": [s["fraction_stable"] for s in stats],
        "seconds": res.meta["timing_s"]["total"],
        "executor": res.meta.get("executor"),
        "workers": res.meta.get("workers"),
    }
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        beh = ", ".join(f"{k} {v}" for k, v in summary["behaviour"].items() if v)
        print(
            f"{spec.n_runs} runs ({beh}) in {summary['seconds']:.1f} s on {summary['executor']} "
            f"({summary['workers']} worker(s)); wrote {args.out}"
        )


def _run_batch(args: argparse.Namespace) -> int:
    from ..io import OutputSet
    from ..reporting.batch_report import FILES, batch_files
    from ..study.batch import export_files, run_batch

    spec, base = _batch_spec(args)
    names = list(FILES) + [f"runs/{k:05d}" for k in args.export]
    with OutputSet(args.out, names, args.force) as oset:  # refuse early, before computing
        ex = _executor(args)
        bar, progress = _progress(spec.n_runs, "runs")
        try:
            res = run_batch(spec, executor=ex, progress=progress)
        finally:
            if bar is not None:
                bar.close()

        def write(d: Path) -> None:
            batch_files(d, res, figures=not args.no_figures)
            for k in args.export:
                export_files(res.plan.recipes[k], d / "runs" / f"{k:05d}", base_dir=base)

        oset.commit(write)
    _print_batch_summary(args, spec, res)
    return 0


def _sum_counts(ds: list[dict[str, int]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in ds:
        for k, v in d.items():
            out[k] = out.get(k, 0) + v
    return out


def _settings(args: argparse.Namespace) -> Any:
    from ..study.search import SearchSettings

    kw = dict(
        objective=args.objective,
        restarts=args.restarts,
        local=args.local,
        local_starts=args.local_starts,
        harmonics=args.harmonics,
        seed=args.seed,
    )
    if args.band:
        kw["band"] = args.band
    return SearchSettings(**kw)


def _run_worst(args: argparse.Namespace) -> int:
    from ..io import OutputSet
    from ..reporting.worstcase_report import FILES, worst_case_files
    from ..study.worstcase import TRACE_DT, worst_case_delays

    sc, base = _scenario(args)
    box = _box(args)
    st = _settings(args)
    with OutputSet(args.out, FILES, args.force) as oset:  # refuse early, before computing
        ex = _executor(args)
        bar, progress = _progress(st.restarts + st.local_starts * st.local, "worst-case")
        try:
            wc = worst_case_delays(
                sc,
                floor=args.floor,
                settings=st,
                executor=ex,
                progress=progress,
                base_dir=base,
                compile=False if args.no_compile else None,
                cache_dir=args.cache_dir,
                trace_dt=args.trace_dt if args.trace_dt is not None else TRACE_DT,
                **box,
            )
        finally:
            if bar is not None:
                bar.close()
        oset.commit(lambda d: worst_case_files(d, wc, figures=not args.no_figures))
    summary = {
        "behaviour": wc.behaviour,
        "objective": st.objective,
        "score": wc.best["score"],
        "replay": {k: wc.replay.get(k) for k in ("behaviour", "growth", "rms_tracking", "max_sync_error")},
        "nominal": {k: wc.nominal.get(k) for k in ("behaviour", "growth", "rms_tracking", "max_sync_error")},
        "lmi_certified": wc.lmi["feasible"],
        "evaluations": len(wc.evaluations),
        "out": args.out,
        "seconds": wc.meta["timing_s"]["total"],
    }
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        print(
            f"worst case ({st.objective}): {wc.behaviour}, score {wc.best['score']:.6g} (scenario's delays: "
            f"{summary['nominal']['growth' if st.objective == 'growth' else 'rms_tracking']:.6g}) after "
            f"{len(wc.evaluations)} runs; LMI {'certified' if wc.lmi['feasible'] else 'not certified'}; wrote "
            f"{args.out} (replay: cac-design simulate --config {Path(args.out) / 'scenario.toml'} --out ...)"
        )
    return 0


def _run_map(args: argparse.Namespace) -> int:
    from ..io import OutputSet
    from ..reporting.stabmap_report import FILES, stability_map_files
    from ..study.stabmap import parse_map_axis, stability_map

    sc, base = _scenario(args)
    axes = [parse_map_axis(s) for s in args.sweep]
    st = _settings(args)
    n = 1
    for _, v in axes:
        n *= len(v)
    with OutputSet(args.out, FILES, args.force) as oset:  # refuse early, before computing
        ex = _executor(args)
        bar, progress = _progress(n, "map")
        try:
            m = stability_map(
                sc,
                axes,
                settings=st,
                executor=ex,
                progress=progress,
                floor=args.floor,
                base_dir=base,
                compile=False if args.no_compile else None,
                cache_dir=args.cache_dir,
            )
        finally:
            if bar is not None:
                bar.close()
        oset.commit(lambda d: stability_map_files(d, m, figures=not args.no_figures))
    counts = m.counts()
    summary = {
        "points": len(m.points),
        "counts": counts,
        "evaluations": m.meta["evaluations"],
        "out": args.out,
        "seconds": m.meta["timing_s"]["total"],
    }
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        cs = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
        print(
            f"{len(m.points)} points ({cs}) from {m.meta['evaluations']} runs in {summary['seconds']:.1f} s; "
            f"wrote {args.out}"
        )
    if counts["counterexample"]:
        print(
            f"cac-design batch map: {counts['counterexample']} certified point(s) observed unstable (see map.csv)",
            file=sys.stderr,
        )
    return 0


def _run_replay(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..io import read_text_input
    from ..study.batch import export_run
    from ..study.plan import make_plan
    from ..study.spec import spec_from_dict

    path = Path(args.batch) / "batch.json"
    if not path.exists() and not path.is_symlink():
        raise InputError("batch.json", str(path), "not found: DIR must be the output of cac-design batch runs")
    try:
        d = json.loads(read_text_input(path, "batch.json"))
    except (json.JSONDecodeError, RecursionError) as e:
        raise InputError("batch.json", str(path), f"not JSON ({e})") from None
    if not isinstance(d, dict):
        raise InputError("batch.json", str(path), "not a batch specification (not a JSON object)")
    try:
        spec = spec_from_dict(d.get("spec", d))
    except InputError as e:  # a field of the file, not a flag of this command
        if e.field == "batch.json":
            raise
        raise InputError("batch.json", e.value, f"{e.field}: {e.reason}") from None
    if not 0 <= args.run < spec.n_runs:
        raise InputError("run", args.run, f"must lie in [0, {spec.n_runs - 1}]")
    plan = make_plan(spec)
    paths = export_run(plan.recipes[args.run], args.out, base_dir=spec.base_dir, force=args.force)
    print(
        f"run {args.run}: wrote {', '.join(p.name for p in paths)} to {args.out} "
        f"(cac-design simulate --config {Path(args.out) / 'scenario.toml'} --out ...)"
    )
    return 0

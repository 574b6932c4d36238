"""``cac-design simulate``: run the delayed master-slave loop of a scenario and write its outputs."""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path


def add_parser(p):
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", metavar="NAME", help="built-in scenario preset (A: free motion, B: wall)")
    src.add_argument(
        "--config",
        metavar="FILE",
        help="scenario TOML file (see 'cac-design scenario show A'); its "
        "master/slave may name robot files, found beside it",
    )
    p.add_argument(
        "--controller",
        choices=("cac", "baseline"),
        default=None,
        help="proposed composite adaptive controller (cac) or the baseline reconstruction",
    )
    p.add_argument(
        "--variant",
        choices=("printed", "exact"),
        default=None,
        help="z-law as printed in the paper, or the exact variant (z = P_d theta~)",
    )
    p.add_argument(
        "--prediction",
        choices=("ideal", "filtered"),
        default=None,
        help="prediction error from accelerations (ideal) or the Remark's filtered regressor",
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="S",
        help="scale the operator force (the paper drives its baseline in B with 10 F_h)",
    )
    p.add_argument(
        "--rtol",
        type=float,
        default=None,
        metavar="TOL",
        help="integrator tolerance (default: the scenario's, chosen from a measured accuracy study)",
    )
    p.add_argument(
        "--no-compile",
        action="store_true",
        help="evaluate CasADi SX in the Python engine instead of compiled C (slow; for checks)",
    )
    p.add_argument(
        "--cache-dir",
        default=None,
        help="directory for compiled code (default $CAC_DESIGN_CACHE or the user cache directory)",
    )
    p.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    p.add_argument(
        "--animate",
        nargs="?",
        const="animation.gif",
        default=None,
        metavar="FILE",
        help="also write an animation of both arms into --out (default animation.gif; .mp4 where ffmpeg exists)",
    )
    p.add_argument("--fps", type=float, default=20.0, help="frames per second of the animation (default 20)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="length of the animation in seconds (default: real time)",
    )
    p.add_argument(
        "--allow-outside-limits",
        "--allow",
        action="store_true",
        dest="allow_outside_limits",
        help="run from a start posture outside the joint limits (a warning instead of an error; the "
        "bounds are certified inside the limits only)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite existing results in --out")


def flag_for(ns, field: str) -> str | None:
    """The flag that carried a library field (scenario errors name the scenario file or preset)."""
    if field == "scenario":
        return "--config" if getattr(ns, "config", None) else "--scenario"
    if field == "force_scale":
        return "--force-scale"
    if field == "integrator.rtol":
        return "--rtol"
    if field.startswith("scenario.") and getattr(ns, "config", None):
        return f"{ns.config}: {field[len('scenario.') :]}"
    return None


def _simulate(args, sc, base, figures: bool):
    from ..sim import simulate

    bar = None
    progress = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=round(sc.horizon, 3), unit="s", file=sys.stderr, desc="simulate", leave=False)

        def progress(t):
            bar.n = round(t, 3)
            bar.refresh()

    try:
        return simulate(
            sc,
            controller=args.controller,
            variant=args.variant,
            prediction=args.prediction,
            force_scale=args.force_scale,
            compile=False if args.no_compile else None,
            cache_dir=args.cache_dir,
            progress=progress,
            base_dir=base,
            allow_outside_limits=args.allow_outside_limits,
        )
    finally:
        if bar is not None:
            bar.close()


def run(args) -> int:
    import dataclasses

    from ..errors import InputError
    from ..io import OutputSet
    from ..reporting.run_files import output_names, write_files
    from ..sim import SimStatus
    from ..spec.scenario import get_scenario, load_scenario

    base = None
    if args.config:
        sc = load_scenario(args.config)
        base = Path(args.config).resolve().parent
    else:
        sc = get_scenario(args.scenario)
    if args.rtol is not None:
        try:
            sc = dataclasses.replace(
                sc, integrator=dataclasses.replace(sc.integrator, rtol=args.rtol, atol=args.rtol * 1e-2)
            )
        except InputError as e:
            raise InputError("integrator.rtol", args.rtol, e.reason) from None
    figures = not args.no_figures and sc.output.figures
    names = output_names(figures) + ([args.animate] if args.animate else [])
    if args.animate:
        if Path(args.animate).name != args.animate or Path(args.animate).suffix.lower() not in (".gif", ".mp4"):
            raise InputError(
                "--animate", args.animate, "must be a file name ending in .gif or .mp4 (written into --out)"
            )
        if not (args.fps > 0 and args.fps <= 120):
            raise InputError("--fps", args.fps, "must be in (0, 120]")
        if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
            raise InputError("--duration", args.duration, "must be a positive number of seconds")
        from ..limits import MAX_FRAMES

        frames = (args.duration if args.duration is not None else sc.horizon) * args.fps
        if frames > MAX_FRAMES:  # checked before the run, not after it
            raise InputError(
                "--duration" if args.duration is not None else "--fps",
                args.duration if args.duration is not None else args.fps,
                f"gives {frames:.3g} frames (limit {MAX_FRAMES})",
            )
    workers = None
    if figures:  # forked before any lock or file is open: they import matplotlib while the run computes, then draw
        from ..reporting.figure_workers import FigureWorkers

        workers = FigureWorkers()
    with contextlib.ExitStack() as stack:
        if workers is not None:
            stack.callback(workers.close)
        oset = stack.enter_context(OutputSet(args.out, names, args.force))  # refuse early, before computing
        res = _simulate(args, sc, base, figures)

        def write(d: Path) -> None:
            write_files(res, d, figures=figures, draw=workers.draw if workers is not None else None)
            if args.animate:
                from ..reporting.animation import animate

                animate(res, d / args.animate, fps=args.fps, duration=args.duration)

        oset.commit(write)
    sm = res.summary
    dj = ", ".join(f"{v:.4g}" for v in sm["Delta_J"]["Delta_p"])
    print(
        f"{sm['status']}: scenario {sc.name}, controller {sm['controller']}, t = {sm['t_final']:.6g} s, "
        f"Delta_J_p = [{dj}], {sm['integrator'].get('steps', 0)} steps in {sm['timing']['integration_s']:.3f} s; "
        f"wrote {args.out}"
    )
    if res.status is not SimStatus.OK:
        print(f"cac-design simulate: solver failure: {res.message} (partial results in {args.out})", file=sys.stderr)
        return 1
    return 0

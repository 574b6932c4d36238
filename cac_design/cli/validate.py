"""``cac-design validate --engine mujoco``: a scenario's controllers driving MuJoCo arms through the delayed channel."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(p):
    p.add_argument("--engine", choices=("mujoco",), default="mujoco", help="the physics engine (MuJoCo)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", metavar="NAME", help="built-in scenario preset (A, B, ur5, so101)")
    src.add_argument("--config", metavar="FILE", help="scenario TOML file")
    src.add_argument("--design", metavar="DIR", help="a design directory holding scenario.toml")
    p.add_argument(
        "--rate", type=float, default=1000.0, metavar="HZ", help="control rate of both sides (default 1000 Hz)"
    )
    p.add_argument(
        "--timestep",
        type=float,
        default=None,
        metavar="S",
        help="MuJoCo's step (default 0.5 ms or the control period, whichever is shorter)",
    )
    p.add_argument(
        "--controllers",
        choices=("exported", "reference"),
        default="exported",
        help="the exported C controllers (default) or the Python reference law (a stand-in)",
    )
    p.add_argument("--horizon", type=float, default=None, metavar="S", help="override the scenario's horizon")
    p.add_argument("--no-render", action="store_true", help="do not render MuJoCo's scene")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite existing results in --out")


def flag_for(ns, field: str) -> str | None:
    if field == "scenario":
        return "--config" if getattr(ns, "config", None) else "--scenario"
    return {"rate": "--rate", "timestep": "--timestep", "horizon": "--horizon"}.get(field)


def _scenario(args):
    from ..errors import InputError
    from ..spec.scenario import get_scenario, load_scenario

    if args.config:
        return load_scenario(args.config), Path(args.config).resolve().parent
    if args.design:
        f = Path(args.design) / "scenario.toml"
        if not f.is_file():
            raise InputError("--design", args.design, "holds no scenario.toml")
        return load_scenario(f), f.resolve().parent
    return get_scenario(args.scenario), None


def run(args) -> int:
    import contextlib
    import os

    if not os.environ.get("DISPLAY"):  # offscreen rendering without a display: EGL (MuJoCo reads this on import)
        os.environ.setdefault("MUJOCO_GL", "egl")

    from ..io import OutputSet
    from ..reporting.validate_report import output_names, write_validation
    from ..validate import validate_mujoco

    sc, base = _scenario(args)
    names = output_names(render=not args.no_render)
    with contextlib.ExitStack() as stack:
        oset = stack.enter_context(OutputSet(args.out, names, args.force))
        res = validate_mujoco(
            sc,
            rate=args.rate,
            timestep=args.timestep,
            controllers=args.controllers,
            horizon=args.horizon,
            base_dir=base,
        )
        oset.commit(lambda d: write_validation(res, d, render=not args.no_render))
    s = res.summary
    fm = s["free_motion"]
    print(
        f"validate: scenario {s['scenario']}, {s['controllers']['kind']} controllers at {s['rate_hz']:g} Hz, "
        f"MuJoCo {s['mujoco']['version']} step {s['mujoco']['timestep']:g} s; free motion until "
        f"{fm['until_s']:.4g} s: max |q_mujoco - q_model| = {fm['max_abs_dq']:.3g} rad; wrote {args.out}"
    )
    over = [k for k, v in s["sampled_stability"].items() if v["K_dt_over_lambda_min_M"] >= 2.0]
    if over:
        print(
            f"validate: warning: K dt / lambda_min(M) >= 2 on the {' and '.join(over)}: the sampled loop is "
            f"unstable at {s['rate_hz']:g} Hz (raise --rate)",
            file=sys.stderr,
        )
    return 0 if s["complete"] else 1

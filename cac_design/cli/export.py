"""``cac-design export``: the proposed controller of a scenario (or a design) as self-contained C, per side."""

from __future__ import annotations

from pathlib import Path


def add_parser(p):
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", metavar="NAME", help="built-in scenario preset (A, B, ur5, so101)")
    src.add_argument("--config", metavar="FILE", help="scenario TOML file")
    src.add_argument("--design", metavar="DIR", help="a design's output directory (its scenario.toml)")
    p.add_argument(
        "--side", choices=("master", "slave", "both"), default="both", help="which side(s) to export (default both)"
    )
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="control rate in Hz (default 1000)")
    p.add_argument(
        "--integrator",
        choices=("implicit", "euler"),
        default="implicit",
        help="integration of the adaptation: (theta_hat, z) linearly implicit (default) or forward Euler",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (gets master/ and/or slave/)")
    p.add_argument("--force", action="store_true", help="overwrite an earlier export in --out")


def flag_for(ns, field: str) -> str | None:
    if field == "scenario":
        return (
            "--design" if getattr(ns, "design", None) else ("--config" if getattr(ns, "config", None) else "--scenario")
        )
    if field in ("side", "rate", "integrator"):
        return f"--{field}"
    return None


def run(args) -> int:
    from ..deploy.export import export_controller
    from ..errors import InputError

    if args.design:
        source = Path(args.design) / "scenario.toml"
        if not source.is_file():
            raise InputError("scenario", args.design, "holds no scenario.toml (the designed scenario)")
        scenario: str = str(source)
    else:
        scenario = args.config or args.scenario
    dirs = export_controller(
        scenario, side=args.side, rate=args.rate, out=args.out, force=args.force, integrator=args.integrator
    )
    import json
    import sys

    for side, d in dirs.items():
        meta = json.loads((d / f"cac_{side}.json").read_text())
        print(f"{side}: {d} (lib{'cac_' + side}.so, cac_{side}.h; build: {d / 'build.sh'})")
        if args.rate < meta["sampling_rate_floor_hz"]:
            print(
                f"cac-design export: note: {side}: {args.rate:g} Hz is below {meta['sampling_rate_floor_hz']:.4g} Hz, "
                "where the held damping torque alone destabilises the sampled loop (K / lambda_min(M) at q(0)); "
                "raise --rate or lower K",
                file=sys.stderr,
            )
    return 0

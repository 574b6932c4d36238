"""``cac-design design``: choose the proposed controller's gains through the delayed loop, certified, within limits."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(p):
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", metavar="NAME", help="built-in scenario preset (A, B, ur5, so101)")
    src.add_argument("--config", metavar="FILE", help="scenario TOML file")
    p.add_argument(
        "--free",
        default="K,lam,gamma,mu0",
        metavar="LIST",
        help="free gains, comma-separated: K, lam, gamma, mu0 (both sides) or K_m, lam_s ... (default K,lam,gamma,mu0)",
    )
    p.add_argument("--per-joint", action="store_true", help="K_i per joint instead of K_i = k_i I")
    p.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="bounds of a gain (K=20:500, lam_s=0.1:1); repeatable",
    )
    p.add_argument(
        "--max-torque",
        default=None,
        metavar="T[,T_SLAVE]",
        help="effort limit (N m) of every joint, or master,slave (default: the scenario's "
        "[actuators], else the robots' URDF/DH effort)",
    )
    p.add_argument(
        "--weights",
        default=None,
        metavar="TERM=W,...",
        help="weights of the objective's terms position, force, parameter, effort (default "
        "position=1,force=1,parameter=0.1,effort=0.01; each term relative to the initial gains)",
    )
    p.add_argument(
        "--h-target",
        type=float,
        default=None,
        metavar="BUDGET",
        help="maximise the certified delay bound (h_m, h_s scaled together) with the robust tracking "
        "measure (ensemble mean) at most BUDGET, instead of the weighted objective",
    )
    p.add_argument(
        "--pareto",
        nargs="?",
        const="",
        default=None,
        metavar="A:B,...",
        help="also write the Pareto fronts of the feasible evaluations (tables pareto_A_B.csv/.json and "
        "a figure): pairs of position, rms_tracking, force, parameter, effort, delay_scale, "
        "lmi_margin (default position:effort,position:delay_scale)",
    )
    p.add_argument("--popsize", type=int, default=8, help="CMA-ES population per generation (default 8)")
    p.add_argument("--generations", type=int, default=12, help="CMA-ES generations (default 12)")
    p.add_argument("--random-profiles", type=int, default=2, help="random delay profiles in the ensemble (default 2)")
    p.add_argument("--no-worst-case", action="store_true", help="leave the worst-case delays out of the ensemble")
    p.add_argument(
        "--params",
        type=float,
        default=None,
        metavar="SPREAD",
        help="model error: the random members' true robots drawn with every physical parameter x "
        "U(1 - SPREAD, 1 + SPREAD), as batch --params does (e.g. 0.2)",
    )
    p.add_argument("--margin", type=float, default=0.01, help="LMI margin: lambda_max <= -margin (default 0.01)")
    p.add_argument("--seed", type=int, default=0, help="seed of the optimiser and of the random profiles")
    p.add_argument("--resume", default=None, metavar="FILE", help="evaluations.jsonl of an earlier run to resume")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="Dask LocalCluster workers (default serial)")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite existing results in --out")


def flag_for(ns, field: str) -> str | None:
    if field == "scenario":
        return "--config" if getattr(ns, "config", None) else "--scenario"
    if field.startswith("max_torque"):
        return "--max-torque"
    if field == "free":
        return "--free"
    if field.startswith("bounds."):
        return "--bound"
    if field.startswith("budget."):
        return "--" + field.split(".", 1)[1]
    if field == "weights" or field.startswith("weights."):
        return "--weights"
    if field.startswith("parameters."):
        return "--params"
    if field == "h_target":
        return "--h-target"
    if field == "pareto":
        return "--pareto"
    return {"resume": "--resume", "margin": "--margin", "workers": "--jobs"}.get(field)


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    from ..errors import InputError

    out = {}
    for it in items:
        name, _, rng = it.partition("=")
        lo, _, hi = rng.partition(":")
        try:
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise InputError("bounds." + name.strip(), it, "must read NAME=LO:HI") from None
    return out


def _weights(text: str | None):
    from ..design import Weights
    from ..errors import InputError

    if text is None:
        return None
    kw = {}
    for it in text.split(","):
        k, _, v = it.partition("=")
        try:
            kw[k.strip()] = float(v)
        except ValueError:
            raise InputError("weights", it, "must read TERM=NUMBER") from None
    unknown = set(kw) - {"position", "force", "parameter", "effort"}
    if unknown:
        raise InputError("weights", sorted(unknown)[0], "unknown term (position, force, parameter, effort)")
    return Weights(**kw)


def _torque(text: str | None):
    from ..errors import InputError

    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError("max_torque", text, "must be a number or master,slave") from None
    if len(vals) not in (1, 2):
        raise InputError("max_torque", text, "must be a number or master,slave")
    return vals[0] if len(vals) == 1 else (vals[0], vals[1])


def _print_fronts(fronts) -> None:
    from ..reporting.design_pareto import front_stem

    for f in fronts:
        print(
            f"  Pareto front {':'.join(f.axes)}: {f.counts['front']} of {f.counts['feasible']} feasible "
            f"evaluations ({f.counts['records']} in all) -> {front_stem(f.axes)}.csv"
        )


def run(args) -> int:
    from ..design import Budget, design_gains
    from ..executors import make_executor
    from ..spec.scenario import as_scenario as load

    sc = load(args.scenario or args.config)
    pairs = None
    if args.pareto is not None:
        from ..design.pareto import parse_pairs
        from ..io import check_out_dir
        from ..reporting.design_pareto import pareto_names

        pairs = parse_pairs(args.pareto)
        check_out_dir(args.out, pareto_names(pairs, not args.no_figures), args.force)  # refuse before the work
    base = str(Path(args.config).resolve().parent) if args.config else None
    resume: list = []
    if args.resume:
        from ..reporting.design_report import load_evaluations

        resume = load_evaluations(args.resume)
    budget = Budget(popsize=args.popsize, generations=args.generations, seed=args.seed)
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=budget.evaluations, unit="candidate", file=sys.stderr, desc="design", leave=False)
    kw = {} if args.no_worst_case is False else {"worst_case": None}
    try:
        with make_executor(workers=args.jobs, serial=args.jobs is None) as ex:
            res = design_gains(
                sc,
                free=[s.strip() for s in args.free.split(",") if s.strip()],
                per_joint=args.per_joint,
                bounds=_bounds(args.bound),
                max_torque=_torque(args.max_torque),
                budget=budget,
                random_profiles=args.random_profiles,
                margin=args.margin,
                weights=_weights(args.weights),
                h_target=args.h_target,
                params=args.params,
                executor=ex,
                resume=resume,
                progress=bar.update if bar else None,
                base_dir=base,
                **kw,
            )
    finally:
        if bar is not None:
            bar.close()
    from ..reporting.design_report import write_design

    fronts = tuple(res.pareto(p, verify=True) for p in pairs) if pairs is not None else ()
    write_design(args.out, res, force=args.force, figures=not args.no_figures, fronts=fronts)
    _print_fronts(fronts)
    b, a = res.before, res.after
    print(f"design {'found' if res.success else 'FAILED'}: {res.message or 'certified, within the limits'}")
    for g in res.space.names:
        print(f"  {g:10s} {b['gains'][g]:12.5g} -> " + (f"{a['gains'][g]:12.5g}" if a else "-"))
    if a:
        print(
            f"  robust tracking (ensemble mean) {b['terms']['position']:.4g} -> {a['terms']['position']:.4g}; RMS "
            f"{b['terms']['rms_tracking']:.4g} -> {a['terms']['rms_tracking']:.4g} rad; "
            f"LMI margin {b['lmi_margin']:.4g} -> {a['lmi_margin']:.4g} (SDP: {res.certificate.get('status')})"
        )
    if a and "delay_scale" in a:
        lmi = res.problem.lmi.base
        s0, s1 = res.problem.lmi.delay_scale(res.initial), a["delay_scale"]
        print(
            f"  certified delay bounds h_m, h_s: {s0 * lmi.h_m:.4g}, {s0 * lmi.h_s:.4g} -> {s1 * lmi.h_m:.4g}, "
            f"{s1 * lmi.h_s:.4g} s"
        )
    print(f"  {len(res.evaluations)} evaluations in {res.meta['timing_s']:.1f} s; written to {args.out}")
    return 0 if res.success else 1

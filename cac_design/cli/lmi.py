"""``cac-design lmi``: the LMI of the Theorem / Proposition at a point, the delay margin, sweeps and reports.

Inputs come from :func:`cac_design.analysis.resolve.resolve_lmi_inputs` (robots, a scenario, explicit flags,
the paper's defaults); library fields in its errors are mapped back to the flags here (:func:`flag_for`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
from typing import Any

from ..errors import InputError

#: input field -> (per-channel flag, both-channel flag)
_FLAGS = {
    "h_m": ("hm", "h"),
    "h_s": ("hs", "h"),
    "d_m": ("dm", "d"),
    "d_s": ("ds", "d"),
    "lam_m": ("lam_m", "lam"),
    "lam_s": ("lam_s", "lam"),
    "k_m": ("km", "k"),
    "k_s": ("ks", "k"),
    "rho_m": ("rho_m", None),
    "rho_s": ("rho_s", None),
}
#: library field -> flag, for the fields that are not channel quantities
_STATIC_FLAGS = {
    "dof": "--dof",
    "form": "--form",
    "method": "--method",
    "ratio": "--ratio",
    "sweep": "--sweep",
    "jobs": "--jobs",
    "out": "--out",
    "master": "--master",
    "slave": "--slave",
    "scenario": "--scenario",
    "controller": "--controller",
    "delay_bounds": "--delay-bounds",
    "scheduler": "--scheduler",
    "workers": "--jobs",
}
SINGLE_FILES = ("report.md", "report.tex", "result.json")  # as in cac_design.reporting.lmi_report
SWEEP_FILES = ("sweep.csv", "sweep.json", "map.png", "map.pdf", "report.md", "report.tex")


def _num(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return v


def add_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``cac-design lmi`` (contract: the README's tour)."""
    _robot_flags(p)
    _point_flags(p)
    _analysis_flags(p)
    _output_flags(p)


#: the numeric flags of the point: (flag, dest or None, help)
_POINT_FLAGS: tuple[tuple[str, str | None, str], ...] = (
    ("--h", None, "delay bound h for both channels (per-channel flags override)"),
    ("--hm", None, "master-to-slave delay bound h_m, eq. (BoundofDelay)"),
    ("--hs", None, "slave-to-master delay bound h_s"),
    ("--d", None, "delay-rate bound d for both channels, |dT/dt| <= d < 1"),
    ("--dm", None, "delay-rate bound d_m"),
    ("--ds", None, "delay-rate bound d_s"),
    ("--lam", None, "λ for both robots (eqs. eta_m, eta_s)"),
    ("--lam-m", "lam_m", "λ_m"),
    ("--lam-s", "lam_s", "λ_s"),
    ("--k", None, "K = k I for both robots"),
    ("--km", None, "K_m = k_m I"),
    ("--ks", None, "K_s = k_s I"),
    ("--rho-m", "rho_m", "ρ_m^M (default: the master model's bound)"),
    ("--rho-s", "rho_s", "ρ_s^M (default: the slave model's bound)"),
)


def _robot_flags(p: argparse.ArgumentParser) -> None:
    r = p.add_argument_group("robots and scenario (default: the paper's robots and operating point)")
    r.add_argument(
        "--master", metavar="ROBOT", help="master robot (built-in name or robot spec file): gives ρ_m^M and n"
    )
    r.add_argument("--slave", metavar="ROBOT", help="slave robot (built-in name or robot spec file): gives ρ_s^M and n")
    r.add_argument(
        "--scenario",
        metavar="NAME|FILE",
        help="scenario preset (A, B) or TOML file: gives the robots, the "
        "gains K_i, λ_i, the delay bounds of its delay profiles and the form (Ξ with a wall or "
        "operator force)",
    )
    r.add_argument(
        "--controller",
        choices=("cac", "baseline"),
        default=None,
        help="whose gains to take from --scenario (default: the scenario's controller)",
    )
    r.add_argument(
        "--delay-bounds",
        choices=("global", "horizon"),
        default="global",
        help="delay bounds from --scenario: valid for all t >= 0 (global, default, as the Theorem needs) "
        "or measured on the scenario's horizon",
    )


def _point_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "point (explicit flags override robots and scenario; paper defaults: h_m=0.6, h_s=1.2, "
        "d_m=0.9, d_s=0.95, λ=0.5, K=100 I)"
    )
    for flag, dest, text in _POINT_FLAGS:
        extra: dict[str, Any] = {"dest": dest} if dest else {}
        g.add_argument(flag, type=_num, help=text, **extra)
    g.add_argument(
        "--dof",
        type=int,
        default=None,
        help="n, size of R_i and K_i, when no robot is named (then give "
        "--rho-m and --rho-s unless n = 2, the paper's robots)",
    )
    g.add_argument(
        "--form",
        choices=("theorem", "proposition"),
        default=None,
        help="Π of the Theorem (free motion) or Ξ of the Proposition (external forces); default: from "
        "--scenario, else theorem",
    )


def _analysis_flags(p: argparse.ArgumentParser) -> None:
    a = p.add_argument_group("analysis")
    a.add_argument(
        "--method",
        choices=("sdp", "closed-form", "both"),
        default="both",
        help="SDP (Clarabel), exact closed form, or both (closed form + SDP certification; default)",
    )
    a.add_argument(
        "--max-delay",
        action="store_true",
        help="also put the largest delay bound h_max into --json (the readable output always shows it)",
    )
    a.add_argument(
        "--ratio",
        type=_num,
        default=None,
        help="h_s/h_m along which h_max is taken (default: the scenario's own h_s/h_m with --scenario, else h_m = h_s)",
    )
    a.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="NAME=GRID",
        help="sweep an axis (h, hm, hs, d, dm, ds, k, km, ks, lam, lam_m, lam_s, rho_m, rho_s) over "
        "start:stop:num or v1,v2,...; repeat for more axes",
    )
    a.add_argument("--map-axes", default=None, metavar="X,Y", help="the two swept axes of the map (default: first two)")
    a.add_argument(
        "--jobs",
        type=int,
        default=2,
        help="worker processes (a Dask LocalCluster) for SDP sweeps of "
        "2000 points or more (default 2; smaller sweeps run in this process, with the same numbers)",
    )
    a.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="address of a running Dask scheduler (tcp://host:8786) for the SDP path of sweeps",
    )


def _output_flags(p: argparse.ArgumentParser) -> None:
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    o.add_argument("--check", action="store_true", help="exit 3 unless the LMI is certified feasible (every point)")
    o.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write report.md, report.tex and result.json (sweeps: "
        "sweep.csv, sweep.json, map.png/.pdf, report.md/.tex)",
    )
    o.add_argument("--force", action="store_true", help="overwrite existing files in --out")


def _flag_of(args: argparse.Namespace, field: str) -> str:
    one, both = _FLAGS.get(field, (field, None))
    if getattr(args, one, None) is None and both and getattr(args, both, None) is not None:
        return "--" + both
    return "--" + one.replace("_", "-")


def flag_for(args: argparse.Namespace, field: str) -> str | None:
    """The flag behind a library field of :class:`~cac_design.errors.InputError` (``None``: keep the field)."""
    field = {"K_m": "k_m", "K_s": "k_s"}.get(field, field)
    if field in _FLAGS:
        return _flag_of(args, field)
    if field.startswith("sweep axis "):
        return "--sweep " + field.removeprefix("sweep axis ")
    return _STATIC_FLAGS.get(field)


def _resolve(args: argparse.Namespace) -> Any:
    """The :class:`~cac_design.analysis.resolve.ResolvedLmiInputs` of the flags, with flags as sources."""
    from ..analysis.resolve import resolve_lmi_inputs, sources_as

    given: dict[str, Any] = {}
    for field, (one, both) in _FLAGS.items():
        v = getattr(args, one, None)
        if v is None and both:
            v = getattr(args, both, None)
        if v is not None:
            given["K_" + field[2:] if field.startswith("k_") else field] = v
    res = resolve_lmi_inputs(
        args.scenario,
        master=args.master,
        slave=args.slave,
        controller=args.controller,
        form=args.form,
        delay_bounds=args.delay_bounds,
        dof=args.dof,
        **given,
    )
    flags = {f: _flag_of(args, f) for f in _FLAGS}
    flags.update(dof="--dof", form="--form")
    return dataclasses.replace(res, sources=sources_as(res.sources, flags))


def _output_set(args: argparse.Namespace, names: tuple[str, ...]) -> Any:
    """The :class:`~cac_design.io.OutputSet` of ``--out`` (checked now, before any work), or a null context."""
    if not args.out:
        return contextlib.nullcontext(None)
    from ..io import OutputSet

    return OutputSet(args.out, names, args.force)


def run(args: argparse.Namespace) -> int:
    """Run ``cac-design lmi``; returns the exit code (0 result, 1 no verdict, 3 failed ``--check``)."""
    from ..limits import MAX_DOF, MAX_WORKERS

    if args.dof is not None and args.dof > MAX_DOF:  # before the inputs that n asks for (--rho-m, --rho-s)
        raise InputError("dof", args.dof, f"too many joints (limit {MAX_DOF})")
    if args.jobs < 1:
        raise InputError("jobs", args.jobs, "must be >= 1")
    if args.jobs > MAX_WORKERS:
        raise InputError("jobs", args.jobs, f"too many worker processes (limit {MAX_WORKERS})")
    if args.ratio is not None and args.ratio <= 0:
        raise InputError("ratio", args.ratio, "must be > 0")
    axes = []
    if args.sweep:
        from ..analysis.sweep import parse_axis

        axes = [parse_axis(s) for s in args.sweep]
    res = _resolve(args)
    if axes:
        return _run_sweep(args, res.inputs, axes, res.sources)
    with _output_set(args, SINGLE_FILES) as oset:
        return _run_point(args, res, oset)


def _run_point(args: argparse.Namespace, res: Any, oset: Any = None) -> int:
    from ..analysis.lmi import lmi_record

    want_hmax = args.max_delay or not args.json  # the readable verdict always shows the largest delay
    ratio = args.ratio if args.ratio is not None else res.ratio  # a scenario's own h_s/h_m unless --ratio
    out = lmi_record(
        res.inputs, args.method, ratio=ratio, max_delay=want_hmax, sources=res.sources, provenance=res.provenance()
    )
    if not args.max_delay:
        hm = out.pop("h_max_detail", None)
        out.pop("h_max", None)
    else:
        hm = out["h_max_detail"]
    if oset is not None:
        from ..reporting.lmi_report import lmi_check_files

        record = {**out, "h_max_detail": hm} if hm else out
        oset.commit(lambda d: lmi_check_files(d, record))
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        print(_readable(out, hm))
    if out["status"] in ("solver_failed", "check_failed", "inaccurate"):
        print(
            f"cac-design lmi: solver failure: no verdict ({out['status']}"
            + (f": {out['detail']}" if out.get("detail") else "")
            + ")",
            file=sys.stderr,
        )
        return 1
    return 3 if (args.check and not out["feasible"]) else 0


def _certificate_line(out: dict[str, Any]) -> str:
    """What the numpy certificate establishes, in words (never a bare ``verified = True``)."""
    c, X = out["certificate"], out["matrix"]
    if not c:
        return "  certificate: none (no solution to check)"
    state = "verified" if c["verified"] else "NOT verified"
    if c["kind"] == "primal" and c["max_eig"] is not None:
        return (
            f"  certificate of feasibility (primal: R_m, R_s ≻ 0 with {X}(R) ≺ 0): {state}; numpy "
            f"λ_max({X}(R)) = {c['max_eig']:.9g}, min eig R = {c['min_eig_R']:.3g}"
        )
    if c["kind"] == "dual":
        bound = (
            f"dual bound = {c['dual_bound']:.6g} ≥ 0"
            if c.get("dual_bound") is not None
            else "α_m or α_s ≤ 0, so no R makes it negative definite"
        )
        return (
            f"  certificate of infeasibility (dual: Z ⪰ 0 with ⟨Z, {X}(R)⟩ ≥ 0 for every R ≻ 0): {state}; numpy {bound}"
        )
    if c["kind"] == "closed-form":
        if c["max_eig"] is None or not c["basis"].startswith("numpy"):  # an extreme scale: the exact condition
            return f"  certificate of infeasibility (exact closed form): {state}; {c['basis']}"
        return (
            f"  certificate of infeasibility (exact closed form): {state}; numpy λ_max({X}(r* I)) = "
            f"{c['max_eig']:.9g} reproduces t* > 0 at the minimiser"
        )
    eig = "none" if c["max_eig"] is None else f"{c['max_eig']:.3g}"
    return f"  certificate: none (|t*| within the decision tolerance: no verdict to certify); numpy λ_max = {eig}"


def _readable(out: dict[str, Any], hm: dict[str, Any] | None) -> str:
    x = out["inputs"]
    X = out["matrix"]
    head = (
        f"LMI of the Theorem: Π ≺ 0, eq. (LMI_PI), n = {x['dof']}"
        if x["form"] == "theorem"
        else f"LMI of the Proposition: Ξ ≺ 0 (Π of eq. (LMI_PI) with the ν-terms doubled), n = {x['dof']}"
    )
    lines = [head]
    origin = []
    if out.get("scenario"):
        origin.append(f"scenario {out['scenario']} (gains of the {out['controller']} controller)")
    if out.get("robots"):
        origin.append(f"robots {out['robots']['master']}, {out['robots']['slave']}")
    if out.get("delay_bounds"):
        origin.append(
            "delay bounds valid for all t ≥ 0 (global)"
            if out["delay_bounds"]["choice"] == "global"
            else "delay bounds measured on the scenario's horizon"
        )
    if origin:
        lines.append("  from " + "; ".join(origin))
    lines += [
        f"  h_m = {x['h_m']:g}, h_s = {x['h_s']:g}, d_m = {x['d_m']:g}, d_s = {x['d_s']:g}, "
        f"λ_m = {x['lam_m']:g}, λ_s = {x['lam_s']:g}, k_m = {x['k_m']:g}, k_s = {x['k_s']:g}, "
        f"ρ_m^M = {x['rho_m']:.8g}, ρ_s^M = {x['rho_s']:.8g}",
        f"  ν_m = {x['nu_m']:.6g}, ν_s = {x['nu_s']:.6g}, α_m = {x['alpha_m']:.6g}, α_s = {x['alpha_s']:.6g}",
        f"verdict: {out['status'].upper()}" + (f" ({out['detail']})" if out.get("detail") else ""),
    ]
    margin = "none" if out["margin"] is None else f"{out['margin']:.9g}"
    lines.append(
        f"  margin t* = min_R λ_max({X}) = {margin}  [{out['method']}"
        + (f", {out['solver']}, decision tol {out['tolerance']:g}]" if out["solver"] else "]")
    )
    if out.get("margin_sdp") is not None and out["method"] == "both":
        lines.append(f"  SDP margin = {out['margin_sdp']:.9g}, closed form = {out['margin_closed_form']:.9g}")
    lines.append(_certificate_line(out))
    if hm:
        lines.append(
            f"largest delay at these gains: h_m < {hm['h_m']:.9g} with h_s = {hm['ratio']:g}·h_m "
            f"(< {hm['h_s']:.9g})  [{hm['method']}]"
        )
    lines.append(
        "condition: feasible ⇔ α_m, α_s > 0 and (h_m + h_s)² < α_m α_s: "
        f"{(x['h_m'] + x['h_s']) ** 2:.6g} vs {x['alpha_m'] * x['alpha_s']:.6g}"
    )
    lines += [f"note: {n}" for n in out.get("notes", [])]
    return "\n".join(lines)


def _run_sweep(args: argparse.Namespace, inputs: Any, axes: list[Any], src: dict[str, str]) -> int:
    from ..analysis.sweep import run_sweep

    names = [n for n, _ in axes]
    map_axes = None
    if args.map_axes:
        map_axes = [s.strip() for s in args.map_axes.split(",")]
        from ..analysis.sweep import _ALIASES

        map_axes = [_ALIASES.get(a, a) for a in map_axes]
        if len(map_axes) not in (1, 2) or any(a not in names for a in map_axes) or len(set(map_axes)) != len(map_axes):
            raise InputError(
                "--map-axes", args.map_axes, f"must name one or two distinct swept axes ({', '.join(names)})"
            )
    n_points = 1
    for _, v in axes:
        n_points *= len(v)
    with _output_set(args, SWEEP_FILES) as oset:
        bar = _progress(n_points)
        try:
            sweep = run_sweep(
                inputs,
                axes,
                method=args.method,
                jobs=args.jobs,
                progress=bar.update if bar else None,
                scheduler=args.scheduler,
            )
        finally:
            if bar:
                bar.close()
        if oset is not None:
            from ..reporting.lmi_report import sweep_files

            oset.commit(lambda d: sweep_files(d, sweep, map_axes or (), sources=src))
    summary = {
        "n_points": sweep.n_points,
        "counts": sweep.counts(),
        "method": sweep.method,
        "form": sweep.form,
        "axes": {n: [float(v[0]), float(v[-1]), len(v)] for n, v in axes},
        "out": args.out,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        listed = ", ".join(f"{k} {v}" for k, v in sorted(sweep.counts().items()))
        print(f"swept {sweep.n_points} points ({sweep.method}): {listed}" + (f"; wrote {args.out}" if args.out else ""))
    bad = {"solver_failed", "check_failed", "inaccurate"} & set(sweep.counts())
    if bad:
        counts = sweep.counts()
        print(
            "cac-design lmi: solver failure: no verdict at "
            + ", ".join(f"{counts[b]} point(s) ({b})" for b in sorted(bad)),
            file=sys.stderr,
        )
        return 1
    return 3 if (args.check and sweep.counts().get("feasible", 0) != sweep.n_points) else 0


def _progress(total: int) -> Any:
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="pt", file=sys.stderr, desc="lmi sweep")

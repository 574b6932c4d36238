"""``cac-design lmi``: the LMI of the Theorem / Proposition at a point, the delay margin, sweeps and reports."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..analysis.lmi_inputs import PAPER_POINT as _DEFAULTS  # numpy only
from ..errors import CacError, InputError
#: input field -> (per-channel flag, both-channel flag)
_FLAGS = {"h_m": ("hm", "h"), "h_s": ("hs", "h"), "d_m": ("dm", "d"), "d_s": ("ds", "d"),
          "lam_m": ("lam_m", "lam"), "lam_s": ("lam_s", "lam"), "k_m": ("km", "k"), "k_s": ("ks", "k"),
          "rho_m": ("rho_m", None), "rho_s": ("rho_s", None)}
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
    """Options of ``cac-design lmi`` (contract: DESIGN.md)."""
    g = p.add_argument_group("point (paper defaults: h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, λ=0.5, K=100 I)")
    g.add_argument("--h", type=_num, help="delay bound h for both channels (per-channel flags override)")
    g.add_argument("--hm", type=_num, help="master-to-slave delay bound h_m, eq. (BoundofDelay)")
    g.add_argument("--hs", type=_num, help="slave-to-master delay bound h_s")
    g.add_argument("--d", type=_num, help="delay-rate bound d for both channels, |dT/dt| <= d < 1")
    g.add_argument("--dm", type=_num, help="delay-rate bound d_m")
    g.add_argument("--ds", type=_num, help="delay-rate bound d_s")
    g.add_argument("--lam", type=_num, help="λ for both robots (eqs. eta_m, eta_s)")
    g.add_argument("--lam-m", dest="lam_m", type=_num, help="λ_m")
    g.add_argument("--lam-s", dest="lam_s", type=_num, help="λ_s")
    g.add_argument("--k", type=_num, help="K = k I for both robots")
    g.add_argument("--km", type=_num, help="K_m = k_m I")
    g.add_argument("--ks", type=_num, help="K_s = k_s I")
    g.add_argument("--rho-m", dest="rho_m", type=_num, help="ρ_m^M (default: the paper-master model's bound)")
    g.add_argument("--rho-s", dest="rho_s", type=_num, help="ρ_s^M (default: the paper-slave model's bound)")
    g.add_argument("--dof", type=int, default=None, help="n, size of R_i and K_i (default: the robots' dof, 2)")
    g.add_argument("--form", choices=("theorem", "proposition"), default="theorem",
                   help="Π of the Theorem (free motion) or Ξ of the Proposition (external forces)")
    a = p.add_argument_group("analysis")
    a.add_argument("--method", choices=("sdp", "closed-form", "both"), default="both",
                   help="SDP (Clarabel), exact closed form, or both (closed form + SDP certification; default)")
    a.add_argument("--max-delay", action="store_true", help="also compute the largest delay bound h_max")
    a.add_argument("--ratio", type=_num, default=None, help="h_s/h_m along which h_max is taken (default: h_m = h_s)")
    a.add_argument("--sweep", action="append", default=[], metavar="NAME=GRID",
                   help="sweep an axis (h, hm, hs, d, dm, ds, k, km, ks, lam, lam_m, lam_s, rho_m, rho_s) over "
                        "start:stop:num or v1,v2,...; repeat for more axes")
    a.add_argument("--map-axes", default=None, metavar="X,Y", help="the two swept axes of the map (default: first two)")
    a.add_argument("--jobs", type=int, default=2, help="processes for SDP sweeps (default 2)")
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    o.add_argument("--check", action="store_true", help="exit 3 unless the LMI is certified feasible (every point)")
    o.add_argument("--out", default=None, metavar="DIR", help="write report.md, report.tex and result.json (sweeps: "
                   "sweep.csv, sweep.json, map.png/.pdf, report.md/.tex)")
    o.add_argument("--force", action="store_true", help="overwrite existing files in --out")


def _flag_of(args, field: str) -> str:
    one, both = _FLAGS.get(field, (field, None))
    if getattr(args, one, None) is None and both and getattr(args, both, None) is not None:
        return "--" + both
    return "--" + one.replace("_", "-")


def _resolve(args) -> tuple[dict, dict[str, str]]:
    vals, src = {}, {}
    for field, (one, both) in _FLAGS.items():
        v = getattr(args, one, None)
        if v is not None:
            vals[field], src[field] = v, f"--{one.replace('_', '-')}"
        elif both and getattr(args, both, None) is not None:
            vals[field], src[field] = getattr(args, both), f"--{both}"
        elif field in _DEFAULTS:
            vals[field], src[field] = _DEFAULTS[field], "paper default"
    dof = args.dof
    if dof is not None and dof < 1:
        raise InputError("--dof", dof, "must be a positive integer")
    for field, robot in (("rho_m", "paper-master"), ("rho_s", "paper-slave")):
        if field not in vals:
            model = _model(robot)
            vals[field], src[field] = float(model.rho_max), f"robot model {robot} (build_model().rho_max)"
            dof = dof if dof is not None else int(model.dof)
    vals["dof"] = dof if dof is not None else 2
    src["dof"] = "--dof" if args.dof is not None else "robots' dof"
    return vals, src


def _model(robot: str):
    try:
        from ..codegen import build_model
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise CacError(f"cannot load the robot model {robot} ({exc}); pass --rho-m and --rho-s") from None
    return build_model(robot)


def _inputs(args, vals: dict):
    from ..analysis.lmi_inputs import LmiInputs

    kw = {k: vals[k] for k in ("h_m", "h_s", "d_m", "d_s", "lam_m", "lam_s", "rho_m", "rho_s")}
    try:
        return LmiInputs(**kw, K_m=vals["k_m"], K_s=vals["k_s"], form=args.form, dof=vals["dof"])
    except InputError as exc:
        field = {"K_m": "k_m", "K_s": "k_s"}.get(exc.field, exc.field)
        raise InputError(_flag_of(args, field), exc.value, exc.reason) from None


def _precheck_out(args, names) -> None:
    if args.out and Path(args.out).exists():
        from ..io import prepare_out_dir

        prepare_out_dir(args.out, names, args.force)


def run(args) -> int:
    """Run ``cac-design lmi``; returns the exit code (0 result, 1 no verdict, 3 failed ``--check``)."""
    if args.jobs < 1:
        raise InputError("--jobs", args.jobs, "must be >= 1")
    if args.ratio is not None and args.ratio <= 0:
        raise InputError("--ratio", args.ratio, "must be > 0")
    axes = []
    if args.sweep:
        from ..analysis.sweep import parse_axis

        axes = [parse_axis(s) for s in args.sweep]
    vals, src = _resolve(args)
    inputs = _inputs(args, vals)
    if axes:
        return _run_sweep(args, inputs, axes, src)
    _precheck_out(args, SINGLE_FILES)
    return _run_point(args, inputs, src)


def _run_point(args, inputs, src) -> int:
    from ..analysis.lmi import lmi_record

    want_hmax = args.max_delay or not args.json  # the readable verdict always shows the largest delay
    out = lmi_record(inputs, args.method, ratio=args.ratio, max_delay=want_hmax, sources=src)
    if not args.max_delay:
        hm = out.pop("h_max_detail", None)
        out.pop("h_max", None)
    else:
        hm = out["h_max_detail"]
    if args.out:
        from ..reporting.lmi_report import write_lmi_check

        write_lmi_check(args.out, {**out, "h_max_detail": hm} if hm else out, args.force)
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        print(_readable(out, hm))
    if out["status"] in ("solver_failed", "check_failed", "inaccurate"):
        return 1
    return 3 if (args.check and not out["feasible"]) else 0


def _readable(out: dict, hm: dict | None) -> str:
    x = out["inputs"]
    c = out["certificate"] or {}
    lines = [
        f"LMI of the {x['form']} ({'Π, eq. (LMI_PI)' if x['form'] == 'theorem' else 'Ξ, ν-terms doubled'}), n = {x['dof']}",
        f"  h_m = {x['h_m']:g}, h_s = {x['h_s']:g}, d_m = {x['d_m']:g}, d_s = {x['d_s']:g}, "
        f"λ_m = {x['lam_m']:g}, λ_s = {x['lam_s']:g}, k_m = {x['k_m']:g}, k_s = {x['k_s']:g}, "
        f"ρ_m^M = {x['rho_m']:.8g}, ρ_s^M = {x['rho_s']:.8g}",
        f"  ν_m = {x['nu_m']:.6g}, ν_s = {x['nu_s']:.6g}, α_m = {x['alpha_m']:.6g}, α_s = {x['alpha_s']:.6g}",
        f"verdict: {out['status'].upper()}" + (f" ({out['detail']})" if out.get("detail") else ""),
        f"  margin t* = min_R λ_max(Π) = {out['margin']:.9g}  [{out['method']}"
        + (f", {out['solver']}, decision tol {out['tolerance']:g}]" if out["solver"] else "]"),
    ]
    if out.get("margin_sdp") is not None and out["method"] == "both":
        lines.append(f"  SDP margin = {out['margin_sdp']:.9g}, closed form = {out['margin_closed_form']:.9g}")
    if c:
        lines.append(f"  certificate: λ_max(Π(R)) = {c['max_eig']:.9g} (numpy), min eig R = {c['min_eig_R']:.3g}, "
                     f"verified = {c['verified']}" + (f", dual bound = {c['dual_bound']:.6g}" if c.get("dual_bound") is not None else ""))
    if hm:
        lines.append(f"largest delay at these gains: h_m < {hm['h_m']:.9g} with h_s = {hm['ratio']:g}·h_m "
                     f"(< {hm['h_s']:.9g})  [{hm['method']}]")
    lines.append("condition: feasible ⇔ α_m, α_s > 0 and (h_m + h_s)² < α_m α_s: "
                 f"{(x['h_m'] + x['h_s']) ** 2:.6g} vs {x['alpha_m'] * x['alpha_s']:.6g}")
    return "\n".join(lines)


def _run_sweep(args, inputs, axes, src) -> int:
    from ..analysis.sweep import run_sweep

    names = [n for n, _ in axes]
    map_axes = None
    if args.map_axes:
        map_axes = [s.strip() for s in args.map_axes.split(",")]
        from ..analysis.sweep import _ALIASES

        map_axes = [_ALIASES.get(a, a) for a in map_axes]
        if len(map_axes) not in (1, 2) or any(a not in names for a in map_axes) or len(set(map_axes)) != len(map_axes):
            raise InputError("--map-axes", args.map_axes, f"must name one or two distinct swept axes ({', '.join(names)})")
    _precheck_out(args, SWEEP_FILES)
    n_points = 1
    for _, v in axes:
        n_points *= len(v)
    bar = _progress(n_points)
    try:
        sweep = run_sweep(inputs, axes, method=args.method, jobs=args.jobs, progress=bar.update if bar else None)
    finally:
        if bar:
            bar.close()
    if args.out:
        from ..reporting.lmi_report import write_sweep

        write_sweep(args.out, sweep, map_axes or (), sources=src, force=args.force)
    summary = {"n_points": sweep.n_points, "counts": sweep.counts(), "method": sweep.method, "form": sweep.form,
               "axes": {n: [float(v[0]), float(v[-1]), len(v)] for n, v in axes}, "out": args.out}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"swept {sweep.n_points} points ({sweep.method}): " + ", ".join(f"{k} {v}" for k, v in sorted(sweep.counts().items()))
              + (f"; wrote {args.out}" if args.out else ""))
    bad = {"solver_failed", "check_failed", "inaccurate"} & set(sweep.counts())
    if bad:
        return 1
    return 3 if (args.check and sweep.counts().get("feasible", 0) != sweep.n_points) else 0


def _progress(total: int):
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="pt", file=sys.stderr, desc="lmi sweep")

"""``cac-design derive ROBOT``: derivation documents, JSON and (optionally) compiled code."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from ..io import OutputSet, atomic_write_json, atomic_write_text


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "robot",
        metavar="ROBOT",
        help="built-in robot (paper-master, paper-slave, ur5, panda, so101, scara), a URDF file, or a robot "
        'spec TOML file (planar links, a DH table with kind = "dh"/"dh-modified", or kind = "urdf")',
    )
    p.add_argument("--base", metavar="LINK", help="URDF robots: the base link of the chain (default: the root link)")
    p.add_argument(
        "--tip",
        metavar="LINK",
        help="URDF robots: the tip link where the end-effector force acts (default: end of the longest chain)",
    )
    p.add_argument("--out", metavar="DIR", help="write ROBOT.md, ROBOT.tex and ROBOT.json into DIR")
    p.add_argument(
        "--check", action="store_true", help="exit 3 unless every certificate holds and every bound is guaranteed"
    )
    p.add_argument("--json", action="store_true", help="print the derivation as JSON on stdout")
    p.add_argument(
        "--expressions",
        action="store_true",
        help="spatial arms: include M, C, G, J, fk, J6, fk_links, Yo, Y, Y_Mdq, Y_CtG as SymPy strings in the "
        "JSON (off by default: for 6-7 joints they run to megabytes and take a while; planar robots always "
        "include them)",
    )
    p.add_argument(
        "--bounds",
        choices=("guaranteed", "sampled", "none"),
        default="guaranteed",
        help="how the bounds rho_min, rho_max, c are obtained: guaranteed (branch and bound, cached beside the "
        "model; built-in arms ship theirs), sampled (extremes over random states: fast, NOT guaranteed) "
        "or none (default: guaranteed)",
    )
    p.add_argument(
        "--bound-seconds",
        type=float,
        default=None,
        metavar="S",
        help="spatial arms: a wall-clock cap on each guaranteed bound's branch and bound (default: none; the "
        "effort is a count of boxes, so that a bound is the same number on every machine); a bound "
        "stopped by the cap says so, one that does not close is reported as sampled, not guaranteed",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="spatial arms: processes that evaluate the boxes of the bounds' branch and bound (default: one; "
        "the numbers are the same)",
    )
    p.add_argument(
        "--recheck",
        action="store_true",
        help="built-in arms: verify each shipped certificate by testing every leaf of its partition again "
        "(a proof; its verdict is cached), instead of the cover, the value and the leaves nearest to "
        "failing (the default, about a second)",
    )
    p.add_argument(
        "--bound-budget",
        type=int,
        default=None,
        metavar="BOXES",
        help="spatial arms: the effort of each guaranteed bound in boxes (default: the search's own)",
    )
    p.add_argument(
        "--codegen",
        choices=("none", "sx", "compiled"),
        default="none",
        help="also build the compiled C (compiled) into the cache; the CasADi Functions (sx) are always "
        "built or read from the cache that build_model uses",
    )
    p.add_argument("--cache-dir", metavar="DIR", help="code cache (default: $CAC_DESIGN_CACHE or the user cache dir)")
    p.add_argument("--force", action="store_true", help="overwrite existing files in --out")


def _verdict(cert, mode: str = "guaranteed") -> str:
    if mode != "guaranteed":
        failed = [c.name for c in cert.certificates if not c.holds]
        return (
            ("FAILED: " + ", ".join(failed))
            if failed
            else f"identities hold; bounds {mode} (--bounds {mode}), not guaranteed"
        )
    if cert.all_hold:
        return "all hold"
    failed = [c.name for c in cert.certificates if not c.holds and "not proven" not in (c.detail or "")]
    unproven = not (cert.rho_min.guaranteed and cert.rho_min.value > 0)
    if not failed:  # every identity holds; only the guaranteed inertia floor is missing
        return "identities hold; rho_min > 0 NOT PROVEN (the value above is sampled, not guaranteed)"
    return "FAILED: " + ", ".join(failed + (["rho_min > 0 not proven"] if unproven else []))


#: a θ entry below this fraction of the largest is zero within the numerical grouping (QR noise, e.g. 1e-19)
THETA_ZERO_REL = 1e-12


def _theta_lines(names, values) -> list[str]:
    """θ as wrapped lines of ``name = value`` (6 significant digits; entries within the grouping's noise: 0)."""
    import textwrap

    scale = max((abs(v) for v in values), default=0.0)
    items = [f"{n}\0=\0{0.0 if abs(v) <= THETA_ZERO_REL * scale else v:.6g}" for n, v in zip(names, values)]
    lines = textwrap.wrap(
        ", ".join(items), width=110, initial_indent="  theta = ", subsequent_indent="          ", break_on_hyphens=False
    )
    return [line.replace("\0", " ") for line in lines]


def run(args: argparse.Namespace) -> int:
    from ..limits import MAX_BOUND_SECONDS, check_number
    from ..spec.robot import load_robot
    from ..spec.spatial import SpatialRobotSpec

    if args.bound_seconds is not None:
        check_number("--bound-seconds", args.bound_seconds, positive=True, limit=MAX_BOUND_SECONDS)
    if args.bound_budget is not None and args.bound_budget < 1:
        from ..errors import InputError

        raise InputError("--bound-budget", args.bound_budget, "must be a positive number of boxes")
    spec = load_robot(args.robot, base=args.base, tip=args.tip)
    spatial = isinstance(spec, SpatialRobotSpec)
    names = [f"{spec.name}.md", f"{spec.name}.tex", f"{spec.name}.json"]
    out = Path(args.out) if args.out else None
    with OutputSet(out, names, args.force) if out is not None else contextlib.nullcontext() as oset:
        return _derive(args, spec, spatial, names, out, oset)


def _bounds(args: argparse.Namespace, mf, model, spatial: bool):
    """The certificates (identities, and for spatial arms P1's M ≻ 0) and the three bounds, one after the other,
    with a progress bar on a terminal (a start and an end line on the log otherwise)."""
    import logging

    from ..codegen import certify_bounds
    from ..codegen.bounds import QUANTITIES
    from ..codegen.build import structural_certificates
    from ..symbolic.certify import Certification

    log = logging.getLogger("cac_design")
    certs = list(structural_certificates(model))
    bounds = {}
    bar = None
    if args.bounds != "none" and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(QUANTITIES), unit="bound", file=sys.stderr, desc=f"bounds of {mf.name}", leave=False)
    try:
        for q in QUANTITIES:
            t = time.perf_counter()
            if bar is not None:
                bar.set_postfix_str(q)
            elif args.bounds == "guaranteed":
                log.info("bounds of %s: %s ...", mf.name, q)
            bounds[q] = certify_bounds(
                mf,
                q,
                mode=args.bounds,
                budget=args.bound_budget,
                time_limit=args.bound_seconds,
                workers=args.workers,
                derived=model,
                cache_dir=args.cache_dir,
                recheck="full" if args.recheck else "spot",
            )[q]
            if bar is not None:
                bar.update(1)
            elif args.bounds == "guaranteed":
                log.info("bounds of %s: %s = %.6g in %.1f s", mf.name, q, bounds[q].value, time.perf_counter() - t)
    finally:
        if bar is not None:
            bar.close()
    if spatial:
        from ..symbolic.spatial_certify import positive_definite_certificate

        certs.append(positive_definite_certificate(bounds["rho_min"]))
    return Certification(certificates=tuple(certs), rho_min=bounds["rho_min"], rho_max=bounds["rho_max"], c=bounds["c"])


def _derive(args: argparse.Namespace, spec, spatial: bool, names: list[str], out, oset) -> int:
    from ..codegen import build_model
    from ..symbolic.model import derive

    t0 = time.perf_counter()
    model = derive(spec)
    mf = build_model(spec, cache_dir=args.cache_dir, derived=model)  # reads and fills build_model's cache
    t_derive = time.perf_counter() - t0
    cert = _bounds(args, mf, model, spatial)
    t_cert = time.perf_counter() - t0 - t_derive
    payload, errata = _payload(args, spec, model, cert, spatial)
    command = (
        f"cac-design derive {spec.name}"
        if not spatial or args.robot == spec.name
        else f"cac-design derive {args.robot}"
    )
    if oset is not None:
        md, tex = _documents(spatial, payload, model, cert, errata, command)

        def write(d: Path) -> None:
            atomic_write_text(d / names[0], md)
            atomic_write_text(d / names[1], tex)
            atomic_write_json(d / names[2], payload)

        oset.commit(write)
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        timing = f"  derived in {t_derive:.2f} s, certified in {t_cert:.2f} s" + (f"; written to {out}" if out else "")
        print("\n".join(_summary_lines(args, spec, model, cert, spatial, len(errata)) + [timing]))
    return _exit_code(args, spec, cert)


def _payload(args: argparse.Namespace, spec, model, cert, spatial: bool) -> tuple[dict, list]:
    """The ``--json`` payload of the derivation (with the bound mode and the code generated) and the errata."""
    from ..codegen import build_model

    if spatial:
        from ..symbolic.describe import spatial_payload

        payload = spatial_payload(model, cert, expressions=args.expressions)
        errata: list = []
    else:
        from ..symbolic.describe import planar_payload
        from ..symbolic.paper import paper_errata

        errata = paper_errata(model)
        payload = planar_payload(model, cert, errata, args.bounds)
    payload["bounds"]["mode"] = args.bounds
    if args.codegen != "none":
        t1 = time.perf_counter()
        mfc = build_model(spec, backend=args.codegen, cache_dir=args.cache_dir, derived=model)
        payload["codegen"] = {"backend": mfc.backend, "cache_key": mfc.cache_key, "seconds": time.perf_counter() - t1}
    return payload, errata


def _documents(spatial: bool, payload: dict, model, cert, errata: list, command: str) -> tuple[str, str]:
    """``(Markdown, LaTeX)`` of the derivation: the structure document of a spatial arm, else the full one."""
    if spatial:
        from ..reporting.structure import structure_latex, structure_markdown

        return structure_markdown(payload, command), structure_latex(payload, command)
    from ..reporting.derivation import latex, markdown

    return markdown(model, cert, errata, command), latex(model, cert, errata, command)


def _summary_lines(args: argparse.Namespace, spec, model, cert, spatial: bool, n_errata: int) -> list[str]:
    """The text summary of a derivation on stdout (without its timing line)."""

    def b(x):
        return f"{x.value:.6g}" + ("" if x.guaranteed else " (sampled, NOT guaranteed)")

    chain = f" {spec.base_link} -> {spec.tip_link}," if spatial else ""
    lines = [f"{spec.name}: {spec.dof} DOF,{chain} {len(model.theta)} parameters ({model.parameterization})"]
    if spatial:
        lines.append(f"  joints: {', '.join(f'{j.name} ({j.type})' for j in (bb.joint for bb in spec.bodies))}")
        lines.append(f"  {len(model.param_names)} physical parameters, {len(model.base.dependent)} dropped directions")
        lines += _theta_lines(model.theta_names, model.theta_values)
    else:
        lines.append(
            "  theta = "
            + ", ".join(f"{n} = {e} = {v:.6g}" for n, e, v in zip(model.theta_names, model.theta, model.theta_values))
        )
    return lines + [
        f"  rho_min = {b(cert.rho_min)}, rho_max = {b(cert.rho_max)}, c = {b(cert.c)}",
        f"  certificates: {_verdict(cert, args.bounds)}",
        f"  errata against the paper: {n_errata}",
    ]


def _exit_code(args: argparse.Namespace, spec, cert) -> int:
    """0 done; 3 for ``--check`` when a bound is only sampled; 1 when an identity the theory needs is false."""
    if not cert.all_hold:
        if args.bounds != "guaranteed" and all(
            c.holds for c in cert.certificates if "not proven" not in (c.detail or "")
        ):
            return 3 if args.check else 0
        failed = [c.name for c in cert.certificates if not c.holds and "not proven" not in (c.detail or "")]
        if failed:  # an identity the theory needs is false for this model: the derivation itself is wrong
            print(f"cac-design derive: certificate failed for {spec.name}: {', '.join(failed)}", file=sys.stderr)
            return 1
        print(
            f"cac-design derive: warning: rho_min > 0 is not proven for {spec.name} (sampled value reported)",
            file=sys.stderr,
        )
        return 3 if args.check else 0
    return 0

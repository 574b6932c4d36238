"""``cac-design derive ROBOT``: derivation documents, JSON and (optionally) compiled code."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ..io import atomic_write_json, atomic_write_text, check_out_dir, prepare_out_dir


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT",
                   help="built-in robot (paper-master, paper-slave) or a robot spec TOML file")
    p.add_argument("--out", metavar="DIR", help="write ROBOT.md, ROBOT.tex and ROBOT.json into DIR")
    p.add_argument("--json", action="store_true", help="print the derivation as JSON on stdout")
    p.add_argument("--codegen", choices=("none", "sx", "compiled"), default="none",
                   help="also build the CasADi Functions (sx) or compiled C (compiled) into the cache")
    p.add_argument("--cache-dir", metavar="DIR", help="code cache (default: $CAC_DESIGN_CACHE or the user cache dir)")
    p.add_argument("--force", action="store_true", help="overwrite existing files in --out")


def run(args: argparse.Namespace) -> int:
    from ..reporting.derivation import json_payload, latex, markdown
    from ..spec.robot import load_robot
    from ..symbolic.certify import certify
    from ..symbolic.model import derive
    from ..symbolic.paper import paper_errata

    spec = load_robot(args.robot)
    names = [f"{spec.name}.md", f"{spec.name}.tex", f"{spec.name}.json"]
    out = check_out_dir(args.out, names, args.force) if args.out else None
    t0 = time.perf_counter()
    model = derive(spec)
    cert = certify(model)
    errata = paper_errata(model)
    payload = json_payload(model, cert, errata)
    t_derive = time.perf_counter() - t0
    if args.codegen != "none":
        from ..codegen import build_model

        t1 = time.perf_counter()
        mf = build_model(spec, backend=args.codegen, cache_dir=args.cache_dir)
        payload["codegen"] = {"backend": mf.backend, "cache_key": mf.cache_key, "seconds": time.perf_counter() - t1}
    command = f"cac-design derive {args.robot}" if args.robot == spec.name else f"cac-design derive {spec.name}"
    if out is not None:
        prepare_out_dir(out, names, args.force)
        atomic_write_text(out / names[0], markdown(model, cert, errata, command))
        atomic_write_text(out / names[1], latex(model, cert, errata, command))
        atomic_write_json(out / names[2], payload)
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        ok = all(c.holds for c in cert.certificates)
        lines = [f"{spec.name}: {spec.dof} DOF, {len(model.theta)} parameters ({model.parameterization})",
                 "  theta = " + ", ".join(f"{n} = {e} = {v:.6g}"
                                          for n, e, v in zip(model.theta_names, model.theta, model.theta_values)),
                 f"  rho_min = {cert.rho_min.value:.6g}, rho_max = {cert.rho_max.value:.6g}, c = {cert.c.value:.6g}",
                 "  certificates: " + ("all hold" if ok else
                                       "FAILED: " + ", ".join(c.name for c in cert.certificates if not c.holds)),
                 f"  errata against the paper: {len(errata)}",
                 f"  derived in {t_derive:.2f} s" + (f"; written to {out}" if out else "")]
        print("\n".join(lines))
    if not all(c.holds for c in cert.certificates):
        print(f"cac-design derive: a structural certificate failed for {spec.name}", file=sys.stderr)
        return 1
    return 0

"""``cac-design reproduce --out DIR``: the whole paper, end to end."""

from __future__ import annotations

import argparse
import sys
import time

from ..io import OutputSet

#: what a reproduction writes at the top of its directory (each checked before the work starts)
NAMES = (
    "results.json",
    "timings.json",
    "report.md",
    "report.tex",
    "report.pdf",
    "report-page1.png",
    "figures",
    "animations",
    "derivations",
    "runs",
)


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        metavar="DIR",
        required=True,
        help="output directory (report.md, report.tex/.pdf, results.json, figures/, derivations/, runs/)",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing reproduction in DIR")
    p.add_argument("--no-pdf", action="store_true", help="do not compile report.tex even where pdflatex is available")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes of the sensitivity study (default: min(2, CPUs)); the results do not depend on it",
    )


def run(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    t0 = time.perf_counter()
    show = not args.quiet

    def progress(msg: str) -> None:
        if show:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    import os

    from ..errors import InputError

    workers = args.workers if args.workers is not None else min(2, os.cpu_count() or 1)
    if workers < 1:
        raise InputError("--workers", workers, "must be >= 1")
    out = args.out
    with OutputSet(out, NAMES, args.force) as oset:  # refuse early, before computing
        results = oset.commit(lambda d: reproduce(d, progress=progress, compile_pdf=not args.no_pdf, workers=workers))
    pdf = results.get("report", {}).get("pdf")
    if pdf == "pdflatex not found":
        print(
            "cac-design reproduce: pdflatex not found: report.pdf not written (report.tex, report.md and the "
            "report's own note say so)",
            file=sys.stderr,
        )
    verdicts = [c["verdict"] for c in results["claims"]]
    print(
        f"reproduction written to {out}: {verdicts.count('reproduced')} of {len(verdicts)} claims reproduced "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    failed = [r for r, v in results["runs"].items() if v["status"] != "ok"]
    if failed:
        print(f"cac-design reproduce: simulation(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0

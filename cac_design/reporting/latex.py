"""LaTeX documents of the toolkit: one journal-like preamble, figures, compilation and layout checks.

Every generated ``.tex`` is a portrait A4 ``article`` at 10 pt whose text width is
:data:`TEXT_WIDTH_IN` (the width :mod:`.style` gives page-wide figures, so they are included at
their natural size and their 8 pt text stays 8 pt), typeset in Computer Modern (OT1: Type 1 fonts
from amsfonts, nothing beyond texlive-latex-base/-recommended), with booktabs tables and
reproducible PDFs (fixed dates and trailer id).

:func:`compile_latex` runs pdflatex and keeps the log; :func:`layout_problems` reads that log for
what makes a page unfit for a journal: overfull boxes beyond a tolerance, undefined references,
missing files, and a page size other than the paper's.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import CacError
from .style import COLUMN_WIDTH, PAGE_WIDTH

#: text width of the documents (inches): the width of a page-wide figure
TEXT_WIDTH_IN = PAGE_WIDTH
#: paper size (mm) of the documents: A4 portrait
PAPER_MM = (210.0, 297.0)
#: overfull boxes up to this many points are typographic noise, not a layout failure
OVERFULL_TOLERANCE_PT = 1.0

_PACKAGES = ("amsmath", "amssymb", "booktabs", "graphicx", "longtable", "array", "caption")


def preamble(*, title: str = "", packages: Sequence[str] = ()) -> str:
    """The common preamble (up to and including ``\\begin{document}`` and the title block)."""
    pk = list(dict.fromkeys(list(_PACKAGES) + list(packages)))
    lines = [
        r"\documentclass[10pt,a4paper]{article}",
        r"\ifdefined\pdftrailerid\pdftrailerid{}\fi",  # reproducible PDFs (with SOURCE_DATE_EPOCH)
        r"\ifdefined\pdfsuppressptexinfo\pdfsuppressptexinfo=-1\fi",  # no file paths of included figures
        rf"\usepackage[a4paper,textwidth={TEXT_WIDTH_IN}in,top=25mm,bottom=28mm,heightrounded]{{geometry}}",
        *[rf"\usepackage{{{p}}}" for p in pk],
        r"\captionsetup{font=small,labelfont=bf,format=plain}",
        r"\allowdisplaybreaks[1]",
        r"\setlength{\emergencystretch}{2em}",  # ragged rather than overfull where a line cannot be broken
        r"\renewcommand{\arraystretch}{1.1}",
        r"\newcolumntype{L}[1]{>{\raggedright\arraybackslash}p{#1}}",
        r"\sloppy",
        r"\begin{document}",
    ]
    if title:
        lines += [rf"\title{{{title}}}", r"\date{}", r"\author{}", r"\maketitle", r"\vspace{-4ex}"]
    return "\n".join(lines) + "\n"


def document(body: str, *, title: str = "", packages: Sequence[str] = ()) -> str:
    """A complete standalone document around ``body`` (``title`` is LaTeX, already escaped)."""
    return preamble(title=title, packages=packages) + body.rstrip() + "\n\\end{document}\n"


def figure(path: str, caption: str, *, label: str = "", width: str = "page", placement: str = "!htbp") -> str:
    """A ``figure`` including ``path`` (a vector PDF) at its natural two-column size.

    ``width="column"`` includes it :data:`~cac_design.reporting.style.COLUMN_WIDTH` wide,
    ``"page"`` at the text width, ``"natural"`` at the size it was drawn (never wider than the text);
    ``caption`` is LaTeX.
    """
    if width == "natural":  # as drawn, scaled down only if wider than the text
        inc = (
            rf"\sbox0{{\includegraphics{{{path}}}}}"
            r"\ifdim\wd0>\linewidth\resizebox{\linewidth}{!}{\usebox0}\else\usebox0\fi"
        )
    else:
        w = {"column": f"{COLUMN_WIDTH}in", "page": r"\linewidth"}[width]
        inc = rf"\includegraphics[width={w},height=0.6\textheight,keepaspectratio]{{{path}}}"  # room for the caption
    lines = [rf"\begin{{figure}}[{placement}]", r"\centering", inc, rf"\caption{{{caption}}}"]
    if label:
        lines.append(rf"\label{{{label}}}")
    lines.append(r"\end{figure}")
    return "\n".join(lines) + "\n"


def have_pdflatex() -> bool:
    return shutil.which("pdflatex") is not None


@dataclass(frozen=True, kw_only=True)
class Compiled:
    """A compiled document: the PDF's path and the log of the last pdflatex pass."""

    pdf: Path
    log: str


def compile_latex(
    tex_path: str | Path, *, timeout: float = 120.0, out_dir: str | Path | None = None, passes: int = 2
) -> Compiled:
    """Compile ``tex_path`` with pdflatex (``passes`` times, -halt-on-error) in a temporary directory.

    Files next to the .tex (figures) are found through TEXINPUTS.  The PDF is written atomically to
    ``out_dir`` (default: beside the .tex); dates are fixed so that a rerun gives the same bytes.
    Raises :class:`~cac_design.errors.CacError` with the log's first error.
    """
    from ..io import atomic_write_bytes

    tex_path = Path(tex_path).resolve()
    exe = shutil.which("pdflatex")
    if exe is None:
        raise CacError("pdflatex not found on PATH")
    dest = Path(out_dir) if out_dir else tex_path.parent
    env = {
        "TEXINPUTS": f"{tex_path.parent}//:",
        "PATH": str(Path(exe).parent) + ":/usr/bin:/bin",
        "HOME": tempfile.gettempdir(),
        "SOURCE_DATE_EPOCH": "0",
        "FORCE_SOURCE_DATE": "1",
    }
    with tempfile.TemporaryDirectory(prefix="cac-latex-") as tmp:
        log = ""
        for _ in range(passes):
            try:
                proc = subprocess.run(
                    [exe, "-halt-on-error", "-interaction=nonstopmode", f"-output-directory={tmp}", str(tex_path)],
                    cwd=tmp,
                    env=env,
                    capture_output=True,
                    timeout=timeout,
                )
            except subprocess.TimeoutExpired:
                raise CacError(f"pdflatex timed out after {timeout:g} s on {tex_path.name}") from None
            logf = Path(tmp) / (tex_path.stem + ".log")
            log = logf.read_text("latin-1") if logf.exists() else proc.stdout.decode("utf-8", "replace")
            if proc.returncode != 0:
                lines = log.splitlines()
                err = next((ln for ln in lines if ln.startswith("!")), f"exit code {proc.returncode}")
                raise CacError(f"pdflatex failed on {tex_path.name}: {err}")
        pdf = Path(tmp) / (tex_path.stem + ".pdf")
        dest.mkdir(parents=True, exist_ok=True)
        target = atomic_write_bytes(dest / pdf.name, pdf.read_bytes())
    return Compiled(pdf=target, log=log)


def compile_pdf(tex_path: str | Path, timeout: float = 120.0, out_dir: str | Path | None = None) -> Path:
    """Compile ``tex_path`` (see :func:`compile_latex`) and return the PDF's path."""
    return compile_latex(tex_path, timeout=timeout, out_dir=out_dir).pdf


_OVERFULL = re.compile(r"Overfull \\[hv]box \((?P<pt>[\d.]+)pt too (?:wide|high)\)(?P<where>[^\n]*)")


def layout_problems(log: str, *, tolerance_pt: float = OVERFULL_TOLERANCE_PT) -> list[str]:
    """What the pdflatex ``log`` says is wrong with the layout (empty list: nothing).

    Overfull boxes beyond ``tolerance_pt``, undefined references or citations, labels that changed
    (a rerun is needed), and missing files or figures.
    """
    text = log.replace("\n", "\n")
    out = []
    for m in _OVERFULL.finditer(text):
        if float(m["pt"]) > tolerance_pt:
            out.append(f"overfull box, {m['pt']} pt{m['where'].rstrip()}")
    for pat, what in (
        (r"LaTeX Warning: Reference `([^']+)' on page \d+ undefined", "undefined reference"),
        (r"LaTeX Warning: Citation `([^']+)' on page \d+ undefined", "undefined citation"),
        (r"LaTeX Warning: There were undefined references", "undefined references"),
        (r"LaTeX Warning: Label\(s\) may have changed", "labels changed: needs another pass"),
        (r"LaTeX Warning: File `([^']+)' not found", "missing file"),
        (r"! LaTeX Error: File `([^']+)' not found", "missing file"),
    ):
        for m in re.finditer(pat, text):
            out.append(f"{what}: {m.group(1)}" if m.groups() else what)
    return out


def page_sizes_mm(pdf: str | Path) -> list[tuple[float, float]]:
    """(width, height) in mm of every page of ``pdf`` (from pdfinfo; [] where it is missing)."""
    exe = shutil.which("pdfinfo")
    if exe is None:
        return []
    proc = subprocess.run([exe, "-f", "1", "-l", "9999", str(pdf)], capture_output=True, text=True, timeout=60)
    sizes = []
    for m in re.finditer(r"Page\s+\d+ size:\s+([\d.]+) x ([\d.]+) pts", proc.stdout):
        sizes.append((float(m.group(1)) * 25.4 / 72.0, float(m.group(2)) * 25.4 / 72.0))
    return sizes

"""Checks of a compiled document as a reader sees it: layout (log, page size, margins) and the text (pdftotext).

Used by the tests that compile the committed documents and the generated reports.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from cac_design.reporting.latex import PAPER_MM, TEXT_WIDTH_IN, compile_latex, layout_problems, page_sizes_mm

#: ASCII stand-ins for mathematics that must not reach a reader (patterns on pdftotext output)
STAND_INS = {
    "theta~": r"theta~",
    "theta_": r"\btheta_",
    "_m^i": r"_m\^i",
    "Delta_": r"Delta_",
    "||": r"\|\|",
    "dq_": r"\bdq_",
    "ddq_": r"\bddq_",
    "lambda =": r"\blambda\s*=",
    "lambda_": r"\blambda_",
    "kappa": r"\bkappa",
    "^-1": r"\^-1",
    "**": r"\*\*",
    "F_h": r"\bF_h\b",
    "rho^": r"\brho\^",
    "mu0": r"\bmu0\b",
    "(dq": r"\(dq\b",
}


def pdf_text(pdf: Path) -> str:
    """The text of ``pdf`` as pdftotext extracts it (raw order)."""
    return subprocess.run(
        ["pdftotext", "-enc", "UTF-8", str(pdf), "-"], capture_output=True, text=True, check=True, timeout=60
    ).stdout


#: code a document shows as code (dotted configuration keys, module paths, file names): not mathematics
CODE = re.compile(r"\b[A-Za-z_][\w-]*(?:\.[A-Za-z_][\w-]*)+\b")


def stand_ins(text: str, *, allow: tuple[str, ...] = ()) -> list[str]:
    """The stand-in patterns found in ``text`` (with a little context), except those in ``allow``.

    Dotted names (``cac.master.kappa0``, ``cac_design.analysis``) are code and are not searched.
    """
    text = CODE.sub("<code>", text)
    found = []
    for name, pat in STAND_INS.items():
        if name in allow:
            continue
        for m in re.finditer(pat, text):
            found.append(f"{name!r} in …{text[max(0, m.start() - 30) : m.end() + 30]!r}…")
    return found


#: defects of the text a reader sees (patterns on pdftotext output): Python's booleans, a raw caret or ``!=``,
#: "from never", equations or figures cited by the labels of the paper's source instead of its numbers
def _label_pattern() -> str:
    from cac_design.reporting.paper_numbers import EQUATIONS, FIGURES

    labels = sorted((k for k in (*EQUATIONS, *FIGURES) if "_" in k), key=len, reverse=True)
    return r"\beqs?\.\s*\(?[A-Za-z]+(?:_[A-Za-z]+)*\)?(?=[\s,;.)–-])(?<!\d\))|\b(?:" + "|".join(labels) + r")\b"


TEXT_DEFECTS = {
    "True/False": r"\b(?:True|False)\b",
    "raw caret": r"[\^ˆ]\{",
    "!=": r"!=",
    "from never": r"\bfrom never\b",
}


def text_defects(text: str) -> list[str]:
    """The defects of :data:`TEXT_DEFECTS` and paper labels cited as text, with a little context."""
    text = CODE.sub("<code>", text)
    found = []
    pats = dict(TEXT_DEFECTS, **{"LaTeX label": _label_pattern()})
    for name, pat in pats.items():
        for m in re.finditer(pat, text):
            if name == "LaTeX label" and re.fullmatch(r"eqs?\.\s*\(?\d", m.group(0)[:8]):
                continue
            found.append(f"{name}: …{text[max(0, m.start() - 30) : m.end() + 30]!r}…")
    return found


#: the bottom margin of the documents' text block (mm; geometry bottom=28mm) and how far below the block the
#: footer's page number sits
BOTTOM_MM = 28.0


def words_below_text_block(pdf: Path, *, slack_mm: float = 3.0) -> list[str]:
    """Words (other than the page number) printed below the text block: a caption or a table run into the footer,
    over the page number.  Reads the word boxes of ``pdftotext -bbox``; ``slack_mm`` lets the descenders and
    subscripts of a last line pass (the footer's page number sits some 10 mm below the text block)."""
    out = subprocess.run(
        ["pdftotext", "-bbox", str(pdf), "-"], capture_output=True, text=True, check=True, timeout=60
    ).stdout
    problems = []
    for k, page in enumerate(re.findall(r"<page [^>]*>(.*?)</page>", out, flags=re.S), 1):
        h = float(re.search(r'height="([\d.]+)"', out.split("<page ")[k]).group(1))
        limit = h * (1.0 - (BOTTOM_MM - slack_mm) / PAPER_MM[1])
        for y_max, word in re.findall(r'<word [^>]*yMax="([\d.]+)"[^>]*>([^<]*)</word>', page):
            if float(y_max) > limit and not word.strip().isdigit():
                problems.append(f"page {k}: {word!r} below the text block")
    return problems


def figure_defects(pdf: Path) -> list[str]:
    """Axis units a reader cannot read in a figure: ``(1)`` and ``(SI)``."""
    text = pdf_text(pdf)
    return [f"{pdf.name}: {u}" for u in ("(1)", "(SI)") if u in text]


def ink_outside_text_block(pdf: Path, *, dpi: int = 40, slack_mm: float = 2.0) -> list[str]:
    """Pages with ink left or right of the text block (beyond ``slack_mm``): something ran off the text.

    Renders each page with pdftoppm (grey) and looks at the side margins.
    """
    from PIL import Image

    exe = shutil.which("pdftoppm")
    if exe is None:
        return []
    tmp = pdf.parent / f".{pdf.stem}-pages"
    tmp.mkdir(exist_ok=True)
    try:
        subprocess.run([exe, "-r", str(dpi), "-gray", "-png", str(pdf), str(tmp / "p")], check=True, timeout=120)
        problems = []
        margin_mm = (PAPER_MM[0] - TEXT_WIDTH_IN * 25.4) / 2.0 - slack_mm
        for png in sorted(tmp.glob("p-*.png")):
            im = Image.open(png).convert("L")
            w, h = im.size
            cut = int(round(margin_mm / 25.4 * dpi))
            px = im.load()
            for x0, x1, side in ((0, cut, "left"), (w - cut, w, "right")):
                dark = sum(1 for x in range(x0, x1) for y in range(h) if px[x, y] < 128)
                if dark:
                    problems.append(f"{png.stem}: {dark} dark pixels in the {side} margin")
        return problems
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def check_document(tex: Path, *, allow: tuple[str, ...] = ()) -> Path:
    """Compile ``tex`` into a temporary sibling directory and assert that it reads as a journal page.

    Fails on layout problems in the log (overfull boxes beyond 1 pt, undefined references, missing
    figures), a page that is not A4 portrait, ink in the side margins, and ASCII stand-ins for
    mathematics in the extracted text.  Returns the PDF.
    """
    out = tex.parent / ".check"
    res = compile_latex(tex, out_dir=out)
    problems = layout_problems(res.log)
    assert not problems, f"{tex.name}: {problems}"
    for k, (w, h) in enumerate(page_sizes_mm(res.pdf), 1):
        assert abs(w - PAPER_MM[0]) < 1.0 and abs(h - PAPER_MM[1]) < 1.0, f"{tex.name} page {k}: {w:.0f} x {h:.0f} mm"
    ink = ink_outside_text_block(res.pdf)
    assert not ink, f"{tex.name}: {ink}"
    text = pdf_text(res.pdf)
    found = stand_ins(text, allow=allow)
    assert not found, f"{tex.name}: ASCII stand-ins in the compiled text: {found[:5]}"
    bad = text_defects(text)
    assert not bad, f"{tex.name}: {bad[:5]}"
    below = words_below_text_block(res.pdf)
    assert not below, f"{tex.name}: {below[:5]}"
    assert r"\left[\begin{bmatrix}" not in tex.read_text(), f"{tex.name}: doubled matrix brackets"
    raw = res.pdf.read_bytes()
    assert b"PTEX.FileName" not in raw and str(tex.parent).encode() not in raw, f"{tex.name}: file paths in the PDF"
    return res.pdf

"""Generic report helpers: Markdown and booktabs tables, LaTeX escaping, number formatting, pdflatex."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import unicodedata
from collections.abc import Sequence
from pathlib import Path

from ..errors import CacError

_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
}
#: Unicode that shows up in our messages, mapped to LaTeX (text mode)
_UNICODE = {
    "λ": r"$\lambda$", "ρ": r"$\rho$", "ν": r"$\nu$", "α": r"$\alpha$", "ε": r"$\varepsilon$", "ξ": r"$\xi$",
    "Π": r"$\Pi$", "Ξ": r"$\Xi$", "Σ": r"$\Sigma$", "ᵀ": r"$^{T}$", "≤": r"$\le$", "≥": r"$\ge$", "≺": r"$\prec$",
    "≻": r"$\succ$", "⪯": r"$\preceq$", "⪰": r"$\succeq$", "−": "-", "·": r"$\cdot$", "×": r"$\times$",
    "√": r"$\surd$", "⟨": r"$\langle$", "⟩": r"$\rangle$", "²": r"$^2$", "₁": r"$_1$", "₂": r"$_2$",
    "₃": r"$_3$", "₄": r"$_4$", "̇": "", "∫": r"$\int$", "‖": r"$\|$", "…": r"\ldots{}", "⇔": r"$\Leftrightarrow$",
    "⇒": r"$\Rightarrow$", "→": r"$\to$", "∈": r"$\in$", "∞": r"$\infty$", "±": r"$\pm$", "≈": r"$\approx$",
    "ₘ": r"$_m$", "ₛ": r"$_s$", "ᵢ": r"$_i$", "θ": r"$\theta$", "η": r"$\eta$", "μ": r"$\mu$", "κ": r"$\kappa$",
    "δ": r"$\delta$", "Γ": r"$\Gamma$", "Δ": r"$\Delta$", "τ": r"$\tau$", "“": "``", "”": "''",
    "‘": "`", "’": "'", "–": "--", "—": "---",
}


_ACCENTS = {"\u0307": "dot", "\u0303": "tilde", "\u0302": "hat", "\u0308": "ddot", "\u0301": "acute", "\u0300": "grave"}


def latex_escape(text: object) -> str:
    """Escape text for LaTeX text mode (special characters and the Unicode used in our messages)."""
    out: list[str] = []
    text = "".join(ch if ch in _UNICODE or ord(ch) < 128 else unicodedata.normalize("NFD", ch) for ch in str(text))
    for ch in text:
        if ch in _ACCENTS:  # combining accent: applied to the previous character, in math mode
            base = out.pop() if out else ""
            inner = base[1:-1] if base.startswith("$") and base.endswith("$") else base
            out.append(f"$\\{_ACCENTS[ch]}{{{inner}}}$")
            continue
        if ch in _LATEX_SPECIAL:
            out.append(_LATEX_SPECIAL[ch])
        elif ch in _UNICODE:
            out.append(_UNICODE[ch])
        elif ord(ch) < 128:
            out.append(ch)
        else:
            out.append("?")  # never let an unknown glyph break pdflatex
    return re.sub(r"(?<!\\)\$\$", "", "".join(out))  # merge adjacent math fragments


def fmt(x: object, digits: int = 6) -> str:
    """Numbers with ``digits`` significant digits; bools, None and strings as text."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)) or hasattr(x, "__float__"):
        try:
            return f"{float(x):.{digits}g}"
        except (TypeError, ValueError):
            pass
    return str(x)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]], align: str | None = None) -> str:
    """A GitHub-flavoured Markdown table; ``align`` is a string of ``l``/``r``/``c`` per column."""
    align = align or "l" * len(headers)
    rule = {"l": ":---", "r": "---:", "c": ":---:"}

    def esc(s: object) -> str:
        return str(s).replace("|", r"\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in headers) + " |",
             "| " + " | ".join(rule[a] for a in align) + " |"]
    lines += ["| " + " | ".join(esc(fmt(c)) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def booktabs_table(headers: Sequence[str], rows: Sequence[Sequence[object]], caption: str = "", label: str = "",
                   align: str | None = None, escape: bool = True, fit: bool = False) -> str:
    """A ``table`` environment with a booktabs ``tabular`` (needs ``\\usepackage{booktabs}``).

    Cells are escaped unless ``escape`` is false (then they must already be LaTeX).  ``fit`` scales
    the tabular to the text width (``\\resizebox``, needs graphicx) for wide tables.
    """
    align = align or "l" * len(headers)
    cell = (lambda c: latex_escape(fmt(c))) if escape else (lambda c: fmt(c))
    head = (lambda h: latex_escape(h)) if escape else (lambda h: str(h))
    body = ["\\begin{table}[htbp]", "\\centering"]
    if caption:
        body.append(f"\\caption{{{latex_escape(caption) if escape else caption}}}")
    if label:
        body.append(f"\\label{{{label}}}")
    body += [("\\resizebox{\\linewidth}{!}{" if fit else "") + f"\\begin{{tabular}}{{{align}}}", "\\toprule",
             " & ".join(head(h) for h in headers) + r" \\", "\\midrule"]
    body += [" & ".join(cell(c) for c in row) + r" \\" for row in rows]
    body += ["\\bottomrule", "\\end{tabular}" + ("}" if fit else ""), "\\end{table}"]
    return "\n".join(body) + "\n"


def latex_document(body: str, title: str = "", packages: Sequence[str] = ("booktabs", "graphicx", "amsmath")) -> str:
    """A minimal standalone article around ``body`` (UTF-8 input, T1 fonts)."""
    pre = ["\\documentclass[11pt]{article}", "\\usepackage[utf8]{inputenc}", "\\usepackage[T1]{fontenc}",
           "\\usepackage[margin=2.2cm]{geometry}"]
    pre += [f"\\usepackage{{{p}}}" for p in packages]
    head = ([f"\\title{{{latex_escape(title)}}}", "\\date{}", "\\begin{document}", "\\maketitle"] if title
            else ["\\begin{document}"])
    return "\n".join(pre + head) + "\n" + body + "\n\\end{document}\n"


def have_pdflatex() -> bool:
    return shutil.which("pdflatex") is not None


def compile_pdf(tex_path: str | Path, timeout: float = 120.0, out_dir: str | Path | None = None) -> Path:
    """Compile ``tex_path`` with pdflatex (twice, -halt-on-error) in a temporary directory.

    Files next to the .tex (figures) are visible through TEXINPUTS.  The PDF is copied to ``out_dir``
    (default: beside the .tex).  Raises :class:`~cac_design.errors.CacError` with the log's first error.
    """
    tex_path = Path(tex_path).resolve()
    exe = shutil.which("pdflatex")
    if exe is None:
        raise CacError("pdflatex not found on PATH")
    dest = Path(out_dir) if out_dir else tex_path.parent
    env = {"TEXINPUTS": f"{tex_path.parent}//:", "PATH": str(Path(exe).parent) + ":/usr/bin:/bin",
           "HOME": tempfile.gettempdir(),
           # reproducible PDFs: fixed dates (pdfTeX honours these) so that a rerun gives the same bytes
           "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1"}
    with tempfile.TemporaryDirectory(prefix="cac-latex-") as tmp:
        for _ in range(2):
            try:
                proc = subprocess.run([exe, "-halt-on-error", "-interaction=nonstopmode", f"-output-directory={tmp}",
                                       str(tex_path)], cwd=tmp, env=env, capture_output=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                raise CacError(f"pdflatex timed out after {timeout:g} s on {tex_path.name}") from None
            if proc.returncode != 0:
                log = proc.stdout.decode("utf-8", "replace").splitlines()
                err = next((ln for ln in log if ln.startswith("!")), f"exit code {proc.returncode}")
                raise CacError(f"pdflatex failed on {tex_path.name}: {err}")
        pdf = Path(tmp) / (tex_path.stem + ".pdf")
        dest.mkdir(parents=True, exist_ok=True)
        target = dest / pdf.name
        from ..io import atomic_write_bytes

        atomic_write_bytes(target, pdf.read_bytes())
    return target

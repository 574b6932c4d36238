"""Tables and text helpers of the reports: Markdown and booktabs tables in the paper's notation.

Cells, headers and captions are running text (:mod:`.prose`): formulas written as ASCII stand-ins
or in Unicode print as mathematics in LaTeX (``$\\lambda_m$``) and as Unicode in Markdown (λₘ).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .latex import compile_pdf, document, have_pdflatex  # noqa: F401  (re-exported: the reports' entry points)
from .prose import to_latex, to_unicode


def latex_escape(text: object) -> str:
    """Text for LaTeX text mode: specials escaped, formulas in math mode in the paper's notation.

    ``latex_escape("λ_m & 50%")`` → ``$\\lambda_{m}$ \\& 50\\%``; see :func:`cac_design.reporting.prose.to_latex`.
    """
    return to_latex(text)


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


def markdown_table(
    headers: Sequence[str], rows: Sequence[Sequence[object]], align: str | None = None, *, notation: bool = True
) -> str:
    """A GitHub-flavoured Markdown table; ``align`` is a string of ``l``/``r``/``c`` per column.

    With ``notation`` (default) cells and headers are typeset by :func:`~.prose.to_unicode`.
    """
    align = align or "l" * len(headers)
    rule = {"l": ":---", "r": "---:", "c": ":---:"}

    def esc(s):
        if isinstance(s, tuple):  # (LaTeX, Unicode): typeset already
            s = s[1]
        else:
            s = to_unicode(fmt(s), markdown=True) if notation else fmt(s)
        return s.replace("|", r"\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "| " + " | ".join(rule[a] for a in align) + " |"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def booktabs_table(
    headers: Sequence[str],
    rows: Sequence[Sequence[object]],
    caption: str = "",
    label: str = "",
    align: str | None = None,
    escape: bool = True,
    fit: bool = False,
    *,
    groups: Sequence[tuple[str, int]] | None = None,
    size: str = "",
    notes: str = "",
    long: bool = False,
    placement: str = "tbp",
) -> str:
    """A booktabs table (``table`` + ``tabular``, or a page-breaking ``longtable``).

    Parameters
    ----------
    headers, rows
        Column headers and cells: running text typeset by :func:`~.prose.to_latex` unless
        ``escape`` is false (then they are LaTeX already).  Numbers go through :func:`fmt`; a
        ``(latex, unicode)`` pair is a cell typeset already.
    caption, label
        The caption (above the table, journal style) and ``\\label``.
    align
        A ``tabular`` column specification (``"lrr"``, ``"lL{6cm}"`` …), one column per header.
    fit
        Scale the tabular to the text width (``\\resizebox``); a last resort, since it changes the font
        size: narrow tables and :data:`groups` read better.
    groups
        An optional header row above ``headers``: ``(title, span)`` pairs (``("", 1)`` leaves a column
        blank), ruled with ``\\cmidrule``.
    size
        A font size command for the table (``"small"``, ``"footnotesize"``).
    notes
        Running text set under the table (how its numbers were obtained).
    long
        Use ``longtable`` (breaks across pages; no ``fit``).
    placement
        Float placement (``"tbp"``), or ``"here"``: not a float, the caption and the table kept
        together where they stand in the text (``\\captionof``, reading order preserved).
    """
    align = align or "l" * len(headers)
    tx = to_latex if escape else str

    def cell(c):
        if isinstance(c, tuple):
            return c[0]
        return to_latex(fmt(c)) if escape else fmt(c)

    parts = _Parts(
        head=" & ".join(tx(h) for h in headers) + r" \\",
        groups=_group_lines(groups, tx) if groups else [],
        body=[" & ".join(cell(c) for c in row) + r" \\" for row in rows],
        caption=tx(caption) if caption else "",
        notes=tx(notes) if notes else "",
    )
    if long:
        return _longtable(parts, align, label, size)
    return _float_table(parts, align, label, size, fit, placement)


@dataclass(frozen=True)
class _Parts:
    """A table's typeset pieces: header row, group rows, body rows, caption and notes (LaTeX)."""

    head: str
    groups: list[str]
    body: list[str]
    caption: str
    notes: str


def _group_lines(groups: Sequence[tuple[str, int]], tx) -> list[str]:
    """The group header row (``\\multicolumn`` titles) and its ``\\cmidrule`` rules."""
    spans, rules, col = [], [], 1
    for title, span in groups:
        spans.append(rf"\multicolumn{{{span}}}{{c}}{{{tx(title)}}}" if span > 1 else tx(title))
        if title:
            rules.append(rf"\cmidrule(lr){{{col}-{col + span - 1}}}")
        col += span
    return [" & ".join(spans) + r" \\", "".join(rules)]


def _longtable(p: _Parts, align: str, label: str, size: str) -> str:
    out = [rf"{{\{size}" if size else "{", rf"\begin{{longtable}}{{{align}}}"]
    if p.caption:
        out.append(rf"\caption{{{p.caption}}}" + (rf"\label{{{label}}}" if label else "") + r"\\")
    head = [r"\toprule", *p.groups, p.head, r"\midrule"]
    out += [*head, r"\endfirsthead", *head, r"\endhead", r"\bottomrule", r"\endlastfoot"]
    out += p.body + [r"\end{longtable}"]
    if p.notes:
        out.append(r"\vspace{-1ex}{\footnotesize " + p.notes + r"\par}")
    out.append("}")
    return "\n".join(out) + "\n"


def _float_table(p: _Parts, align: str, label: str, size: str, fit: bool, placement: str) -> str:
    here = placement == "here"
    out = (
        [r"\par\medskip\noindent\begin{minipage}{\linewidth}", r"\centering"]
        if here
        else [rf"\begin{{table}}[{placement}]", r"\centering"]
    )
    if size:
        out.append("\\" + size)
    if p.caption:
        out.append((r"\captionof{table}{" if here else r"\caption{") + p.caption + "}")
    if label:
        out.append(rf"\label{{{label}}}")
    out += [
        (r"\resizebox{\linewidth}{!}{" if fit else "") + rf"\begin{{tabular}}{{{align}}}",
        r"\toprule",
        *p.groups,
        p.head,
        r"\midrule",
        *p.body,
        r"\bottomrule",
        r"\end{tabular}" + ("}" if fit else ""),
    ]
    if p.notes:
        out.append(r"\par\smallskip\parbox{\linewidth}{\footnotesize " + p.notes + "}")
    out.append(r"\end{minipage}\par\medskip" if here else r"\end{table}")
    return "\n".join(out) + "\n"


def latex_document(body: str, title: str = "", packages: Sequence[str] = ()) -> str:
    """A standalone document around ``body`` in the common preamble (``title`` is running text)."""
    return document(body, title=to_latex(title) if title else "", packages=packages)

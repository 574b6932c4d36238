"""Display mathematics that fits a journal page: matrices when they fit, entries listed and broken when not.

:func:`matrix_display` typesets ``lhs = [entries]`` as one ``bmatrix`` when its widest row fits the
text width, and otherwise as a per-entry listing (``M_{11} = …``, upper triangle only for a
symmetric matrix, zeros left out) in an ``align*`` whose long entries are broken at their top-level
sums (``multline``-style continuation lines, ``\\Bigl(``…``\\Bigr)`` for a long factor).  Widths are
estimated from the LaTeX source (characters as printed, scripts at 70 %); :data:`LINE_UNITS` is
calibrated so that nothing exceeds the text width of :mod:`.latex` documents.

The expressions arrive printed: the symbolic layer (:mod:`cac_design.symbolic.printing`) turns SymPy
expressions into LaTeX strings and the tree of their terms (:class:`~cac_design.symbolic.printing.TexSum`,
:class:`~cac_design.symbolic.printing.TexMatrix`); this module lays those strings out and never sees SymPy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..symbolic.printing import TexMatrix, TexSum

#: printed width of a display line, in the units of :func:`width` (≈ 5.5 pt at 10 pt)
LINE_UNITS = 78.0


def width(tex: str) -> float:
    """Estimated printed width of LaTeX math ``tex`` (units of one average math character)."""
    s = re.sub(r"\\(?:left|right|Bigl|Bigr|bigl|bigr)(?=[^A-Za-z])", "", tex)
    s = re.sub(r"\\(?:,|;|!|quad|qquad)", " ", s)
    s = re.sub(r"\\(?:dot|ddot|hat|tilde|bar|mathrm|operatorname|begin\{[a-z]*\}|end\{[a-z]*\})", "", s)
    s = re.sub(r"\\(?:cos|sin|tan|exp|log|min|max)", "xxx", s)
    total = 0.0
    script = []  # stack: True if the group is a sub/superscript
    i = 0
    while i < len(s):
        ch = s[i]
        if ch in "_^":
            if i + 1 < len(s) and s[i + 1] == "{":
                script.append(True)
                i += 2
                continue
            i += 1
            if i < len(s):
                total += 0.7
                i += 1
                continue
        if ch == "{":
            script.append(False)
        elif ch == "}":
            if script:
                script.pop()
        elif ch == "\\":
            m = re.match(r"\\[A-Za-z]+", s[i:])
            if m:
                total += 0.7 if any(script) else 1.0
                i += m.end()
                continue
        elif ch in "+-=<>":
            total += 0.7 if any(script) else 2.2
        elif ch == "&" or ch == " ":
            pass
        else:
            total += 0.7 if any(script) else 1.0
        i += 1
    return total


@dataclass(frozen=True, kw_only=True)
class Display:
    """One display: LaTeX for a ``.tex`` document and the Markdown (``$$…$$``) twin."""

    latex: str
    markdown: str


def _signed_terms(expr: TexSum) -> list[str]:
    """The top-level terms of a sum with their signs: ``['a', '+ b', '- c']``."""
    return [("- " if t.neg else ("+ " if k else "")) + t.body for k, t in enumerate(expr.terms)]


def break_expression(expr: TexSum, first: float, rest: float) -> list[str]:
    """Lines of ``expr`` no wider than ``first`` (the first line) and ``rest`` units (the others).

    Sums break between terms; a term too long for a line that is a product with one sum factor
    breaks inside the sum (``c\\Bigl(`` … ``\\Bigr)``).  A term that cannot be broken stays whole.
    """
    lines: list[str] = []
    cur = ""
    limit = first
    for term in _signed_terms(expr):
        w = width(term)
        if cur and width(cur) + w > limit:
            lines.append(cur)
            cur, limit = "", rest
        if not cur and w > limit:
            lines.extend(_break_term(term, expr, limit, rest))
            limit = rest
            continue
        cur = (cur + " " + term) if cur else term
    if cur:
        lines.append(cur)
    return lines or ["0"]


def _break_term(term_tex: str, expr: TexSum, limit: float, rest: float) -> list[str]:
    """Break one long product term ``sign coeff (sum)`` inside its sum factor."""
    sign = ""
    t = term_tex
    if t[:2] in ("- ", "+ "):
        sign, t = t[:2], t[2:]
    # the first term of the sum printed as this one (its tree says what may open inside it)
    for cand in expr.terms:
        if cand.tex == t or r"\left(" + cand.tex + r"\right)" == t:
            term = cand
            break
    else:
        return [term_tex]
    if term.inner is not None:
        inner = break_expression(term.inner, limit - 4, rest - 4)
        return [sign + r"\Bigl(" + inner[0]] + inner[1:-1] + [inner[-1] + r"\Bigr)"] if len(inner) > 1 else [term_tex]
    if term.factor is None:
        return [term_tex]
    head = sign + ("" if term.coeff is None else term.coeff + " ") + r"\Bigl("
    inner = break_expression(term.factor, limit - width(head), rest - 4)
    if len(inner) == 1:
        return [term_tex]
    return [head + inner[0]] + inner[1:-1] + [inner[-1] + r"\Bigr)"]


def _entry_lines(lhs: str, expr: TexSum) -> list[str]:
    """align* rows of ``lhs = expr`` (``lhs &= …`` then ``&\\quad …`` continuation rows)."""
    lw = width(lhs) + 3
    parts = break_expression(expr, LINE_UNITS - lw, LINE_UNITS - lw - 3)
    rows = [f"{lhs} &= {parts[0]}"] + [rf"&\quad {p}" for p in parts[1:]]
    return rows


def matrix_display(
    lhs: str, mat: TexMatrix, *, entry: str, symmetric: bool = False, vector: bool = False, note: str = ""
) -> Display:
    """``lhs = mat`` as a ``bmatrix`` if it fits :data:`LINE_UNITS`, else listed entry by entry.

    Parameters
    ----------
    lhs
        LaTeX of the left-hand side (``M(q)``).
    mat
        The matrix printed (:func:`cac_design.symbolic.printing.tex_matrix`, with the symbol names of
        :func:`~.notation.sympy_symbol_names`).
    entry
        LaTeX of the entry symbol: ``M`` gives ``M_{12}``; ``Y_{o}`` gives ``Y_{o,12}``.
    symmetric
        List only the upper triangle (and say so).
    vector
        Index entries by one number (``G_{1}``).
    """
    cells = mat.cells
    col_w = [max(width(cells[i][j]) for i in range(mat.rows)) for j in range(mat.cols)]
    total = width(lhs) + 4 + sum(col_w) + 3 * (mat.cols - 1) + 3
    if total <= LINE_UNITS:
        body = r"\begin{bmatrix}" + r" \\ ".join(" & ".join(row) for row in cells) + r"\end{bmatrix}"
        tex = rf"\[ {lhs} = {body} \]"
        return Display(latex=tex + "\n", markdown=f"$$ {lhs} = {body} $$\n")
    rows: list[str] = []
    zeros = 0
    for i in range(mat.rows):
        for j in range(mat.cols):
            if symmetric and j < i:
                continue
            tree = mat.trees[i][j]
            if mat.zero[i][j] or tree is None:
                zeros += 1
                continue
            idx = f"{i + 1}" if vector else f"{i + 1}{j + 1}"
            name = _indexed(entry, idx)
            rows += _entry_lines(name, tree)
    said = []
    if symmetric:
        said.append(rf"${entry}$ is symmetric: ${_indexed(entry, 'ji')} = {_indexed(entry, 'ij')}$")
    if zeros:
        said.append("entries not listed are zero")
    if note:
        said.append(note)
    text = ("; ".join(said) + ".") if said else ""
    text = text[:1].upper() + text[1:]
    tex = r"\begin{align*}" + "\n" + " \\\\\n".join(rows) + "\n" + r"\end{align*}" + "\n"
    md = "$$\n\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}\n$$\n"
    if text:
        tex += r"\noindent " + text + "\n"
        md += "\n" + text + "\n"
    head = rf"\noindent ${lhs}$, entry by entry:" + "\n"
    return Display(latex=head + tex, markdown=f"${lhs}$, entry by entry:\n\n" + md)


def _indexed(entry: str, idx: str) -> str:
    """``M`` → ``M_{12}``; ``Y_{o}`` → ``Y_{o,12}``; ``Y_{M\\dot{q}}`` → ``Y_{M\\dot{q},12}``."""
    k = entry.find("_")
    if k > 0:
        head, sub = entry[:k], entry[k + 1 :]
        if sub.startswith("{") and _closing(sub) == len(sub) - 1:
            return f"{head}_{{{sub[1:-1]},{idx}}}"
        if len(sub) == 1:
            return f"{head}_{{{sub},{idx}}}"
    return f"{entry}_{{{idx}}}"


def _closing(s: str) -> int:
    depth = 0
    for i, ch in enumerate(s):
        depth += (ch == "{") - (ch == "}")
        if depth == 0:
            return i
    return -1


def equation_display(lhs: str, expr: TexSum) -> Display:
    """``lhs = expr``, broken over lines (``align*``) when it is wider than the text (``expr``: the printed
    expression, :func:`cac_design.symbolic.printing.tex_sum`)."""
    rows = _entry_lines(lhs, expr)
    if len(rows) == 1:
        body = rows[0].replace("&=", "=")
        return Display(latex=rf"\[ {body} \]" + "\n", markdown=f"$$ {body} $$\n")
    tex = r"\begin{align*}" + "\n" + " \\\\\n".join(rows) + "\n" + r"\end{align*}" + "\n"
    md = "$$\n\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}\n$$\n"
    return Display(latex=tex, markdown=md)

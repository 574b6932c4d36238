"""Display mathematics that fits a journal page: matrices when they fit, entries listed and broken when not.

:func:`matrix_display` typesets ``lhs = [entries]`` as one ``bmatrix`` when its widest row fits the
text width, and otherwise as a per-entry listing (``M_{11} = …``, upper triangle only for a
symmetric matrix, zeros left out) in an ``align*`` whose long entries are broken at their top-level
sums (``multline``-style continuation lines, ``\\Bigl(``…``\\Bigr)`` for a long factor).  Widths are
estimated from the LaTeX source (characters as printed, scripts at 70 %); :data:`LINE_UNITS` is
calibrated so that nothing exceeds the text width of :mod:`.latex` documents.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import sympy as sp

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


def _tex(expr, names) -> str:
    return sp.latex(expr, symbol_names=names, fold_func_brackets=True)


def _signed_terms(expr, names) -> list[str]:
    """The top-level terms of a sum with their signs: ``['a', '+ b', '- c']``."""
    terms = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
    out = []
    for k, t in enumerate(terms):
        neg = t.could_extract_minus_sign()
        body = _tex(-t if neg else t, names)
        if isinstance(-t if neg else t, sp.Add):
            body = r"\left(" + body + r"\right)"
        out.append(("- " if neg else ("+ " if k else "")) + body)
    return out


def break_expression(expr, names, first: float, rest: float) -> list[str]:
    """Lines of ``expr`` no wider than ``first`` (the first line) and ``rest`` units (the others).

    Sums break between terms; a term too long for a line that is a product with one sum factor
    breaks inside the sum (``c\\Bigl(`` … ``\\Bigr)``).  A term that cannot be broken stays whole.
    """
    lines: list[str] = []
    cur = ""
    limit = first
    for term in _signed_terms(sp.sympify(expr), names):
        w = width(term)
        if cur and width(cur) + w > limit:
            lines.append(cur)
            cur, limit = "", rest
        if not cur and w > limit:
            lines.extend(_break_term(term, expr, names, limit, rest))
            limit = rest
            continue
        cur = (cur + " " + term) if cur else term
    if cur:
        lines.append(cur)
    return lines or ["0"]


def _break_term(term_tex: str, expr, names, limit: float, rest: float) -> list[str]:
    """Break one long product term ``sign coeff (sum)`` inside its sum factor."""
    sign = ""
    t = term_tex
    if t[:2] in ("- ", "+ "):
        sign, t = t[:2], t[2:]
    # find the sympy term again: cheap, the expression is the one being broken
    for cand in expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]:
        c = -cand if cand.could_extract_minus_sign() else cand
        if _tex(c, names) == t or r"\left(" + _tex(c, names) + r"\right)" == t:
            term = c
            break
    else:
        return [term_tex]
    if isinstance(term, sp.Add):
        inner = break_expression(term, names, limit - 4, rest - 4)
        return [sign + r"\Bigl(" + inner[0]] + inner[1:-1] + [inner[-1] + r"\Bigr)"] if len(inner) > 1 else [term_tex]
    if not isinstance(term, sp.Mul):
        return [term_tex]
    sums = [f for f in term.args if isinstance(f, sp.Add)]
    if len(sums) != 1:
        return [term_tex]
    coeff = sp.Mul(*[f for f in term.args if f is not sums[0]])
    head = sign + ("" if coeff == 1 else _tex(coeff, names) + " ") + r"\Bigl("
    inner = break_expression(sums[0], names, limit - width(head), rest - 4)
    if len(inner) == 1:
        return [term_tex]
    return [head + inner[0]] + inner[1:-1] + [inner[-1] + r"\Bigr)"]


def _entry_lines(lhs: str, expr, names) -> list[str]:
    """align* rows of ``lhs = expr`` (``lhs &= …`` then ``&\\quad …`` continuation rows)."""
    lw = width(lhs) + 3
    parts = break_expression(expr, names, LINE_UNITS - lw, LINE_UNITS - lw - 3)
    rows = [f"{lhs} &= {parts[0]}"] + [rf"&\quad {p}" for p in parts[1:]]
    return rows


def matrix_display(
    lhs: str, mat, names, *, entry: str, symmetric: bool = False, vector: bool = False, note: str = ""
) -> Display:
    """``lhs = mat`` as a ``bmatrix`` if it fits :data:`LINE_UNITS`, else listed entry by entry.

    Parameters
    ----------
    lhs
        LaTeX of the left-hand side (``M(q)``).
    mat
        A SymPy matrix.
    names
        ``symbol_names`` for :func:`sympy.latex` (see :func:`~.notation.sympy_symbol_names`).
    entry
        LaTeX of the entry symbol: ``M`` gives ``M_{12}``; ``Y_{o}`` gives ``Y_{o,12}``.
    symmetric
        List only the upper triangle (and say so).
    vector
        Index entries by one number (``G_{1}``).
    """
    mat = sp.Matrix(mat)
    cells = [[_tex(mat[i, j], names) for j in range(mat.cols)] for i in range(mat.rows)]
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
            e = mat[i, j]
            if e == 0:
                zeros += 1
                continue
            idx = f"{i + 1}" if vector else f"{i + 1}{j + 1}"
            name = _indexed(entry, idx)
            rows += _entry_lines(name, e, names)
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


def equation_display(lhs: str, expr, names) -> Display:
    """``lhs = expr``, broken over lines (``align*``) when it is wider than the text."""
    rows = _entry_lines(lhs, expr, names)
    if len(rows) == 1:
        body = rows[0].replace("&=", "=")
        return Display(latex=rf"\[ {body} \]" + "\n", markdown=f"$$ {body} $$\n")
    tex = r"\begin{align*}" + "\n" + " \\\\\n".join(rows) + "\n" + r"\end{align*}" + "\n"
    md = "$$\n\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}\n$$\n"
    return Display(latex=tex, markdown=md)

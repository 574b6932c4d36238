"""The printing of symbolic expressions for documents: SymPy in, strings and plain data out.

The reporting layer typesets the derivation documents and the reproduction report without SymPy; what it needs
of an expression is computed here and handed over as strings:

- :func:`latex`, :func:`text` — an expression's LaTeX (SymPy's printer, the documents' symbol names) and its
  SymPy string;
- :func:`tex_sum`, :func:`tex_matrix` — an expression, or a matrix of them, as the tree of LaTeX strings that
  the line breaker of :mod:`cac_design.reporting.mathlayout` works on (a sum's signed terms; inside a term, the
  sum it is, or the one sum factor of a product);
- :func:`matrix_stats`, :func:`sparsity`, :func:`latex_size` — size, non-zeros and pattern of a matrix;
- :func:`theta_unit`, :func:`theta_unit_by_name` — the SI unit of a θ entry (a polynomial in the physical
  parameters);
- :func:`parse_erratum`, :func:`erratum_strings` — the printed/corrected expressions of an erratum (the
  package's own SymPy strings, never user input), printed.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp


def latex(expr: Any, names: Mapping[Any, str], *, fold: bool = True) -> str:
    """``expr`` in LaTeX with the symbols' ``names`` (``fold``: SymPy's ``fold_func_brackets``, ``sin q_1``)."""
    if fold:
        return sp.latex(expr, symbol_names=names, fold_func_brackets=True)
    return sp.latex(expr, symbol_names=names)


def text(expr: Any) -> str:
    """``expr`` as its SymPy string (``l1**2*m2``)."""
    return str(expr)


@dataclass(frozen=True)
class TexTerm:
    """One top-level term of a sum, printed: its sign, the LaTeX of the term without the sign, and what a line
    breaker may open inside it — the sum the term is (``inner``), or, for a product with exactly one sum factor,
    that factor (``factor``) with the LaTeX of the rest (``coeff``, ``None`` when it is 1)."""

    neg: bool
    tex: str
    inner: TexSum | None = None
    coeff: str | None = None
    factor: TexSum | None = None

    @property
    def body(self) -> str:
        """The term as printed inside a sum: a term that is a sum in ``\\left(`` … ``\\right)``."""
        return r"\left(" + self.tex + r"\right)" if self.inner is not None else self.tex


@dataclass(frozen=True)
class TexSum:
    """An expression as its signed top-level terms (one term when it is not a sum)."""

    terms: tuple[TexTerm, ...]


def _term(t: Any, names: Mapping[Any, str]) -> TexTerm:
    neg = bool(t.could_extract_minus_sign())
    pos = -t if neg else t
    tex = latex(pos, names)
    if isinstance(pos, sp.Add):
        return TexTerm(neg, tex, inner=tex_sum(pos, names))
    if isinstance(pos, sp.Mul):
        sums = [f for f in pos.args if isinstance(f, sp.Add)]
        if len(sums) == 1:
            coeff = sp.Mul(*[f for f in pos.args if f is not sums[0]])
            return TexTerm(neg, tex, coeff=None if coeff == 1 else latex(coeff, names), factor=tex_sum(sums[0], names))
    return TexTerm(neg, tex)


def tex_sum(expr: Any, names: Mapping[Any, str]) -> TexSum:
    """``expr`` as the tree of its printed terms, in SymPy's print order (``as_ordered_terms``)."""
    expr = sp.sympify(expr)
    terms = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
    return TexSum(tuple(_term(t, names) for t in terms))


@dataclass(frozen=True)
class TexMatrix:
    """A matrix printed: its shape, each entry's LaTeX, which entries are zero, and each non-zero entry's tree."""

    rows: int
    cols: int
    cells: tuple[tuple[str, ...], ...]
    zero: tuple[tuple[bool, ...], ...]
    trees: tuple[tuple[TexSum | None, ...], ...]


def tex_matrix(mat: Any, names: Mapping[Any, str]) -> TexMatrix:
    """A SymPy matrix (or a nested list) as a :class:`TexMatrix`."""
    mat = sp.Matrix(mat)
    idx = [[(i, j) for j in range(mat.cols)] for i in range(mat.rows)]
    zero = tuple(tuple(bool(mat[i, j] == 0) for i, j in row) for row in idx)
    return TexMatrix(
        rows=mat.rows,
        cols=mat.cols,
        cells=tuple(tuple(latex(mat[i, j], names) for i, j in row) for row in idx),
        zero=zero,
        trees=tuple(tuple(None if zero[i][j] else tex_sum(mat[i, j], names) for i, j in row) for row in idx),
    )


def latex_size(exprs: Iterable[Any]) -> int:
    """LaTeX characters of ``exprs`` (plain symbol names)."""
    return sum(len(sp.latex(e)) for e in exprs)


def matrix_stats(mat: Any) -> tuple[int, int, int, int]:
    """``(rows, cols, non-zero entries, LaTeX characters)`` of a matrix."""
    m = sp.Matrix(mat)
    return m.rows, m.cols, sum(1 for e in m if e != 0), latex_size(m)


def sparsity(mat: Any) -> list[str]:
    """Sparsity pattern rows of ``mat``: ``×`` non-zero, ``·`` zero."""
    return ["".join("×" if mat[i, j] != 0 else "·" for j in range(mat.cols)) for i in range(mat.rows)]


def _unit_of_monomials(expr: Any, dims: Mapping[Any, tuple[int, int]]) -> tuple[int, int] | None:
    """The (kg, m) exponents shared by every monomial of ``expr``, or None if they differ."""
    syms = list(dims)
    seen = {
        tuple(sum(k * dims[x][j] for k, x in zip(mono, syms)) for j in (0, 1)) for mono in sp.Poly(expr, *syms).monoms()
    }
    if len(seen) != 1:
        return None
    kg, m = seen.pop()
    return int(kg), int(m)


def theta_unit(expr: Any, dims: Mapping[Any, tuple[int, int]]) -> str:
    """The SI unit of one θ entry (``"kg m²"``) given each physical parameter's (kg, m) exponents ``dims``.

    ``"mixed"`` if ``expr`` is not dimensionally homogeneous (or has a parameter of unknown unit).
    """
    expr = sp.expand(sp.sympify(expr))
    syms = list(expr.free_symbols)
    if any(s not in dims for s in syms):
        return "mixed"
    if not syms:
        return ""
    unit = _unit_of_monomials(expr, {s: dims[s] for s in syms})
    if unit is None:
        return "mixed"
    parts = []
    for sym, e in (("kg", unit[0]), ("m", unit[1])):
        if e:
            parts.append(sym + ({1: "", 2: "²", 3: "³"}.get(e, f"^{e}")))
    return " ".join(parts)


def theta_unit_by_name(expr: str) -> str:
    """SI unit of a θ entry from its SymPy string in m_i (kg), l_i, c_i (m) and I_i (kg m²); ``"mixed"`` if it
    is not homogeneous or not in those parameters, ``"1"`` when dimensionless."""
    try:
        e = sp.expand(sp.sympify(expr))
    except (sp.SympifyError, SyntaxError, TypeError):
        return "mixed"
    dims: dict = {}
    for x in e.free_symbols:
        m = re.match(r"[A-Za-z]+", x.name)
        unit = {"m": (1, 0), "l": (0, 1), "c": (0, 1), "I": (1, 2)}.get(m.group(0)) if m else None
        if unit is None:
            return "mixed"
        dims[x] = unit
    if not dims:
        return "mixed"
    found = _unit_of_monomials(e, dims)
    if found is None:
        return "mixed"
    a, b = found
    parts = [
        ("kg" + ("" if a == 1 else f"^{a}")) if a else "",
        ("m" + {1: "", 2: "²", 3: "³"}.get(b, f"^{b}")) if b else "",
    ]
    return " ".join(p for p in parts if p) or "1"


@dataclass(frozen=True)
class TexExpr:
    """A scalar expression printed: its LaTeX and its tree (:func:`tex_sum`)."""

    tex: str
    tree: TexSum


def parse_erratum(text: str, symbols: Sequence[Any], names: Mapping[Any, str]) -> TexMatrix | TexExpr | None:
    """A printed/corrected string of an erratum (an expression, a list or a matrix in the model's ``symbols``),
    printed; None if it does not parse."""
    local = {s.name: s for s in symbols}
    try:
        if text.strip().startswith("["):
            data = ast.literal_eval(text.strip())
            val = (
                sp.Matrix([[sp.sympify(c, locals=local) for c in row] for row in data])
                if isinstance(data[0], list)
                else sp.Matrix([sp.sympify(c, locals=local) for c in data])
            )
        else:
            val = sp.sympify(text, locals=local)
    except (SyntaxError, TypeError, ValueError, sp.SympifyError, IndexError, AttributeError):
        return None
    if isinstance(val, sp.MatrixBase):
        return tex_matrix(val, names)
    return TexExpr(latex(val, names), tex_sum(val, names))


def erratum_strings(
    s: str, latex_name: Callable[[str], str], unicode_name: Callable[[str], str]
) -> tuple[str, str] | None:
    """``(LaTeX, plain text)`` of an erratum's SymPy string with its symbols named (``latex_name``,
    ``unicode_name``); None for a list, a constant or a string that does not parse."""
    try:
        if s.startswith("["):
            return None
        e_ = sp.sympify(s)
    except (sp.SympifyError, SyntaxError, TypeError):
        return None
    if not isinstance(e_, sp.Expr) or not e_.free_symbols:
        return None
    names = {x: latex_name(x.name) for x in e_.free_symbols}
    un = str(e_)
    for x in sorted(e_.free_symbols, key=lambda y: -len(y.name)):
        un = re.sub(rf"\b{x.name}\b", unicode_name(x.name), un)
    return sp.latex(e_, symbol_names=names, fold_func_brackets=True), un


__all__ = [
    "TexExpr",
    "TexMatrix",
    "TexSum",
    "TexTerm",
    "erratum_strings",
    "latex",
    "latex_size",
    "matrix_stats",
    "parse_erratum",
    "sparsity",
    "tex_matrix",
    "tex_sum",
    "text",
    "theta_unit",
    "theta_unit_by_name",
]

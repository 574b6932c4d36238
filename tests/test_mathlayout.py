"""The display layout of the derivation documents works on printed strings alone (no SymPy in reporting)."""

from __future__ import annotations

import sympy as sp

from cac_design.reporting.mathlayout import LINE_UNITS, break_expression, equation_display, matrix_display, width
from cac_design.symbolic.printing import TexMatrix, TexSum, TexTerm, tex_matrix, tex_sum


def _long_sum(k: int) -> TexSum:
    return TexSum(tuple(TexTerm(neg=bool(i % 2), tex=f"a_{{{i}}} b_{{{i}}}") for i in range(k)))


def test_a_long_sum_of_strings_breaks_between_terms_within_the_widths():
    expr = _long_sum(40)
    lines = break_expression(expr, 30.0, 40.0)
    assert len(lines) > 1
    assert width(lines[0]) <= 30.0 and all(width(x) <= 40.0 for x in lines[1:])
    # every term once, in order, with its sign
    joined = " ".join(lines)
    assert joined == "a_{0} b_{0} " + " ".join(("- " if i % 2 else "+ ") + f"a_{{{i}}} b_{{{i}}}" for i in range(1, 40))


def test_a_product_with_one_sum_factor_breaks_inside_it():
    inner = _long_sum(30)
    term = TexTerm(neg=True, tex="c (" + " ".join(t.tex for t in inner.terms) + ")", coeff="c", factor=inner)
    lines = break_expression(TexSum((term,)), 40.0, 40.0)
    assert lines[0].startswith(r"- c \Bigl(a_{0} b_{0}") and lines[-1].endswith(r"\Bigr)")


def test_matrix_from_strings_fits_or_is_listed_entry_by_entry():
    small = TexMatrix(rows=1, cols=2, cells=(("x", "0"),), zero=((False, True),), trees=((_long_sum(1), None),))
    d = matrix_display("A", small, entry="A")
    assert d.latex == r"\[ A = \begin{bmatrix}x & 0\end{bmatrix} \]" + "\n"
    big = _long_sum(60)
    cell = " ".join(("- " if t.neg else ("+ " if i else "")) + t.tex for i, t in enumerate(big.terms))
    wide = TexMatrix(rows=1, cols=2, cells=((cell, "0"),), zero=((False, True),), trees=((big, None),))
    w = matrix_display("A", wide, entry="A")
    assert (
        "entry by entry" in w.latex and "A_{11} &= a_{0} b_{0}" in w.latex and "Entries not listed are zero." in w.latex
    )
    assert all(width(row.split("&", 1)[-1]) <= LINE_UNITS for row in w.latex.splitlines() if "&" in row)


def test_the_symbolic_side_prints_what_the_layout_needs():
    x, y, z = sp.symbols("x y z")
    names = {x: "x", y: "y", z: "z"}
    t = tex_sum(x - 2 * y * (x + z), names)
    assert [(k.neg, k.tex) for k in t.terms] == [(False, "x"), (True, r"2 y \left(x + z\right)")]
    assert t.terms[1].coeff == "2 y" and [k.tex for k in t.terms[1].factor.terms] == ["x", "z"]
    m = tex_matrix(sp.Matrix([[x, 0], [0, y]]), names)
    assert m.cells == (("x", "0"), ("0", "y")) and m.zero == ((False, True), (True, False))
    assert equation_display("f", t).latex == r"\[ f = x - 2 y \left(x + z\right) \]" + "\n"

"""Report helpers: LaTeX escaping of the Unicode our messages use, Markdown tables."""

from __future__ import annotations

from cac_design.reporting.tables import latex_escape, markdown_table


def test_combining_accents_become_math_accents():
    assert latex_escape("q̇_m") == r"$\dot{q}$\_m"
    assert latex_escape("θ̃") == r"$\tilde{\theta}$"
    assert latex_escape("θ̂ and ẍ") == r"$\hat{\theta}$ and $\ddot{x}$"


def test_specials_are_escaped_and_unknown_glyphs_do_not_break_latex():
    assert latex_escape("50% & $x_1#") == r"50\% \& \$x\_1\#"
    assert "?" in latex_escape("\u2603")  # a snowman has no LaTeX mapping


def test_markdown_table_escapes_pipes():
    t = markdown_table(["a", "b"], [["x|y", 1.23456789]])
    assert "x\\|y" in t and "1.23457" in t


def test_booktabs_fit_wraps_only_the_tabular():
    from cac_design.reporting.tables import booktabs_table

    t = booktabs_table(["a"], [[1]], caption="c", fit=True)
    assert "\\resizebox{\\linewidth}{!}{\\begin{tabular}{l}" in t and "\\end{tabular}}\n\\end{table}" in t
    assert "resizebox" not in booktabs_table(["a"], [[1]])

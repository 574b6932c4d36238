"""Report helpers: text typeset in the paper's notation for LaTeX, Markdown and booktabs tables."""

from __future__ import annotations

from cac_design.reporting.tables import latex_escape, markdown_table


def test_combining_accents_become_math_accents():
    assert latex_escape("q̇_m") == r"$\dot{q}_{m}$"
    assert latex_escape("θ̃") == r"$\tilde{\theta}$"
    assert latex_escape("θ̂ and ẍ") == r"$\hat{\theta}$ and $\ddot{x}$"


def test_specials_are_escaped_and_unknown_glyphs_do_not_break_latex():
    assert latex_escape("50% & $x_1#") == r"50\% \& \$$x_{1}$\#"
    assert latex_escape("see <id> | more") == r"see \textless{}id\textgreater{} \textbar{} more"  # OT1: never bare
    assert "?" in latex_escape("\u2603")  # a snowman has no LaTeX mapping


def test_markdown_table_escapes_pipes():
    t = markdown_table(["a", "b"], [["x|y", 1.23456789]])
    assert "x\\|y" in t and "1.23457" in t


def test_booktabs_fit_wraps_only_the_tabular():
    from cac_design.reporting.tables import booktabs_table

    t = booktabs_table(["a"], [[1]], caption="c", fit=True)
    assert "\\resizebox{\\linewidth}{!}{\\begin{tabular}{l}" in t and "\\end{tabular}}\n\\end{table}" in t
    assert "resizebox" not in booktabs_table(["a"], [[1]])


def test_booktabs_groups_units_and_cells_typeset_already():
    from cac_design.reporting.tables import booktabs_table

    t = booktabs_table(
        ["x", "paper", "ours"],
        [["Δ_p^1", 3.0677, ("$3.9$", "3.9")]],
        caption="Δ_J (s)",
        groups=[("", 1), ("Scenario A", 2)],
        placement="here",
        notes="ratio = ours / paper",
    )
    assert r"\multicolumn{2}{c}{Scenario A}" in t and r"\cmidrule(lr){2-3}" in t
    assert r"$\Delta_{p}^{1}$ & 3.0677 & $3.9$ \\" in t and r"\captionof{table}{$\Delta_{J}$ (s)}" in t
    assert "table}[" not in t and "ratio = ours / paper" in t


def test_markdown_table_typesets_the_notation():
    t = markdown_table(["ρ^M", "value"], [["||theta~_m||", -0.5]])
    assert "| ρᴹ | value |" in t and "| ‖θ̃ₘ‖ | −0.5 |" in t

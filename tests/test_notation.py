"""One notation: toolkit names to the paper's LaTeX and Unicode; running text with mathematics typeset."""

from __future__ import annotations

import re

import pytest

from cac_design.reporting import notation as nt
from cac_design.reporting.prose import to_latex, to_latex_math, to_mathtext, to_unicode

#: ASCII stand-ins that must never survive into a typeset document (LaTeX source after typesetting)
STAND_INS = re.compile(r"theta~|_m\^i|Delta_|\|\||dq_|ddq_|lambda =|lambda_|kappa0|\bmu0\b|\^-1")


@pytest.mark.parametrize(
    "name, latex, uni, unit",
    [
        ("qm1", "q_{m1}", "qₘ₁", "rad"),
        ("dqs2", r"\dot q_{s2}", "q̇ₛ₂", "rad/s"),
        ("ddqm1", r"\ddot q_{m1}", "q̈ₘ₁", "rad/s²"),
        ("thm3", r"\hat\theta_{m3}", "θ̂ₘ₃", "mixed"),
        ("taus2", r"\tau_{s2}", "τₛ₂", "N m"),
        ("Fm1", "F_{m1}", "Fₘ₁", "N m"),
        ("Tm", "T_m", "Tₘ", "s"),
        ("lminPs", r"\lambda_{\min}(P_s)", "λₘᵢₙ(Pₛ)", "mixed"),
        ("dp2", r"\Delta_p^{2}", "Δₚ²", ""),
        ("df1", r"\Delta_f^{1}", "Δ_f¹", ""),
    ],
)
def test_trajectory_columns_print_in_the_papers_notation(name, latex, uni, unit):
    assert nt.column_symbol(name) == (latex, uni, unit)
    assert nt.is_column(name)


def test_unknown_column_is_a_key_error():
    with pytest.raises(KeyError):
        nt.column_symbol("qx1")
    assert not nt.is_column("robust_position")


def test_sympy_symbols_of_a_derivation():
    assert nt.symbol_latex("dq2") == r"\dot{q}_{2}"
    assert nt.symbol_latex("ddq1") == r"\ddot{q}_{1}"
    assert nt.symbol_latex("theta1") == r"\theta_{1}"
    assert nt.symbol_latex("l2") == "l_{2}" and nt.symbol_latex("I3") == "I_{3}"
    assert nt.symbol_unicode("dq2") == "q̇₂" and nt.symbol_unicode("theta5") == "θ₅"


def test_symbol_table_carries_units_and_labels():
    assert nt.symbol("rho_max").latex == r"\rho^M" and nt.symbol("rho_max").unit == "kg m²"
    assert nt.symbol("P").label == "update_P" and nt.symbol("mu").label == "update_lambda"
    assert all(s.label is None or s.label in nt.PAPER_LABELS for s in nt.SYMBOLS.values())
    assert nt.symbol("theta_hat").sided("m") == (r"\hat\theta_{m}", "θ̂ₘ")
    assert nt.symbol("rho_max").sided("s") == (r"\rho_{s}^M", "ρₛᴹ")


def test_unicode_scripts_fall_back_where_none_exists():
    assert len(nt.SUB) == 32 and len(nt.SUP) == 42  # the tables are zipped: a length slip would truncate them
    assert nt.unicode_sub("m1") == "ₘ₁" and nt.unicode_sup("T") == "ᵀ"
    assert nt.unicode_sub("J") == "_J" and nt.unicode_sub("Jp") == "_{Jp}"


@pytest.mark.parametrize(
    "text, latex",
    [
        (
            "||theta~_m||/||theta_m|| = 0.00827 at the end",
            r"$\|\tilde{\theta}_{m}\|/\|\theta_{m}\| = 0.00827$ at the end",
        ),
        ("max_i |q_m^i - q_s^i| stays below 0.01 rad", r"$\max_{i} |q_{m}^{i} - q_{s}^{i}|$ stays below 0.01~rad"),
        ("proposed Delta_p^2 < baseline", r"proposed $\Delta_{p}^{2}$ \textless{} baseline"),
        ("(K = 100 I, lambda = 0.5, delays of Section 5)", r"($K = 100 I$, $\lambda = 0.5$, delays of Section 5)"),
        ("mu = mu0 (1 - kappa0 ||P^-1||)", r"$\mu = \mu_{0} (1 - \kappa_{0} \|P^{-1}\|)$"),
        ("the delay derivative (1 - dT/dt)", r"the delay derivative $(1 - \dot{T})$"),
        ("joint torques J^T F are used", r"joint torques $J^{T} F$ are used"),
        (
            "sqrt(x^2 + eps^2) - eps with eps = 1e-10",
            r"$\sqrt{x^{2} + \varepsilon^{2}} - \varepsilon$ with $\varepsilon = 10^{-10}$",
        ),
        ("the label eq:LMI_PI, here eq. (LMI_XI)", r"the label \texttt{eq:LMI\_\allowbreak{}PI}, here eq.~(36)"),
        ("eqs. (taum)-(update_lambda)", r"eqs.~(15)--(21)"),  # the paper's numbers, not its labels
        (
            "see cac_design.analysis.closed_form",
            r"see \texttt{cac\_\allowbreak{}design.\allowbreak{}analysis.\allowbreak{}closed\_\allowbreak{}form}",
        ),
        ("with 10 F_h 0.6181 m", r"with $10 F_{h}$ 0.6181~m"),
        ("Scenario A dp1: 3.9 vs 152", r"Scenario A $\Delta_p^{1}$: 3.9 vs 152"),
        ("a robust measure in a 20 s run", "a robust measure in a 20~s run"),
        ("R_i ⪰ εI", r"$R_{i} \succeq \varepsilon I$"),
        ("ξᵀΠξ and (h_m + h_s)² < α_m α_s", r"$\xi^{T}\Pi\xi$ and $(h_{m} + h_{s})^{2} < \alpha_{m} \alpha_{s}$"),
        ("t* = -0.104", r"$t^{*} = -0.104$"),
        ("Nuño, 50% & $x#", r"Nu\~{n}o, 50\% \& \$$x$\#"),
        ("B-baseline-10Fh", "B-baseline-10Fh"),
        ("inertia (kg m²), 2 N m", r"inertia (kg\,m\textsuperscript{2}), 2~N\,m"),
    ],
)
def test_running_text_to_latex(text, latex):
    assert to_latex(text) == latex


@pytest.mark.parametrize(
    "text, uni",
    [
        ("||theta~_m||/||theta_m|| = 0.00827", "‖θ̃ₘ‖/‖θₘ‖ = 0.00827"),
        ("max_i |q_m^i - q_s^i|", "maxᵢ |qₘⁱ − qₛⁱ|"),
        ("Delta_p^2 and lambda_min(P0) >= kappa0", "Δₚ² and λₘᵢₙ(P₀) ≥ κ₀"),
        ("Yo*theta = M ddq + C dq + G", "Yₒθ = M q̈ + C q̇ + G"),
        ("z = P_d theta~ (eq. (updatelaw_z))", "z = P_d θ̃ (eq. (19))"),
        ("rates ~1e4 1/s", "rates ~10⁴ 1/s"),
    ],
)
def test_running_text_to_unicode(text, uni):
    assert to_unicode(text) == uni


def test_markdown_mode_escapes_what_markdown_would_eat():
    assert to_unicode("t* = -0.1 for robust_position", markdown=True) == r"t\* = −0.1 for `robust_position`"


def test_math_of_names_and_mathtext_labels():
    assert to_latex_math("lambda_min(P_m)") == r"\lambda_{\min}(P_{m})"
    assert to_latex_math("rho_s^M") == r"\rho_{s}^{M}"
    assert to_mathtext("baseline, 10 F_h < 2|x|") == r"baseline, $10 F_{h} < 2|x|$"
    assert to_mathtext("fewer words < more words") == "fewer words $<$ more words"  # cmr10 draws a bare '<' as '¡'
    assert to_mathtext("Nuño — x_ee") == r"Nuno - $x_{\mathrm{ee}}$"


def test_errata_of_the_toolkit_leave_no_stand_ins():
    """Every message the reports carry, typeset, has no ASCII stand-in left outside code."""
    from cac_design.analysis.lmi_inputs import ERRATA as LMI
    from cac_design.spec.scenario import open_choices

    texts = list(LMI) + [v["reason"] for v in open_choices().values()]
    try:
        from cac_design.sim import ERRATA as SIM

        texts += list(SIM)
    except ImportError:  # the simulator's errata may move: the LMI and settings texts still count
        pass
    for t in texts:
        out = re.sub(r"\\texttt\{(?:[^{}]|\{\})*\}", "", to_latex(t))  # code stays code
        prose = re.sub(r"(?<!\\)\$[^$]*(?<!\\)\$", "", out)  # what is left outside the formulas
        assert not STAND_INS.search(prose), (t, prose)
        assert not re.search(r"\b(?:theta|lambda|kappa|Delta|alpha|xi|mu|eps)\b|\\_", prose), (t, prose)

"""One notation, the paper's: the toolkit's names mapped to LaTeX and to Unicode.

Every writer (derivation documents, LMI reports, the reproduction report, figure labels) takes
its symbols from here, so that q̇ is ``\\dot q`` in a PDF, ``q̇`` in Markdown and ``$\\dot q$`` on a
plot, and never ``dq``.  Three kinds of names are covered:

- quantities of the paper (:data:`SYMBOLS`): ``theta_hat`` → θ̂, ``rho_max`` → ρ^M, ``Delta_p`` → Δ_p,
  each with its unit and the paper's equation label where it is defined there;
- trajectory columns (:func:`column_latex`, :func:`column_unicode`): ``qm1`` → q_{m1},
  ``dqs2`` → q̇_{s2}, ``thm3`` → θ̂_{m3}, ``lminPm`` → λ_min(P_m), ``Tm`` → T_m;
- SymPy symbols of a derivation (:func:`sympy_symbol_names`): ``dq1`` → q̇₁, ``ddq1`` → q̈₁,
  ``theta1`` → θ₁.

Running text written with ASCII stand-ins (``||theta~_m||``, ``Delta_p^2``) is translated by
:mod:`cac_design.reporting.prose`, which uses the same tables.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: The paper's equation labels (``\\label{eq:…}`` in the paper, without the ``eq:`` prefix), and the
#: toolkit's own name for the Proposition's LMI, which the paper labels like the Theorem's.
PAPER_LABELS: frozenset[str] = frozenset(
    {
        "master",
        "slave",
        "regeressor",
        "BoundofDelay",
        "BoundofDelaysderivative",
        "dem",
        "des",
        "eta_m",
        "eta_s",
        "linearparametrization",
        "taum",
        "taus",
        "closeddynamics",
        "updatelaw_m",
        "updatelaw_z",
        "update_P",
        "update_lambda",
        "predictionerror_m",
        "predictionerror_s",
        "LMI_PI",
        "LMI_XI",
        "V",
        "V1",
        "V2",
        "V3",
        "V4",
        "e",
        "dotV",
        "barV",
        "dbarV",
    }
)


@dataclass(frozen=True, kw_only=True)
class Symbol:
    """One quantity: how it prints, what it means, its unit and where the paper defines it.

    Parameters
    ----------
    name
        The toolkit's name (as in code, JSON keys and CLI output).
    latex
        LaTeX math, without ``$``.
    unicode
        Plain Unicode for Markdown and terminal text.
    meaning
        A few words.
    unit
        SI unit as plain text (``"rad"``, ``"N m"``); ``""`` for dimensionless, ``"mixed"`` where the
        entries carry different units.
    label
        The paper's equation label where the quantity is defined (``"update_P"``), else ``None``.
    """

    name: str
    latex: str
    unicode: str
    meaning: str
    unit: str = ""
    label: str | None = None

    def sided(self, side: str) -> tuple[str, str]:
        """(LaTeX, Unicode) of the master's (``side="m"``) or slave's (``"s"``) quantity."""
        return _attach(self.latex, side), _attach_unicode(self.unicode, side)


def _sym(name, latex, uni, meaning, unit="", label=None) -> Symbol:
    return Symbol(name=name, latex=latex, unicode=uni, meaning=meaning, unit=unit, label=label)


#: The paper's quantities by the toolkit's name.
SYMBOLS: dict[str, Symbol] = {
    s.name: s
    for s in (
        _sym("q", "q", "q", "joint positions", "rad", "master"),
        _sym("dq", r"\dot q", "q̇", "joint velocities", "rad/s", "master"),
        _sym("ddq", r"\ddot q", "q̈", "joint accelerations", "rad/s²", "master"),
        _sym("tau", r"\tau", "τ", "control torques", "N m", "taum"),
        _sym("F", "F", "F", "external joint torques (J_mᵀF_h on the master, J_sᵀF_e on the slave)", "N m", "master"),
        _sym("F_h", "F_h", "Fₕ", "operator force at the master's end effector", "N"),
        _sym("F_e", "F_e", "Fₑ", "environment (wall) force at the slave's end effector", "N"),
        _sym("M", "M", "M", "inertia matrix", "kg m²", "master"),
        _sym("C", "C", "C", "Coriolis and centrifugal matrix (Christoffel)", "kg m²/s", "master"),
        _sym("G", "G", "G", "gravity torques", "N m", "master"),
        _sym("J", "J", "J", "end-effector position Jacobian", "m"),
        _sym("e", "e", "e", "position error", "rad"),
        _sym("e_v", "e_v", "eᵥ", "velocity error", "rad/s"),
        _sym("eta", r"\eta", "η", "auxiliary (sliding) variable", "rad/s", "eta_m"),
        _sym("theta", r"\theta", "θ", "dynamic parameters", "mixed", "regeressor"),
        _sym("theta_hat", r"\hat\theta", "θ̂", "parameter estimate", "mixed", "updatelaw_m"),
        _sym("theta_tilde", r"\tilde\theta", "θ̃", "parameter error θ − θ̂", "mixed", "closeddynamics"),
        _sym("Yo", "Y_o", "Yₒ", "regressor of the dynamics", "mixed", "regeressor"),
        _sym("Y", "Y", "Y", "control regressor", "mixed", "linearparametrization"),
        _sym("e_o", "e_o", "eₒ", "prediction error", "N m", "predictionerror_m"),
        _sym("P", "P", "P", "excitation matrix of the composite law", "mixed", "update_P"),
        _sym("P0", "P_0", "P₀", "initial value of P", "mixed", "update_P"),
        _sym("z", "z", "z", "auxiliary variable z = Pθ̃ of the composite law", "mixed", "updatelaw_z"),
        _sym("mu", r"\mu", "μ", "forgetting rate", "1/s", "update_lambda"),
        _sym("mu0", r"\mu_0", "μ₀", "maximum forgetting rate", "1/s", "update_lambda"),
        _sym("kappa0", r"\kappa_0", "κ₀", "lower bound of P", "mixed", "update_lambda"),
        _sym("xi", r"\xi", "ξ", "adaptive coefficient ξ = α‖Yᵀη‖/κ₀", "mixed"),
        _sym("Gamma", r"\Gamma", "Γ", "adaptation gain", "mixed", "updatelaw_m"),
        _sym("delta", r"\delta", "δ", "gain of the composite term", "", "updatelaw_m"),
        _sym("alpha", r"\alpha", "α", "gain of ξ", ""),
        _sym("lam", r"\lambda", "λ", "error gain", "1/s", "eta_m"),
        _sym("K", "K", "K", "damping gain", "N m s/rad", "taum"),
        _sym("k", "k", "k", "λ_min(K)", "N m s/rad"),
        _sym("T", "T", "T", "communication delay", "s", "BoundofDelay"),
        _sym("h", "h", "h", "delay bound", "s", "BoundofDelay"),
        _sym("d", "d", "d", "delay-rate bound", "", "BoundofDelaysderivative"),
        _sym("rho_min", r"\rho^m", "ρᵐ", "lower inertia bound λ_min(M) ≥ ρᵐ (P1)", "kg m²"),
        _sym("rho_max", r"\rho^M", "ρᴹ", "upper inertia bound λ_max(M) ≤ ρᴹ (P1)", "kg m²"),
        _sym("c", "c", "c", "Coriolis bound ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (P3)", "kg m²"),
        _sym("nu", r"\nu", "ν", "delay-rate term of the LMI", "", "LMI_PI"),
        _sym("alpha_lmi", r"\alpha", "α", "1/λ − ν (closed form of the LMI)", "s"),
        _sym("R", "R", "R", "LMI variable", "", "LMI_PI"),
        _sym("Pi", r"\Pi", "Π", "LMI of the Theorem", "", "LMI_PI"),
        _sym("Xi", r"\Xi", "Ξ", "LMI of the Proposition", "", "LMI_XI"),
        _sym("margin", r"t^\star", "t*", "LMI margin min_R λ_max(Π) (negative: strictly feasible)", ""),
        _sym("Delta_p", r"\Delta_p", "Δₚ", "position tracking measure (Section 4)", ""),
        _sym("Delta_f", r"\Delta_f", "Δ_f", "force tracking measure (Section 4)", ""),
        _sym("Delta_J", r"\Delta_J", "Δ_J", "integrated tracking measure (Section 4)", "s"),
        _sym(
            "lambda_min_P", r"\lambda_{\min}(P)", "λₘᵢₙ(P)", "excitation: smallest eigenvalue of P", "mixed", "update_P"
        ),
        _sym("lambda_max_P", r"\lambda_{\max}(P)", "λₘₐₓ(P)", "largest eigenvalue of P", "mixed", "update_P"),
    )
}

#: Unicode subscripts and superscripts (characters that have one)
SUB = dict(zip("0123456789+-=()aehijklmnoprstuvx", "₀₁₂₃₄₅₆₇₈₉₊₋₌₍₎ₐₑₕᵢⱼₖₗₘₙₒₚᵣₛₜᵤᵥₓ"))
SUP = dict(zip("0123456789+-=()TMabcdeghijklmnoprstuvwxyz*", "⁰¹²³⁴⁵⁶⁷⁸⁹⁺⁻⁼⁽⁾ᵀᴹᵃᵇᶜᵈᵉᵍʰⁱʲᵏˡᵐⁿᵒᵖʳˢᵗᵘᵛʷˣʸᶻ*"))


_SUB_CHARS = frozenset(SUB.values())
_SUP_CHARS = frozenset(SUP.values()) - {"*"}


def unicode_sub(text: str) -> str:
    """``text`` as Unicode subscript characters, or ``_text`` (``_{text}``) when one has none."""
    if text and all(ch in SUB for ch in text):
        return "".join(SUB[ch] for ch in text)
    return "_" + (text if len(text) == 1 else "{" + text + "}")


def unicode_sup(text: str) -> str:
    """``text`` as Unicode superscript characters, or ``^text`` when one has none."""
    if text and all(ch in SUP for ch in text):
        return "".join(SUP[ch] for ch in text)
    return "^" + (text if len(text) == 1 else "{" + text + "}")


def _attach(latex: str, sub: str) -> str:
    """Append subscript ``sub`` to a LaTeX symbol that may already carry ``_x`` or ``^X``."""
    m = re.fullmatch(r"(.*?)(?:_\{?([^{}^]*)\}?)?(\^\{?[^{}]*\}?)?", latex)
    assert m is not None  # every group is optional or ``.*?``: any one-line symbol matches
    base, old, sup = m.group(1), m.group(2), m.group(3) or ""
    inner = (old or "") + sub
    return f"{base}_{{{inner}}}{sup}"


def _attach_unicode(uni: str, sub: str) -> str:
    k = len(uni)
    while k > 0 and uni[k - 1] in _SUP_CHARS:
        k -= 1
    j = k
    while j > 0 and uni[j - 1] in _SUB_CHARS:
        j -= 1
    return uni[:j] + uni[j:k] + unicode_sub(sub) + uni[k:]


# ----------------------------------------------------------------------------- trajectory columns

_COLUMN = re.compile(r"(?P<kind>ddq|dq|q|tau|th|F)(?P<side>[ms])(?P<idx>\d+)")
_KIND = {
    "q": ("q", "q", "rad"),
    "dq": (r"\dot q", "q̇", "rad/s"),
    "ddq": (r"\ddot q", "q̈", "rad/s²"),
    "tau": (r"\tau", "τ", "N m"),
    "th": (r"\hat\theta", "θ̂", "mixed"),
    "F": ("F", "F", "N m"),
}
_SCALAR_COLUMNS = {
    "t": ("t", "t", "s"),
    "Tm": ("T_m", "Tₘ", "s"),
    "Ts": ("T_s", "Tₛ", "s"),
    "lminPm": (r"\lambda_{\min}(P_m)", "λₘᵢₙ(Pₘ)", "mixed"),
    "lminPs": (r"\lambda_{\min}(P_s)", "λₘᵢₙ(Pₛ)", "mixed"),
    "lmaxPm": (r"\lambda_{\max}(P_m)", "λₘₐₓ(Pₘ)", "mixed"),
    "lmaxPs": (r"\lambda_{\max}(P_s)", "λₘₐₓ(Pₛ)", "mixed"),
    "mum": (r"\mu_m", "μₘ", "1/s"),
    "mus": (r"\mu_s", "μₛ", "1/s"),
    "xim": (r"\xi_m", "ξₘ", "mixed"),
    "xis": (r"\xi_s", "ξₛ", "mixed"),
    "wall_gap": (r"y_s - y_w", "yₛ − y_w", "m"),
    "contact": (r"\mathrm{contact}", "contact", ""),
}
#: keys of the tracking measures in results and summaries (the paper's Table rows)
_MEASURE = re.compile(r"(?P<kind>dp|df)(?P<idx>\d+)")


def column_symbol(name: str) -> tuple[str, str, str]:
    """(LaTeX, Unicode, unit) of a trajectory column or measure key.

    ``qm1`` → (``q_{m1}``, ``qₘ₁``, rad); ``dqs2`` → (``\\dot q_{s2}``, ``q̇ₛ₂``, rad/s);
    ``thm3`` → (``\\hat\\theta_{m3}``, ``θ̂ₘ₃``, mixed); ``Tm`` → (``T_m``, ``Tₘ``, s);
    ``dp1`` → (``\\Delta_p^{1}``, ``Δₚ¹``, ''), the paper's Table rows.

    Raises
    ------
    KeyError
        For a name that is not a column of the trajectory contract.
    """
    m = _COLUMN.fullmatch(name)
    if m:
        lx, uni, unit = _KIND[m["kind"]]
        sub = m["side"] + m["idx"]
        return f"{lx}_{{{sub}}}", uni + unicode_sub(sub), unit
    m = _MEASURE.fullmatch(name)
    if m:
        letter = m["kind"][1]
        return rf"\Delta_{letter}^{{{m['idx']}}}", "Δ" + unicode_sub(letter) + unicode_sup(m["idx"]), ""
    if name in _SCALAR_COLUMNS:
        return _SCALAR_COLUMNS[name]
    raise KeyError(name)


def column_latex(name: str) -> str:
    """LaTeX math (no ``$``) of a trajectory column; see :func:`column_symbol`."""
    return column_symbol(name)[0]


def column_unicode(name: str) -> str:
    """Unicode of a trajectory column; see :func:`column_symbol`."""
    return column_symbol(name)[1]


def is_column(name: str) -> bool:
    """True if ``name`` is a trajectory column or a measure key known to :func:`column_symbol`."""
    try:
        column_symbol(name)
    except KeyError:
        return False
    return True


# ----------------------------------------------------------------------------- SymPy symbols

_SYMPY_NAME = re.compile(r"(?P<base>ddq|dq|theta|[A-Za-z])(?P<idx>\d+)")
_SYMPY_BASE = {"ddq": (r"\ddot{q}", "q̈"), "dq": (r"\dot{q}", "q̇"), "theta": (r"\theta", "θ")}


def symbol_latex(name: str) -> str:
    """LaTeX of one SymPy symbol name of a derivation: ``dq2`` → ``\\dot{q}_{2}``, ``theta1`` → ``\\theta_{1}``.

    Single letters with an index (``q1``, ``l2``, ``m1``, ``I3``, ``a1``) print as ``q_{1}``; ``g`` as is.
    Names outside that pattern go through :mod:`.prose` (so ``lambda`` prints λ).
    """
    m = _SYMPY_NAME.fullmatch(name)
    if m:
        base = _SYMPY_BASE.get(m["base"], (m["base"], m["base"]))[0]
        return f"{base}_{{{m['idx']}}}"
    from .prose import to_latex_math

    return to_latex_math(name)


def symbol_unicode(name: str) -> str:
    """Unicode of one SymPy symbol name: ``dq2`` → ``q̇₂``, ``theta1`` → ``θ₁``, ``l2`` → ``l₂``."""
    m = _SYMPY_NAME.fullmatch(name)
    if m:
        base = _SYMPY_BASE.get(m["base"], (m["base"], m["base"]))[1]
        return base + unicode_sub(m["idx"])
    from .prose import to_unicode

    return to_unicode(name)


def sympy_symbol_names(symbols) -> dict:
    """``symbol_names`` for :func:`sympy.latex`: every symbol of ``symbols`` to its LaTeX (above)."""
    return {s: symbol_latex(s.name) for s in symbols}


def symbol(name: str) -> Symbol:
    """The :class:`Symbol` of a paper quantity (``KeyError`` naming it if unknown)."""
    return SYMBOLS[name]


def eq_ref_latex(label: str) -> str:
    """A reference to the paper's equation ``label``: ``eq.~(\\texttt{update\\_P})``."""
    return r"eq.~(\texttt{" + label.replace("_", r"\_") + "})"


def eq_ref_unicode(label: str) -> str:
    """A reference to the paper's equation ``label`` in Markdown: ``eq. (update_P)``."""
    return f"eq. ({label})"

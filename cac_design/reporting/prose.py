"""Running text with mathematics in it, typeset: ASCII stand-ins and Unicode to LaTeX or Unicode.

The toolkit's messages, errata and settings are written as plain text, with mathematics either
as ASCII stand-ins (``||theta~_m||/||theta_m||``, ``Delta_p^2``, ``lambda_min(P)``, ``J^T F``,
``dT/dt``) or in Unicode (``‖θ̃_m‖``, ``ρ_s^M``, ``ξᵀΠξ``).  :func:`to_latex` turns such text into
LaTeX with every formula in math mode (``$\\|\\tilde\\theta_m\\|$``) and the prose escaped;
:func:`to_unicode` turns it into Unicode for Markdown (``‖θ̃ₘ‖``).  Both read the same token
stream, so a PDF and its Markdown twin say the same thing.

What counts as mathematics is decided token by token, conservatively:

- identifiers of the notation: Greek names (``theta``, ``lambda``, ``kappa0``), single letters
  with an index, subscript, superscript or accent (``q_m``, ``F_h``, ``P0``, ``theta~``, ``q̇``),
  ``dq``/``ddq``, the toolkit's column and measure names (``qm1``, ``dp2``, ``Yo``);
- numbers, operators and brackets joining them (``h_m + h_s``, ``(1 - d_m)``, ``|q_m^i - q_s^i|``);
- a bare single letter only where it cannot be an English word or a scenario name.

Everything else is prose: words, code (file names, dotted module paths, CLI flags, identifiers
with underscores), units after numbers (``0.6 m``, ``20 1/s``), equation references
(``eq. (update_P)``, rendered as the paper's label).

The tokenizer is a table of scanners tried in order (:data:`_SCANNERS`), and each renderer a table of
handlers by token kind (:data:`_LATEX_BY_KIND`, :data:`_UNICODE_BY_KIND`).  Why the text is not written
as LaTeX and rendered to Unicode by a library (pylatexenc's ``LatexNodes2Text``): the text is written
in the modules that compute what it says (the reproduction, its claims, the scenarios, the errata of the
paper, the measures), and much of it is also stored in ``results.json``, so a LaTeX source form would
change that document or need a second copy; and ``LatexNodes2Text`` keeps scripts as ASCII
(``\\theta_{m}`` → ``θ_m``, ``10^{-3}`` → ``10^-3``) and drops ``\\|``, so its output would still need the
script, number and Markdown handling here, which is most of this module beside the detection of
formulas in prose.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

from .notation import PAPER_LABELS, SUB, SUP, column_symbol, unicode_sub, unicode_sup
from .paper_numbers import cite_numbers

GREEK = {
    "alpha": "α",
    "beta": "β",
    "gamma": "γ",
    "Gamma": "Γ",
    "delta": "δ",
    "Delta": "Δ",
    "epsilon": "ε",
    "eps": "ε",
    "varepsilon": "ε",
    "zeta": "ζ",
    "eta": "η",
    "theta": "θ",
    "Theta": "Θ",
    "kappa": "κ",
    "lambda": "λ",
    "Lambda": "Λ",
    "mu": "μ",
    "nu": "ν",
    "xi": "ξ",
    "Xi": "Ξ",
    "pi": "π",
    "Pi": "Π",
    "rho": "ρ",
    "sigma": "σ",
    "Sigma": "Σ",
    "tau": "τ",
    "phi": "φ",
    "Phi": "Φ",
    "psi": "ψ",
    "Psi": "Ψ",
    "omega": "ω",
    "Omega": "Ω",
}
_GREEK_LATEX = {v: k for k, v in GREEK.items() if k not in ("eps", "varepsilon")}
_GREEK_LATEX.update({"ε": "varepsilon", "ϵ": "epsilon", "ϑ": "vartheta", "ϕ": "phi"})
_GREEK_CHARS = "".join(sorted(set(_GREEK_LATEX)))

#: function names: math only next to an argument or a subscript
FUNCS = {
    "exp": r"\exp",
    "cos": r"\cos",
    "sin": r"\sin",
    "tan": r"\tan",
    "log": r"\log",
    "ln": r"\ln",
    "max": r"\max",
    "min": r"\min",
    "sup": r"\sup",
    "inf": r"\inf",
    "det": r"\det",
    "int": r"\int",
    "sqrt": r"\sqrt",
    "sum": r"\sum",
    "col": r"\operatorname{col}",
    "diag": r"\operatorname{diag}",
    "tr": r"\operatorname{tr}",
}
_FUNC_UNICODE = {"int": "∫", "sqrt": "√", "sum": "Σ"}
#: multi-letter toolkit names that print as symbols in running text
_TEXT_NAMES = {
    "Yo": ("Y_o", "Yₒ"),
    "dq": (r"\dot{q}", "q̇"),
    "ddq": (r"\ddot{q}", "q̈"),
    "dt": (r"\,dt", "dt"),
    "ds": (r"\,ds", "ds"),
    "Mdot": (r"\dot{M}", "Ṁ"),
}
#: single lowercase letters that are mathematics even when they stand alone
_BARE_LOWER = set("tqxyzhkncgpfr")
_BARE_UPPER_TEXT = {"A", "B"}  # scenario names
_ACCENTS = {"\u0307": "dot", "\u0308": "ddot", "\u0303": "tilde", "\u0302": "hat", "\u0304": "bar"}
_ACCENT_SUBS = {"hat": "hat", "tilde": "tilde", "dot": "dot", "ddot": "ddot", "bar": "bar"}
_UNIT = (
    r"1/s|rad/s²|rad/s\^2|rad/s|m/s²|m/s\^2|N\s?m/rad|N\s?m|N/m|kg\s?m²|kg\s?m\^2|kg\s?m|kg|rad|Hz|ms|"
    r"s|m|N|%"
)
_UNIT_RX = re.compile(rf"(?:{_UNIT})(?![\w/^²])")
_UNIT_AFTER_BRACKET = re.compile(r"(?:N\s?m|N|rad|kg|Hz)(?![\w/^²])")
_UNIT_AFTER_INTERVAL = re.compile(r"(?:N\s?m|N|rad|kg|Hz|s|m)(?![\w/^²])")
_SUP_UNI = {v: k for k, v in SUP.items() if v != "*"} | {"¹": "1", "²": "2", "³": "3"}
_SUB_UNI = {v: k for k, v in SUB.items()}

_OPS_LATEX = {
    "=": "=",
    "<": "<",
    ">": ">",
    "<=": r"\le",
    "≤": r"\le",
    ">=": r"\ge",
    "≥": r"\ge",
    "!=": r"\ne",
    "≠": r"\ne",
    "≈": r"\approx",
    "~": r"\sim",
    "->": r"\to",
    "→": r"\to",
    "=>": r"\Rightarrow",
    "⇒": r"\Rightarrow",
    "<=>": r"\Leftrightarrow",
    "⇔": r"\Leftrightarrow",
    "+": "+",
    "-": "-",
    "−": "-",
    "±": r"\pm",
    "·": r"\cdot",
    "×": r"\times",
    "/": "/",
    "|": "|",
    "||": r"\|",
    "‖": r"\|",
    "∫": r"\int",
    "^": "^",
    "⪯": r"\preceq",
    "⪰": r"\succeq",
    "≺": r"\prec",
    "≻": r"\succ",
    "∈": r"\in",
    "…": r"\dots",
    "..": r"\dots",
    "...": r"\dots",
    "∞": r"\infty",
    "√": r"\sqrt",
    "∑": r"\sum",
    "Σ": r"\Sigma",
    "*": "*",
    "**": "**",
    "≡": r"\equiv",
    "∂": r"\partial",
    "∇": r"\nabla",
    "⊂": r"\subset",
    "∉": r"\notin",
    "≪": r"\ll",
    "≫": r"\gg",
    "∝": r"\propto",
}
_OPS_UNICODE = {
    "-": "−",
    "<=": "≤",
    ">=": "≥",
    "!=": "≠",
    "~": "~",
    "->": "→",
    "=>": "⇒",
    "<=>": "⇔",
    "||": "‖",
    "..": "…",
    "...": "…",
    "**": "**",
}
_TEXT_UNICODE_LATEX = {
    "–": "--",
    "—": "---",
    "“": "``",
    "”": "''",
    "‘": "`",
    "’": "'",
    "…": r"\ldots{}",
    "°": r"\ensuremath{^\circ}",
    "\u00a0": "~",
    "×": r"\ensuremath{\times}",
    "±": r"\ensuremath{\pm}",
    "≈": r"\ensuremath{\approx}",
    "→": r"\ensuremath{\to}",
    "⇒": r"\ensuremath{\Rightarrow}",
    "⇔": r"\ensuremath{\Leftrightarrow}",
    "≤": r"\ensuremath{\le}",
    "≥": r"\ensuremath{\ge}",
    "·": r"\ensuremath{\cdot}",
    "−": r"\ensuremath{-}",
    "√": r"\ensuremath{\surd}",
    "∞": r"\ensuremath{\infty}",
    "✓": "yes",
    "✗": "no",
    "≡": r"\ensuremath{\equiv}",
    "∂": r"\ensuremath{\partial}",
    "∈": r"\ensuremath{\in}",
    "≠": r"\ensuremath{\ne}",
    "⪰": r"\ensuremath{\succeq}",
    "⪯": r"\ensuremath{\preceq}",
    "≺": r"\ensuremath{\prec}",
    "≻": r"\ensuremath{\succ}",
    "‖": r"\ensuremath{\|}",
    "∫": r"\ensuremath{\int}",
    "²": r"\textsuperscript{2}",
}
_TEXT_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
    "|": r"\textbar{}",
}
_TEXT_ACCENTS = {
    "\u0301": "'",
    "\u0300": "`",
    "\u0302": "^",
    "\u0308": '"',
    "\u0303": "~",
    "\u0304": "=",
    "\u0327": "c",
    "\u030c": "v",
    "\u0307": ".",
}


@dataclass(frozen=True)
class _Tok:
    kind: str  # ws, ident, func, num, op, open, close, punct, word, code, unit, ref, quote, atom, sup, sub
    text: str
    latex: str = ""
    uni: str = ""


# ----------------------------------------------------------------------------- tokenizer

_LETTERS = "A-Za-z" + _GREEK_CHARS
_IDENT = re.compile(
    rf"(?P<base>[A-Za-z]+|[{_GREEK_CHARS}])(?P<acc>[\u0300-\u036f]*)(?P<digits>\d*)"
    r"(?P<suf>(?:~|_\{[^{}]*\}|_[A-Za-z0-9]+|\^\{[^{}]*\}|\^-?[A-Za-z0-9]+|\^\*|"
    r"[ᵀᴹᵐⁱ⁻¹²³⁰⁴⁵⁶⁷⁸⁹]+|[₀₁₂₃₄₅₆₇₈₉ₘₛᵢₚₕₒₑ]+)*)"
)
_WORD = re.compile(r"[A-Za-z][A-Za-z\u0300-\u036f]*(?:'[a-z]+)?(?:-[A-Za-z0-9][A-Za-z0-9\u0300-\u036f]*)*")
_NUMBER = re.compile(r"\d{1,3}(?:,\d{3})+(?![\d.])|\d+(?:\.\d+)?(?:[eE][-+]?\d+)?|\.\d+")
_SPECIAL = [
    ("codespan", re.compile(r"`(?P<code>[^`\n]+)`")),
    (
        "ref",
        re.compile(
            r"(?i:eqs?)\.\s*\((?P<l1>[A-Za-z][A-Za-z0-9_]*)\)(?P<more>(?:\s*(?:-|–|,|and)\s*"
            r"\([A-Za-z][A-Za-z0-9_]*\))*)"
        ),
    ),
    ("ref", re.compile(r"(?i:eqs?)\.\s+(?P<l1>[A-Za-z][A-Za-z0-9_]*)(?P<more>)")),
    ("code", re.compile(r"eq:[A-Za-z_][A-Za-z0-9_]*")),
    ("figref", re.compile(r"Figs?\.\s+(?P<l1>[A-Za-z][A-Za-z0-9]*_[a-z][a-z0-9_]+)")),
    ("deriv", re.compile(r"d(?P<x>[A-Za-z])/dt(?![A-Za-z])")),
    ("partial", re.compile(r"d(?P<x>[A-Za-z])/d(?P<y>q(?:_[A-Za-z0-9]+|\d+)?)(?![A-Za-z0-9])")),
    ("text", re.compile(r"(?:e\.g\.|i\.e\.|cf\.|vs\.|etc\.)")),
    ("text", re.compile(r"Scenarios?\s+[AB](?![\w])")),
    ("text", re.compile(r"P[1-4](?![\w])")),
    ("text", re.compile(r"[A-Z]\.(?=\s[A-Z][a-z])")),  # an initial: "J. Franklin Inst."
    ("code", re.compile(r"--[a-z][a-z0-9-]*")),
    (
        "code",
        re.compile(
            r"(?:[A-Za-z_][\w.-]*/)+[\w.<>-]*\.(?:py|json|csv|md|tex|toml|npz|png|pdf|gif|mp4)(?![\w])"
            r"|(?:[A-Za-z_][\w.<>-]*/)+(?:<[\w-]+>/?)(?:[\w/<>-]|\.(?=\w))*"
            r"|(?:[A-Za-z_][\w-]*/)+(?=[\s),;:]|\.(?!\w)|$)"
        ),
    ),
    ("code", re.compile(r"[A-Za-z_][\w-]*\.(?:py|json|csv|md|tex|toml|npz|png|pdf|gif|mp4)(?![\w])")),
    ("code", re.compile(r"[a-z_][a-z0-9_]+(?:\.[a-z_][a-z0-9_]+)+(?![\w(])")),
    ("mult", re.compile(r"(?P<n>\d+)x(?![\w])")),
    ("unitparen", re.compile(r"\((?P<u>s|m|N|rad|rad/s|rad/s²|kg|Hz|ms|1/s|N m|N/m|kg m²|%|–)\)(?![\w(])")),
    (
        "unit",
        re.compile(
            r"(?:kg\s?m(?:²|\^2)?|kg|rad/s(?:²|\^2)?|m/s(?:²|\^2)?|N\s?m\s?s/rad|N\s?m(?:/rad)?|N/m|1/s)"
            r"(?![\w/^²])"
        ),
    ),
]
_OPS = sorted(
    [
        "...",
        "||",
        "<=>",
        "<=",
        ">=",
        "!=",
        "->",
        "=>",
        "..",
        "**",
        "=",
        "<",
        ">",
        "+",
        "-",
        "−",
        "*",
        "/",
        "|",
        "‖",
        "·",
        "×",
        "±",
        "≤",
        "≥",
        "≈",
        "≠",
        "⇔",
        "⇒",
        "→",
        "∈",
        "⪯",
        "⪰",
        "≺",
        "≻",
        "∫",
        "√",
        "∑",
        "^",
        "~",
        "…",
        "∞",
        "≡",
        "∂",
        "∇",
        "⊂",
        "∉",
        "≪",
        "≫",
        "∝",
    ],
    key=len,
    reverse=True,
)


def _ident_match(text: str) -> re.Match[str]:
    """The ``_IDENT`` match of an ident or func token's text (the tokenizer makes those from ``_IDENT`` matches)."""
    m = _IDENT.fullmatch(text)
    assert m is not None, f"not an identifier: {text!r}"
    return m


def _classify_ident(m: re.Match[str]) -> _Tok:
    base, digits, suf = m["base"], m["digits"], m["suf"]
    text = m.group(0)
    if base in GREEK or (len(base) == 1 and base in _GREEK_LATEX):
        return _Tok("ident", text)
    if len(base) == 1:
        if base in _BARE_UPPER_TEXT and not (digits or suf or m["acc"]):
            return _Tok("word", text)
        return _Tok("ident", text)
    if base in ("dq", "ddq"):
        return _Tok("ident", text)
    if base in FUNCS and not digits and (not suf or suf.startswith("_")):
        return _Tok("func", text)
    if (base + digits) in _TEXT_NAMES and (not suf or suf.startswith("_")):
        return _Tok("ident", text)
    if not suf:
        try:
            column_symbol(base + digits)
            if re.fullmatch(r"(?:ddq|dq|q|tau|th|F)[ms]\d+|d[pf]\d+|T[ms]|lm(?:in|ax)P[ms]", base + digits):
                return _Tok("ident", text)
        except KeyError:
            pass
    if "_" in suf:
        return _Tok("code", text)
    return _Tok("word", text)


#: a scanner reads one token (or a few) at ``text[i]`` after the tokens so far: (new tokens, end) or None
_Scan = tuple[list[_Tok], int] | None


def _scan_ws(text: str, i: int, toks: list[_Tok]) -> _Scan:
    j = i
    while j < len(text) and text[j].isspace():
        j += 1
    return ([_Tok("ws", text[i:j])], j) if j > i else None


def _special_allowed(kind: str, text: str, i: int) -> bool:
    if kind == "unitparen":  # "(s)" after a word is a unit; "W(s)" is a function of s
        return i > 0 and text[i - 1] == " "
    if kind in ("code", "text", "mult", "figref", "codespan", "unit"):
        return i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")
    return True


def _scan_special(text: str, i: int, toks: list[_Tok]) -> _Scan:
    for kind, rx in _SPECIAL:
        m = rx.match(text, i)
        if m is not None and _special_allowed(kind, text, i):
            return _special(kind, m), m.end()
    return None


def _scan_unit(text: str, i: int, toks: list[_Tok]) -> _Scan:
    """A unit after a number (``0.6 m``, ``5 %``) or after a closing bracket (``(...) N``, ``[0, 1] s``)."""
    rx = None
    if _prev_is_number(toks) or (toks and toks[-1].kind == "num" and text[i] == "%"):
        rx = _UNIT_RX
    elif len(toks) > 1 and toks[-1].kind == "ws" and toks[-2].kind == "close":
        rx = _UNIT_AFTER_INTERVAL if toks[-2].text == "]" else _UNIT_AFTER_BRACKET
    m = rx.match(text, i) if rx is not None else None  # (the two cases exclude each other)
    return ([_Tok("unit", m.group(0))], m.end()) if m else None


def _scan_number(text: str, i: int, toks: list[_Tok]) -> _Scan:
    m = _NUMBER.match(text, i)
    if m and not (i > 0 and (text[i - 1].isalpha() or text[i - 1] == "_")):
        return [_Tok("num", m.group(0))], m.end()
    return None


def _scan_letters(text: str, i: int, toks: list[_Tok]) -> _Scan:
    """An identifier of the notation, or a word (hyphenated and possessive words stay prose)."""
    ch = text[i]
    if not (ch.isalpha() and ch.isascii() or ch in _GREEK_LATEX):
        return None
    w = _WORD.match(text, i) if ch.isascii() else None
    m = _IDENT.match(text, i)
    assert m is not None  # ch is an ASCII letter or a Greek letter, which _IDENT's base matches
    tok = _classify_ident(m)
    if w and tok.kind == "word" and w.end() >= m.end():
        return [_Tok("word", w.group(0))], w.end()
    return [tok], m.end()


def _scan_char(text: str, i: int, toks: list[_Tok]) -> _Scan:
    kind = _CHAR_KINDS.get(text[i])
    return ([_Tok(kind, text[i])], i + 1) if kind else None


def _scan_scripts(text: str, i: int, toks: list[_Tok]) -> _Scan:
    """A run of Unicode super- or subscript characters, read back to ASCII."""
    for kind, table in (("sup", _SUP_UNI), ("sub", _SUB_UNI)):
        if text[i] in table:
            j = i
            while j < len(text) and text[j] in table:
                j += 1
            return [_Tok(kind, "".join(table[c] for c in text[i:j]))], j
    return None


def _scan_quote(text: str, i: int, toks: list[_Tok]) -> _Scan:
    return ([_Tok("quote", text[i])], i + 1) if text[i] in "'\"" else None


def _scan_op(text: str, i: int, toks: list[_Tok]) -> _Scan:
    op = next((o for o in _OPS if text.startswith(o, i)), None)
    return ([_Tok("op", op)], i + len(op)) if op is not None else None


def _scan_punct(text: str, i: int, toks: list[_Tok]) -> _Scan:
    return ([_Tok("punct", text[i])], i + 1) if text[i] in ",;:.!?" else None


_CHAR_KINDS = {"(": "open", "[": "open", ")": "close", "]": "close"}
#: the scanners in the order they are tried; the first that reads something wins
_SCANNERS = (
    _scan_ws,
    _scan_special,
    _scan_unit,
    _scan_number,
    _scan_letters,
    _scan_char,
    _scan_scripts,
    _scan_quote,
    _scan_op,
    _scan_punct,
)


def _tokenize(text: str) -> list[_Tok]:
    text = unicodedata.normalize("NFD", str(text))
    toks: list[_Tok] = []
    i, n = 0, len(text)
    while i < n:
        hit = next((r for r in (scan(text, i, toks) for scan in _SCANNERS) if r is not None), None)
        new, i = hit if hit is not None else ([_Tok("other", text[i])], i + 1)
        toks.extend(new)
    return toks


def _prev_is_number(toks: list[_Tok]) -> bool:
    return len(toks) >= 2 and toks[-1].kind == "ws" and toks[-2].kind in ("num", "mult")


def _special(kind: str, m: re.Match) -> list[_Tok]:
    g = m.group(0)
    if kind == "ref":
        labels = [m["l1"]] + re.findall(r"\(([A-Za-z][A-Za-z0-9_]*)\)", m["more"] or "")
        if not all(lb in PAPER_LABELS for lb in labels) and "(" not in g:  # "eq. something" that is no label
            return [_Tok("word", g.split()[0]), _Tok("ws", " ")] + _tokenize(" ".join(g.split()[1:]))
        prefix = "eqs." if len(labels) > 1 else "eq."
        if g[:1] == "E":
            prefix = prefix.capitalize()
        joiners = re.findall(r"\)\s*(-|–|,|and)\s*\(", g)
        lx = prefix + "~(" + r"\texttt{" + _tt(labels[0]) + "})"
        un = f"{prefix} ({labels[0]})"
        for j, lb in zip(joiners, labels[1:]):
            sep_l = {"-": "--", "–": "--", ",": ", ", "and": " and "}[j]
            sep_u = {"-": "–", "–": "–", ",": ", ", "and": " and "}[j]
            lx += sep_l + "(" + r"\texttt{" + _tt(lb) + "})"
            un += f"{sep_u}({lb})"
        return [_Tok("ref", g, lx, un)]
    if kind == "codespan":
        return [_Tok("code", m["code"])]
    if kind == "figref":
        return [_Tok("word", g.split()[0]), _Tok("ws", " "), _Tok("code", m["l1"])]
    if kind == "deriv":
        x = m["x"]
        return [_Tok("atom", g, rf"\dot{{{x}}}", x + "\u0307")]
    if kind == "partial":
        y = _Tok("ident", m["y"])
        return [_Tok("atom", g, rf"\partial {m['x']}/\partial {_ident_latex(y)}", f"∂{m['x']}/∂{_ident_unicode(y)}")]
    if kind == "mult":
        return [
            _Tok(
                "atom",
                g,
                m["n"] + r"\times",
                m["n"] + "×",
            )
        ]
    if kind == "text":
        return [_Tok("word", g)]
    if kind == "unit":
        return [_Tok("unit", g)]
    if kind == "unitparen":
        return [_Tok("word", "("), _Tok("unit", m["u"]), _Tok("word", ")")]
    return [_Tok("code", g)]


def _tt(s: str) -> str:
    return "".join(_TEXT_SPECIAL.get(c, c) for c in s)


def code_latex(s: str) -> str:
    """Code in ``\\texttt``, breakable after ``.``, ``_`` and ``/`` (long names in narrow columns)."""
    out = []
    for k, c in enumerate(s):
        out.append(_TEXT_SPECIAL.get(c, c))
        if c in "._/" and 0 < k < len(s) - 1:
            out.append(r"\allowbreak{}")
    return r"\texttt{" + "".join(out) + "}"


# ----------------------------------------------------------------------------- spans

_MATHY = {"ident", "func", "num", "op", "open", "close", "sup", "sub", "atom", "ws", "punct"}
_STARTS = {"ident", "func", "num", "op", "open", "atom", "sup"}


def _spans(toks: list[_Tok]) -> list[tuple[str, list[_Tok]]]:
    """Split tokens into ('text', toks) and ('math', toks) pieces."""
    out: list[tuple[str, list[_Tok]]] = []
    i, n = 0, len(toks)
    while i < n:
        t = toks[i]
        if t.kind in _STARTS:
            j = i
            while j < n and toks[j].kind in _MATHY and not (toks[j].kind == "punct" and toks[j].text not in ","):
                j += 1
            _process(toks[i:j], out)
            i = j
        else:
            out.append(("text", [t]))
            i += 1
    return out


def _is_binary_op(t: _Tok) -> bool:
    return t.kind == "op" and t.text not in ("|", "||", "‖", "…", "..", "...", "∞")


def _process(run: list[_Tok], out: list) -> None:
    if not run:
        return
    # trim: leading whitespace, commas, closing brackets, binary operators other than a unary minus
    lead = []
    while run and (
        run[0].kind in ("ws", "punct", "close")
        or (
            _is_binary_op(run[0])
            and not (
                run[0].text in ("-", "−", "~", "√", "∫")
                and len(run) > 1
                and run[1].kind in ("num", "ident", "func", "open", "atom", "op")
            )
        )
    ):
        lead.append(run.pop(0))
    tail: list[_Tok] = []
    while run and (run[-1].kind in ("ws", "punct", "open") or _is_binary_op(run[-1])):
        tail.insert(0, run.pop())
    for t in lead:
        out.append(("text", [t]))
    if run:
        _balanced(run, out)
    for t in tail:
        out.append(("text", [t]))


def _balanced(run: list[_Tok], out: list) -> None:
    stack = []
    for k, t in enumerate(run):
        if t.kind == "open":
            stack.append(k)
        elif t.kind == "close":
            if not stack:
                _process(run[:k], out)
                out.append(("text", [t]))
                _process(run[k + 1 :], out)
                return
            stack.pop()
    if stack:
        k = stack[0]
        _process(run[:k], out)
        out.append(("text", [run[k]]))
        _process(run[k + 1 :], out)
        return
    # top-level commas separate formulas
    depth = 0
    for k, t in enumerate(run):
        depth += (t.kind == "open") - (t.kind == "close")
        if t.kind == "punct" and depth == 0:
            _process(run[:k], out)
            out.append(("text", [t]))
            _process(run[k + 1 :], out)
            return
    _emit(run, out)


def _emit(run: list[_Tok], out: list) -> None:
    # a number after a symbol with only a space between starts a new formula ("F_h 0.60 m")
    for k in range(2, len(run)):
        if run[k].kind == "num" and run[k - 1].kind == "ws" and run[k - 2].kind in ("ident", "close", "atom"):
            _process(run[:k], out)
            _process(run[k:], out)
            return
    core = [t for t in run if t.kind != "ws"]
    idents = [t for t in core if t.kind in ("ident", "atom", "func")]
    if not idents:
        _emit_numbers(run, out)
        return
    if len(core) == 1:
        t = core[0]
        if t.kind == "func" and not _ident_match(t.text)["suf"]:
            out.append(("text", run))
            return
        if t.kind == "ident" and not _math_alone(t):
            out.append(("text", run))
            return
    out.append(("math", run))


def _emit_numbers(run: list[_Tok], out: list) -> None:
    """A run without symbols: signed and scientific numbers as math, ranges with an en dash, the rest prose."""
    k, n = 0, len(run)
    while k < n:
        t = run[k]
        nxt = run[k + 1] if k + 1 < n else None
        if (
            t.kind == "op"
            and t.text in ("-", "−", "~", "≈")
            and nxt is not None
            and nxt.kind == "num"
            and not (k > 0 and run[k - 1].kind == "num")
        ):
            out.append(("math", [t, nxt]))
            k += 2
            continue
        if (
            t.kind == "op"
            and t.text == "-"
            and k > 0
            and run[k - 1].kind == "num"
            and nxt is not None
            and nxt.kind == "num"
        ):
            out.append(("text", [_Tok("dash", "-")]))
        elif t.kind == "num" and re.search(r"[eE]", t.text) or t.kind in ("sup", "sub") and k > 0:
            out.append(("math", [t]))
        else:
            out.append(("text", [t]))
        k += 1


def _math_alone(t: _Tok) -> bool:
    m = _IDENT.fullmatch(t.text)
    if m is None:
        return True
    base = m["base"]
    if m["digits"] or m["suf"] or m["acc"] or len(base) > 1 or base in _GREEK_LATEX:
        return True
    return base.isupper() or base in _BARE_LOWER


# ----------------------------------------------------------------------------- rendering


def _split_suffix(suf: str) -> list[tuple[str, str]]:
    """``_m^i~`` → [('sub', 'm'), ('sup', 'i'), ('acc', 'tilde')]."""
    parts = []
    for m in re.finditer(
        r"~|_\{([^{}]*)\}|_([A-Za-z0-9]+)|\^\{([^{}]*)\}|\^(-?[A-Za-z0-9]+|\*)|([ᵀᴹᵐⁱ⁻¹²³⁰⁴⁵⁶⁷⁸⁹]+)|"
        r"([₀₁₂₃₄₅₆₇₈₉ₘₛᵢₚₕₒₑ]+)",
        suf,
    ):
        if m.group(0) == "~":
            parts.append(("acc", "tilde"))
        elif m.group(1) is not None or m.group(2) is not None:
            s = m.group(1) if m.group(1) is not None else m.group(2)
            parts.append(("acc", _ACCENT_SUBS[s]) if s in _ACCENT_SUBS else ("sub", s))
        elif m.group(3) is not None or m.group(4) is not None:
            parts.append(("sup", m.group(3) if m.group(3) is not None else m.group(4)))
        elif m.group(5):
            parts.append(("sup", "".join(_SUP_UNI[c] for c in m.group(5))))
        else:
            parts.append(("sub", "".join(_SUB_UNI[c] for c in m.group(6))))
    return parts


#: subscripts that name something (Y_Mdq: the regressor of M q̇)
_SUB_NAMES = {"Mdq": (r"M\dot{q}", "Mq̇"), "CtG": (r"C^{T}G", "CᵀG"), "ee": (r"\mathrm{ee}", "ee")}


def _script_latex(s: str) -> str:
    if s in _SUB_NAMES:
        return _SUB_NAMES[s][0]
    if re.fullmatch(r"[A-Za-z0-9]+(?:,[A-Za-z0-9]+)+", s):
        return s
    if s in ("min", "max"):
        return "\\" + s
    if s in GREEK:
        return "\\" + ("varepsilon" if s in ("eps", "epsilon") else s)
    if re.fullmatch(r"[A-Za-z]{3,}", s):
        return r"\mathrm{" + s + "}"
    if len(s) > 1 and not re.fullmatch(r"-?[A-Za-z0-9]+", s):
        return to_latex_math(s)
    return s


def _text_name_parts(m: re.Match[str]) -> tuple[str, str, list[str], list[str]]:
    """A toolkit name of :data:`_TEXT_NAMES` (``Yo``, ``dq``, ``Mdot``) with its scripts."""
    lx, un = _TEXT_NAMES[m["base"] + m["digits"]]
    suffix = _split_suffix(m["suf"])
    subs = [v for kind, v in suffix if kind == "sub"]
    sups = [v for kind, v in suffix if kind == "sup"]
    if subs and "_" in lx:  # Y_o with index 12 -> Y_{o,12}
        head, inner = lx.split("_", 1)
        return head, un[:1], [inner + "," + ",".join(subs)], sups
    return lx, un, subs, sups


def _column_parts(t: _Tok) -> tuple[str, str, list[str], list[str]] | None:
    """A column or measure name (``qm1``, ``dp2``, ``lminPm``) as its symbol; None for anything else."""
    try:
        lx, un, _unit = column_symbol(t.text)
    except KeyError:
        return None
    if t.kind != "ident" or t.text in GREEK:
        return None
    m = _ident_match(t.text)
    if m["suf"] or len(m["base"]) == 1 or m["base"] in ("dq", "ddq"):
        return None
    return lx, un, [], []


def _base_symbol(base: str) -> tuple[str, str]:
    """(LaTeX, Unicode) of an identifier's base letter or name."""
    if base in GREEK:
        return "\\" + ("varepsilon" if base in ("eps", "epsilon") else base), GREEK[base]
    if base in _GREEK_LATEX:
        return "\\" + _GREEK_LATEX[base], base
    return {"dq": (r"\dot{q}", "q̇"), "ddq": (r"\ddot{q}", "q̈")}.get(base, (base, base))


_COMBINING = {"dot": "\u0307", "ddot": "\u0308", "tilde": "\u0303", "hat": "\u0302", "bar": "\u0304"}


def _ident_parts(t: _Tok) -> tuple[str, str, list[str], list[str]]:
    """(LaTeX base, Unicode base, subscripts, superscripts) with accents applied."""
    m0 = _IDENT.fullmatch(t.text)
    if m0 is not None and (m0["base"] + m0["digits"]) in _TEXT_NAMES:
        return _text_name_parts(m0)
    column = _column_parts(t)
    if column is not None:
        return column
    m = _ident_match(t.text)
    lx, un = _base_symbol(m["base"])
    accents = [_ACCENTS[c] for c in m["acc"] if c in _ACCENTS]
    scripts: dict[str, list[str]] = {"acc": accents, "sub": [m["digits"]] if m["digits"] else [], "sup": []}
    for kind, val in _split_suffix(m["suf"]):
        scripts[kind].append(val)
    for a in accents:
        lx = rf"\{a}{{{lx}}}"
        un = un + _COMBINING[a]
    return lx, un, scripts["sub"], scripts["sup"]


def _ident_latex(t: _Tok) -> str:
    lx, _un, subs, sups = _ident_parts(t)
    if subs:
        inner = _script_latex(subs[-1])
        for s in reversed(subs[:-1]):
            inner = _script_latex(s) + "_{" + inner + "}"
        lx += "_{" + inner + "}"
    if sups:
        lx += "^{" + "".join(_script_latex(s) if s != "*" else r"\ast" for s in sups) + "}"
    return lx


def _ident_unicode(t: _Tok) -> str:
    _lx, un, subs, sups = _ident_parts(t)
    subs = [_SUB_NAMES[x][1] if x in _SUB_NAMES else x for x in subs]
    if subs:
        un += unicode_sub("_".join(subs)) if len(subs) > 1 else unicode_sub(subs[0])
    for s in sups:
        un += unicode_sup(s)
    return un


def _number_latex(s: str) -> str:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)[eE]([-+]?\d+)", s)
    if m:
        mant, ex = m.group(1), int(m.group(2))
        return f"10^{{{ex}}}" if float(mant) == 1.0 else rf"{mant}\times 10^{{{ex}}}"
    return s.replace(",", "{,}")


def _number_unicode(s: str) -> str:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)[eE]([-+]?\d+)", s)
    if m:
        mant, ex = m.group(1), int(m.group(2))
        pw = "10" + unicode_sup(str(ex))
        return pw if float(mant) == 1.0 else f"{mant}·{pw}"
    return s


class _Out(list):
    """Pieces of LaTeX math; a control word followed by a letter gets a separating space."""

    def append(self, piece: str) -> None:
        if self and piece[:1].isalpha() and re.search(r"\\[A-Za-z]+$", self[-1]):
            super().append(" ")
        super().append(piece)


def _sqrt_latex(run: list[_Tok], k: int, out: list[str]) -> int:
    """``sqrt(…)``/``√(…)`` at ``run[k]``: the bracket's contents under ``\\sqrt{…}``; the index after it."""
    end = _match_close(run, k + 1)
    out.append(r"\sqrt{" + _math_latex(run[k + 2 : end]) + "}")
    return end + 1


def _func_latex(run: list[_Tok], k: int, out: list[str]) -> int:
    m = _ident_match(run[k].text)
    base = m["base"]
    if base == "sqrt" and k + 1 < len(run) and run[k + 1].kind == "open":
        return _sqrt_latex(run, k, out)
    s = FUNCS[base]
    subs = [v for kind, v in _split_suffix(m["suf"]) if kind == "sub"]
    if subs:
        s += "_{" + _script_latex(subs[0]) + "}"
    out.append(s + " ")
    return k + 1


def _star_role(run: list[_Tok], k: int) -> str:
    """What ``*`` means at ``run[k]``: 'ast' (``x^*``), 'times' (between two numbers) or 'juxt' (a product)."""
    prev = run[k - 1] if k > 0 else None
    nxt = run[k + 1] if k + 1 < len(run) else None
    if (
        prev is not None
        and prev.kind in ("ident", "close")
        and (nxt is None or nxt.kind in ("ws", "op", "close", "punct"))
    ):
        return "ast"
    if prev is not None and prev.kind == "num" and nxt is not None and nxt.kind == "num":
        return "times"
    return "juxt"


def _power_operand(run: list[_Tok], k: int) -> tuple[str, list[_Tok]]:
    """The exponent after ``^``/``**`` at ``run[k]``: ('tok', [token]), ('neg', [number]) or ('', [])."""
    nxt = run[k + 1] if k + 1 < len(run) else None
    if nxt is not None and nxt.kind in ("num", "ident"):
        return "tok", [nxt]
    if (
        nxt is not None
        and nxt.kind == "op"
        and nxt.text in ("-", "−")
        and k + 2 < len(run)
        and run[k + 2].kind == "num"
    ):
        return "neg", [run[k + 2]]
    return "", []


def _op_latex(run: list[_Tok], k: int, out: list[str]) -> int:
    t = run[k]
    if t.text == "√" and k + 1 < len(run) and run[k + 1].kind == "open":
        return _sqrt_latex(run, k, out)
    if t.text == "*":
        out.append({"ast": "^{*}", "times": r"\cdot ", "juxt": r"\, "}[_star_role(run, k)])
        return k + 1
    if t.text in ("**", "^"):
        how, arg = _power_operand(run, k)
        if how == "tok":
            out.append("^{" + (_number_latex(arg[0].text) if arg[0].kind == "num" else _ident_latex(arg[0])) + "}")
            return k + 2
        if how == "neg":
            out.append("^{-" + arg[0].text + "}")
            return k + 3
        out.append("^")
        return k + 1
    s = _OPS_LATEX.get(t.text, t.text)
    out.append(s + (" " if s.startswith("\\") and s[-1].isalpha() else ""))
    return k + 1


def _one(render):  # a token rendered on its own: the handler appends it and moves on by one
    def handler(run: list[_Tok], k: int, out: list[str]) -> int:
        out.append(render(run[k]))
        return k + 1

    return handler


#: LaTeX of a math token by kind: handler(run, k, out) appends the pieces and returns the next index
_LATEX_BY_KIND = {
    "ws": _one(lambda t: " "),
    "ident": _one(_ident_latex),
    "func": _func_latex,
    "num": _one(lambda t: _number_latex(t.text)),
    "atom": _one(lambda t: t.latex),
    "sup": _one(lambda t: "^{" + t.text + "}"),
    "sub": _one(lambda t: "_{" + t.text + "}"),
    "open": _one(lambda t: t.text),
    "close": _one(lambda t: t.text),
    "punct": _one(lambda t: t.text + (r"\," if t.text == "," else "")),
    "op": _op_latex,
}
_LATEX_OTHER = _one(lambda t: _tt(t.text))


def _math_latex(run: list[_Tok]) -> str:
    out: list[str] = _Out()
    k = 0
    while k < len(run):
        k = _LATEX_BY_KIND.get(run[k].kind, _LATEX_OTHER)(run, k, out)
    return re.sub(r" {2,}", " ", "".join(out)).strip()


def _func_unicode(t: _Tok) -> str:
    m = _ident_match(t.text)
    s = _FUNC_UNICODE.get(m["base"], m["base"])
    subs = [v for kind, v in _split_suffix(m["suf"]) if kind == "sub"]
    return s + unicode_sub(subs[0]) if subs else s


def _star_unicode(run: list[_Tok], k: int) -> str:
    role = _star_role(run, k)
    nxt = run[k + 1] if k + 1 < len(run) else None
    if role == "ast":
        return "*"
    if role == "times" or nxt is not None and nxt.kind in ("open", "num", "func"):
        return "·"
    return ""  # a product of symbols: juxtaposition


def _op_unicode(run: list[_Tok], k: int, out: list[str]) -> int:
    t = run[k]
    nxt = run[k + 1] if k + 1 < len(run) else None
    if t.text == "*":
        out.append(_star_unicode(run, k))
    elif t.text in ("**", "^") and nxt is not None and nxt.kind in ("num", "ident"):
        out.append(unicode_sup(nxt.text) if nxt.kind == "num" else "^" + _ident_unicode(nxt))
        return k + 2
    elif t.text in ("**", "^") and nxt is not None and nxt.text in ("-", "−") and k + 2 < len(run):
        out.append(unicode_sup("-" + run[k + 2].text))
        return k + 3
    else:
        out.append(_OPS_UNICODE.get(t.text, t.text))
    return k + 1


#: Unicode of a math token by kind, as :data:`_LATEX_BY_KIND`
_UNICODE_BY_KIND = {
    "ws": _one(lambda t: " "),
    "ident": _one(_ident_unicode),
    "func": _one(_func_unicode),
    "num": _one(lambda t: _number_unicode(t.text)),
    "atom": _one(lambda t: t.uni),
    "sup": _one(lambda t: unicode_sup(t.text)),
    "sub": _one(lambda t: unicode_sub(t.text)),
    "op": _op_unicode,
}
_UNICODE_OTHER = _one(lambda t: t.text)


def _math_unicode(run: list[_Tok]) -> str:
    out: list[str] = []
    k = 0
    while k < len(run):
        k = _UNICODE_BY_KIND.get(run[k].kind, _UNICODE_OTHER)(run, k, out)
    return re.sub(r" {2,}", " ", "".join(out)).strip()


def _match_close(run: list[_Tok], k: int) -> int:
    depth = 0
    for j in range(k, len(run)):
        depth += (run[j].kind == "open") - (run[j].kind == "close")
        if depth == 0:
            return j
    return len(run) - 1


def _text_latex(toks: list[_Tok], state: dict) -> str:
    out = []
    for k, t in enumerate(toks):
        if t.kind == "code":
            out.append(code_latex(t.text))
        elif t.kind == "ref":
            out.append(t.latex)
        elif t.kind == "unit":
            out.append(unit_latex(t.text))
        elif t.kind == "quote":
            if t.text == '"':
                out.append("``" if not state.get("dq_open") else "''")
                state["dq_open"] = not state.get("dq_open")
            else:
                prev = state.get("prev", " ")
                out.append("`" if (prev[-1:].isspace() or prev[-1:] in "([") else "'")
        elif t.kind == "ws":  # a number and its unit stay on one line
            out.append("~" if k + 1 < len(toks) and toks[k + 1].kind == "unit" else " ")
        elif t.kind == "dash":
            out.append("--")
        else:
            out.append(escape_text(t.text))
        state["prev"] = t.text
    return "".join(out)


def _text_unicode(toks: list[_Tok], markdown: bool) -> str:
    out = []
    for t in toks:
        if t.kind == "code":
            out.append(f"`{t.text}`" if markdown else t.text)
        elif t.kind == "ref":
            out.append(t.uni)
        elif t.kind == "unit":
            out.append(t.text.replace("^2", "²"))
        elif t.kind == "dash":
            out.append("–")
        else:
            s = unicodedata.normalize("NFC", t.text)
            out.append(s.replace("*", r"\*").replace("_", r"\_") if markdown else s)
    return "".join(out)


def unit_latex(unit: str) -> str:
    """A unit in upright text: ``kg m²`` → ``kg\\,m\\textsuperscript{2}``, ``1/s``, ``%`` → ``\\%``."""
    u = unit.replace("^2", "²").replace("^3", "³")
    u = re.sub(r"\s+", r"\\,", u)
    return "".join({"²": r"\textsuperscript{2}", "³": r"\textsuperscript{3}", "%": r"\%"}.get(c, c) for c in u)


def escape_text(text: str) -> str:
    """Escape prose for LaTeX text mode (OT1-safe: ``<``, ``>``, ``|`` included; accents as text accents)."""
    text = unicodedata.normalize("NFD", str(text))
    out: list[str] = []
    for ch in text:
        if ch in _TEXT_ACCENTS and out and len(out[-1]) == 1 and out[-1].isalpha():
            base = out.pop()
            if ch == "\u0307" or base in "ij" and ch in "\u0301\u0300\u0302\u0308":
                base = {"i": r"\i", "j": r"\j"}.get(base, base)
            out.append("\\" + _TEXT_ACCENTS[ch] + "{" + base + "}")
        elif ch in _TEXT_SPECIAL:
            out.append(_TEXT_SPECIAL[ch])
        elif ch in _TEXT_UNICODE_LATEX:
            out.append(_TEXT_UNICODE_LATEX[ch])
        elif ch in _GREEK_LATEX:
            out.append(rf"\ensuremath{{\{_GREEK_LATEX[ch]}}}")
        elif ch in _SUP_UNI:
            out.append(r"\textsuperscript{" + _SUP_UNI[ch] + "}")
        elif ch in _SUB_UNI:
            out.append(r"\ensuremath{_{" + _SUB_UNI[ch] + "}}")
        elif ord(ch) < 128:
            out.append(ch)
        elif unicodedata.category(ch).startswith("M"):
            continue  # a stray combining mark: drop it rather than break the document
        else:
            out.append("?")  # never let an unknown glyph break pdflatex
    return "".join(out)


# ----------------------------------------------------------------------------- public API


def to_latex(text: object) -> str:
    """Running text → LaTeX (text mode), every formula in ``$…$`` and in the paper's notation.

    Examples
    --------
    >>> to_latex("||theta~_m||/||theta_m|| = 0.0083 at t = 20 s")
    '$\\\\|\\\\tilde{\\\\theta}_{m}\\\\|/\\\\|\\\\theta_{m}\\\\| = 0.0083$ at $t = 20$~s'
    """
    toks = _tokenize(cite_numbers(str(text)))
    state: dict = {}
    parts = []
    spans = _spans(toks)
    for k, (kind, run) in enumerate(spans):
        if kind == "math":
            parts.append("$" + _math_latex(run) + "$")
            state["prev"] = "x"
        elif (
            len(run) == 1
            and run[0].kind == "ws"
            and k + 1 < len(spans)
            and spans[k + 1][1]
            and spans[k + 1][1][0].kind == "unit"
        ):
            parts.append("~")  # a number and its unit stay on one line
            state["prev"] = " "
        else:
            parts.append(_text_latex(run, state))
    return re.sub(r"\b(eqs?|Eqs?|Figs?)\. (?=[(\d])", r"\1.~", _merge_math("".join(parts)))  # eq.~(15), Fig.~1


def _merge_math(s: str) -> str:
    """Join adjacent math fragments (``$a$$b$`` → ``$ab$``, ``$a$ $b$`` → ``$a$ $b$``), escaped ``\\$`` untouched."""
    return re.sub(r"(?<!\\)\$\$", "", s)


def to_latex_math(text: object) -> str:
    """A whole string as math-mode LaTeX (no ``$``): ``lambda_min(P_m)`` → ``\\lambda_{\\min}(P_{m})``.

    Words that are not symbols become ``\\text{…}``.
    """
    toks = _tokenize(cite_numbers(str(text)))
    out = []
    for t in toks:
        if t.kind in ("word", "code", "unit", "ref", "quote", "other"):
            out.append(r"\text{" + _text_latex([t], {}) + "}")
        else:
            out.append(_math_latex([t]) if t.kind != "ws" else " ")
    # re-render runs of math tokens together so that operators such as ** and sqrt( see their operands
    return (
        _math_latex(toks)
        if all(t.kind not in ("word", "code", "unit", "ref", "quote", "other") for t in toks)
        else "".join(out)
    )


def to_unicode(text: object, *, markdown: bool = False) -> str:
    """Running text → Unicode in the paper's notation (``θ̃ₘ``, ``Δₚ²``, ``λₘᵢₙ(P)``).

    With ``markdown=True`` code becomes ``code spans`` and ``*``/``_`` left in prose are escaped.
    """
    toks = _tokenize(cite_numbers(str(text)))
    parts = []
    for kind, run in _spans(toks):
        if kind == "math":
            s = _math_unicode(run)
            parts.append(s.replace("*", r"\*").replace("_", r"\_") if markdown else s)
        else:
            parts.append(_text_unicode(run, markdown))
    return unicodedata.normalize("NFC", "".join(parts))


#: characters that matplotlib's cmr10 (OT1 layout) does not draw as themselves, in mathtext
_MATHTEXT_TEXT = {
    "$": r"\$",
    "<": "$<$",
    ">": "$>$",
    "|": "$|$",
    '"': "''",
    "{": r"$\{$",
    "}": r"$\}$",
    "_": r"$\_$",
    "\\": r"$\backslash$",
    "~": r"$\sim$",
    "^": r"$\hat{}$",
    "–": "-",
    "—": "-",
    "…": "...",
    "×": r"$\times$",
    "·": r"$\cdot$",
    "≈": r"$\approx$",
    "≤": r"$\leq$",
    "≥": r"$\geq$",
    "−": "$-$",
    "±": r"$\pm$",
    "→": r"$\rightarrow$",
    "“": "``",
    "”": "''",
    "’": "'",
    "‘": "`",
}


def _escape_mathtext(text: str) -> str:
    out = []
    for ch in unicodedata.normalize("NFD", text):
        if ch in _MATHTEXT_TEXT:
            out.append(_MATHTEXT_TEXT[ch])
        elif ch in _GREEK_LATEX:
            out.append(rf"$\{_GREEK_LATEX[ch]}$")
        elif ord(ch) < 128:
            out.append(ch)
        elif unicodedata.category(ch).startswith("M"):
            continue  # accents: cmr10 has none outside mathtext; the bare letter reads fine on a plot
        else:
            out.append("?")
    return "".join(out)


def to_mathtext(text: object) -> str:
    """Running text → a matplotlib label in the toolkit's figure style (cmr10 text, ``cm`` mathtext).

    Formulas become ``$…$``; characters that the Computer Modern text font of matplotlib cannot draw
    (``<``, ``|``, ``_``, dashes, accents) are replaced by their mathtext forms or plain ASCII.
    """
    toks = _tokenize(cite_numbers(str(text)))
    parts = []
    for kind, run in _spans(toks):
        if kind == "math":
            m = _math_latex(run)
            m = m.replace(r"\operatorname{", r"\mathrm{").replace(r"\dots", r"\ldots").replace(r"\le ", r"\leq ")
            m = m.replace(r"\ge ", r"\geq ")
            parts.append("$" + m + "$")
        else:
            for t in run:
                if t.kind == "code":
                    parts.append(_escape_mathtext(t.text))
                elif t.kind == "ref":
                    parts.append(_escape_mathtext(t.uni))
                elif t.kind == "dash":
                    parts.append("-")
                else:
                    parts.append(_escape_mathtext(t.text))
    return _merge_math("".join(parts))

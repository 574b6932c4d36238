"""A restricted parser for user-supplied expressions (never ``eval``/``sympify`` on raw text).

Grammar (``^`` and ``**`` are both powers, right-associative)::

    expr   := term (('+' | '-') term)*
    term   := unary (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom (('^' | '**') unary)?
    atom   := NUMBER | NAME | FUNC '(' expr ')' | '(' expr ')'

Only the names the caller allows become symbols, and only ``sin``, ``cos``, ``sqrt`` are
functions.  Numbers become exact rationals.
"""

from __future__ import annotations

import re
from fractions import Fraction

import sympy as sp

from ..errors import InputError

_TOKEN = re.compile(
    r"\s*(?:(\d+\.\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|\d+(?:[eE][-+]?\d+)?)"  # number
    r"|([A-Za-z_][A-Za-z_0-9]*)"  # name
    r"|(\*\*|[-+*/^()]))"  # operator
)
_FUNCS = {"sin": sp.sin, "cos": sp.cos, "sqrt": sp.sqrt}


def _tokens(text: str, field: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise InputError(field, text, f"unexpected character {text[pos:].strip()[:1]!r} at position {pos}")
        num, name, op = m.groups()
        out.append(("num", num) if num else ("name", name) if name else ("op", op))
        pos = m.end()
    out.append(("end", ""))
    return out


def parse_expression(text: str, symbols: dict[str, sp.Symbol], *, field: str = "expression") -> sp.Expr:
    """Parse ``text`` into a SymPy expression over ``symbols`` only.

    Raises
    ------
    InputError
        naming ``field`` for any syntax error or unknown name.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, text, "must be a non-empty expression")
    toks = _tokens(text, field)
    i = 0

    def peek() -> tuple[str, str]:
        return toks[i]

    def take(kind: str | None = None, value: str | None = None) -> tuple[str, str]:
        nonlocal i
        tok = toks[i]
        if (kind and tok[0] != kind) or (value and tok[1] != value):
            want = value or kind
            raise InputError(field, text, f"expected {want!r} but found {tok[1] or 'end of input'!r}")
        i += 1
        return tok

    def expr() -> sp.Expr:
        node = term()
        while peek() in (("op", "+"), ("op", "-")):
            op = take()[1]
            rhs = term()
            node = node + rhs if op == "+" else node - rhs
        return node

    def term() -> sp.Expr:
        node = unary()
        while peek() in (("op", "*"), ("op", "/")):
            op = take()[1]
            rhs = unary()
            node = node * rhs if op == "*" else node / rhs
        return node

    def unary() -> sp.Expr:
        if peek() in (("op", "+"), ("op", "-")):
            op = take()[1]
            val = unary()
            return val if op == "+" else -val
        return power()

    def power() -> sp.Expr:
        base = atom()
        if peek() in (("op", "^"), ("op", "**")):
            take()
            return base ** unary()
        return base

    def atom() -> sp.Expr:
        kind, val = peek()
        if kind == "num":
            take()
            return sp.Rational(Fraction(val))
        if kind == "name":
            take()
            if val in _FUNCS and peek() == ("op", "("):
                take("op", "(")
                arg = expr()
                take("op", ")")
                return _FUNCS[val](arg)
            if val not in symbols:
                allowed = ", ".join(sorted(symbols)) or "none"
                raise InputError(field, text, f"unknown name {val!r} (allowed: {allowed})")
            return symbols[val]
        if (kind, val) == ("op", "("):
            take()
            node = expr()
            take("op", ")")
            return node
        raise InputError(field, text, f"unexpected {val or 'end of input'!r}")

    result = expr()
    take("end")
    return result

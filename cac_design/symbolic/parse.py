"""A restricted parser for user-supplied expressions (never ``eval``/``sympify`` on raw text).

Grammar (``^`` and ``**`` are both powers, right-associative)::

    expr   := term (('+' | '-') term)*
    term   := unary (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom (('^' | '**') unary)?
    atom   := NUMBER | NAME | FUNC '(' expr ')' | '(' expr ')'

Only the names the caller allows become symbols, and only ``sin``, ``cos``, ``sqrt`` are
functions.  Numbers become exact rationals.

Bounded by construction (:mod:`cac_design.limits`): the text's length and nesting depth, each number
literal's length and magnitude, every exponent (a number, at most :data:`~cac_design.limits.MAX_EXPONENT`
in magnitude), every constant SymPy folds, and the number of terms the expression would expand to are
checked as the tree is built, before SymPy is asked to do anything large; the result must be a finite
real expression (no ``sqrt(-1)``, no division by zero).
"""

from __future__ import annotations

import math
import re
from fractions import Fraction

import sympy as sp

from ..errors import InputError
from ..limits import MAX_CONSTANT, MAX_EXPONENT, MAX_EXPRESSION_DEPTH, MAX_EXPRESSION_LENGTH, MAX_LITERAL_LENGTH

#: terms the expanded expression may have at most (an upper bound computed without expanding)
MAX_EXPANDED_TERMS = 10_000
_LOG_MAX = math.log10(MAX_CONSTANT)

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


def _log10_abs(r: sp.Rational) -> float:
    """log10 |r| of a nonzero rational without converting huge integers to float."""
    p, q = abs(int(r.p)), int(r.q)
    return (p.bit_length() - q.bit_length()) * math.log10(2.0)


def _check_constant(c: sp.Expr, field: str, text: str) -> None:
    """Refuse a folded rational beyond MAX_CONSTANT in magnitude (or, nonzero, below its reciprocal)."""
    if isinstance(c, sp.Rational) and c != 0:
        lg = _log10_abs(c)
        if abs(lg) > _LOG_MAX + 1:
            raise InputError(
                field,
                text,
                f"a constant of about 1e{lg:.0f} is beyond the limit ({MAX_CONSTANT:g} "
                "in magnitude, and its reciprocal)",
            )


def _literal(val: str, field: str, text: str) -> sp.Rational:
    if len(val) > MAX_LITERAL_LENGTH:
        raise InputError(field, text, f"a number literal of {len(val)} characters (limit {MAX_LITERAL_LENGTH})")
    v = float(val)  # the exponent is bounded by the literal's length: float() is cheap and says the magnitude
    mantissa = re.split("[eE]", val)[0]
    nonzero = any(ch in "123456789" for ch in mantissa)
    if not math.isfinite(v) or (nonzero and (v == 0.0 or abs(v) > MAX_CONSTANT or abs(v) < 1.0 / MAX_CONSTANT)):
        raise InputError(
            field, text, f"the number {val} is beyond the limit ({MAX_CONSTANT:g} in magnitude, and its reciprocal)"
        )
    return sp.Rational(Fraction(val))


def _terms(e: sp.Expr, cap: int) -> int:
    """An upper bound on the number of terms of ``expand(e)`` (capped at ``cap + 1``), computed without expanding."""
    if e.is_Atom:
        return 1
    if isinstance(e, sp.Add):
        return min(cap + 1, sum(_terms(a, cap) for a in e.args))
    if isinstance(e, sp.Mul):
        n = 1
        for a in e.args:
            n = min(cap + 1, n * _terms(a, cap))
        return n
    if isinstance(e, sp.Pow):
        t = _terms(e.base, cap)
        ex = e.exp
        if isinstance(ex, sp.Integer) and ex > 0 and t > 1:
            return min(cap + 1, math.comb(t + int(ex) - 1, int(ex)))  # monomials of degree n in t terms
        return t
    return max((_terms(a, cap) for a in e.args), default=1)  # sin, cos: their argument's size


def parse_expression(text: str, symbols: dict[str, sp.Symbol], *, field: str = "expression") -> sp.Expr:
    """Parse ``text`` into a SymPy expression over ``symbols`` only.

    Raises
    ------
    InputError
        naming ``field`` for any syntax error, unknown name, exceeded limit (length, depth, literal,
        exponent, constant, expanded size; :mod:`cac_design.limits`) or a value that is not finite and real.

    Examples
    --------
    >>> import sympy as sp
    >>> m1, l1 = sp.symbols("m1 l1", positive=True)
    >>> parse_expression("l1^2*m1", {"m1": m1, "l1": l1})
    l1**2*m1
    >>> try:
    ...     parse_expression("m1**99999999", {"m1": m1}, field="parameterization.theta1")
    ... except InputError as e:
    ...     print(e.reason)
    an exponent of 99999999 is beyond the limit (16 in magnitude)
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, text, "must be a non-empty expression")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise InputError(field, text, f"is {len(text)} characters long (limit {MAX_EXPRESSION_LENGTH})")
    parser = _Parser(text, symbols, field)
    result = parser.expr()
    parser.take("end")
    if result.has(sp.I, sp.zoo, sp.nan, sp.oo, -sp.oo) or result.is_real is False:
        raise InputError(
            field,
            text,
            "is not a finite real expression (e.g. a square root of a negative quantity, or a division by zero)",
        )
    return result


class _Parser:
    """Recursive descent over the tokens of one expression (grammar in the module docstring), checking the limits
    as it builds: nesting depth, exponents, constants, the expanded size."""

    def __init__(self, text: str, symbols: dict[str, sp.Symbol], field: str):
        self.text, self.symbols, self.field = text, symbols, field
        self.toks = _tokens(text, field)
        self.i = 0
        self.depth = 0

    def enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_EXPRESSION_DEPTH:
            raise InputError(self.field, self.text, f"nested more than {MAX_EXPRESSION_DEPTH} levels deep (limit)")

    def leave(self) -> None:
        self.depth -= 1

    def folded(self, node: sp.Expr) -> sp.Expr:
        """Check what SymPy made of an operation: folded constants, merged exponents, the expanded size."""
        parts = node.args if isinstance(node, (sp.Mul, sp.Add)) else (node,)
        for a in parts:
            if a.is_Number:
                _check_constant(a, self.field, self.text)
            elif isinstance(a, sp.Pow) and a.exp.is_Rational and abs(a.exp) > MAX_EXPONENT:
                raise InputError(
                    self.field,
                    self.text,
                    f"a combined exponent of {a.exp} is beyond the limit ({MAX_EXPONENT} in magnitude)",
                )
        if _terms(node, MAX_EXPANDED_TERMS) > MAX_EXPANDED_TERMS:
            raise InputError(self.field, self.text, f"would expand to more than {MAX_EXPANDED_TERMS} terms (limit)")
        return node

    def peek(self) -> tuple[str, str]:
        return self.toks[self.i]

    def take(self, kind: str | None = None, value: str | None = None) -> tuple[str, str]:
        tok = self.toks[self.i]
        if (kind and tok[0] != kind) or (value and tok[1] != value):
            want = value or kind
            raise InputError(self.field, self.text, f"expected {want!r} but found {tok[1] or 'end of input'!r}")
        self.i += 1
        return tok

    def expr(self) -> sp.Expr:
        terms = [self.term()]
        while self.peek() in (("op", "+"), ("op", "-")):
            op = self.take()[1]
            rhs = self.term()
            terms.append(rhs if op == "+" else -rhs)
        return terms[0] if len(terms) == 1 else self.folded(sp.Add(*terms))  # one Add: linear, not quadratic

    def term(self) -> sp.Expr:
        node = self.unary()
        while self.peek() in (("op", "*"), ("op", "/")):
            op = self.take()[1]
            rhs = self.unary()
            if op == "/" and rhs == 0:
                raise InputError(self.field, self.text, "divides by zero")
            node = self.folded(node * rhs if op == "*" else node / rhs)
        return node

    def unary(self) -> sp.Expr:
        if self.peek() in (("op", "+"), ("op", "-")):
            op = self.take()[1]
            self.enter()
            val = self.unary()
            self.leave()
            return val if op == "+" else -val
        return self.power()

    def power(self) -> sp.Expr:
        base = self.atom()
        if self.peek() in (("op", "^"), ("op", "**")):
            self.take()
            self.enter()
            ex = self.unary()
            self.leave()
            return self.raise_to(base, ex)
        return base

    def raise_to(self, base: sp.Expr, ex: sp.Expr) -> sp.Expr:
        if not ex.is_Rational:
            raise InputError(
                self.field, self.text, "an exponent must be a number (a symbolic power is not linear in the parameters)"
            )
        if abs(ex) > MAX_EXPONENT:
            shown = ex if isinstance(ex, sp.Integer) else f"{float(ex):g}"
            raise InputError(
                self.field, self.text, f"an exponent of {shown} is beyond the limit ({MAX_EXPONENT} in magnitude)"
            )
        if base == 0 and ex < 0:
            raise InputError(self.field, self.text, "divides by zero (0 to a negative power)")
        if base.is_Rational and base != 0 and abs(_log10_abs(base) * float(ex)) > _LOG_MAX + 1:
            raise InputError(
                self.field,
                self.text,
                f"a power of about 1e{_log10_abs(base) * float(ex):.0f} is beyond the "
                f"limit ({MAX_CONSTANT:g} in magnitude, and its reciprocal)",
            )
        return self.folded(base**ex)  # SymPy merges (x^a)^b into x^(ab): folded() checks the merged exponent

    def atom(self) -> sp.Expr:
        kind, val = self.peek()
        if kind == "num":
            self.take()
            return _literal(val, self.field, self.text)
        if kind == "name":
            self.take()
            if val in _FUNCS and self.peek() == ("op", "("):
                self.take("op", "(")
                self.enter()
                arg = self.expr()
                self.leave()
                self.take("op", ")")
                if val == "sqrt" and arg.is_number and arg.is_negative:
                    raise InputError(self.field, self.text, "takes the square root of a negative number")
                return self.folded(_FUNCS[val](arg))
            if val not in self.symbols:
                allowed = ", ".join(sorted(self.symbols)) or "none"
                raise InputError(self.field, self.text, f"unknown name {val!r} (allowed: {allowed})")
            return self.symbols[val]
        if (kind, val) == ("op", "("):
            self.take()
            self.enter()
            node = self.expr()
            self.leave()
            self.take("op", ")")
            return node
        raise InputError(self.field, self.text, f"unexpected {val or 'end of input'!r}")

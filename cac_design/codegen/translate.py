"""SymPy → CasADi translation of expression trees (shared sub-expressions translated once)."""

from __future__ import annotations

import casadi as ca
import sympy as sp


class Translator:
    """Translate SymPy expressions into CasADi SX over a fixed symbol table.

    Parameters
    ----------
    table
        SymPy symbol → CasADi SX (state inputs) or float (parameters substituted numerically).
    """

    def __init__(self, table: dict):
        self.table = dict(table)
        self.memo: dict = {}

    def __call__(self, expr):
        if isinstance(expr, sp.MatrixBase):
            out = ca.SX.zeros(expr.rows, expr.cols)
            for i in range(expr.rows):
                for j in range(expr.cols):
                    out[i, j] = self(expr[i, j])
            return out
        e = sp.sympify(expr)
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        val = self._node(e)
        self.memo[e] = val
        return val

    def _node(self, e):
        if e.is_Symbol:
            if e not in self.table:
                raise KeyError(f"symbol {e} has no value in the translation table")
            return self.table[e]
        if e.is_Number:
            return float(e)
        if e.is_Add:
            acc = self(e.args[0])
            for a in e.args[1:]:
                acc = acc + self(a)
            return acc
        if e.is_Mul:
            acc = self(e.args[0])
            for a in e.args[1:]:
                acc = acc * self(a)
            return acc
        if e.is_Pow:
            base, ex = e.args
            b = self(base)
            if ex.is_Integer:
                k = int(ex)
                if k == 0:
                    return 1.0
                p = b
                for _ in range(abs(k) - 1):
                    p = p * b
                return p if k > 0 else 1.0 / p
            if ex == sp.Rational(1, 2):
                return ca.sqrt(b)
            return ca.power(b, self(ex))
        funcs = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log, sp.Abs: ca.fabs}
        if e.func in funcs:
            return funcs[e.func](self(e.args[0]))
        raise NotImplementedError(f"no CasADi translation for {e.func.__name__}")

"""Forward-mode dual numbers over any scalar backend (numpy arrays, intervals, floats).

``Dual(a, b)`` stands for a + b ε with ε² = 0, so f(Dual(x, v)) = Dual(f(x), f'(x) v): an
exact directional derivative, used to differentiate the recursions of
:mod:`.newton_euler` without a symbolic expansion (Ṁ along q̇, ∂T/∂q, and the derivative
enclosures of the guaranteed bounds).
"""

from __future__ import annotations

from .newton_euler import Ops, add, mul, neg, sub


class Dual:
    """a + b ε (ε² = 0) with a, b of one scalar backend."""

    __slots__ = ("a", "b")
    __array_ufunc__ = None  # numpy arrays defer to our reflected operators

    def __init__(self, a, b=0.0):
        self.a, self.b = a, b

    def __add__(self, o):
        if isinstance(o, Dual):
            return Dual(add(self.a, o.a), add(self.b, o.b))
        return Dual(add(self.a, o), self.b)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, Dual):
            return Dual(sub(self.a, o.a), sub(self.b, o.b))
        return Dual(sub(self.a, o), self.b)

    def __rsub__(self, o):
        return Dual(sub(o, self.a), neg(self.b))

    def __neg__(self):
        return Dual(neg(self.a), neg(self.b))

    def __mul__(self, o):
        if isinstance(o, Dual):
            return Dual(mul(self.a, o.a), add(mul(self.a, o.b), mul(self.b, o.a)))
        return Dual(mul(self.a, o), mul(self.b, o))

    __rmul__ = __mul__


def dual_ops(base: Ops) -> Ops:
    """:class:`~.newton_euler.Ops` on :class:`Dual` numbers over ``base``."""

    def sin(x):
        return Dual(base.sin(x.a), mul(base.cos(x.a), x.b)) if isinstance(x, Dual) else base.sin(x)

    def cos(x):
        return Dual(base.cos(x.a), neg(mul(base.sin(x.a), x.b))) if isinstance(x, Dual) else base.cos(x)

    def tanh(x):
        if not isinstance(x, Dual):
            return base.tanh(x)
        t = base.tanh(x.a)
        return Dual(t, mul(sub(1.0, mul(t, t)), x.b))

    return Ops(sin=sin, cos=cos, tanh=tanh)


def value(x):
    return x.a if isinstance(x, Dual) else x


def derivative(x):
    return x.b if isinstance(x, Dual) else 0.0


__all__ = ["Dual", "derivative", "dual_ops", "value"]

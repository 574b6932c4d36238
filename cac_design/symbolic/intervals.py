"""Interval arithmetic over numpy arrays (one interval per box), with outward rounding.

Every operation returns an interval that contains the exact result for all real numbers in
its operands: endpoints computed in floating point are moved one ulp outwards
(``numpy.nextafter``), which covers the round-to-nearest error of +, −, ×.  ``sin`` and
``cos`` are exact ranges (extrema located by the multiples of π/2 inside the interval)
widened by 2·10⁻¹⁵ for the error of the library's sin and cos and of the argument shift
sin t = cos(t − π/2) (a few ulps of 1 for |t| ≤ 2π).  The class
is a scalar backend of :mod:`.newton_euler` (with :data:`INTERVAL_OPS`), also under
:class:`~.dual.Dual` numbers for derivative enclosures.
"""

from __future__ import annotations

import math

import numpy as np

from .newton_euler import Ops

_EPS = np.finfo(float).eps

_TRIG_PAD = 2e-15
_INF = np.inf


def _down(x):
    return np.nextafter(x, -_INF)


def _up(x):
    return np.nextafter(x, _INF)


class Interval:
    """[lo, hi] elementwise over arrays (or floats)."""

    __slots__ = ("lo", "hi")
    __array_ufunc__ = None

    def __init__(self, lo, hi=None):
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    @staticmethod
    def _coerce(o):
        return o if isinstance(o, Interval) else Interval(o, o)

    def __add__(self, o):
        o = self._coerce(o)
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, o):
        o = self._coerce(o)
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, o):
        return self._coerce(o) - self

    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __mul__(self, o):
        if not isinstance(o, Interval):
            c = float(o)
            if c >= 0:
                return Interval(_down(self.lo * c), _up(self.hi * c))
            return Interval(_down(self.hi * c), _up(self.lo * c))
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        return Interval(
            _down(np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))),
            _up(np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))),
        )

    __rmul__ = __mul__

    @property
    def mid(self):
        return 0.5 * (self.lo + self.hi)

    @property
    def rad(self):
        """An upper bound of the radius: every point of the interval is within it of :attr:`mid`."""
        m = self.mid
        return _up(np.maximum(self.hi - m, m - self.lo))

    @property
    def mag(self):
        return np.maximum(np.abs(self.lo), np.abs(self.hi))


def _cos_range(lo, hi):
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    two_pi = 2 * math.pi
    full = (hi - lo) >= two_pi
    clo, chi = np.cos(lo), np.cos(hi)
    low = np.minimum(clo, chi)
    high = np.maximum(clo, chi)
    # a maximum (cos = 1) at 2πk, a minimum (cos = −1) at 2πk + π inside [lo, hi]
    k = np.ceil(lo / two_pi - 1e-15)
    has_max = two_pi * k <= hi + 1e-15
    k2 = np.ceil((lo - math.pi) / two_pi - 1e-15)
    has_min = two_pi * k2 + math.pi <= hi + 1e-15
    high = np.where(has_max | full, 1.0, high + _TRIG_PAD)
    low = np.where(has_min | full, -1.0, low - _TRIG_PAD)
    return Interval(np.maximum(low, -1.0), np.minimum(high, 1.0))


def isin(x):
    if not isinstance(x, Interval):
        return math.sin(x) if np.ndim(x) == 0 else np.sin(x)
    return _cos_range(x.lo - math.pi / 2, x.hi - math.pi / 2)  # sin t = cos(t − π/2)


def icos(x):
    if not isinstance(x, Interval):
        return math.cos(x) if np.ndim(x) == 0 else np.cos(x)
    return _cos_range(x.lo, x.hi)


def itanh(x):
    if not isinstance(x, Interval):
        return np.tanh(x)
    return Interval(np.tanh(x.lo) - 4e-16, np.tanh(x.hi) + 4e-16)


INTERVAL_OPS = Ops(sin=isin, cos=icos, tanh=itanh)


def matrix_enclosure(rows, N: int) -> tuple[np.ndarray, np.ndarray]:
    """(mid, rad) arrays (N, m, k) of a matrix given as rows of intervals or constants over N boxes.

    Every point of entry (i, j) of box b lies within rad[b, i, j] of mid[b, i, j].
    """
    m, k = len(rows), len(rows[0])
    lo, hi = np.empty((N, m, k)), np.empty((N, m, k))
    for i, r in enumerate(rows):
        for j, e in enumerate(r):
            if isinstance(e, Interval):
                lo[:, i, j], hi[:, i, j] = np.broadcast_to(e.lo, (N,)), np.broadcast_to(e.hi, (N,))
            else:
                lo[:, i, j] = hi[:, i, j] = float(e)
    mid = 0.5 * (lo + hi)
    return mid, _up(np.maximum(hi - mid, mid - lo))


def positive_definite(A: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Whether A − shift·I ≻ 0 for a batch of symmetric A (..., n, n), proven by floating Cholesky.

    A floating-point Cholesky factorisation that runs to completion on A − cI with
    c ≥ γ_{n+1}·tr(A)·2 proves A ≻ 0 up to the tiny underflow term (Rump, *Verification of positive
    definiteness*, BIT 46, 2006, Thm 2.3); the margin is added to ``shift``.  Vectorised over
    the batch, column by column.
    """
    n = A.shape[-1]
    diag = np.einsum("...ii->...i", A)
    gamma = (n + 1) * _EPS / (1 - (n + 1) * _EPS)
    c = shift + 2 * gamma * np.abs(diag).sum(axis=-1) + 1e-290
    B = A - c[..., None, None] * np.eye(n)
    L = np.zeros_like(B)
    ok = np.ones(B.shape[:-2], dtype=bool)
    for j in range(n):
        d = B[..., j, j] - (L[..., j, :j] ** 2).sum(axis=-1)
        ok &= d > 0
        r = np.sqrt(np.where(d > 0, d, 1.0))
        L[..., j, j] = r
        if j + 1 < n:
            L[..., j + 1 :, j] = (
                B[..., j + 1 :, j] - np.einsum("...ik,...k->...i", L[..., j + 1 :, :j], L[..., j, :j])
            ) / r[..., None]
    return ok


def positive_definite_packed(P: np.ndarray, n: int, shift: np.ndarray, *, chunk: int = 2048) -> np.ndarray:
    """:func:`positive_definite` for a batch stored by entries: P (K, n(n+1)/2) holds the entries i ≤ j of K
    symmetric matrices in the order of ``numpy.triu_indices(n)``, one matrix per row; shift (K,).

    The same floating-point Cholesky and Rump's margin, each step a vector operation over ``chunk``
    matrices at a time (so that the entries stay in cache; the summation order differs, which the bound
    γ_{n+1} does not depend on)."""
    iu, ju = np.triu_indices(n)
    at = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(iu, ju))}
    gamma = (n + 1) * _EPS / (1 - (n + 1) * _EPS)
    K = P.shape[0]
    ok = np.ones(K, dtype=bool)
    for a in range(0, K, chunk):
        B = P[a : a + chunk]
        c = shift[a : a + chunk] + 2 * gamma * sum(np.abs(B[:, at[j, j]]) for j in range(n)) + 1e-290
        L: dict[tuple[int, int], np.ndarray] = {}
        good = ok[a : a + chunk]
        for j in range(n):
            d = B[:, at[j, j]] - c
            for k in range(j):
                d -= L[j, k] * L[j, k]
            good &= d > 0
            r = np.sqrt(np.where(d > 0, d, 1.0))
            for i in range(j + 1, n):
                x = B[:, at[j, i]].copy()
                for k in range(j):
                    x -= L[i, k] * L[j, k]
                x /= r
                L[i, j] = x
    return ok


__all__ = ["INTERVAL_OPS", "Interval", "matrix_enclosure", "positive_definite", "positive_definite_packed"]

"""The dense history of one block: every accepted step's own continuous extension, queried at delayed times."""

from __future__ import annotations

import numpy as np


def dense_eval(x0, x1, c3, c4, s):
    """A Rosenbrock step's continuous extension at s ∈ [0, 1] (arrays broadcast over leading axes).

    x0 (1 − s) + s (x1 + (1 − s)(c3 + s c4)), evaluated in place in one buffer: the same operations in the same
    order (products and sums are commutative in floating point), so the same bits, with two temporaries instead of
    six (the measures evaluate millions of entries: a third less time)."""
    s1 = 1.0 - s
    t = np.multiply(s, c4)
    if t.shape != np.broadcast_shapes(np.shape(x0), np.shape(x1), np.shape(c3), t.shape, np.shape(s)):
        return x0 * s1 + s * (x1 + s1 * (c3 + s * c4))
    t += c3
    t *= s1
    t += x1
    t *= s
    u = np.multiply(x0, s1)
    if u.shape != t.shape:
        return u + t
    u += t
    return u


def dense_deriv(x0, x1, c3, c4, s, h):
    """d/dt of :func:`dense_eval` (t = t₀ + s h)."""
    return (-x0 + x1 + (1 - 2 * s) * c3 + (2 * s - 3 * s * s) * c4) / h


class DenseHistory:
    """Piecewise dense output x(t) of a block over its accepted steps, plus the rest state for t < 0.

    Step k covers [t_k, t_k + h_k] with x(t_k + s h_k) = dense_eval(x0_k, x1_k, c3_k, c4_k, s) (order 3,
    continuous across steps).  Before t = 0 the robots rest: x(t) = x_rest, ẋ = 0.  While a step is
    being computed (Python engine), a provisional step can be attached so that delayed times inside it
    use its own polynomial; beyond the last accepted step otherwise that step's polynomial extrapolates.
    """

    def __init__(self, x_rest: np.ndarray, capacity: int = 1024):
        self.x_rest = np.asarray(x_rest, float).copy()
        self.nx = self.x_rest.size
        self.t = np.empty(capacity)
        self.h = np.empty(capacity)
        self.coef = np.empty((capacity, 4, self.nx))
        self.n = 0
        self.prov: tuple[float, float, np.ndarray] | None = None  # (t0, h, coef (4, nx)) of the step being computed
        self._subs: dict = {}  # (n, components) -> their coefficients, (4, n, len) (queries of a few components)

    @classmethod
    def from_arrays(cls, x_rest, t, h, coef) -> DenseHistory:
        hist = cls(x_rest, capacity=1)
        hist.t, hist.h, hist.coef, hist.n = np.asarray(t, float), np.asarray(h, float), np.asarray(coef, float), len(t)
        return hist

    def append(self, t0: float, h: float, coef: np.ndarray) -> None:
        if self.n == self.t.size:
            cap = 2 * self.t.size
            self.t = np.resize(self.t, cap)
            self.h = np.resize(self.h, cap)
            c = np.empty((cap, 4, self.nx))
            c[: self.n] = self.coef[: self.n]
            self.coef = c
        self.t[self.n], self.h[self.n] = t0, h
        self.coef[self.n] = coef
        self.n += 1

    @property
    def t_end(self) -> float:
        return float(self.t[self.n - 1] + self.h[self.n - 1]) if self.n else 0.0

    def query(self, tau, idx=None, *, deriv: bool = True):
        """Values (and d/dt) of components ``idx`` (all if None) at the times ``tau`` (1-D).

        Returns arrays of shape (len(tau), len(idx)).  Times beyond the accepted history use the
        provisional step if set, else extrapolate the last accepted step's polynomial.
        """
        tau = np.asarray(tau, float).ravel()
        full = idx is None
        idx = np.arange(self.nx) if full else np.asarray(idx, int)
        if self.prov is None and self.n and tau.size and tau.min() > 0.0:  # all inside or after the steps
            return self._accepted(tau, idx, full, deriv)
        val = np.empty((tau.size, idx.size))
        der = np.zeros((tau.size, idx.size)) if deriv else None
        pre = tau <= 0.0
        if self.n == 0 and self.prov is None:
            pre[:] = True
        val[pre] = self.x_rest[idx]
        post = ~pre
        if post.any():
            tp = tau[post]
            ins = np.zeros(tp.size, bool) if self.prov is None else tp > self.t_end
            vi = np.empty((tp.size, idx.size))
            di = np.empty((tp.size, idx.size)) if deriv else None
            acc = ~ins
            if acc.any():
                tq = tp[acc]
                k = np.clip(np.searchsorted(self.t[: self.n], tq, side="right") - 1, 0, self.n - 1)
                h = self.h[k][:, None]
                s = (tq - self.t[k])[:, None] / h
                c0, c1, c2, c3 = self._coefficients(k, idx, full)
                vi[acc] = dense_eval(c0, c1, c2, c3, s)
                if di is not None:
                    di[acc] = dense_deriv(c0, c1, c2, c3, s, h)
            if self.prov is not None and ins.any():
                t0, h, c = self.prov
                s = ((tp[ins] - t0) / h)[:, None]
                ci = c[:, idx]
                vi[ins] = dense_eval(ci[0], ci[1], ci[2], ci[3], s)
                if di is not None:
                    di[ins] = dense_deriv(ci[0], ci[1], ci[2], ci[3], s, h)
            val[post] = vi
            if der is not None:
                der[post] = di
        return (val, der) if deriv else (val, None)

    def _accepted(self, tq: np.ndarray, idx: np.ndarray, full: bool, deriv: bool):
        """:meth:`query` at times after t = 0 with no provisional step (the same arithmetic, no masks)."""
        k = np.clip(np.searchsorted(self.t[: self.n], tq, side="right") - 1, 0, self.n - 1)
        h = self.h[k][:, None]
        s = (tq - self.t[k])[:, None] / h
        c0, c1, c2, c3 = self._coefficients(k, idx, full)
        val = dense_eval(c0, c1, c2, c3, s)
        return val, (dense_deriv(c0, c1, c2, c3, s, h) if deriv else None)

    def _coefficients(self, k: np.ndarray, idx: np.ndarray, full: bool):
        """The four coefficient rows of the steps ``k`` for the components ``idx``, each (len(k), len(idx)).

        A few components (up to a quarter of the state): their coefficients over all steps are copied once
        (kept while the history does not grow) and gathered row-wise; a contiguous range: gathered as slices;
        else the whole rows.  The values are the same whatever the path (the same numbers, only gathered).
        """
        n = self.n
        key = (n, idx.tobytes())
        sub = self._subs.get(key)
        if sub is None and not full and 4 * idx.size <= self.nx and 8 * k.size >= n:  # the copy pays for itself
            if len(self._subs) > 32:
                self._subs.clear()
            sub = self._subs[key] = np.ascontiguousarray(np.moveaxis(self.coef[:n][:, :, idx], 1, 0))
        if sub is not None:
            return tuple(np.take(sub[j], k, axis=0) for j in range(4))
        if full:
            c = np.take(self.coef[:n], k, axis=0)
        elif idx.size and idx[-1] - idx[0] + 1 == idx.size and np.all(np.diff(idx) == 1):
            c = self.coef[k, :, int(idx[0]) : int(idx[-1]) + 1]
        else:
            c = np.take(self.coef[:n], k, axis=0)[:, :, idx]
        return c[:, 0], c[:, 1], c[:, 2], c[:, 3]

    def evaluate(self, tgrid, idx=None) -> np.ndarray:
        """States (components ``idx``, all if None) on a grid; t < 0 gives the rest state."""
        return self.query(tgrid, idx, deriv=False)[0]

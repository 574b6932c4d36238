"""The dense history of one block: every accepted step's own continuous extension, queried at delayed times."""

from __future__ import annotations

import numpy as np


def dense_eval(x0, x1, c3, c4, s):
    """A Rosenbrock step's continuous extension at s ∈ [0, 1] (arrays broadcast over leading axes)."""
    s1 = 1.0 - s
    return x0 * s1 + s * (x1 + s1 * (c3 + s * c4))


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
        self.prov = None  # (t0, h, coef (4, nx)) of the step being computed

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
                # one gather of the needed coefficients (no full (m, 4, nx) intermediate for a few components)
                c = self.coef[k] if full else \
                    self.coef[k[:, None, None], np.arange(4)[None, :, None], idx[None, None, :]]
                vi[acc] = dense_eval(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s)
                if deriv:
                    di[acc] = dense_deriv(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s, h)
            if ins.any():
                t0, h, c = self.prov
                s = ((tp[ins] - t0) / h)[:, None]
                ci = c[:, idx]
                vi[ins] = dense_eval(ci[0], ci[1], ci[2], ci[3], s)
                if deriv:
                    di[ins] = dense_deriv(ci[0], ci[1], ci[2], ci[3], s, h)
            val[post] = vi
            if deriv:
                der[post] = di
        return (val, der) if deriv else (val, None)

    def evaluate(self, tgrid, idx=None) -> np.ndarray:
        """States (components ``idx``, all if None) on a grid; t < 0 gives the rest state."""
        return self.query(tgrid, idx, deriv=False)[0]

"""The dense history of the loop: every accepted step's own continuous extension, queried at delayed times."""

from __future__ import annotations

import numpy as np

from .rodas import dense_deriv, dense_eval


class DenseHistory:
    """Piecewise dense output x(t) over accepted steps, plus the rest state for t < 0.

    Each step k covers [t_k, t_k + h_k] with x(t_k + s h_k) = rodas.dense_eval(x0_k, x1_k, c3_k, c4_k, s)
    (order 3, continuous across steps).  Before t = 0 the robots rest: x(t) = x_rest, ẋ = 0.
    A provisional current step can be attached (:meth:`set_provisional`) so that delayed times
    inside the step being computed (T(t) shorter than the step) use that step's own polynomial.
    """

    def __init__(self, x_rest: np.ndarray, capacity: int = 4096, tx: np.ndarray | None = None):
        self.nx = x_rest.size
        self.x_rest = np.asarray(x_rest, float).copy()
        self.tx = np.arange(self.nx) if tx is None else np.asarray(tx, int)  # components queried during integration
        self._alloc(capacity)
        self.n = 0
        self.prov = None  # (t0, h, x0, x1, c3, c4) of the step being computed

    def _alloc(self, cap):
        self.t = np.empty(cap)
        self.h = np.empty(cap)
        self.coef = np.empty((cap, 4, self.nx))
        self.coef_tx = np.empty((cap, 4, self.tx.size))

    def append(self, t0, h, x0, x1, c3, c4):
        if self.n == self.t.size:
            t, hh, co, ct = self.t, self.h, self.coef, self.coef_tx
            self._alloc(2 * t.size)
            self.t[: self.n], self.h[: self.n], self.coef[: self.n], self.coef_tx[: self.n] = t, hh, co, ct
        k = self.n
        self.t[k], self.h[k] = t0, h
        self.coef[k, 0], self.coef[k, 1], self.coef[k, 2], self.coef[k, 3] = x0, x1, c3, c4
        self.coef_tx[k] = self.coef[k][:, self.tx]
        self.n += 1

    def set_provisional(self, step):
        self.prov = step

    @property
    def t_end(self) -> float:
        return float(self.t[self.n - 1] + self.h[self.n - 1]) if self.n else 0.0

    def query(self, tau: np.ndarray, idx: np.ndarray, *, deriv: bool = True):
        """Values (and d/dt) of components ``idx`` at times ``tau`` (1-D). Returns arrays (len(tau), len(idx)).

        Times beyond the accepted history use the provisional step if set, else extrapolate the
        last accepted step's polynomial (first pass of a step whose delayed time lies inside it).
        """
        tau = np.asarray(tau, float)
        m = tau.size
        val = np.empty((m, idx.size))
        der = np.zeros((m, idx.size))
        pre = tau <= 0.0
        if pre.any():
            val[pre] = self.x_rest[idx]
        post = ~pre
        if not post.any():
            return val, der
        tp = tau[post]
        n = self.n
        if n == 0 and self.prov is None:
            val[post] = self.x_rest[idx]
            return val, der
        tend = self.t_end
        inside = tp > tend
        vi = np.empty((tp.size, idx.size))
        di = np.empty((tp.size, idx.size))
        if (~inside).any():
            tq = tp[~inside]
            k = np.clip(np.searchsorted(self.t[:n], tq, side="right") - 1, 0, n - 1)
            h = self.h[k]
            s = ((tq - self.t[k]) / h)[:, None]
            c = self.coef[k][:, :, idx]
            vi[~inside] = dense_eval(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s)
            di[~inside] = dense_deriv(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s, h[:, None])
        if inside.any():
            tq = tp[inside]
            if self.prov is not None:
                t0, h, x0, x1, c3, c4 = self.prov
            else:
                k = n - 1
                t0, h = self.t[k], self.h[k]
                x0, x1, c3, c4 = self.coef[k]
            s = ((tq - t0) / h)[:, None]
            vi[inside] = dense_eval(x0[idx], x1[idx], c3[idx], c4[idx], s)
            di[inside] = dense_deriv(x0[idx], x1[idx], c3[idx], c4[idx], s, h)
        val[post] = vi
        der[post] = di
        return val, der

    def query_tx(self, tau: np.ndarray):
        """Fast path used during integration: values and d/dt of the ``tx`` components at ``tau``.

        Same semantics as :meth:`query`: the rest state before 0, the accepted steps, then the
        provisional step if set (else the last accepted step's polynomial, extrapolated).
        """
        tau = np.asarray(tau, float)
        n = self.n
        if n == 0:
            return self.query(tau, self.tx)
        k = np.searchsorted(self.t[:n], tau, side="right") - 1
        np.clip(k, 0, n - 1, out=k)
        h = self.h[k][:, None]
        sv = (tau[:, None] - self.t[k][:, None]) / h
        c = self.coef_tx[k]
        c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        s1 = 1.0 - sv
        val = c0 * s1 + sv * (c1 + s1 * (c2 + sv * c3))
        der = (c1 - c0 + (1 - 2 * sv) * c2 + (2 * sv - 3 * sv * sv) * c3) / h
        if tau.min() <= 0.0:
            pre = tau <= 0.0
            val[pre] = self.x_rest[self.tx]
            der[pre] = 0.0
        if self.prov is not None:
            tend = self.t[n - 1] + self.h[n - 1]
            ins = tau > tend
            if ins.any():
                t0, hp, x0, x1, p3, p4 = self.prov
                tx = self.tx
                sp = ((tau[ins] - t0) / hp)[:, None]
                val[ins] = dense_eval(x0[tx], x1[tx], p3[tx], p4[tx], sp)
                der[ins] = dense_deriv(x0[tx], x1[tx], p3[tx], p4[tx], sp, hp)
        return val, der

    def evaluate(self, tgrid: np.ndarray) -> np.ndarray:
        """Full state on a grid (for outputs); t < 0 gives the rest state."""
        v, _ = self.query(np.asarray(tgrid, float), np.arange(self.nx), deriv=False)
        return v

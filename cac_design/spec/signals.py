"""Time signals as data: piecewise polynomials plus sinusoids, evaluated identically by numpy and by the engine.

A :class:`PiecewiseSignal` has pieces [b_k, b_{k+1}) (b_0 = −∞, b_N = +∞); on piece k, with the local
time τ = t − t_ref,k,

    s(t) = c_0 + c_1 τ + c_2 τ² + c_3 τ³ + Σ_j a_j sin(ω_j τ + φ_j).

Every delay profile and operator force of the toolkit is one of these (sums of sinusoids, PCHIP
traces of recorded data, pulses, steps, ramps, sines), so a change of a delay or a force is a change
of numbers only: the compiled simulator never depends on them.  ``use_ref`` (forces): the piece is
chosen by a reference time — the current step's midpoint — so that a step ending exactly on a jump
uses the left limit; without a reference (output grids) the right-continuous branch is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, eq=False)
class PiecewiseSignal:
    breaks: np.ndarray  # N + 1, breaks[0] = -inf, breaks[N] = +inf
    tref: np.ndarray  # N
    poly: np.ndarray  # N × 4, ascending powers of τ
    soff: np.ndarray  # N + 1 offsets into the sinusoid arrays
    sa: np.ndarray
    sw: np.ndarray
    sp: np.ndarray
    use_ref: bool = False

    @staticmethod
    def build(
        pieces: list[tuple[float, float, tuple[float, ...], list[tuple[float, float, float]]]], use_ref: bool = False
    ) -> PiecewiseSignal:
        """From ``[(start, tref, (c0, c1, c2, c3), [(a, ω, φ), ...]), ...]`` sorted by start; the first
        piece extends to −∞ whatever its start."""
        n = len(pieces)
        breaks = np.empty(n + 1)
        breaks[0], breaks[n] = -np.inf, np.inf
        for k in range(1, n):
            breaks[k] = pieces[k][0]
        if np.any(np.diff(breaks) <= 0):
            raise ValueError("signal pieces must have increasing starts")
        poly = np.zeros((n, 4))
        soff = np.zeros(n + 1, np.int32)
        sa, sw, sp = [], [], []
        for k, (_, _, c, sins) in enumerate(pieces):
            poly[k, : len(c)] = c
            for a, w, p in sins:
                sa.append(a)
                sw.append(w)
                sp.append(p)
            soff[k + 1] = len(sa)
        return PiecewiseSignal(
            breaks=breaks,
            tref=np.array([p[1] for p in pieces], float),
            poly=poly,
            soff=soff,
            sa=np.array(sa, float),
            sw=np.array(sw, float),
            sp=np.array(sp, float),
            use_ref=use_ref,
        )

    @staticmethod
    def constant(value: float = 0.0) -> PiecewiseSignal:
        return PiecewiseSignal.build([(-np.inf, 0.0, (value,), [])])

    def piece(self, r: np.ndarray) -> np.ndarray:
        """Index k with breaks[k] <= r < breaks[k+1]."""
        return np.searchsorted(self.breaks, np.asarray(r, float), side="right") - 1

    def eval(self, t, ref=None, *, derivatives: bool = True):
        """(s, ṡ, s̈) at the times ``t`` (array); ``ref`` chooses the piece when ``use_ref``.  With
        ``derivatives=False`` only s is computed (the same arithmetic; ṡ and s̈ are None)."""
        t0 = np.asarray(t, float)
        t = np.atleast_1d(t0)
        r = t if (ref is None or not self.use_ref) else np.broadcast_to(np.asarray(ref, float), t.shape)
        k = np.clip(self.piece(r), 0, self.tref.size - 1)
        tau = t - self.tref[k]
        c = self.poly[k]
        v = c[..., 0] + tau * (c[..., 1] + tau * (c[..., 2] + tau * c[..., 3]))
        if not derivatives:
            return self._sines_value(v, k, tau).reshape(t0.shape), None, None
        d1 = c[..., 1] + tau * (2.0 * c[..., 2] + 3.0 * c[..., 3] * tau)
        d2 = 2.0 * c[..., 2] + 6.0 * c[..., 3] * tau
        for m, j in self._sine_pieces(k):
            arg = np.multiply.outer(tau[m], self.sw[j]) + self.sp[j]
            sn, cs = np.sin(arg), np.cos(arg)
            a, w = self.sa[j], self.sw[j]
            v[m] += sn @ a
            d1[m] += cs @ (a * w)
            d2[m] -= sn @ (a * w * w)
        return v.reshape(t0.shape), d1.reshape(t0.shape), d2.reshape(t0.shape)

    def _sine_pieces(self, k: np.ndarray):
        """``(rows, sinusoid slice)`` of every piece among ``k`` that carries sinusoids."""
        if not self.sa.size:
            return
        for kk in np.unique(k):
            j = slice(int(self.soff[kk]), int(self.soff[kk + 1]))
            if j.start != j.stop:
                yield k == kk, j

    def _sines_value(self, v: np.ndarray, k: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """v plus each piece's sinusoids (as :meth:`eval` adds them)."""
        for m, j in self._sine_pieces(k):
            v[m] += np.sin(np.multiply.outer(tau[m], self.sw[j]) + self.sp[j]) @ self.sa[j]
        return v

    def value(self, t, ref=None):
        return self.eval(t, ref, derivatives=False)[0]

    def rate(self, t, ref=None):
        return self.eval(t, ref)[1]

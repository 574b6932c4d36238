"""Communication delay profiles T(t) and their check against Assumption 1.

Eqs. (BoundofDelay), (BoundofDelaysderivative): 0 ≤ T_i(t) ≤ h_i and |Ṫ_i(t)| ≤ d_i < 1.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import check_trace, read_two_column_csv
from .signals import PiecewiseSignal


@dataclass(frozen=True, kw_only=True)
class DelayBounds:
    """Measured bounds of a delay profile over ``[0, horizon]``.

    ``h`` = max T, ``d`` = max |Ṫ|, ``t_min`` = min T; ``h_global`` and ``d_global`` are
    bounds valid for all t ≥ 0 (for sinusoid sums: offset + Σ|a|, Σ|a ω|).
    """

    h: float
    d: float
    t_min: float
    h_global: float
    d_global: float
    method: str

    def as_dict(self) -> dict:
        return {
            "h": self.h,
            "d": self.d,
            "T_min": self.t_min,
            "h_global_bound": self.h_global,
            "d_global_bound": self.d_global,
            "method": self.method,
        }


class DelayProfile:
    """Base class: a delay T(t) ≥ 0 with derivatives, vectorised in t, evaluated through its
    :class:`~cac_design.spec.signals.PiecewiseSignal` (the same numbers the compiled engine uses)."""

    kind: str = ""
    #: set by each profile's ``__post_init__`` (declared on this plain class: no dataclass field)
    _signal: PiecewiseSignal

    def signal(self) -> PiecewiseSignal:
        """T(t) as a piecewise signal (chosen by t itself, no reference time)."""
        return self._signal

    def eval3(self, t):
        """(T, Ṫ, T̈) at t."""
        return self._signal.eval(t)

    def value(self, t):
        return self._signal.value(t)

    def rate(self, t):
        return self._signal.eval(t)[1]

    def rate2(self, t):
        return self._signal.eval(t)[2]

    def bounds(self, horizon: float) -> DelayBounds:  # pragma: no cover - abstract
        raise NotImplementedError

    def check(self, horizon: float, field_name: str) -> DelayBounds:
        """Measure h, d on ``[0, horizon]`` and enforce Assumption 1: 0 ≤ T ≤ h and |Ṫ| ≤ d < 1.

        Raises
        ------
        InputError
            naming ``field_name`` when T < 0 somewhere (non-causal channel) or d ≥ 1
            (the delayed time t − T(t) would stop advancing or run backwards).
        """
        b = self.bounds(horizon)
        if b.t_min < -1e-12:
            raise InputError(field_name, round(b.t_min, 6), "delay must satisfy T(t) >= 0 (Assumption 1)")
        if b.d >= 1.0:
            raise InputError(field_name, round(b.d, 6), "delay rate must satisfy max|dT/dt| = d < 1 (Assumption 1)")
        return b


class _SinusoidArrays:
    """The arrays :class:`SinusoidDelay` derives from its fields (declared on a plain class: no dataclass fields)."""

    _a: np.ndarray  # amplitudes
    _w: np.ndarray  # frequencies
    _p: np.ndarray  # phases


@dataclass(frozen=True, kw_only=True)
class SinusoidDelay(DelayProfile, _SinusoidArrays):
    """T(t) = offset + Σ_k a_k sin(ω_k t + φ_k); with no terms, a constant delay.

    The paper's profiles are ``paper_master()`` (T_m = 0.3 + 0.2 sin 2t + 0.1 sin 5t) and
    ``paper_slave()`` (T_s = 0.8 + 0.3 sin 1.5t + 0.1 sin 5t).
    """

    offset: float
    amplitudes: tuple[float, ...] = ()
    frequencies: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()
    kind: str = field(default="sinusoids", init=False)

    def __post_init__(self):
        if not (len(self.amplitudes) == len(self.frequencies) == len(self.phases)):
            raise InputError(
                "delays.amplitudes",
                (len(self.amplitudes), len(self.frequencies), len(self.phases)),
                "amplitudes, frequencies and phases must have the same length",
            )
        object.__setattr__(self, "_a", np.asarray(self.amplitudes, float))
        object.__setattr__(self, "_w", np.asarray(self.frequencies, float))
        object.__setattr__(self, "_p", np.asarray(self.phases, float))
        sins = list(zip(self.amplitudes, self.frequencies, self.phases))
        object.__setattr__(self, "_signal", PiecewiseSignal.build([(-np.inf, 0.0, (self.offset,), sins)]))

    def _deriv(self, t, k: int):
        """k-th derivative of T at t (k = 0 … 3) straight from the sinusoids."""
        arg = np.multiply.outer(np.asarray(t, float), self._w) + self._p
        trig = (np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x))[k % 4]
        return (self.offset if k == 0 else 0.0) + trig(arg) @ (self._a * self._w**k)

    def bounds(self, horizon: float) -> DelayBounds:
        """Dense evaluation (≥ 40 points per shortest period), then Newton's method on every grid extremum."""
        return _sinusoid_bounds(self, float(horizon))

    def to_dict(self) -> dict:
        if not self.amplitudes:
            return {"kind": "constant", "value": self.offset}
        return {
            "kind": "sinusoids",
            "offset": self.offset,
            "amplitudes": list(self.amplitudes),
            "frequencies": list(self.frequencies),
            "phases": list(self.phases),
        }


@functools.lru_cache(maxsize=256)
def _sinusoid_bounds(d: SinusoidDelay, horizon: float) -> DelayBounds:
    h_glob = d.offset + float(np.abs(d._a).sum())
    d_glob = float(np.abs(d._a * d._w).sum())
    if d._a.size == 0:
        return DelayBounds(h=d.offset, d=0.0, t_min=d.offset, h_global=h_glob, d_global=0.0, method="constant")
    wmax = float(np.abs(d._w).max()) or 1.0
    n = int(np.ceil(horizon * wmax / (2 * np.pi) * 40)) + 41
    tg = np.linspace(0.0, horizon, n)

    def extreme(k: int, sign: float) -> float:
        """max over [0, horizon] of sign·T^(k): grid maxima refined by Newton on the derivative, kept in their cell."""
        y = sign * d._deriv(tg, k)
        best = float(y.max())
        i = np.where((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1
        if i.size:
            lo, hi, t = tg[i - 1], tg[i + 1], tg[i].copy()
            for _ in range(30):
                num, den = d._deriv(t, k + 1), d._deriv(t, k + 2)
                step = np.divide(num, den, out=np.zeros_like(num), where=den != 0)
                t = np.clip(t - step, lo, hi)
                if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(t))):
                    break
            best = max(best, float((sign * d._deriv(t, k)).max()))
        return sign * best

    return DelayBounds(
        h=extreme(0, 1.0),
        d=max(extreme(1, 1.0), -extreme(1, -1.0)),
        t_min=extreme(0, -1.0),
        h_global=h_glob,
        d_global=d_glob,
        method="dense grid + Newton refinement of every extremum",
    )


def paper_master() -> SinusoidDelay:
    """T_m(t) = 0.3 + 0.2 sin 2t + 0.1 sin 5t (Section Simulations)."""
    return SinusoidDelay(offset=0.3, amplitudes=(0.2, 0.1), frequencies=(2.0, 5.0), phases=(0.0, 0.0))


def paper_slave() -> SinusoidDelay:
    """T_s(t) = 0.8 + 0.3 sin 1.5t + 0.1 sin 5t (Section Simulations)."""
    return SinusoidDelay(offset=0.8, amplitudes=(0.3, 0.1), frequencies=(1.5, 5.0), phases=(0.0, 0.0))


class _RecordedTrace:
    """What :class:`RecordedDelay` derives from its samples (declared on a plain class: no dataclass fields)."""

    _pp: Any  # the PCHIP interpolant (scipy.interpolate.PchipInterpolator)
    _t: np.ndarray  # the sample times, checked


@dataclass(frozen=True, kw_only=True)
class RecordedDelay(DelayProfile, _RecordedTrace):
    """A recorded delay trace (CSV with columns t, T) interpolated by a monotone cubic (PCHIP).

    PCHIP is C¹, never overshoots the data (so 0 ≤ T ≤ max data holds for the interpolant) and
    its derivative is a quadratic per interval, so h and d are measured exactly. Outside the
    recorded span the end values are held (Ṫ = 0).
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    source: str = ""
    kind: str = field(default="recorded", init=False)

    def __post_init__(self):
        t, v = check_trace(self.times, self.values, "delays.file", self.source, "delay values")
        from scipy.interpolate import PchipInterpolator

        pp = PchipInterpolator(t, v, extrapolate=True)
        object.__setattr__(self, "_pp", pp)
        object.__setattr__(self, "_t", t)
        # held before the first and after the last sample (Ṫ = 0 there)
        pieces = [(-np.inf, t[0], (v[0],), [])]
        pieces += [(t[k], t[k], tuple(pp.c[::-1, k]), []) for k in range(t.size - 1)]
        pieces.append((t[-1], t[-1], (v[-1],), []))
        object.__setattr__(self, "_signal", PiecewiseSignal.build(pieces))

    def bounds(self, horizon: float) -> DelayBounds:
        t = self._t
        v = np.asarray(self.values, float)
        h = float(v.max())
        tmin = float(v.min())
        # |Ṫ| on each interval: quadratic, extremum at the ends or at the vertex
        c = self._pp.c  # (4, m): T = c0 s^3 + c1 s^2 + c2 s + c3
        a3, a2, a1 = c[0], c[1], c[2]
        dx = np.diff(t)
        cand = [np.abs(a1), np.abs(3 * a3 * dx**2 + 2 * a2 * dx + a1)]
        with np.errstate(divide="ignore", invalid="ignore"):
            sv = np.where(a3 != 0, -a2 / (3 * a3), -1.0)
        ok = (sv > 0) & (sv < dx)
        cand.append(np.where(ok, np.abs(3 * a3 * sv**2 + 2 * a2 * sv + a1), 0.0))
        d = float(np.max(np.concatenate(cand)))
        return DelayBounds(h=h, d=d, t_min=tmin, h_global=h, d_global=d, method="exact per PCHIP interval")

    def to_dict(self) -> dict:
        return {"kind": "recorded", "file": self.source}


def load_delay_csv(path: str | Path, field_name: str = "delays.file") -> RecordedDelay:
    """Read a CSV of (t, T) rows (an optional header line is skipped)."""
    ts, vs = read_two_column_csv(path, field_name)
    return RecordedDelay(times=ts, values=vs, source=str(path))

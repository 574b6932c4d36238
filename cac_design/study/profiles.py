"""Admissible delay profiles: random smooth ones, resampled recorded traces, and the search family of worst cases.

Every profile returned here satisfies Assumption 1 inside a given box on the horizon [0, H]::

    floor ≤ T(t) ≤ h,   |Ṫ(t)| ≤ d < 1,        eqs. (BoundofDelay), (BoundofDelaysderivative)

*by construction and by measurement*: a raw shape is drawn, its exact bounds on [0, H] are measured
(:meth:`~cac_design.spec.delays.SinusoidDelay.bounds`: dense grid and Newton refinement of every extremum;
:meth:`~cac_design.spec.delays.RecordedDelay.bounds`: exact per PCHIP interval), and an affine map
T = c + s·g fits it into the box.  Both measurements are affine-equivariant, so the fitted profile's
bounds are the raw ones mapped (up to rounding, which :data:`SAFETY` absorbs), and the fitted profile is
measured once more before it is returned.

- :func:`harmonic_delay` — T = c + s Σ_k w_k sin(ω_k t + φ_k), a smooth (analytic) profile; a
  :class:`~cac_design.spec.scenario.DelaySpec` of kind ``sinusoids`` replays it exactly.
- :func:`random_smooth_delay` — such a profile with random frequencies (log-uniform in a band), phases,
  weights, amplitude and level.
- :func:`resample_trace` — a window of a recorded trace (mirror-tiled when shorter than the horizon),
  scaled into the box only where it leaves it.
- :class:`HarmonicFamily` — the parameterisation of the worst-case search: a point of the unit cube
  [0, 1]^dim ↦ one admissible harmonic profile per channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..spec.delays import DelayBounds, RecordedDelay, SinusoidDelay

#: relative margin kept inside the box, so that rounding in the affine fit never crosses h or d
SAFETY = 1e-9
#: default band of the delay's variation (rad/s): network delays drift slowly (0.2 rad/s ≈ a 30 s period)
#: and jitter up to ~1.6 Hz; the paper's profiles use 1.5, 2 and 5 rad/s
OMEGA_BAND = (0.2, 10.0)


@dataclass(frozen=True, kw_only=True)
class DelayBox:
    """The admissible set of one channel: floor ≤ T ≤ h and |Ṫ| ≤ d on the horizon (Assumption 1).

    Examples
    --------
    >>> DelayBox(h=0.6, d=0.9).contains(SinusoidDelay(offset=0.3, amplitudes=(0.2,), frequencies=(2.0,),
    ...                                                phases=(0.0,)).bounds(20.0))
    True
    >>> DelayBox(h=0.6, d=1.0)
    Traceback (most recent call last):
    ...
    cac_design.errors.InputError: d: must lie in [0, 1) (Assumption 1) (got 1.0)
    """

    h: float
    d: float
    floor: float = 0.0

    def __post_init__(self) -> None:
        for name in ("h", "d", "floor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(name, v, "must be a finite number")
            object.__setattr__(self, name, float(v))
        if not self.h > 0:
            raise InputError("h", self.h, "must be > 0")
        if not 0.0 <= self.d < 1.0:
            raise InputError("d", self.d, "must lie in [0, 1) (Assumption 1)")
        if not 0.0 <= self.floor < self.h:
            raise InputError("floor", self.floor, f"must lie in [0, h = {self.h:g})")

    def contains(self, b: DelayBounds) -> bool:
        """Whether measured bounds lie in the box."""
        return b.h <= self.h and b.d <= self.d and b.t_min >= self.floor


def default_bounds(b: DelayBounds) -> tuple[float, float]:
    """(h, d) of a scenario's delay as a box: its bounds valid for all t (as the LMI takes them by default;
    for Scenario A the paper's 0.6, 0.9 and 1.2, 0.95), the rate measured on the horizon where the global
    bound of a sum of sinusoids reaches 1.

    Examples
    --------
    >>> from cac_design.spec.delays import paper_slave
    >>> [round(v, 12) for v in default_bounds(paper_slave().bounds(20.0))]
    [1.2, 0.95]
    """
    d = b.d_global if b.d_global < 1.0 else b.d
    return float(b.h_global), float(d)


def _inner(box: DelayBox) -> tuple[float, float]:
    """The box's value range shrunk by :data:`SAFETY` at both ends."""
    m = SAFETY * (box.h - box.floor)
    return box.floor + m, box.h - m


def _fit(
    shape_lo: float, shape_hi: float, shape_rate: float, box: DelayBox, fill: float, level: float
) -> tuple[float, float]:
    """Scale s and offset c of T = c + s·g: s = fill × the largest scale the box allows, c at ``level`` in its range."""
    bot, top = _inner(box)
    span = shape_hi - shape_lo
    s_max = math.inf
    if span > 0:
        s_max = (top - bot) / span
    if shape_rate > 0:
        s_max = min(s_max, box.d * (1.0 - SAFETY) / shape_rate)
    s = 0.0 if not math.isfinite(s_max) else fill * s_max
    lo = bot - s * shape_lo
    hi = top - s * shape_hi
    c = lo + level * max(hi - lo, 0.0)
    return s, c


def harmonic_delay(
    box: DelayBox, horizon: float, *, frequencies, phases, weights, fill: float = 1.0, level: float = 0.5
) -> SinusoidDelay:
    """The admissible profile T = c + s Σ_k w_k sin(ω_k t + φ_k) of a shape, fitted into ``box`` on [0, horizon].

    Parameters
    ----------
    box
        The admissible set (h, d, floor).
    horizon
        H (s): the bounds are those measured on [0, H].
    frequencies, phases, weights
        ω_k (rad/s), φ_k (rad) and w_k of the shape g.
    fill
        s as a fraction of the largest scale the box allows, in [0, 1]: 1 makes T span [floor, h] or
        reach the rate d (whichever binds first); 0 gives a constant delay.
    level
        Where the profile sits in the room left by its variation, in [0, 1] (1: its maximum touches h).

    Returns
    -------
    SinusoidDelay
        Measured inside the box.

    Examples
    --------
    >>> box = DelayBox(h=1.2, d=0.95)
    >>> T = harmonic_delay(box, 20.0, frequencies=(1.5, 5.0), phases=(0.0, 0.0), weights=(0.3, 0.1))
    >>> b = T.bounds(20.0)
    >>> box.contains(b), round(b.d, 6)            # the rate binds: |dT/dt| reaches d
    (True, 0.95)
    >>> T0 = harmonic_delay(box, 20.0, frequencies=(1.0,), phases=(0.0,), weights=(1.0,), fill=0.0, level=1.0)
    >>> round(T0.offset, 6), T0.amplitudes                 # fill 0: the constant delay T = h
    (1.2, ())
    """
    if not 0.0 <= fill <= 1.0:
        raise InputError("fill", fill, "must lie in [0, 1]")
    if not 0.0 <= level <= 1.0:
        raise InputError("level", level, "must lie in [0, 1]")
    terms = [(float(a), float(o), float(p)) for a, o, p in zip(weights, frequencies, phases) if a != 0.0]
    w, om, ph = (tuple(x) for x in zip(*terms)) if terms else ((), (), ())
    raw = SinusoidDelay(offset=0.0, amplitudes=w, frequencies=om, phases=ph)
    b = raw.bounds(horizon)
    s, c = _fit(b.t_min, b.h, b.d, box, fill, level)
    if not w or s * max(abs(a) for a in w) < 1e-12 * box.h:
        # a constant delay: a variation below 1e-12 h is none (and zero or denormal amplitudes would make the
        # Newton steps of the bounds 0/0)
        prof = SinusoidDelay(offset=c)
    else:
        prof = SinusoidDelay(offset=c, amplitudes=tuple(s * a for a in w), frequencies=om, phases=ph)
    _check_inside(prof.bounds(horizon), box, "harmonic profile")
    return prof


def _check_inside(b: DelayBounds, box: DelayBox, what: str) -> None:
    # A miss here would be a defect of the fit (not of the input): the margin SAFETY absorbs rounding.
    if not box.contains(b):
        raise AssertionError(f"{what} left its box: T in [{b.t_min!r}, {b.h!r}], |dT/dt| <= {b.d!r} vs {box}")


def random_smooth_delay(
    rng: np.random.Generator,
    box: DelayBox,
    horizon: float,
    *,
    harmonics: int = 3,
    band: tuple[float, float] = OMEGA_BAND,
) -> SinusoidDelay:
    """A random smooth admissible delay: ``harmonics`` sinusoids, frequencies log-uniform in ``band``.

    Phases are uniform in [0, 2π), weights uniform in [0, 1], the fill (amplitude as a fraction of the
    largest the box allows) and the level uniform in [0, 1]: every admissible amplitude and level of the
    drawn shape is equally likely, from a constant delay to one that spans the box or reaches the rate d.

    Examples
    --------
    >>> import numpy as np
    >>> box = DelayBox(h=0.6, d=0.9)
    >>> T = random_smooth_delay(np.random.default_rng(7), box, 20.0)
    >>> box.contains(T.bounds(20.0)), len(T.frequencies)
    (True, 3)
    """
    lo, hi = band
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise InputError("band", band, "must be 0 < low <= high (rad/s)")
    om = np.exp(rng.uniform(math.log(lo), math.log(hi), harmonics))
    ph = rng.uniform(0.0, 2 * math.pi, harmonics)
    w = rng.uniform(0.0, 1.0, harmonics)
    fill, level = rng.uniform(0.0, 1.0, 2)
    return harmonic_delay(
        box, horizon, frequencies=tuple(om), phases=tuple(ph), weights=tuple(w), fill=float(fill), level=float(level)
    )


# ------------------------------------------------------------------------------------------------
# recorded traces


@dataclass(frozen=True, kw_only=True)
class Resampled:
    """A window of a recorded trace: where it was taken and how it was fitted (for the run's table)."""

    profile: RecordedDelay
    start: float  # s, in the (mirror-tiled) trace's own time
    scale: float  # s of the fit (1: the window was inside the box as recorded)
    shift: float  # added to the scaled values


def _mirror_tile(t: np.ndarray, v: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """The trace continued by reflection (forwards, backwards, …) until it spans ``length`` beyond its start.

    Reflection keeps the values continuous at every join; the joins are extrema of the tiled data, where
    PCHIP sets the slope to 0, so the interpolant stays C¹.
    """
    tt, vv = [t], [v]
    end, forward = t[-1], False
    while end - t[0] < length:
        seg_t = (t[-1] - t[::-1])[1:] if not forward else (t - t[0])[1:]
        seg_v = v[::-1][1:] if not forward else v[1:]
        tt.append(end + seg_t)
        vv.append(seg_v)
        end = tt[-1][-1]
        forward = not forward
    return np.concatenate(tt), np.concatenate(vv)


def resample_trace(
    rng: np.random.Generator, times, values, box: DelayBox, horizon: float, *, source: str = ""
) -> Resampled:
    """A random window of length ``horizon`` of a recorded delay trace, fitted into ``box`` where needed.

    The window starts at a knot of the recording drawn uniformly (any but the last); where the recording
    ends before the window does, it continues by reflection (forwards, backwards, …), which keeps it
    continuous.  Its times are shifted to start at 0.  If the window
    leaves the box (PCHIP's exact bounds), its variation about its minimum is scaled by the largest
    s ≤ 1 that fits the rate d and the room h − floor, and the whole window shifted by the least amount
    that brings it inside; ``scale`` and ``shift`` record what was done (1 and 0 when nothing).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 8.0, 81)
    >>> rec = resample_trace(np.random.default_rng(1), t, 0.3 + 0.2 * np.sin(t), DelayBox(h=0.6, d=0.9), 20.0)
    >>> float(rec.profile.times[0]), bool(rec.profile.times[-1] >= 20.0), rec.scale
    (0.0, True, 1.0)
    """
    t = np.asarray(times, float)
    v = np.asarray(values, float)
    if t.ndim != 1 or t.size < 2 or t.size != v.size or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(v)):
        raise InputError("trace", source or "trace", "needs >= 2 rows of finite (t, T) with increasing t")
    tt, vv = _mirror_tile(t, v, horizon + (t[-1] - t[0]))
    k = int(rng.integers(t.size - 1))  # the tiling spans the recording plus a horizon: every window is whole
    j = min(int(np.searchsorted(tt, tt[k] + horizon, side="left")), tt.size - 1)
    while j < tt.size - 1 and tt[j] - tt[k] < horizon:  # the shifted window covers [0, horizon] despite rounding
        j += 1
    wt, wv = tt[k : j + 1] - tt[k], vv[k : j + 1].copy()
    prof, scale, shift = fit_trace(wt, wv, box, horizon, source=source)
    return Resampled(profile=prof, start=float(tt[k]), scale=scale, shift=shift)


def fit_trace(times, values, box: DelayBox, horizon: float, *, source: str = "") -> tuple[RecordedDelay, float, float]:
    """A recorded trace as a :class:`RecordedDelay` inside ``box``: (profile, scale, shift).

    Unchanged (scale 1, shift 0) when its exact PCHIP bounds lie in the box; otherwise its variation about
    its minimum is scaled by the largest s ≤ 1 that fits the rate d and the room h − floor, and the trace
    shifted by the least amount that brings it inside (PCHIP commutes with this affine map, so the bounds
    map exactly).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 20.0, 2001)
    >>> prof, s, c = fit_trace(t, 0.6 + 0.6 * np.sin(3 * t), DelayBox(h=1.0, d=0.9), 20.0)
    >>> b = prof.bounds(20.0)
    >>> b.h <= 1.0 and b.d <= 0.9 and b.t_min >= 0.0, round(s, 3)      # the rate binds: 0.9 / 1.8
    (True, 0.5)
    """
    wt = tuple(float(x) for x in times)
    wv = np.asarray(values, float)
    raw = RecordedDelay(times=wt, values=tuple(float(x) for x in wv), source=source)
    b = raw.bounds(horizon)
    scale, shift = 1.0, 0.0
    if box.contains(b):
        return raw, scale, shift
    bot, top = _inner(box)
    span = b.h - b.t_min
    if span > top - bot:
        scale = (top - bot) / span
    if b.d * scale > box.d * (1.0 - SAFETY):
        scale = box.d * (1.0 - SAFETY) / b.d
    new_lo = min(max(b.t_min, bot), top - scale * span)
    shift = new_lo - scale * b.t_min
    prof = RecordedDelay(times=wt, values=tuple(float(x) for x in shift + scale * wv), source=source)
    _check_inside(prof.bounds(horizon), box, "recorded trace")
    return prof, float(scale), float(shift)


# ------------------------------------------------------------------------------------------------
# the worst-case search's parameterisation


@dataclass(frozen=True, kw_only=True)
class HarmonicFamily:
    """Admissible harmonic profiles of one channel as a function of a point of the unit cube.

    Coordinates (each in [0, 1]): level, fill, then per harmonic k the frequency (log-scale in ``band``)
    and the phase (× 2π), and for k ≥ 2 the weight relative to the first harmonic's (the first weight
    is 1; a sign is a phase).  ``dim = 2 + 2K + (K − 1)``.  fill = 0 gives the constant delay at the
    level's value; level = fill = 1 gives profiles that touch h.  Every point maps to an admissible
    profile (:func:`harmonic_delay`), so an optimiser can move freely in the cube.

    Examples
    --------
    >>> fam = HarmonicFamily(box=DelayBox(h=1.2, d=0.95), horizon=20.0, harmonics=2)
    >>> fam.dim
    7
    >>> T = fam.profile([1.0, 0.0, 0.5, 0.5, 0.5, 0.5, 0.5])   # fill 0: constant delay at the top of the box
    >>> round(T.offset, 6), T.amplitudes
    (1.2, ())
    """

    box: DelayBox
    horizon: float
    harmonics: int = 2
    band: tuple[float, float] = OMEGA_BAND

    def __post_init__(self) -> None:
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, int) or self.harmonics < 1:
            raise InputError("harmonics", self.harmonics, "must be an integer >= 1")
        lo, hi = self.band
        if not (0 < lo <= hi and math.isfinite(hi)):
            raise InputError("band", self.band, "must be 0 < low <= high (rad/s)")

    @property
    def dim(self) -> int:
        return 2 + 2 * self.harmonics + (self.harmonics - 1)

    def decode(self, z) -> dict:
        """The profile's parameters at z (clipped into the cube)."""
        z = np.clip(np.asarray(z, float), 0.0, 1.0)
        if z.shape != (self.dim,):
            raise InputError("z", list(np.shape(z)), f"needs {self.dim} coordinates")
        K = self.harmonics
        lo, hi = math.log(self.band[0]), math.log(self.band[1])
        om = tuple(float(math.exp(lo + (hi - lo) * z[2 + 2 * k])) for k in range(K))
        ph = tuple(float(2 * math.pi * z[3 + 2 * k]) for k in range(K))
        w = (1.0,) + tuple(float(x) for x in z[2 + 2 * K :])
        return {"level": float(z[0]), "fill": float(z[1]), "frequencies": om, "phases": ph, "weights": w}

    def profile(self, z) -> SinusoidDelay:
        p = self.decode(z)
        return harmonic_delay(
            self.box,
            self.horizon,
            frequencies=p["frequencies"],
            phases=p["phases"],
            weights=p["weights"],
            fill=p["fill"],
            level=p["level"],
        )

    def constant_top(self) -> np.ndarray:
        """The point of the constant delay T ≡ h (level 1, fill 0)."""
        z = np.full(self.dim, 0.5)
        z[0], z[1] = 1.0, 0.0
        return z


__all__ = [
    "DelayBox",
    "default_bounds",
    "HarmonicFamily",
    "OMEGA_BAND",
    "Resampled",
    "SAFETY",
    "harmonic_delay",
    "fit_trace",
    "random_smooth_delay",
    "resample_trace",
]

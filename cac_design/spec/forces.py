"""The operator's hand force F_h(t) at the master end effector and the slave's environment (free or a stiff wall).

Forces are Cartesian (task space, w = 2 for planar arms); the simulator applies the joint torques
J_mᵀ F_h and J_sᵀ F_e (Section Simulations).  Piecewise profiles expose their breakpoints so that
the integrator steps exactly onto every jump or kink.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import check_trace, read_two_column_csv
from .signals import PiecewiseSignal


class ForceProfile:
    """Base class: F_h(t) = direction · f(t), vectorised in t, evaluated through its
    :class:`~cac_design.spec.signals.PiecewiseSignal` (the same numbers the compiled engine uses).

    ``scalar(t, ref)`` evaluates the scalar profile on the smooth piece that contains ``ref``
    (the midpoint of the current step), so a step ending exactly on a jump uses the left limit;
    without ``ref`` the right-continuous branch is used.
    """

    kind = ""

    def signal(self) -> PiecewiseSignal:
        """f(t) as a piecewise signal with a reference time (see :mod:`.signals`)."""
        sig = self.__dict__.get("_signal")
        if sig is None:
            sig = self._build_signal()
            object.__setattr__(self, "_signal", sig)
        return sig

    def _build_signal(self) -> PiecewiseSignal:  # pragma: no cover - abstract
        raise NotImplementedError

    def scalar(self, t, ref=None):
        return self.signal().value(t, ref)

    def scalar_rate(self, t, ref=None):
        return self.signal().eval(t, ref)[1]

    def breakpoints(self) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True, kw_only=True)
class PulseForce(ForceProfile):
    """Rectangle pulse: ``amplitude`` on [onset, onset + duration), 0 elsewhere (the paper's Fig. fhy_free)."""

    amplitude: float
    onset: float
    duration: float
    kind: str = field(default="pulse", init=False)

    def __post_init__(self):
        if self.duration <= 0:
            raise InputError("operator.duration", self.duration, "must be > 0")
        if self.onset < 0:
            raise InputError("operator.onset", self.onset, "must be >= 0")

    def _build_signal(self):
        return PiecewiseSignal.build(
            [
                (-np.inf, 0.0, (0.0,), []),
                (self.onset, self.onset, (self.amplitude,), []),
                (self.onset + self.duration, 0.0, (0.0,), []),
            ],
            use_ref=True,
        )

    def breakpoints(self):
        return (self.onset, self.onset + self.duration)


@dataclass(frozen=True, kw_only=True)
class StepForce(ForceProfile):
    """Step of ``amplitude`` at ``onset``."""

    amplitude: float
    onset: float = 0.0
    kind: str = field(default="step", init=False)

    def _build_signal(self):
        return PiecewiseSignal.build(
            [(-np.inf, 0.0, (0.0,), []), (self.onset, self.onset, (self.amplitude,), [])], use_ref=True
        )

    def breakpoints(self):
        return (self.onset,)


@dataclass(frozen=True, kw_only=True)
class RampForce(ForceProfile):
    """Linear rise from 0 at ``onset`` to ``amplitude`` at ``onset + rise_time``, then held."""

    amplitude: float
    onset: float = 0.0
    rise_time: float = 1.0
    kind: str = field(default="ramp", init=False)

    def __post_init__(self):
        if self.rise_time <= 0:
            raise InputError("operator.rise_time", self.rise_time, "must be > 0")

    def _build_signal(self):
        return PiecewiseSignal.build(
            [
                (-np.inf, 0.0, (0.0,), []),
                (self.onset, self.onset, (0.0, self.amplitude / self.rise_time), []),
                (self.onset + self.rise_time, 0.0, (self.amplitude,), []),
            ],
            use_ref=True,
        )

    def breakpoints(self):
        return (self.onset, self.onset + self.rise_time)


@dataclass(frozen=True, kw_only=True)
class SineForce(ForceProfile):
    """amplitude · sin(2π frequency (t − onset) + phase) for t ≥ onset, 0 before."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    onset: float = 0.0
    kind: str = field(default="sine", init=False)

    def _build_signal(self):
        w = 2 * np.pi * self.frequency
        return PiecewiseSignal.build(
            [(-np.inf, 0.0, (0.0,), []), (self.onset, self.onset, (0.0,), [(self.amplitude, w, self.phase)])],
            use_ref=True,
        )

    def breakpoints(self):
        return (self.onset,) if self.onset > 0 or self.phase != 0 else ()


@dataclass(frozen=True, kw_only=True)
class RecordedForce(ForceProfile):
    """Recorded scalar force (CSV of t, F) interpolated by PCHIP (C¹, no overshoot); 0 outside the record."""

    times: tuple[float, ...]
    values: tuple[float, ...]
    source: str = ""
    kind: str = field(default="recorded", init=False)

    def __post_init__(self):
        t, v = check_trace(self.times, self.values, "operator.file", self.source, "force values")
        from scipy.interpolate import PchipInterpolator

        pp = PchipInterpolator(t, v, extrapolate=False)
        object.__setattr__(self, "_pp", pp)
        pieces = [(-np.inf, 0.0, (0.0,), [])]
        pieces += [(t[k], t[k], tuple(pp.c[::-1, k]), []) for k in range(t.size - 1)]
        pieces.append((t[-1], 0.0, (0.0,), []))  # 0 outside the record
        object.__setattr__(self, "_signal", PiecewiseSignal.build(pieces, use_ref=True))

    def breakpoints(self):
        return (float(self.times[0]), float(self.times[-1]))


def load_force_csv(path: str | Path) -> RecordedForce:
    """Read a CSV of (t, F) rows; an optional header line is skipped."""
    ts, vs = read_two_column_csv(path, "operator.file")
    return RecordedForce(times=ts, values=vs, source=str(path))


@dataclass(frozen=True, kw_only=True)
class Wall:
    """A stiff wall: F_e = −stiffness · (x_axis − position) along ``axis`` when the slave's end effector is beyond it.

    Scenario B: ``position`` = 0.6 m, ``stiffness`` = 10⁴ N/m, axis y.  The contact switch is a
    located event (the integrator steps exactly onto y = position), so the right-hand side is
    smooth inside every step.
    """

    position: float = 0.6
    stiffness: float = 1.0e4
    axis: int = 1

    def __post_init__(self):
        if self.stiffness < 0:
            raise InputError("environment.stiffness", self.stiffness, "must be >= 0")
        if self.axis not in (0, 1):
            raise InputError("environment.axis", self.axis, "must be 'x' or 'y'")

"""The free gains of a design: which of the proposed controller's gains move, their bounds and log scaling.

A design vector is a point u of the unit cube [0, 1]^d; gain k is g_k = lo_k (hi_k / lo_k)^u_k (log
scaling: the gains span decades, and a relative step is what matters for the loop).  The gains are those
of eqs. (taum)/(taus), (eta_m)/(eta_s), (updatelaw_m) and (update_lambda): K_i (scalar, K_i = k_i I, or per
joint), λ_i, Γ_i = γ_i I and μ_i0.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import Scenario

#: default bounds of each gain as factors of its initial value (both sides): K a decade each way, λ from 1/25 to
#: 4 times (0.02 to 2 around the paper's 0.5: beyond 2 the LMI fails at any K for the paper's delay bounds, whose
#: sum 1.8 must stay below 1/λ), γ two decades each way, μ0 from 1/20 to 20 times
DEFAULT_RANGE: dict[str, tuple[float, float]] = {
    "K": (0.1, 10.0),
    "lam": (0.04, 4.0),
    "gamma": (0.01, 100.0),
    "mu0": (0.05, 20.0),
}
#: the initial values the ranges apply to when none are given (the paper's gains, DESIGN.md's Γ and μ0)
PAPER_GAINS = {"K": 100.0, "lam": 0.5, "gamma": 1.0, "mu0": 1.0}
#: the gains free by default (each on both sides)
DEFAULT_FREE = ("K", "lam", "gamma", "mu0")
_SIDES = {"m": "master", "s": "slave"}


@dataclass(frozen=True, kw_only=True)
class FreeGain:
    """One free gain: ``name`` (``K_m``, ``K_s2``, ``lam_m``, ``gamma_s``, ``mu0_m``), its bounds and scaling."""

    name: str
    gain: str
    side: str
    joint: int | None
    lo: float
    hi: float
    log: bool = True

    def value(self, u: float) -> float:
        """The gain at coordinate u, rounded to 12 significant digits (so that the initial gains map back to
        themselves exactly and a designed scenario file reads cleanly)."""
        u = min(max(float(u), 0.0), 1.0)
        v = self.lo * (self.hi / self.lo) ** u if self.log else self.lo + (self.hi - self.lo) * u
        return float(f"{min(max(v, self.lo), self.hi):.12g}")

    def unit(self, v: float) -> float:
        v = min(max(float(v), self.lo), self.hi)
        if self.log:
            return math.log(v / self.lo) / math.log(self.hi / self.lo)
        return (v - self.lo) / (self.hi - self.lo)


def _bounds_of(gain: str, name: str, bounds: Mapping[str, tuple[float, float]], initial: float) -> tuple[float, float]:
    if name in bounds or gain in bounds:
        lo, hi = bounds.get(name, bounds.get(gain))  # type: ignore[misc]
    else:
        lo, hi = (initial * f for f in DEFAULT_RANGE[gain])
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise InputError(f"bounds.{name}", [lo, hi], "must be 0 < low < high")
    return float(lo), float(hi)


def _value(sc: Scenario, gain: str, side: str, joint: int | None) -> float:
    """A scenario's value of one gain (Γ = γ I read as its smallest entry when given per parameter)."""
    gains = getattr(sc.cac, _SIDES[side])
    v: Any = {"K": gains.K, "lam": gains.lam, "gamma": gains.Gamma, "mu0": gains.mu0}[gain]
    if isinstance(v, tuple):
        v = v[(joint - 1) if (joint is not None and len(v) > 1) else 0] if gain == "K" else min(v)
    return float(v)


@dataclass(frozen=True, kw_only=True)
class GainSpace:
    """The free gains, in order (the coordinates of a design vector).

    Examples
    --------
    >>> sp = GainSpace.of(("K", "lam"), dof=2)
    >>> sp.names
    ('K_m', 'K_s', 'lam_m', 'lam_s')
    >>> [round(v, 6) for v in sp.values(sp.unit({"K_m": 100.0, "K_s": 100.0, "lam_m": 0.5, "lam_s": 0.5}))]
    [100.0, 100.0, 0.5, 0.5]
    """

    gains: tuple[FreeGain, ...]

    @classmethod
    def of(
        cls,
        free: Sequence[str] = DEFAULT_FREE,
        *,
        dof: int,
        per_joint: bool = False,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        initial: Scenario | None = None,
    ) -> GainSpace:
        """Free gains from names: a gain (``K``, ``lam``, ``gamma``, ``mu0``: both sides) or ``gain_side``
        (``K_m``, ``lam_s``); K per joint (``K_m1``…) with ``per_joint``.  ``bounds`` by gain or by name
        (absolute); the others are :data:`DEFAULT_RANGE` times the ``initial`` scenario's value of the gain (the
        paper's gains without one)."""
        bnd = dict(bounds or {})
        out: list[FreeGain] = []
        for item in free:
            gain, _, side = item.partition("_")
            if gain not in DEFAULT_RANGE:
                raise InputError("free", item, f"unknown gain (allowed: {', '.join(DEFAULT_RANGE)}, with _m or _s)")
            if side not in ("", "m", "s"):
                raise InputError("free", item, "the side must be _m (master) or _s (slave)")
            for s in (side,) if side else ("m", "s"):
                joints: Sequence[int | None] = range(1, dof + 1) if (gain == "K" and per_joint) else (None,)
                for j in joints:
                    name = f"{gain}_{s}" + (str(j) if j is not None else "")
                    v0 = PAPER_GAINS[gain] if initial is None else _value(initial, gain, s, j)
                    lo, hi = _bounds_of(gain, name, bnd, v0)
                    out.append(FreeGain(name=name, gain=gain, side=s, joint=j, lo=lo, hi=hi))
        names = [g.name for g in out]
        if len(set(names)) != len(names):
            raise InputError("free", list(free), "names a gain twice")
        if not out:
            raise InputError("free", list(free), "no free gain")
        return cls(gains=tuple(out))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    @property
    def dim(self) -> int:
        return len(self.gains)

    def values(self, u: Sequence[float]) -> list[float]:
        return [g.value(x) for g, x in zip(self.gains, u)]

    def unit(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([g.unit(values[g.name]) for g in self.gains])

    def read(self, sc: Scenario) -> dict[str, float]:
        """The scenario's current value of every free gain (a per-joint K from a scalar or a tuple)."""
        return {g.name: _value(sc, g.gain, g.side, g.joint) for g in self.gains}

    def apply(self, sc: Scenario, u: Sequence[float]) -> Scenario:
        """The scenario with the gains of the design vector u (other gains as they were)."""
        vals = dict(zip(self.names, self.values(u)))
        cac = sc.cac
        for s, side in _SIDES.items():
            g = getattr(cac, side)
            repl: dict[str, Any] = {}
            per = [x for x in self.gains if x.side == s and x.gain == "K" and x.joint is not None]
            if per:
                n = max(x.joint for x in per if x.joint is not None)
                old = g.K if isinstance(g.K, tuple) else (g.K,) * n
                repl["K"] = tuple(vals.get(f"K_{s}{j + 1}", old[j] if len(old) > 1 else old[0]) for j in range(n))
            elif f"K_{s}" in vals:
                repl["K"] = vals[f"K_{s}"]
            for key, field_ in (("lam", "lam"), ("gamma", "Gamma"), ("mu0", "mu0")):
                if f"{key}_{s}" in vals:
                    repl[field_] = vals[f"{key}_{s}"]
            if repl:
                cac = dataclasses.replace(cac, **{side: dataclasses.replace(g, **repl)})
        return dataclasses.replace(sc, cac=cac)

    def as_dict(self) -> list[dict[str, Any]]:
        return [{"name": g.name, "bounds": [g.lo, g.hi], "scale": "log" if g.log else "linear"} for g in self.gains]


__all__ = ["DEFAULT_RANGE", "DEFAULT_FREE", "FreeGain", "GainSpace"]

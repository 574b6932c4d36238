"""Scenario settings in words, generated from the settings themselves (so a description cannot drift from them).

The functions read the attributes of :class:`~.scenario.OperatorSpec`, :class:`~.scenario.EnvironmentSpec`
and :class:`~.scenario.Scenario` without importing them.

Examples
--------
>>> from cac_design.spec.scenario import OperatorSpec
>>> operator_phrase(OperatorSpec(amplitude=20.0))
'20 N along y from 2 s to 8 s'
"""

from __future__ import annotations

from typing import Any

_AXES = {(1.0, 0.0): "x", (0.0, 1.0): "y", (1.0, 0.0, 0.0): "x", (0.0, 1.0, 0.0): "y", (0.0, 0.0, 1.0): "z"}


def direction_phrase(direction: tuple[float, ...]) -> str:
    """``"y"`` for the default or an axis, else the vector (``"[0.6, 0.8, 0]"``)."""
    if not direction:
        return "y"
    key = tuple(float(v) for v in direction)
    if key in _AXES:
        return _AXES[key]
    neg = tuple(-v for v in key)
    if neg in _AXES:
        return f"-{_AXES[neg]}"
    return "[" + ", ".join(f"{v:.3g}" for v in key) + "]"


def operator_phrase(op: Any) -> str:
    """The operator force in words: amplitude, direction and when it acts."""
    along = f"{op.amplitude:g} N along {direction_phrase(op.direction)}"
    if op.kind == "pulse":
        return f"{along} from {op.onset:g} s to {op.onset + op.duration:g} s"
    if op.kind == "step":
        return f"{along} from {op.onset:g} s on"
    if op.kind == "ramp":
        return f"{along}, rising over {op.rise_time:g} s from {op.onset:g} s"
    if op.kind == "sine":
        return f"a {op.frequency:g} Hz sine of {along} from {op.onset:g} s"
    if op.kind == "recorded":
        return f"the recorded force of {op.file} along {direction_phrase(op.direction)}"
    return "no operator force"


def environment_phrase(env: Any) -> str:
    """The slave's environment in words: free motion, or the wall's plane and stiffness."""
    if env.kind != "wall":
        return "free motion"
    axis = env.axis if not env.normal else direction_phrase(env.normal)
    plane = f"{axis} = {env.position:g} m" if axis in ("x", "y", "z") else f"nᵀp = {env.position:g} m with n = {axis}"
    return f"a wall at {plane} ({env.stiffness:g} N/m)"


__all__ = ["direction_phrase", "environment_phrase", "operator_phrase"]

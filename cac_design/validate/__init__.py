"""Validation on an independent physics engine: MuJoCo arms driven by the controllers through a delayed channel.

Public API: :func:`validate_mujoco` (scenario → :class:`ValidationResult`).  The pieces:
:mod:`.mjcf` (MuJoCo models from the robot specs), :mod:`.channel` (the time-varying delay channel),
:mod:`.controller` (the controller protocol and the Python reference law), :mod:`.plants` (MuJoCo and
the toolkit's own model as plants), :mod:`.loop` (the sampled-data loop), :mod:`.run` (the comparison).
"""

from .._lazy import attach as _attach

# lazy: importing the package must not import MuJoCo
__getattr__, __dir__, __all__ = _attach(__name__, {"validate_mujoco": ".run", "ValidationResult": ".run"})
del _attach

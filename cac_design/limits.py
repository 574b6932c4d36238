"""Documented limits on every user-controlled size, checked where input enters and before any work.

Each limit is a module-level name with the reason for its value beside it; :data:`LIMITS` lists them for
the README's table (``tests/test_limits.py`` checks that the two agree).  A value beyond a limit raises
:class:`~cac_design.errors.InputError` naming the field and quoting the limit, so the command line exits
with code 2 and one line.  Counts are computed in Python integers (no overflow), and sizes are checked
before anything of that size is allocated.

Examples
--------
>>> from cac_design.limits import MAX_DOF, check_count
>>> check_count("dof", 6, MAX_DOF)
6
>>> try:
...     check_count("dof", 400, MAX_DOF, "joints")
... except Exception as e:
...     print(e)
dof: too many joints (limit 12) (got 400)
"""

from __future__ import annotations

import math
from typing import Any

from .errors import InputError

# ---------------------------------------------------------------------------------------------- files
#: bytes of a robot or scenario TOML file, a URDF file or a batch.json (the largest shipped URDF is 30 kB)
MAX_INPUT_BYTES = 16 * 2**20
#: bytes of a recorded CSV trace (a million rows of two numbers is ~40 MB)
MAX_CSV_BYTES = 128 * 2**20
#: rows of a recorded CSV trace (delay or force): 1000 s sampled at 1 ms
MAX_CSV_ROWS = 1_000_000
#: characters of one CSV field
MAX_CSV_FIELD = 1_000
#: characters of a robot's name (it names files: ROBOT.md, ROBOT.json)
MAX_NAME_LENGTH = 100

# ---------------------------------------------------------------------------------------------- expressions
#: characters of one parameterization expression
MAX_EXPRESSION_LENGTH = 10_000
#: nesting depth of parentheses, signs, powers and function calls in an expression
MAX_EXPRESSION_DEPTH = 64
#: |exponent| of a power; exponents must be numbers (l1^2, sqrt(...) = ^(1/2)), symbolic powers are not linear
MAX_EXPONENT = 16
#: characters of a number literal (digits, point and exponent)
MAX_LITERAL_LENGTH = 40
#: |value| of any constant in an expression, and of its reciprocal when nonzero (literals and folded constants)
MAX_CONSTANT = 1e100
#: entries of a user parameterization theta (a base of the dynamics has at most 10 per joint)
MAX_THETA = 10 * 12

# ---------------------------------------------------------------------------------------------- robots
#: moving joints of a robot (planar links, DH rows, the URDF chain) and n of the LMI: the derivation's cost
#: grows steeply with n (6 planar links: ~8 s; 12: minutes, with progress on stderr)
MAX_DOF = 12
#: <link> plus <joint> elements of a URDF file (off-chain links are locked, but parsed)
MAX_URDF_ELEMENTS = 1_000
#: seconds of one guaranteed bound's branch and bound (derive --bound-seconds; default 10)
MAX_BOUND_SECONDS = 3600.0

# ---------------------------------------------------------------------------------------------- numbers
#: |value| of every number in a robot or scenario file and of every numeric flag (kg, m, s, N, gains ...)
MAX_MAGNITUDE = 1e12
#: smallest value of a strictly positive quantity (a length, mass, gain, delay bound, tolerance, time step)
MIN_POSITIVE = 1e-12

# ---------------------------------------------------------------------------------------------- simulation
#: simulated time, s (about 28 hours)
MAX_HORIZON = 1e5
#: points of any time grid: horizon/output.dt, horizon/metrics_dt, the delay-bound grid, saved traces
MAX_SAMPLES = 1_000_000
#: values of the state histories evaluated on a grid (points x states): 1.6 GB of float64
MAX_GRID_VALUES = 200_000_000
#: integrator.max_steps (each accepted step keeps its dense output in memory)
MAX_STEPS = 5_000_000
#: sinusoids of one delay profile or one searched profile
MAX_HARMONICS = 64
#: |frequency| of a delay sinusoid or a sine force, rad/s (the integrator resolves its period)
MAX_FREQUENCY = 1e4
#: frames of an animation (duration x fps; 20 s of Scenario B at 10 fps is 201)
MAX_FRAMES = 20_000

# ---------------------------------------------------------------------------------------------- sweeps, studies
#: points of an LMI sweep evaluated in closed form (the README's 1000 x 1000 grid; its files hold every point)
MAX_SWEEP_POINTS = 1_000_000
#: points of an LMI sweep that need the SDP (method sdp or both; ~2 ms each)
MAX_SDP_SWEEP_POINTS = 200_000
#: values of one sweep or grid axis (start:stop:num or a list)
MAX_AXIS_POINTS = 1_000_000
#: simulations of a batch (runs x grid points) or a search (restarts + local steps, per map point)
MAX_RUNS = 10_000_000
#: worker processes of a Dask LocalCluster (--jobs, --workers)
MAX_WORKERS = 64

#: every limit: (name, value, what it bounds) in the README's order
LIMITS: tuple[tuple[str, float, str], ...] = (
    ("MAX_INPUT_BYTES", MAX_INPUT_BYTES, "bytes of a robot or scenario TOML, a URDF file, a batch.json"),
    ("MAX_CSV_BYTES", MAX_CSV_BYTES, "bytes of a recorded CSV trace"),
    ("MAX_CSV_ROWS", MAX_CSV_ROWS, "rows of a recorded CSV trace"),
    ("MAX_CSV_FIELD", MAX_CSV_FIELD, "characters of one CSV field"),
    ("MAX_NAME_LENGTH", MAX_NAME_LENGTH, "characters of a robot's name"),
    ("MAX_EXPRESSION_LENGTH", MAX_EXPRESSION_LENGTH, "characters of a parameterization expression"),
    ("MAX_EXPRESSION_DEPTH", MAX_EXPRESSION_DEPTH, "nesting depth of an expression"),
    ("MAX_EXPONENT", MAX_EXPONENT, "|exponent| of a power (exponents are numbers)"),
    ("MAX_LITERAL_LENGTH", MAX_LITERAL_LENGTH, "characters of a number literal in an expression"),
    ("MAX_CONSTANT", MAX_CONSTANT, "|value| (and 1/|value|) of a constant in an expression"),
    ("MAX_THETA", MAX_THETA, "entries of a user parameterization"),
    ("MAX_DOF", MAX_DOF, "joints of a robot, n of the LMI"),
    ("MAX_URDF_ELEMENTS", MAX_URDF_ELEMENTS, "links and joints of a URDF file"),
    ("MAX_BOUND_SECONDS", MAX_BOUND_SECONDS, "time of one bound's branch and bound (s)"),
    ("MAX_MAGNITUDE", MAX_MAGNITUDE, "|value| of a number in a file or a flag"),
    ("MIN_POSITIVE", MIN_POSITIVE, "smallest strictly positive quantity"),
    ("MAX_HORIZON", MAX_HORIZON, "simulated time (s)"),
    ("MAX_SAMPLES", MAX_SAMPLES, "points of a time grid (output, metrics, delay bounds, traces)"),
    ("MAX_GRID_VALUES", MAX_GRID_VALUES, "points x states of the histories on a grid"),
    ("MAX_STEPS", MAX_STEPS, "integrator.max_steps"),
    ("MAX_HARMONICS", MAX_HARMONICS, "sinusoids of a delay profile"),
    ("MAX_FREQUENCY", MAX_FREQUENCY, "|frequency| of a delay sinusoid or sine force (rad/s)"),
    ("MAX_FRAMES", MAX_FRAMES, "frames of an animation"),
    ("MAX_SWEEP_POINTS", MAX_SWEEP_POINTS, "points of a closed-form LMI sweep"),
    ("MAX_SDP_SWEEP_POINTS", MAX_SDP_SWEEP_POINTS, "points of an LMI sweep with the SDP"),
    ("MAX_AXIS_POINTS", MAX_AXIS_POINTS, "values of one sweep or grid axis"),
    ("MAX_RUNS", MAX_RUNS, "simulations of a batch or a search"),
    ("MAX_WORKERS", MAX_WORKERS, "worker processes of a LocalCluster"),
)


def _fmt(limit: float) -> str:
    if isinstance(limit, int):
        return str(limit)
    return f"{limit:g}"


def check_count(field: str, value: Any, limit: int, what: str = "entries", *, minimum: int = 0) -> int:
    """``value`` as an int in [minimum, limit], else an :class:`InputError` naming ``field`` and the limit."""
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            import numpy as np

            if isinstance(value, np.integer):
                value = int(value)
        except ImportError:  # pragma: no cover
            pass
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(field, value, "must be an integer")
    if value < minimum:
        raise InputError(field, value, f"must be >= {minimum}")
    if value > limit:
        raise InputError(field, value, f"too many {what} (limit {_fmt(limit)})")
    return value


def check_number(
    field: str,
    value: Any,
    *,
    positive: bool = False,
    nonneg: bool = False,
    limit: float = MAX_MAGNITUDE,
    smallest: float = MIN_POSITIVE,
) -> float:
    """A finite real ``value`` with |value| <= ``limit`` (and >= ``smallest`` when ``positive``), as a float.

    Examples
    --------
    >>> check_number("mass", 1.5, positive=True)
    1.5
    >>> try:
    ...     check_number("h_m", 1e308)
    ... except Exception as e:
    ...     print(e)
    h_m: must lie within ±1e+12 (got 1e+308)
    """
    if isinstance(value, bool):
        raise InputError(field, value, "must be a number")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field, value, "must be a number") from None
    if not math.isfinite(v):
        raise InputError(field, value, "must be finite")
    if positive and not v > 0:
        raise InputError(field, value, "must be > 0")
    if nonneg and v < 0:
        raise InputError(field, value, "must be >= 0")
    if abs(v) > limit:
        raise InputError(field, value, f"must lie within ±{limit:g}")
    if positive and v < smallest:
        raise InputError(field, value, f"must be >= {smallest:g}")
    return v


def samples(span: float, dt: float) -> int:
    """Points of a uniform grid of step ``dt`` over ``span`` (a Python int; 0 for a non-finite ratio)."""
    r = span / dt
    if not math.isfinite(r):
        return 2**63
    return int(math.floor(r)) + 1


def check_samples(field: str, value: Any, span: float, dt: float, what: str = "samples") -> int:
    """Refuse a grid of step ``dt`` over ``span`` with more than :data:`MAX_SAMPLES` points (names ``field``)."""
    n = samples(span, dt)
    if n > MAX_SAMPLES:
        shown = str(n) if n < 10**9 else f"{n:.3g}"  # exact near the limit: 1000001 is not "1e+06"
        raise InputError(
            field,
            value,
            f"gives {shown} {what} over {span:g} s (limit {MAX_SAMPLES}); use a coarser step or a shorter horizon",
        )
    return n


__all__ = [name for name, _, _ in LIMITS] + ["LIMITS", "check_count", "check_number", "check_samples", "samples"]

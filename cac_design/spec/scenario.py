"""Simulation scenarios: frozen, validated configuration of the delayed master–slave loop (Section Simulations).

Every setting the paper leaves open is chosen here, once, as a field default with its reason in
the field's ``metadata["reason"]`` (collected by :func:`open_choices`).  Scenarios A (free motion)
and B (wall at y = 0.6 m) are the presets :data:`PRESETS`.  Files are TOML:
:func:`load_scenario` reads one, :func:`scenario_to_toml` writes one that reads back identically.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import tomli_w

from ..errors import InputError, did_you_mean
from ..limits import (
    MAX_FREQUENCY,
    MAX_HARMONICS,
    MAX_HORIZON,
    MAX_MAGNITUDE,
    MAX_STEPS,
    MIN_POSITIVE,
    check_count,
    check_samples,
)
from .prose import environment_phrase, operator_phrase
from .robot import RobotSpec, spec_from_dict, spec_to_toml

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from .delays import DelayProfile
    from .forces import ForceProfile

_T = TypeVar("_T")
#: a scenario section's dataclass
_D = TypeVar("_D", bound="DataclassInstance")


def _why(default: _T, reason: str) -> _T:
    return field(default=default, metadata={"reason": reason})


def _pos(name: str, v: float | tuple[float, ...], strict: bool = True) -> None:
    vals = v if isinstance(v, tuple) else (v,)
    for x in vals:
        if not math.isfinite(x) or (x <= 0 if strict else x < 0):
            raise InputError(name, v, "must be > 0" if strict else "must be >= 0")
        if strict and x < MIN_POSITIVE:
            raise InputError(name, v, f"must be >= {MIN_POSITIVE:g}")


def _numbers(obj: DataclassInstance) -> None:
    """Every number of a scenario dataclass (scalars and vectors) finite and within ±MAX_MAGNITUDE.

    One check for every field, so that no NaN or infinity reaches the integrator from any section of a
    scenario (delays, force, wall, initial values, gains, plant, integrator, output).
    """
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        vals = v if isinstance(v, tuple) else (v,)
        for x in vals:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                continue
            if not math.isfinite(x):
                raise InputError(f.name, list(v) if isinstance(v, tuple) else v, "must be finite")
            if abs(x) > MAX_MAGNITUDE:
                raise InputError(f.name, list(v) if isinstance(v, tuple) else v, f"must lie within ±{MAX_MAGNITUDE:g}")


@dataclass(frozen=True, kw_only=True)
class DelaySpec:
    """One channel's delay: ``sinusoids`` T = offset + Σ a sin(ω t + φ), ``constant`` T = value, ``recorded``
    CSV of (t, T)."""

    kind: str = "sinusoids"
    offset: float = 0.0
    amplitudes: tuple[float, ...] = ()
    frequencies: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()
    value: float = 0.0
    file: str = ""

    def __post_init__(self) -> None:
        _numbers(self)
        if self.kind not in ("sinusoids", "constant", "recorded"):
            raise InputError("kind", self.kind, "must be 'sinusoids', 'constant' or 'recorded'")
        check_count("amplitudes", len(self.amplitudes), MAX_HARMONICS, "sinusoids")
        if any(abs(w) > MAX_FREQUENCY for w in self.frequencies):
            raise InputError("frequencies", list(self.frequencies), f"must lie within ±{MAX_FREQUENCY:g} rad/s")
        if self.kind == "sinusoids":
            n = len(self.amplitudes)
            if len(self.frequencies) != n:
                raise InputError("frequencies", list(self.frequencies), f"needs {n} entries like amplitudes")
            if self.phases and len(self.phases) != n:
                raise InputError("phases", list(self.phases), f"needs {n} entries like amplitudes (or none)")
        if self.kind == "constant":
            _pos("value", self.value, strict=False)
        if self.kind == "recorded" and not self.file:
            raise InputError("file", self.file, "a recorded delay needs a CSV file of (t, T)")

    def profile(self, base_dir: Path | None = None) -> DelayProfile:
        """The :class:`~cac_design.spec.delays.DelayProfile` this spec describes."""
        from . import delays

        if self.kind == "constant":
            return delays.SinusoidDelay(offset=self.value)
        if self.kind == "sinusoids":
            ph = self.phases or (0.0,) * len(self.amplitudes)
            return delays.SinusoidDelay(
                offset=self.offset, amplitudes=self.amplitudes, frequencies=self.frequencies, phases=ph
            )
        path = Path(self.file)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return delays.load_delay_csv(path, "file")


@dataclass(frozen=True, kw_only=True)
class OperatorSpec:
    """The human force F_h = direction · f(t) at the master end effector (N)."""

    kind: str = _why("pulse", "the paper's Fig. fhy_free: a rectangle pulse in y")
    amplitude: float = _why(
        100.0,
        "not given by the paper, which uses one F_h (Fig. fhy_free) in both scenarios; "
        "100 N was picked as the smallest round amplitude at which the proposed controller's "
        "slave reaches the wall y = 0.6 m in Scenario B - a choice made with the outcome in "
        "view; the reproduction reports every verdict over a range of amplitudes",
    )
    onset: float = _why(2.0, "the paper: estimates converge 'after t = 2 s, when the human force starts'")
    duration: float = _why(
        6.0,
        "not given; Scenario B as the paper describes it (5.2): contact while the operator "
        "pushes, then release - a 6 s push (2-8 s) brings the slave to the wall before the "
        "release and leaves 12 s of a 20 s run after it",
    )
    direction: tuple[float, ...] = _why(
        (),
        "the paper: F_h = [0, 1]ᵀ F_hy, along y; empty = the y axis of the "
        "master's task space ([0, 1] planar, [0, 1, 0] spatial)",
    )
    frequency: float = 0.5
    phase: float = 0.0
    rise_time: float = 1.0
    file: str = ""

    def __post_init__(self) -> None:
        _numbers(self)
        if abs(self.frequency) > MAX_FREQUENCY:
            raise InputError("frequency", self.frequency, f"must lie within ±{MAX_FREQUENCY:g}")
        if self.kind not in ("pulse", "step", "ramp", "sine", "recorded", "none"):
            raise InputError("kind", self.kind, "must be one of pulse, step, ramp, sine, recorded, none")
        if self.kind == "pulse":
            _pos("duration", self.duration)
        _pos("onset", self.onset, strict=False)
        if self.kind == "ramp":
            _pos("rise_time", self.rise_time)
        if self.kind == "sine":
            _pos("frequency", self.frequency)
        if self.kind == "recorded" and not self.file:
            raise InputError("file", self.file, "a recorded force needs a CSV file of (t, F)")

    def profile(self, base_dir: Path | None = None) -> ForceProfile:
        from . import forces

        if self.kind == "pulse":
            return forces.PulseForce(amplitude=self.amplitude, onset=self.onset, duration=self.duration)
        if self.kind == "step":
            return forces.StepForce(amplitude=self.amplitude, onset=self.onset)
        if self.kind == "ramp":
            return forces.RampForce(amplitude=self.amplitude, onset=self.onset, rise_time=self.rise_time)
        if self.kind == "sine":
            return forces.SineForce(
                amplitude=self.amplitude, frequency=self.frequency, phase=self.phase, onset=self.onset
            )
        if self.kind == "none":
            return forces.StepForce(amplitude=0.0, onset=0.0)
        path = Path(self.file)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return forces.load_force_csv(path)


@dataclass(frozen=True, kw_only=True)
class EnvironmentSpec:
    """The slave's environment: ``free`` motion (Scenario A) or a ``wall`` (Scenario B).

    The wall is the plane nᵀp = ``position`` with unit normal n (``normal``, or the ``axis``); beyond it
    (nᵀp > position) it pushes back with −``stiffness``·(nᵀp − position)·n.
    """

    kind: str = "free"
    position: float = _why(0.6, "the paper: a wall at y = 0.6 m")
    stiffness: float = _why(1.0e4, "the paper: interaction force 10,000 (y - 0.6) N")
    axis: str = "y"
    normal: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _numbers(self)
        if self.kind not in ("free", "wall"):
            raise InputError("kind", self.kind, "must be 'free' or 'wall'")
        if self.axis not in ("x", "y", "z"):
            raise InputError("axis", self.axis, "must be 'x', 'y' or 'z'")
        _pos("stiffness", self.stiffness, strict=False)
        if not math.isfinite(self.position):
            raise InputError("position", self.position, "must be finite")
        if self.normal and (not all(math.isfinite(v) for v in self.normal) or math.hypot(*self.normal) == 0.0):
            raise InputError("normal", list(self.normal), "must be a finite nonzero vector")

    def normal_vector(self, w: int) -> tuple[float, ...]:
        """The unit normal in a task space of dimension w (2 planar, 3 spatial)."""
        if self.normal:
            if len(self.normal) != w:
                raise InputError("normal", list(self.normal), f"needs {w} entries (the slave's task space)")
            nrm = math.hypot(*self.normal)
            return tuple(v / nrm for v in self.normal)
        k = "xyz".index(self.axis)
        if k >= w:
            raise InputError("axis", self.axis, "a planar slave's wall normal must be 'x' or 'y'")
        return tuple(1.0 if i == k else 0.0 for i in range(w))


@dataclass(frozen=True, kw_only=True)
class InitialSpec:
    """Initial state and initial estimates; an empty entry is derived from the robot models.

    Derived values (stated in the resolved configuration): q(0) = 0 (the paper's zero initial
    conditions, moved into the joint limits where 0 lies outside them), q̇(0) = 0, and
    θ̂(0) = ``theta_hat_factor`` · θ of the robot model (0: no prior knowledge of the parameters).
    """

    qm: tuple[float, ...] = ()
    dqm: tuple[float, ...] = ()
    qs: tuple[float, ...] = ()
    dqs: tuple[float, ...] = ()
    theta_hat_m: tuple[float, ...] = ()
    theta_hat_s: tuple[float, ...] = ()
    theta_hat_factor: float = 0.0
    history: str = _why("rest", "the paper: zero initial conditions; before t = 0 the robots rest at q(0), dq = 0")

    def __post_init__(self) -> None:
        _numbers(self)
        if self.history != "rest":
            raise InputError("history", self.history, "only 'rest' (x(t) = x(0), dq = 0 for t < 0) is supported")
        for k in ("qm", "qs", "theta_hat_m", "theta_hat_s"):
            if not all(math.isfinite(v) for v in getattr(self, k)):
                raise InputError(k, list(getattr(self, k)), "must be finite")
        if not math.isfinite(self.theta_hat_factor):
            raise InputError("theta_hat_factor", self.theta_hat_factor, "must be finite")
        for k in ("dqm", "dqs"):
            if any(v != 0.0 for v in getattr(self, k)):
                raise InputError(
                    k,
                    list(getattr(self, k)),
                    "must be zero: the 'rest' history and the filtered regressor of the Remark assume dq(0) = 0",
                )


#: the paper's initial conditions (Section Simulations): zero states, its initial estimates
PAPER_INITIAL = InitialSpec(
    qm=(0.0, 0.0),
    dqm=(0.0, 0.0),
    qs=(0.0, 0.0),
    dqs=(0.0, 0.0),
    theta_hat_m=(0.4, 0.1, 0.2, 0.32, 0.7),
    theta_hat_s=(0.7, 0.2, 0.3, 0.5, 1.7),
)


@dataclass(frozen=True, kw_only=True)
class PlantSpec:
    """The true robots' base parameters θ, when they differ from the models' (model error, Monte-Carlo).

    Empty: the robot models' own θ.  Only numbers change: the simulator is not rebuilt.
    """

    theta_master: tuple[float, ...] = ()
    theta_slave: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _numbers(self)
        for k in ("theta_master", "theta_slave"):
            if not all(math.isfinite(v) for v in getattr(self, k)):
                raise InputError(k, list(getattr(self, k)), "must be finite")


@dataclass(frozen=True, kw_only=True)
class ActuatorSpec:
    """The actuators' effort limits |τ_ij| ≤ effort_ij (N m) and whether the simulated torque saturates at them.

    Empty limits: the robot description's (URDF/DH ``effort``; none for the paper's planar arms).  Every run
    reports its peak torque per joint and the time each joint's command spends beyond its limit; with
    ``saturate`` the plant receives the command clipped at the limits.  The Theorem (and so the LMI
    certificate) does not cover a saturated loop.
    """

    saturate: bool = _why(
        False, "the paper's controllers act unsaturated (its Theorem assumes the commanded torque is applied)"
    )
    effort_master: tuple[float, ...] = ()
    effort_slave: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _numbers(self)
        for k in ("effort_master", "effort_slave"):
            if getattr(self, k):
                _pos(k, getattr(self, k))


@dataclass(frozen=True, kw_only=True)
class CacGains:
    """Gains of one side of the proposed controller, eqs. (taum)-(update_lambda)."""

    K: tuple[float, ...] | float = _why(100.0, "the paper: K_m = K_s = 100 I")
    lam: float = _why(0.5, "the paper: lambda_m = lambda_s = 0.5")
    Gamma: tuple[float, ...] | float = _why(1.0, "not given; Gamma = I (DESIGN.md's measured baseline)")
    delta: float = _why(1.0, "not given; delta = 1")
    alpha: float = _why(1.0, "not given; alpha = 1")
    mu0: float = _why(1.0, "not given; maximum forgetting rate 1 1/s (memory of ~1 s)")
    kappa0: float = _why(0.1, "not given; kappa0 = 0.1 <= lambda_min(P0) so that mu >= 0")
    P0: tuple[float, ...] | float = _why(1.0, "not given; P0 = I (lambda_min(P0) = 1 >= kappa0)")

    def __post_init__(self) -> None:
        _numbers(self)
        for k in ("K", "lam", "delta", "alpha", "mu0", "kappa0", "P0"):
            _pos(k, getattr(self, k))
        _pos("Gamma", self.Gamma, strict=False)
        p0 = min(self.P0) if isinstance(self.P0, tuple) else self.P0
        if p0 < self.kappa0:
            raise InputError(
                "P0",
                self.P0,
                f"lambda_min(P0) = {p0} < kappa0 = {self.kappa0}: eq. (update_lambda) "
                "would give mu < 0 and P >= kappa0 I fails",
            )


@dataclass(frozen=True, kw_only=True)
class BaselineGains:
    """Gains of one side of the baseline (reconstruction of Sarras-Nuno-Basanez 2014)."""

    K: tuple[float, ...] | float = _why(100.0, "same as the proposed controller, as in the paper's comparison")
    lam: float = _why(0.5, "same as the proposed controller")
    Gamma: tuple[float, ...] | float = _why(1.0, "not given; Gamma = I like the proposed controller")

    def __post_init__(self) -> None:
        _numbers(self)
        _pos("K", self.K)
        _pos("lam", self.lam)
        _pos("Gamma", self.Gamma, strict=False)


@dataclass(frozen=True, kw_only=True)
class CacSpec:
    """Options of the proposed controller and its two sides."""

    variant: str = _why(
        "printed", "the paper as printed: z(0) = 0 with P(0) = P0 (see docs: 'exact' restores z = P_d theta~)"
    )
    prediction: str = _why("ideal", "the paper's eq. (predictionerror_m): y = tau + F with the model's acceleration")
    norm: str = _why(
        "spectral", "||P^-1|| in eq. (update_lambda): induced 2-norm = 1/lambda_min(P), the natural reading"
    )
    filter_pole: float = _why(
        20.0,
        "not given; W(s) = a/(s + a) with a = 20 1/s: faster than the motion (< 1 Hz), "
        "slower than the closed loop's stiff modes",
    )
    master: CacGains = field(default_factory=CacGains)
    slave: CacGains = field(default_factory=CacGains)

    def __post_init__(self) -> None:
        _numbers(self)
        if self.variant not in ("printed", "exact"):
            raise InputError("variant", self.variant, "must be 'printed' or 'exact'")
        if self.prediction not in ("ideal", "filtered"):
            raise InputError("prediction", self.prediction, "must be 'ideal' or 'filtered'")
        if self.norm not in ("spectral", "frobenius"):
            raise InputError("norm", self.norm, "must be 'spectral' or 'frobenius'")
        _pos("filter_pole", self.filter_pole)


@dataclass(frozen=True, kw_only=True)
class BaselineSpec:
    master: BaselineGains = field(default_factory=BaselineGains)
    slave: BaselineGains = field(default_factory=BaselineGains)


@dataclass(frozen=True, kw_only=True)
class IntegratorSpec:
    """The integrator: RODAS4 (Rosenbrock, order 4(3), L-stable) with each step's dense output as history."""

    method: str = _why(
        "rodas4", "stiff loop (rates ~1e4 1/s): L-stable linearly implicit, exact Jacobian, no Newton loop"
    )
    rtol: float = _why(
        1e-4,
        "the loosest tolerance with max |q - q_ref| <= 1e-6 against rtol 1e-10 on Scenarios A "
        "and B with margin for both controllers (measured by tests/bench_sim.py accuracy: proposed "
        "1.9e-7, baseline 5.7e-7 at 1e-4; 1e-3 gives 5.3e-7 and 1.8e-6). Delta_p converges more "
        "slowly (baseline 1.8e-3 relative at 1e-4): the reproduction integrates at 1e-6",
    )
    atol: float = _why(
        1e-6, "rtol * 1e-2: states are O(1e-3..1e4); the absolute floor stays below the q accuracy target"
    )
    h0: float = 1e-4
    hmax: float = _why(0.05, "resolves the fastest delay harmonic (5 rad/s) and the 1 ms output grid interpolation")
    max_steps: int = 500000
    compile: bool = _why(True, "generated C compiled with gcc (cached by content hash); falls back to CasADi SX")

    def __post_init__(self) -> None:
        if self.method not in ("rodas4", "scipy-bdf", "scipy-radau"):
            raise InputError("method", self.method, "must be 'rodas4', 'scipy-bdf' or 'scipy-radau'")
        _numbers(self)
        for k in ("rtol", "atol", "h0", "hmax"):
            _pos(k, getattr(self, k))
        if self.rtol > 1.0:
            raise InputError("rtol", self.rtol, "must be <= 1 (a relative tolerance)")
        check_count("max_steps", self.max_steps, MAX_STEPS, "steps", minimum=1)


@dataclass(frozen=True, kw_only=True)
class OutputSpec:
    dt: float = _why(0.005, "trajectory.csv sampled every 5 ms from the dense output (4,001 rows for 20 s)")
    metrics_dt: float = _why(1e-3, "Delta_J by the trapezoidal rule on a 1 ms uniform grid of the dense output")
    convergence_threshold: float = _why(0.05, "||theta~||/||theta|| below 5 % (and staying there) counts as converged")
    figures: bool = True

    def __post_init__(self) -> None:
        _numbers(self)
        for k in ("dt", "metrics_dt", "convergence_threshold"):
            _pos(k, getattr(self, k))


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A complete simulation scenario (Section Simulations): robots, delays, operator, environment, gains, integrator.

    Frozen and validated on construction (errors name the field); vary it with ``dataclasses.replace`` or
    :func:`cac_design.scenario`.  Entries left empty (initial state, force direction, wall normal) are
    derived from the robots when the scenario is resolved.

    Examples
    --------
    >>> import dataclasses
    >>> from cac_design.spec.scenario import Scenario, CacGains, CacSpec
    >>> sc = Scenario(name="stiff", horizon=5.0, cac=CacSpec(master=CacGains(K=150.0), slave=CacGains(K=150.0)))
    >>> sc.cac.master.K, sc.delay_master.offset, dataclasses.replace(sc, horizon=8.0).horizon
    (150.0, 0.3, 8.0)
    >>> Scenario(horizon=-1.0)
    Traceback (most recent call last):
    ...
    cac_design.errors.InputError: horizon: must be > 0 (got -1.0)
    """

    name: str = "custom"
    description: str = ""
    # a built-in robot, a robot spec file (relative to the scenario file), or the robot inline (a TOML table)
    master: str | RobotSpec = "paper-master"
    slave: str | RobotSpec = "paper-slave"
    horizon: float = _why(20.0, "not given; 20 s shows the paper's synchronisation 'around t = 10 s' and the decay")
    controller: str = "cac"
    force_scale: float = _why(1.0, "the paper drives its baseline in Scenario B with 10 F_h (use --force-scale 10)")
    delay_master: DelaySpec = field(
        default_factory=lambda: DelaySpec(
            kind="sinusoids", offset=0.3, amplitudes=(0.2, 0.1), frequencies=(2.0, 5.0), phases=(0.0, 0.0)
        )
    )
    delay_slave: DelaySpec = field(
        default_factory=lambda: DelaySpec(
            kind="sinusoids", offset=0.8, amplitudes=(0.3, 0.1), frequencies=(1.5, 5.0), phases=(0.0, 0.0)
        )
    )
    operator: OperatorSpec = field(default_factory=OperatorSpec)
    environment: EnvironmentSpec = field(default_factory=EnvironmentSpec)
    initial: InitialSpec = field(default_factory=InitialSpec)
    plant: PlantSpec = field(default_factory=PlantSpec)
    cac: CacSpec = field(default_factory=CacSpec)
    baseline: BaselineSpec = field(default_factory=BaselineSpec)
    integrator: IntegratorSpec = field(default_factory=IntegratorSpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    actuators: ActuatorSpec = field(default_factory=ActuatorSpec)

    def __post_init__(self) -> None:
        _numbers(self)
        _pos("horizon", self.horizon)
        if self.horizon > MAX_HORIZON:
            raise InputError("horizon", self.horizon, f"must be at most {MAX_HORIZON:g} s (limit)")
        _pos("force_scale", self.force_scale, strict=False)
        if self.controller not in ("cac", "baseline"):
            raise InputError("controller", self.controller, "must be 'cac' or 'baseline'")
        # every time grid is bounded before anything is allocated or integrated
        for key, dt in (("output.dt", self.output.dt), ("output.metrics_dt", self.output.metrics_dt)):
            check_samples(key, dt, self.horizon, dt)
        for key in ("delay_master", "delay_slave"):
            spec = getattr(self, key)
            if spec.kind == "sinusoids" and spec.frequencies:
                wmax = max(abs(w) for w in spec.frequencies)
                if wmax > 0:  # the delay bounds are measured on a grid of 40 points per shortest period
                    check_samples(
                        f"{key}.frequencies",
                        list(spec.frequencies),
                        self.horizon,
                        2 * math.pi / (40 * wmax),
                        "delay-bound grid points",
                    )
        for key in ("delay_master", "delay_slave"):  # Assumption 1 (recorded traces: checked when loaded)
            spec = getattr(self, key)
            if spec.kind != "recorded":
                try:
                    spec.profile().check(self.horizon, key)
                except InputError as e:
                    raise InputError(key, e.value, e.reason) from None


# ----------------------------------------------------------------------------------------------
# dict / TOML conversion with key-naming validation


def _convert(tp: Any, v: object, key: str) -> Any:
    """``v`` (a TOML value) as type ``tp`` of a scenario field, or an :class:`InputError` naming ``key``."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return _convert_union(tp, v, key)
    if tp is RobotSpec:
        return _convert_robot(v, key)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            raise InputError(key, v, "must be a table")
        return from_dict(tp, v, key)
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise InputError(key, v, "must be a list of numbers")
        check_count(key, len(v), 10_000, "entries")
        return tuple(_convert(float, x, f"{key}[{i}]") for i, x in enumerate(v))
    if tp in _SCALARS:
        return _SCALARS[tp](v, key)
    raise TypeError(tp)  # pragma: no cover


def _convert_union(tp: Any, v: object, key: str) -> Any:
    errs: list[tuple[Any, InputError]] = []
    for alt in typing.get_args(tp):
        try:
            return _convert(alt, v, key)
        except InputError as exc:
            errs.append((alt, exc))
    for alt, err in errs:  # the alternative of the value's own kind says best what is wrong (a list: its entry)
        if isinstance(v, (list, tuple)) and typing.get_origin(alt) is tuple:
            raise err
    raise errs[-1][1]


def _convert_robot(v: object, key: str) -> RobotSpec:
    if isinstance(v, RobotSpec):
        return v
    if not isinstance(v, dict):
        raise InputError(key, v, "must be a robot name, a spec file or a robot table")
    try:
        return spec_from_dict(v, source=key)
    except InputError as e:
        raise InputError(f"{key}.{e.field}", e.value, e.reason) from None


def _to_float(v: object, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(key, v, "must be a number")
    if not math.isfinite(v):  # TOML has nan and inf literals
        raise InputError(key, v, "must be finite")
    if abs(v) > MAX_MAGNITUDE:
        raise InputError(key, v, f"must lie within ±{MAX_MAGNITUDE:g}")
    return float(v)


def _to_int(v: object, key: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(key, v, "must be an integer")
    if abs(v) > MAX_MAGNITUDE:
        raise InputError(key, v, f"must lie within ±{MAX_MAGNITUDE:g}")
    return v


def _to_bool(v: object, key: str) -> bool:
    if not isinstance(v, bool):
        raise InputError(key, v, "must be true or false")
    return v


def _to_str(v: object, key: str) -> str:
    if not isinstance(v, str):
        raise InputError(key, v, "must be a string")
    return v


#: the scalar field types of a scenario and their checked conversions
_SCALARS: dict[type, Callable[[object, str], object]] = {float: _to_float, int: _to_int, bool: _to_bool, str: _to_str}


def from_dict(cls: type[_D], d: dict[str, Any], prefix: str = "") -> _D:
    """Build dataclass ``cls`` from a (TOML) dict; unknown keys, wrong types and bad values name their key."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in names:
            raise InputError(
                key, v, f"unknown key{did_you_mean(k, sorted(names))} (allowed: {', '.join(sorted(names))})"
            )
        kwargs[k] = _convert(hints[k], v, key)
    try:
        return cls(**kwargs)
    except InputError as e:
        if prefix and not e.field.startswith(prefix):
            raise InputError(f"{prefix}.{e.field}", e.value, e.reason) from None
        raise


def to_dict(obj: DataclassInstance) -> dict[str, Any]:
    """Plain dict of a scenario (tuples as lists), the inverse of :func:`from_dict`."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, RobotSpec):  # inline robot: its own TOML form
            out[f.name] = tomllib.loads(spec_to_toml(v))
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = list(v)
        else:
            out[f.name] = v
    return out


def scenario_to_toml(sc: Scenario) -> str:
    """TOML text that :func:`load_scenario` reads back into an equal :class:`Scenario`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from cac_design.spec.scenario import PRESETS, load_scenario, scenario_to_toml
    >>> text = scenario_to_toml(PRESETS["B"])
    >>> "[environment]" in text and 'kind = "wall"' in text
    True
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = pathlib.Path(d, "b.toml"); _ = f.write_text(text)
    ...     load_scenario(f) == PRESETS["B"]
    True
    """
    head = f"# cac-design scenario '{sc.name}' (complete, resolved configuration)\n"
    return head + tomli_w.dumps(to_dict(sc))


def load_scenario(path: str | Path) -> Scenario:
    r"""Read a scenario TOML file. Keys not given take the defaults of :class:`Scenario`.

    Unknown keys, wrong types and bad values raise :class:`~cac_design.errors.InputError` naming the key.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from cac_design.spec.scenario import load_scenario
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = pathlib.Path(d, "s.toml")
    ...     _ = f.write_text('horizon = 5.0\n[cac.master]\nK = 150.0\n')
    ...     sc = load_scenario(f)
    ...     _ = f.write_text('[cac.master]\nKK = 1\n')
    ...     try:
    ...         load_scenario(f)
    ...     except Exception as e:
    ...         print(e)  # doctest: +ELLIPSIS
    cac.master.KK: unknown key; did you mean 'K'? (allowed: Gamma, K, P0, alpha, delta, kappa0, lam, mu0) [in ...s.toml] (got 1)
    >>> sc.horizon, sc.cac.master.K
    (5.0, 150.0)
    """
    from ..io import load_toml

    data = load_toml(path, "scenario", what="scenario file")
    try:
        return from_dict(Scenario, data)
    except InputError as e:  # the key stays the field (callers scope it); the file joins the reason
        raise InputError(e.field, e.value, f"{e.reason} [in {path}]") from None


def open_choices() -> dict[str, Any]:
    """Every setting the paper leaves open: ``{key: {"value": default, "reason": why}}``."""
    out: dict[str, Any] = {}

    def walk(cls: type[DataclassInstance], prefix: str) -> None:
        for f in dataclasses.fields(cls):
            key = f"{prefix}{f.name}"
            if "reason" in f.metadata:
                out[key] = {
                    "value": f.default if not isinstance(f.default, tuple) else list(f.default),
                    "reason": f.metadata["reason"],
                }
            if f.default_factory is not dataclasses.MISSING:
                sub = f.default_factory()
                if dataclasses.is_dataclass(sub) and not isinstance(sub, type):
                    walk(type(sub), key + ".")

    walk(Scenario, "")
    return out


SCENARIO_A = Scenario(
    name="A", description="Scenario A: slave in free motion (Section Simulations)", initial=PAPER_INITIAL
)
_WALL_B = EnvironmentSpec(kind="wall")
SCENARIO_B = Scenario(
    name="B",
    description=f"Scenario B: {environment_phrase(_WALL_B)} on the slave side",
    environment=_WALL_B,
    initial=PAPER_INITIAL,
)

#: the UR5 in its home pose (shoulder lifted, elbow bent, wrist down): away from singularities and joint limits
UR5_HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
_OP_UR5 = OperatorSpec(amplitude=20.0)
_WALL_UR5 = EnvironmentSpec(kind="wall", axis="y", position=0.16, stiffness=1.0e4)
SCENARIO_UR5 = Scenario(
    name="ur5",
    master="ur5",
    slave="ur5",
    description=f"UR5 leader/follower pair (Scenario B in 3D): {operator_phrase(_OP_UR5)} at the leader's tip, "
    f"{environment_phrase(_WALL_UR5)} 5 cm ahead of the follower's tip, the paper's delays and gains, "
    "initial estimates 80 % of the true parameters; contact comes at 5.6 s, while the operator pushes",
    operator=_OP_UR5,
    environment=_WALL_UR5,
    initial=InitialSpec(qm=UR5_HOME, qs=UR5_HOME, theta_hat_factor=0.8),
)
_OP_SO101 = OperatorSpec(amplitude=1.0)
_WALL_SO101 = EnvironmentSpec(kind="wall", axis="y", position=0.03, stiffness=2.0e3)
SCENARIO_SO101 = Scenario(
    name="so101",
    master="so101",
    slave="so101",
    description=f"SO-101 leader/follower pair (its five arm joints, gripper fixed; Scenario B in 3D): "
    f"{operator_phrase(_OP_SO101)} at the leader's tip, {environment_phrase(_WALL_SO101)} 3 cm beside "
    "the follower's tip, K = 2 I (the arm's inertia is ~1e-4 to 2e-2 kg m^2), initial estimates 80 % of "
    "the true parameters; contact comes at 4.2 s, while the operator pushes",
    operator=_OP_SO101,
    environment=_WALL_SO101,
    cac=CacSpec(master=CacGains(K=2.0), slave=CacGains(K=2.0)),
    baseline=BaselineSpec(master=BaselineGains(K=2.0), slave=BaselineGains(K=2.0)),
    initial=InitialSpec(theta_hat_factor=0.8),
)

#: built-in presets by name
PRESETS: dict[str, Scenario] = {"A": SCENARIO_A, "B": SCENARIO_B, "ur5": SCENARIO_UR5, "so101": SCENARIO_SO101}


def get_scenario(name: str) -> Scenario:
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(
            "scenario", name, f"unknown preset{did_you_mean(name, PRESETS)} (available: {', '.join(PRESETS)})"
        ) from None


def as_scenario(source: str | os.PathLike[str] | Scenario = "A", **changes: Any) -> Scenario:
    """A preset name, a scenario file or a :class:`Scenario`, with ``changes`` applied (``cd.scenario``'s body).

    A name that is a preset wins over a file of that name; a path ending in ``.toml`` or naming an existing file is
    loaded; anything else is looked up as a preset (whose error lists the presets).
    """
    if isinstance(source, Scenario):
        sc = source
    elif isinstance(source, str) and source in PRESETS:
        sc = get_scenario(source)
    else:
        path = Path(source)
        sc = load_scenario(path) if path.suffix.lower() == ".toml" or path.exists() else get_scenario(str(source))
    return dataclasses.replace(sc, **changes) if changes else sc

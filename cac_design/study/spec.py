"""What a Monte-Carlo batch varies: delays, physical parameters, the operator's force, gains over a grid.

A :class:`BatchSpec` is declarative and frozen, like a :class:`~cac_design.spec.scenario.Scenario`: the
scenario to vary, the number of runs per grid point, the seed, and one variation object per aspect
(``None``: keep the scenario's).  :func:`~cac_design.study.batch.run_batch` draws the runs
(:mod:`.plan`) and computes them; the same spec and seed give the same runs, number for number, on any
executor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import Scenario
from .measures import ObservedCriteria
from .profiles import OMEGA_BAND

#: a number, or a (low, high) range drawn uniformly
Range = float | tuple[float, float] | None


def _check_range(name: str, v: Range, *, positive: bool = False, nonneg: bool = False) -> Range:
    if v is None:
        return None
    vals = v if isinstance(v, tuple) else (v,)
    if isinstance(v, tuple) and len(v) != 2:
        raise InputError(name, list(v), "must be a number or a (low, high) pair")
    for x in vals:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise InputError(name, v, "must be finite numbers")
        if positive and x <= 0:
            raise InputError(name, v, "must be > 0")
        if nonneg and x < 0:
            raise InputError(name, v, "must be >= 0")
    if isinstance(v, tuple):
        if v[0] > v[1]:
            raise InputError(name, list(v), "low must not exceed high")
        return (float(v[0]), float(v[1]))
    return float(v)


def draw(rng: np.random.Generator, v: Range, default: float) -> float:
    """A value of a :data:`Range`: ``default`` for None, the number, or uniform in (low, high)."""
    if v is None:
        return float(default)
    if isinstance(v, tuple):
        return float(rng.uniform(v[0], v[1]))
    return float(v)


@dataclass(frozen=True, kw_only=True)
class DelayVariation:
    """Each run's two delay profiles, admissible in the box floor ≤ T_i ≤ h_i, |Ṫ_i| ≤ d_i (Assumption 1).

    Parameters
    ----------
    kind
        ``"smooth"``: random sums of ``harmonics`` sinusoids with frequencies log-uniform in ``band``
        (:func:`~cac_design.study.profiles.random_smooth_delay`); ``"recorded"``: random windows of the
        recorded ``traces`` (:func:`~cac_design.study.profiles.resample_trace`); ``"scenario"``: the
        scenario's own delays in every run.
    h_m, h_s, d_m, d_s
        The box of each channel; None takes the scenario's delay's bound
        (:func:`~cac_design.study.profiles.default_bounds`: for Scenario A the paper's 0.6, 1.2, 0.9, 0.95).
    floor
        A smallest delay (s) of both channels (a network's latency floor); 0 by default.
    traces
        CSV files of (t, T): one for both channels, or two (master → slave, then slave → master).
        Relative names are resolved against the batch's ``base_dir``.

    Examples
    --------
    >>> DelayVariation(h_m=0.6, d_m=0.9).kind
    'smooth'
    >>> DelayVariation(kind="recorded")
    Traceback (most recent call last):
    ...
    cac_design.errors.InputError: delays.traces: a recorded variation needs one or two trace files (got [])
    """

    kind: str = "smooth"
    h_m: float | None = None
    h_s: float | None = None
    d_m: float | None = None
    d_s: float | None = None
    floor: float = 0.0
    harmonics: int = 3
    band: tuple[float, float] = OMEGA_BAND
    traces: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("smooth", "recorded", "scenario"):
            raise InputError("delays.kind", self.kind, "must be 'smooth', 'recorded' or 'scenario'")
        for name in ("h_m", "h_s", "d_m", "d_s", "floor"):
            v = getattr(self, name)
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"delays.{name}", v, "must be a finite number")
            if name.startswith("h") and not v > 0:
                raise InputError(f"delays.{name}", v, "must be > 0")
            if name.startswith("d") and not 0.0 <= v < 1.0:
                raise InputError(f"delays.{name}", v, "must lie in [0, 1) (Assumption 1)")
            if name == "floor" and v < 0:
                raise InputError("delays.floor", v, "must be >= 0")
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, int) or self.harmonics < 1:
            raise InputError("delays.harmonics", self.harmonics, "must be an integer >= 1")
        from ..limits import MAX_HARMONICS, check_count

        check_count("delays.harmonics", self.harmonics, MAX_HARMONICS, "sinusoids", minimum=1)
        lo, hi = self.band
        if not (0 < lo <= hi and math.isfinite(hi)):
            raise InputError("delays.band", list(self.band), "must be 0 < low <= high (rad/s)")
        if self.kind == "recorded" and len(self.traces) not in (1, 2):
            raise InputError("delays.traces", list(self.traces), "a recorded variation needs one or two trace files")


@dataclass(frozen=True, kw_only=True)
class ParameterVariation:
    """Model error: each run's true robots differ from the controllers' models by up to ±``spread``.

    Parameters
    ----------
    spread
        Relative half-width of the uniform perturbation (0.2: each perturbed quantity × U(0.8, 1.2)).
    mode
        ``"physical"`` (default): every physical parameter that does not enter the kinematics — masses,
        centres of mass, inertias; the link lengths are compiled into the kinematics and stay — is
        perturbed independently, and θ recomputed from its expressions, so every run is a physically
        consistent robot.  ``"theta"``: each entry of θ is perturbed independently (any robot; the
        perturbed θ need not belong to a physical robot).
    sides
        ``"both"``, ``"master"`` or ``"slave"``.

    Examples
    --------
    >>> ParameterVariation().spread, ParameterVariation(mode="theta").mode
    (0.2, 'theta')
    """

    spread: float = 0.2
    mode: str = "physical"
    sides: str = "both"

    def __post_init__(self) -> None:
        if not (isinstance(self.spread, (int, float)) and 0.0 <= self.spread < 1.0):
            raise InputError("parameters.spread", self.spread, "must lie in [0, 1)")
        if self.mode not in ("physical", "theta"):
            raise InputError("parameters.mode", self.mode, "must be 'physical' or 'theta'")
        if self.sides not in ("both", "master", "slave"):
            raise InputError("parameters.sides", self.sides, "must be 'both', 'master' or 'slave'")


@dataclass(frozen=True, kw_only=True)
class ForceVariation:
    """Each run's operator force: a profile of ``kind`` with each setting fixed or drawn from a range.

    A setting left None keeps the scenario's; a number fixes it; a ``(low, high)`` pair draws it
    uniformly per run.  ``kind`` None keeps the scenario's kind (the paper's pulse for A and B).

    Examples
    --------
    >>> ForceVariation(amplitude=(50.0, 150.0), onset=(1.0, 3.0)).amplitude
    (50.0, 150.0)
    """

    kind: str | None = None
    amplitude: Range = None
    onset: Range = None
    duration: Range = None
    frequency: Range = None
    phase: Range = None
    rise_time: Range = None

    def __post_init__(self) -> None:
        if self.kind not in (None, "pulse", "step", "ramp", "sine"):
            raise InputError("force.kind", self.kind, "must be pulse, step, ramp or sine")
        object.__setattr__(self, "amplitude", _check_range("force.amplitude", self.amplitude))
        object.__setattr__(self, "onset", _check_range("force.onset", self.onset, nonneg=True))
        object.__setattr__(self, "duration", _check_range("force.duration", self.duration, positive=True))
        object.__setattr__(self, "frequency", _check_range("force.frequency", self.frequency, positive=True))
        object.__setattr__(self, "phase", _check_range("force.phase", self.phase))
        object.__setattr__(self, "rise_time", _check_range("force.rise_time", self.rise_time, positive=True))


# ------------------------------------------------------------------------------------------------
# gains over a grid

#: grid axis → (gain field, sides); ``k`` is K_i = k I (both sides), ``km`` the master's only, …
GAIN_AXES: dict[str, tuple[str, tuple[str, ...]]] = {}
for _name, _field in (
    ("k", "K"),
    ("lam", "lam"),
    ("gamma", "Gamma"),
    ("delta", "delta"),
    ("alpha", "alpha"),
    ("mu0", "mu0"),
    ("kappa0", "kappa0"),
):
    GAIN_AXES[_name] = (_field, ("master", "slave"))
    GAIN_AXES[f"{_name}_m"] = (_field, ("master",))
    GAIN_AXES[f"{_name}_s"] = (_field, ("slave",))
GAIN_AXES["km"], GAIN_AXES["ks"] = GAIN_AXES["k_m"], GAIN_AXES["k_s"]
#: gains the baseline controller has
BASELINE_GAINS = ("K", "lam", "Gamma")


def parse_grid(spec: str) -> tuple[str, tuple[float, ...]]:
    """Parse a gain axis ``NAME=start:stop:num`` (inclusive) or ``NAME=v1,v2,...``.

    Names: ``k``, ``lam``, ``gamma``, ``delta``, ``alpha``, ``mu0``, ``kappa0`` (both sides), with ``_m`` or
    ``_s`` for one side (``km``, ``ks`` too).

    Examples
    --------
    >>> parse_grid("k=50:150:3")
    ('k', (50.0, 100.0, 150.0))
    >>> parse_grid("lam_m=0.5,1")
    ('lam_m', (0.5, 1.0))
    """
    name, sep, grid = spec.partition("=")
    name = name.strip().lower().replace("-", "_")
    if not sep or name not in GAIN_AXES:
        raise InputError(
            "grid", spec, f"expected NAME=start:stop:num or NAME=v1,v2,... with NAME in {', '.join(GAIN_AXES)}"
        )
    from ..analysis.sweep import parse_values

    values = tuple(float(x) for x in parse_values(grid, spec, "grid"))
    return name, values


def grid_points(axes: tuple[tuple[str, tuple[float, ...]], ...]) -> list[dict[str, float]]:
    """The Cartesian product of the axes in C order (the last axis fastest); one empty point without axes."""
    if not axes:
        return [{}]
    mesh = np.meshgrid(*[np.asarray(v, float) for _, v in axes], indexing="ij")
    flat = [m.ravel() for m in mesh]
    return [{name: float(f[i]) for (name, _), f in zip(axes, flat)} for i in range(flat[0].size)]


@dataclass(frozen=True, kw_only=True)
class BatchSpec:
    """A Monte-Carlo batch: ``runs`` variations of ``scenario`` at every point of the gain grid.

    Parameters
    ----------
    scenario
        The scenario varied (its controller, robots, environment, horizon and integrator stay).
    runs
        Random variations per grid point.  Sample i is the same draw (delays, parameters, force) at every
        grid point — common random numbers, so gains are compared on the same conditions.
    seed
        Run i of the batch draws from ``numpy.random.default_rng([seed, i, aspect])``: a run does not depend
        on how many runs there are, on their order or on where they are computed.
    delays, parameters, force
        The variations (None: the scenario's).
    gains
        Axes of the gain grid: ``(name, values)`` pairs from :func:`parse_grid`.
    criteria
        Thresholds of the observed behaviour and the synchronisation time.
    measures
        ``"light"`` (default: the table's measures, no output grids) or ``"full"`` (also the force measures
        Δ_f of a wall scenario, by :func:`cac_design.sim.measure.measure`; about 3× slower per run).
    base_dir
        Directory of the scenario's relative file names and of the delay traces.
    compile, cache_dir
        As for :func:`cac_design.simulate`.

    Examples
    --------
    >>> import cac_design as cd
    >>> spec = BatchSpec(scenario=cd.scenario("A"), runs=8, parameters=ParameterVariation(spread=0.2),
    ...                  gains=(parse_grid("k=50,100"),))
    >>> spec.n_points, spec.n_runs
    (2, 16)
    """

    scenario: Scenario
    runs: int = 64
    seed: int = 0
    delays: DelayVariation | None = field(default_factory=DelayVariation)
    parameters: ParameterVariation | None = None
    force: ForceVariation | None = None
    gains: tuple[tuple[str, tuple[float, ...]], ...] = ()
    criteria: ObservedCriteria = field(default_factory=ObservedCriteria)
    measures: str = "light"
    base_dir: str | None = None
    compile: bool | None = None
    cache_dir: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise InputError("scenario", type(self.scenario).__name__, "must be a Scenario")
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or not 1 <= self.runs <= 1_000_000:
            raise InputError("runs", self.runs, "must be an integer in [1, 1000000]")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError("seed", self.seed, "must be an integer >= 0")
        if self.measures not in ("light", "full"):
            raise InputError("measures", self.measures, "must be 'light' or 'full'")
        seen: set[tuple[str, str]] = set()
        gains = []
        for axis in self.gains:
            name, values = axis
            if name not in GAIN_AXES:
                raise InputError("grid", name, f"unknown gain axis (allowed: {', '.join(GAIN_AXES)})")
            fld, sides = GAIN_AXES[name]
            for side in sides:
                if (fld, side) in seen:
                    raise InputError("grid", name, f"sets the {side}'s {fld}, already on another axis")
                seen.add((fld, side))
            if self.scenario.controller == "baseline" and fld not in BASELINE_GAINS:
                raise InputError(
                    "grid", name, f"the baseline controller has no gain {fld} (it has {', '.join(BASELINE_GAINS)})"
                )
            gains.append((name, tuple(float(v) for v in values)))
        object.__setattr__(self, "gains", tuple(gains))
        from ..limits import MAX_RUNS

        if self.n_runs > MAX_RUNS:
            raise InputError("runs", self.n_runs, f"too many runs in total (limit {MAX_RUNS})")

    @property
    def n_points(self) -> int:
        return math.prod(len(v) for _, v in self.gains)  # Python integers: no overflow

    @property
    def n_runs(self) -> int:
        return self.n_points * self.runs

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description (the scenario as its TOML dict)."""
        import dataclasses

        from ..spec.scenario import to_dict

        def var(v: Any) -> Any:
            if v is None:
                return None
            return {
                f.name: (list(x) if isinstance(x := getattr(v, f.name), tuple) else x) for f in dataclasses.fields(v)
            }

        return {
            "scenario": to_dict(self.scenario),
            "runs": self.runs,
            "seed": self.seed,
            "delays": var(self.delays),
            "parameters": var(self.parameters),
            "force": var(self.force),
            "gains": [[n, list(v)] for n, v in self.gains],
            "criteria": self.criteria.as_dict(),
            "measures": self.measures,
            "n_points": self.n_points,
            "n_runs": self.n_runs,
            "base_dir": self.base_dir,
            "compile": self.compile,
        }


def spec_from_dict(d: dict[str, Any], *, cache_dir: str | None = None) -> BatchSpec:
    """The :class:`BatchSpec` of :meth:`BatchSpec.as_dict` (``batch.json``): the same runs, drawn again.

    Examples
    --------
    >>> import cac_design as cd
    >>> spec = BatchSpec(scenario=cd.scenario("A"), runs=4, seed=9, parameters=ParameterVariation(),
    ...                  force=ForceVariation(amplitude=(50.0, 150.0)), gains=(parse_grid("k=50,100"),))
    >>> spec_from_dict(spec.as_dict()) == spec
    True
    """
    from ..spec.scenario import Scenario, from_dict

    def tup(v: Any) -> Any:
        return tuple(tup(x) for x in v) if isinstance(v, list) else v

    def var(cls: Any, v: Any) -> Any:
        return None if v is None else cls(**{k: tup(x) for k, x in v.items()})

    if not isinstance(d, dict):
        raise InputError("batch.json", type(d).__name__, "not a batch specification (not a table)")
    try:
        crit = ObservedCriteria(**{k: v["value"] for k, v in d.get("criteria", {}).items()})
        return BatchSpec(
            scenario=from_dict(Scenario, d["scenario"]),
            runs=d["runs"],
            seed=d["seed"],
            delays=var(DelayVariation, d.get("delays")),
            parameters=var(ParameterVariation, d.get("parameters")),
            force=var(ForceVariation, d.get("force")),
            gains=tuple((n, tuple(v)) for n, v in d.get("gains", [])),
            criteria=crit,
            measures=d.get("measures", "light"),
            base_dir=d.get("base_dir"),
            compile=d.get("compile"),
            cache_dir=cache_dir,
        )
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError("batch.json", type(exc).__name__, f"not a batch specification ({exc})") from None


__all__ = [
    "BASELINE_GAINS",
    "BatchSpec",
    "DelayVariation",
    "ForceVariation",
    "GAIN_AXES",
    "ParameterVariation",
    "Range",
    "draw",
    "grid_points",
    "parse_grid",
    "spec_from_dict",
]

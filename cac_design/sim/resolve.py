"""Stage 1 of a simulation: resolve a scenario against its robots into everything the run needs, or say what is wrong.

:func:`resolve` applies the overrides, builds (or loads) the robot models, sizes every vector from
them (initial state, estimates, gains, force direction, wall normal), loads recorded traces, checks
Assumption 1 on both channels, and returns a :class:`ResolvedRun`.  Everything that
:func:`~cac_design.sim.run.simulate` would reject is rejected here, with an
:class:`~cac_design.errors.InputError` naming the scenario field — so ``cac-design scenario validate``
runs exactly this.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import EnvironmentSpec, InitialSpec, OperatorSpec, Scenario
from .controllers import Controller, make_controller
from .joint_ranges import check_start

if TYPE_CHECKING:
    from ..codegen import ModelFunctions
    from ..spec.delays import DelayBounds, DelayProfile
    from ..spec.forces import ForceProfile


def state_width(n: int, p: int) -> int:
    """An upper estimate of one side's loop state: q, q̇, θ̂, z, P (symmetric), the exact variant's Q and the
    filtered regressor's states (78 states for the paper's pair, both sides; estimated 84)."""
    return 4 * n + 3 * p + p * (p + 1) // 2


def check_grid_memory(sc: Scenario, n: int, pm: int, ps: int) -> None:
    """Refuse a run whose histories on its output or metrics grid would exceed MAX_GRID_VALUES values."""
    from ..limits import MAX_GRID_VALUES, samples

    width = state_width(n, pm) + state_width(n, ps) + 4 * n + pm + ps + 8  # states, then the output columns
    for key, dt in (("output.dt", sc.output.dt), ("output.metrics_dt", sc.output.metrics_dt)):
        values = samples(sc.horizon, dt) * width
        if values > MAX_GRID_VALUES:
            raise InputError(
                f"scenario.{key}",
                dt,
                f"gives {values:.3g} values of the {width}-wide loop state over "
                f"the horizon {sc.horizon:g} s (limit {MAX_GRID_VALUES:.3g}); use a coarser grid or "
                "a shorter horizon",
            )


@dataclass(frozen=True, kw_only=True, eq=False)
class ResolvedRun:
    """A scenario resolved against its robots (the input of :func:`~cac_design.sim.run.build`).

    Attributes
    ----------
    scenario
        The scenario with the overrides applied and every derived vector filled in (its TOML is the
        complete configuration of the run).
    models
        ``(master, slave)`` :class:`~cac_design.codegen.ModelFunctions`.
    controller
        The controller law (:class:`~.controllers.ProposedController` or :class:`~.controllers.BaselineController`).
    delays, bounds
        The two channels' delay profiles (master → slave first) and their measured bounds.
    force
        The operator force profile (scalar; direction and scale separately).
    plant_theta
        The true robots' parameters (the models' θ unless the scenario's ``plant`` overrides them).
    derived
        Which entries were derived from the models, and how (stated in the run's summary).
    """

    scenario: Scenario
    models: tuple[ModelFunctions, ModelFunctions]
    controller: Controller
    delays: tuple[DelayProfile, ...]  # (master -> slave, slave -> master)
    bounds: tuple[DelayBounds, DelayBounds]  # their measured bounds (same order)
    force: ForceProfile
    plant_theta: tuple[np.ndarray, np.ndarray]
    derived: dict = field(default_factory=dict)
    base_dir: Path | None = None
    effort: tuple = (None, None)  # (master, slave) effort limits per joint (N m), None where none is known

    @property
    def wall(self) -> bool:
        return self.scenario.environment.kind == "wall"


def _models(sc: Scenario, models, base_dir):
    if models is not None:
        return tuple(models)
    from ..codegen import build_model

    out = []
    for key in ("master", "slave"):
        ref = getattr(sc, key)
        if isinstance(ref, str):
            p = Path(ref)
            if base_dir is not None and not p.is_absolute() and (base_dir / p).is_file():
                ref = str(base_dir / p)
        try:
            out.append(build_model(ref))
        except InputError as e:
            raise InputError(f"scenario.{key}", e.value, f"{e.field}: {e.reason}") from None
    return tuple(out)


def robot_effort(ref, base_dir: Path | None = None) -> tuple[float, ...] | None:
    """Effort limits per joint of a robot (URDF ``<limit effort>``, DH ``effort``), None when any is missing.

    Examples
    --------
    >>> robot_effort("so101"), robot_effort("paper-master")
    ((10.0, 10.0, 10.0, 10.0, 10.0), None)
    """
    if isinstance(ref, str):
        p = Path(ref)
        if base_dir is not None and not p.is_absolute() and (base_dir / p).is_file():
            ref = str(base_dir / p)
    return _effort_of(ref) if isinstance(ref, str) else _effort_of_spec(ref)


@functools.lru_cache(maxsize=64)
def _effort_of(ref: str) -> tuple[float, ...] | None:
    from ..spec.robot import load_robot

    return _effort_of_spec(load_robot(ref))


def _effort_of_spec(spec) -> tuple[float, ...] | None:
    bodies = getattr(spec, "bodies", None)
    if not bodies:
        return None
    eff = [getattr(getattr(b, "joint", None), "effort", None) for b in bodies]
    return None if any(e is None or not e > 0 for e in eff) else tuple(float(e) for e in eff if e is not None)


def _efforts(sc: Scenario, n: int, base: Path | None, derived: dict) -> tuple:
    """The effort limits of both sides: the scenario's ``actuators`` entries, else the robots' own."""
    out: list[np.ndarray | None] = []
    for side, key in (("master", "effort_master"), ("slave", "effort_slave")):
        given = getattr(sc.actuators, key)
        if given:
            v = _vector(f"scenario.actuators.{key}", given, n, "the joints") if len(given) != 1 else given * n
            out.append(np.asarray(v, float))
            continue
        eff = robot_effort(getattr(sc, side), base)
        if eff is not None and len(eff) == n:
            derived[f"actuators.{key}"] = "the robot description's effort limits"
            out.append(np.asarray(eff, float))
        else:
            out.append(None)
        if sc.actuators.saturate and out[-1] is None:
            raise InputError(
                f"scenario.actuators.{key}",
                [],
                "saturation needs effort limits: give them here or in the robot description (effort)",
            )
    return tuple(out)


def _vector(key: str, v, m: int, what: str) -> tuple[float, ...]:
    if len(v) != m:
        raise InputError(key, list(v), f"needs {m} entries ({what})")
    return tuple(float(x) for x in v)


def _gain(key: str, v, m: int, what: str):
    if isinstance(v, tuple) and len(v) not in (1, m):
        raise InputError(key, list(v), f"needs 1 or {m} entries ({what})")
    return v


def _q0(mf) -> tuple[float, ...]:
    """q(0) = 0, moved to the middle of the joint range where 0 lies outside it."""
    lim = (mf.meta or {}).get("joint_limits")
    q = np.zeros(mf.dof)
    if lim:
        for i, (lo, hi) in enumerate(lim):
            if lo is not None and hi is not None and not lo <= 0.0 <= hi:
                q[i] = 0.5 * (lo + hi)
    return tuple(float(v) for v in q)


def resolve(
    scenario: Scenario,
    *,
    controller: str | None = None,
    variant: str | None = None,
    prediction: str | None = None,
    force_scale: float | None = None,
    models=None,
    base_dir: str | Path | None = None,
    allow_outside_limits: bool = False,
) -> ResolvedRun:
    """Resolve ``scenario`` (with optional overrides) against its robots; raises InputError for bad input.

    Parameters
    ----------
    scenario
        The :class:`~cac_design.spec.scenario.Scenario`.
    controller, variant, prediction, force_scale
        Override ``scenario.controller``, ``scenario.cac.variant``/``prediction`` and ``scenario.force_scale``.
    models
        Optional ``(master, slave)`` models (default: built from ``scenario.master``/``slave``).
    base_dir
        Directory against which the scenario's relative file names (robots, recorded traces) are resolved.
    allow_outside_limits
        A start posture outside the robots' joint limits (over which their bounds are certified) is an
        :class:`~cac_design.errors.InputError`; with ``True`` a :class:`~.joint_ranges.JointRangeWarning`.

    Examples
    --------
    >>> from cac_design.sim.resolve import resolve
    >>> from cac_design.spec.scenario import PRESETS
    >>> r = resolve(PRESETS["A"])
    >>> r.models[0].dof, r.scenario.initial.theta_hat_m, round(r.bounds[0].d, 6)
    (2, (0.4, 0.1, 0.2, 0.32, 0.7), 0.9)
    """
    base = Path(base_dir) if base_dir is not None else None
    sc = _overridden(scenario, controller, variant, prediction, force_scale)
    mm, ms = _models(sc, models, base)
    _check_pair(sc, mm, ms)
    n, pm, ps, w = mm.dof, mm.n_params, ms.n_params, mm.task_dim
    check_grid_memory(sc, n, pm, ps)
    derived: dict = {}
    initial = _initial(sc, mm, ms, derived, allow_outside_limits)
    _check_gains(sc, mm, ms)
    op = _operator(sc, w, derived)
    env = _environment(sc, w, derived)
    tm, ts = _plant_theta(sc, mm, ms)
    profiles, bounds = _channels(sc, base)
    try:
        force = op.profile(base)
    except InputError as e:
        raise InputError("scenario.operator", e.value, f"{e.field}: {e.reason}") from None
    sc = dataclasses.replace(sc, initial=initial, operator=op, environment=env)
    effort = _efforts(sc, n, base, derived)
    ctl = make_controller(sc.controller, sc.cac, saturate=sc.actuators.saturate)
    return ResolvedRun(
        scenario=sc,
        models=(mm, ms),
        controller=ctl,
        delays=profiles,
        bounds=bounds,
        force=force,
        plant_theta=(tm, ts),
        derived=derived,
        base_dir=base,
        effort=effort,
    )


# ------------------------------------------------------------------------------------------------
# the stages of resolve, in its order (the first bad entry is the one reported)


def _overridden(
    sc: Scenario, controller: str | None, variant: str | None, prediction: str | None, force_scale: float | None
) -> Scenario:
    """``sc`` with the command line's overrides applied (an error names the scenario field)."""
    repl: dict[str, Any] = {}
    cac_repl: dict[str, Any] = {}
    if controller is not None:
        repl["controller"] = controller
    if force_scale is not None:
        if not (isinstance(force_scale, (int, float)) and math.isfinite(force_scale) and force_scale >= 0):
            raise InputError("force_scale", force_scale, "must be a finite number >= 0")
        repl["force_scale"] = float(force_scale)
    if variant is not None:
        cac_repl["variant"] = variant
    if prediction is not None:
        cac_repl["prediction"] = prediction
    try:
        if cac_repl:
            repl["cac"] = dataclasses.replace(sc.cac, **cac_repl)
        if repl:
            sc = dataclasses.replace(sc, **repl)
    except InputError as e:
        raise InputError(f"scenario.{e.field}", e.value, e.reason) from None
    return sc


def _check_pair(sc: Scenario, mm: ModelFunctions, ms: ModelFunctions) -> None:
    """Master and slave pair up: the same number of joints and the same task space."""
    if mm.dof != ms.dof:
        raise InputError(
            "scenario.slave",
            sc.slave,
            f"has {ms.dof} joints, the master {mm.dof}: a teleoperator pairs robots with the same number of joints",
        )
    if mm.task_dim != ms.task_dim:
        raise InputError(
            "scenario.slave", sc.slave, f"task space of dimension {ms.task_dim}, the master's {mm.task_dim}"
        )


#: what the entries of ``initial`` are sized by (for the error messages)
_INITIAL_WHAT = {
    "qm": "the master's joints",
    "qs": "the slave's joints",
    "dqm": "the master's joints",
    "dqs": "the slave's joints",
    "theta_hat_m": "the master's parameters",
    "theta_hat_s": "the slave's parameters",
}


def _initial(
    sc: Scenario, mm: ModelFunctions, ms: ModelFunctions, derived: dict, allow_outside_limits: bool
) -> InitialSpec:
    """The initial state sized for the robots, the empty entries derived (and said so in ``derived``)."""
    ini, n = sc.initial, mm.dof

    def fill(key: str, v: tuple, m: int, default: tuple, why: str) -> tuple[float, ...]:
        if len(v) == 0:
            derived[f"initial.{key}"] = why
            return tuple(default)
        return _vector(f"scenario.initial.{key}", v, m, _INITIAL_WHAT[key])

    qm = fill("qm", ini.qm, n, _q0(mm), "q_m(0) = 0 (inside the joint limits)")
    qs = fill("qs", ini.qs, n, _q0(ms), "q_s(0) = 0 (inside the joint limits)")
    check_start("scenario.initial.qm", qm, mm, allow=allow_outside_limits)
    check_start("scenario.initial.qs", qs, ms, allow=allow_outside_limits)
    dqm = fill("dqm", ini.dqm, n, (0.0,) * n, "dq_m(0) = 0 (the rest history)")
    dqs = fill("dqs", ini.dqs, n, (0.0,) * n, "dq_s(0) = 0 (the rest history)")
    fac = ini.theta_hat_factor
    why = "0 (no prior knowledge)" if fac == 0 else f"{fac:g} theta of the model"
    thm = fill("theta_hat_m", ini.theta_hat_m, mm.n_params, tuple(fac * mm.theta), f"theta_hat_m(0) = {why}")
    ths = fill("theta_hat_s", ini.theta_hat_s, ms.n_params, tuple(fac * ms.theta), f"theta_hat_s(0) = {why}")
    return dataclasses.replace(ini, qm=qm, qs=qs, dqm=dqm, dqs=dqs, theta_hat_m=thm, theta_hat_s=ths)


def _check_gains(sc: Scenario, mm: ModelFunctions, ms: ModelFunctions) -> None:
    """Every gain of both controllers has 1 entry or one per joint (per parameter)."""
    for side, mf in (("master", mm), ("slave", ms)):
        g = getattr(sc.cac, side)
        _gain(f"scenario.cac.{side}.K", g.K, mf.dof, "the joints")
        _gain(f"scenario.cac.{side}.Gamma", g.Gamma, mf.n_params, "the parameters")
        _gain(f"scenario.cac.{side}.P0", g.P0, mf.n_params, "the parameters")
        b = getattr(sc.baseline, side)
        _gain(f"scenario.baseline.{side}.K", b.K, mf.dof, "the joints")
        _gain(f"scenario.baseline.{side}.Gamma", b.Gamma, mf.n_params, "the parameters")


def _operator(sc: Scenario, w: int, derived: dict) -> OperatorSpec:
    """The operator with its force direction sized for the task space (default: the y axis)."""
    op = sc.operator
    if op.direction:
        direction = _vector("scenario.operator.direction", op.direction, w, "the master's task space")
        if not all(math.isfinite(v) for v in direction):
            raise InputError("scenario.operator.direction", list(direction), "must be finite")
    else:
        direction = tuple(1.0 if i == 1 else 0.0 for i in range(w))
        derived["operator.direction"] = "the y axis of the task space (the paper's F_h = [0, 1]^T F_hy)"
    return dataclasses.replace(op, direction=direction)


def _environment(sc: Scenario, w: int, derived: dict) -> EnvironmentSpec:
    """The environment with its wall normal sized for the task space."""
    env = sc.environment
    try:
        normal = env.normal_vector(w)
    except InputError as e:
        raise InputError(f"scenario.environment.{e.field}", e.value, e.reason) from None
    if not env.normal:
        derived["environment.normal"] = f"the {env.axis} axis"
    return dataclasses.replace(env, normal=normal)


def _plant_theta(sc: Scenario, mm: ModelFunctions, ms: ModelFunctions) -> tuple[np.ndarray, np.ndarray]:
    """The true robots' parameters: the scenario's ``plant`` entries, else the models' θ."""
    plant = sc.plant
    tm = np.asarray(
        _vector("scenario.plant.theta_master", plant.theta_master, mm.n_params, "the master's parameters")
        if plant.theta_master
        else mm.theta,
        float,
    )
    ts = np.asarray(
        _vector("scenario.plant.theta_slave", plant.theta_slave, ms.n_params, "the slave's parameters")
        if plant.theta_slave
        else ms.theta,
        float,
    )
    return tm, ts


def _channels(
    sc: Scenario, base: Path | None
) -> tuple[tuple[DelayProfile, DelayProfile], tuple[DelayBounds, DelayBounds]]:
    """Both channels' delay profiles (recorded traces loaded) and their bounds, Assumption 1 checked."""
    profiles, bounds = [], []
    for key in ("delay_master", "delay_slave"):
        try:
            prof = getattr(sc, key).profile(base)
            bounds.append(prof.check(sc.horizon, key))
        except InputError as e:
            raise InputError(
                f"scenario.{key}", e.value, e.reason if e.field == key else f"{e.field}: {e.reason}"
            ) from None
        profiles.append(prof)
    return (profiles[0], profiles[1]), (bounds[0], bounds[1])

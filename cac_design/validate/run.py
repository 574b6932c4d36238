"""``validate_mujoco``: one scenario's controllers driving MuJoCo arms through the delayed channel, beside our model.

The same loop (:func:`~.loop.run_loop`), the same controllers and the same channels run twice: on the
MuJoCo pair (:class:`~.plants.MujocoPlant`: contact from MuJoCo) and on the toolkit's model with its
spring wall (:class:`~.plants.ModelPlant`).  Before the first contact both integrate the same
equations by the same method, so they must agree to rounding; in contact they differ by the contact
model, which the summary measures: penetration, contact force, tracking and force transparency.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .loop import LoopRecord, run_loop

if TYPE_CHECKING:
    from ..codegen import ModelFunctions
    from ..sim.resolve import ResolvedRun
    from ..spec.robot import RobotSpec
    from ..spec.scenario import Scenario
    from ..spec.spatial import SpatialRobotSpec
    from .controller import StepController
    from .mjcf import Collisions, ContactParams

#: a robot as a scenario names it: a preset or built-in name, a file, or a spec
RobotRef: TypeAlias = "str | os.PathLike | RobotSpec | SpatialRobotSpec"

#: MuJoCo's step unless given: 0.5 ms, or the control period if that is shorter
DEFAULT_TIMESTEP = 5e-4


@dataclass(frozen=True, kw_only=True, eq=False)
class ValidationResult:
    """Both runs of a validation and their comparison (``summary``: JSON-ready)."""

    mujoco: LoopRecord
    model: LoopRecord
    summary: dict
    xml: str
    controllers: str
    scenario: object = None
    info: dict = field(default_factory=dict)


def _spec(ref: RobotRef, base_dir: str | os.PathLike | None) -> RobotSpec | SpatialRobotSpec:
    from ..spec.robot import load_robot

    if isinstance(ref, str) and base_dir is not None and (Path(base_dir) / ref).is_file():
        ref = str(Path(base_dir) / ref)
    return load_robot(ref)


def urdf_text(ref: RobotRef, base_dir: str | os.PathLike | None = None) -> str | None:
    """The URDF document behind a robot reference (a ``*.urdf`` file, a built-in URDF arm, or a TOML wrapper)."""
    from ..io import load_toml, read_text_input
    from ..spec.robot import BUILTIN_URDF, builtin_urdf_path

    if not isinstance(ref, str):
        return None
    if ref in BUILTIN_URDF:
        return builtin_urdf_path(ref).read_text()
    path = Path(base_dir) / ref if base_dir is not None and (Path(base_dir) / ref).is_file() else Path(ref)
    if not path.is_file():
        return None
    if path.suffix.lower() == ".urdf":
        return read_text_input(path, "ROBOT", what="URDF file")
    if path.suffix.lower() == ".toml":
        data = load_toml(path, "ROBOT", what="robot spec file")
        if isinstance(data, dict) and data.get("kind") == "urdf" and isinstance(data.get("urdf"), str):
            return urdf_text(data["urdf"], path.resolve().parent)
    return None


def _arm_collisions(
    ref: RobotRef, spec: RobotSpec | SpatialRobotSpec, prefix: str, base_dir: str | os.PathLike | None
) -> Collisions | None:
    """The URDF collision primitives of one arm, or ``None`` (no URDF, or none in it: capsules)."""
    from .mjcf import as_spatial, collision_geoms

    text = urdf_text(ref, base_dir)
    if text is None or "<collision" not in text:
        return None
    col = collision_geoms(text, as_spatial(spec), prefix)
    return col if col.geoms else None


def effective_mass(mf: ModelFunctions, q: np.ndarray, normal: ArrayLike) -> float:
    """m_eff = 1/(nᵀ J M⁻¹ Jᵀ n): the arm's inertia felt at its tip along n."""
    J = np.asarray(mf.J(q), float)
    M = np.asarray(mf.M(q), float)
    n = np.asarray(normal, float)
    return float(1.0 / (n @ J @ np.linalg.solve(M, J.T) @ n))


def _controllers(
    r: ResolvedRun, kind: str, rate: float, export_dir: str | os.PathLike[str]
) -> tuple[StepController, StepController, str]:
    """(master, slave, label) of ``kind`` "exported" (exported here or loaded from ``export_dir``) or "reference"."""
    from .controller import ExportedController, ReferenceController

    if kind == "reference":
        return ReferenceController(r, "master", rate), ReferenceController(r, "slave", rate), "reference"
    if kind != "exported":
        raise InputError("controllers", kind, "must be 'exported' or 'reference'")
    if not (Path(export_dir) / "master").is_dir():
        from ..deploy import export_controller

        export_dir = Path(export_dir)
        export_controller(r, rate=rate, out=export_dir, force=True)
    d = Path(export_dir)
    return ExportedController(d / "master"), ExportedController(d / "slave"), "exported"


def _pair_model(
    r: ResolvedRun, base_dir: str | os.PathLike | None, h: float, integrator: str, impedance: float
) -> tuple[str, Any, ContactParams | None, tuple[Collisions | None, Collisions | None]]:
    """(MJCF text, MjModel, contact parameters or None, collision primitives) of the resolved run's pair."""
    from .mjcf import WallGeom, contact_inverse_weight, load_pair, matched_contact, pair_xml

    sc = r.scenario
    env = sc.environment
    n3 = np.zeros(3)
    n3[: r.models[0].task_dim] = env.normal
    specs = (_spec(sc.master, base_dir), _spec(sc.slave, base_dir))
    cols = (_arm_collisions(sc.master, specs[0], "m_", base_dir), _arm_collisions(sc.slave, specs[1], "s_", base_dir))
    xml = pair_xml(*specs, wall=None, timestep=h, integrator=integrator, collisions=cols)
    model = load_pair(xml)
    contact = matched_contact(env.stiffness, contact_inverse_weight(model), impedance=impedance) if r.wall else None
    if contact is not None:  # the wall adds no mass: the inverse weight of the model without it is the same
        wall = WallGeom(normal=tuple(n3), position=env.position, contact=contact)
        xml = pair_xml(*specs, wall=wall, timestep=h, integrator=integrator, collisions=cols)
        model = load_pair(xml)
    return xml, model, contact, cols


def _force_table(sc: Scenario, profile: Any, h: float, sub: int) -> Callable[[float], np.ndarray]:
    """The operator's force F(t) (task space), tabulated on the integration grid (one evaluation per step would
    dominate the loop); off-grid times are evaluated directly."""
    direction = np.asarray(sc.operator.direction, float) * sc.force_scale
    grid = np.arange(int(round(sc.horizon / h)) + sub + 1) * h
    table = np.outer(np.asarray(profile.scalar(grid), float), direction)

    def force(t: float) -> np.ndarray:
        i = int(round(t / h))
        if 0 <= i < grid.size and abs(grid[i] - t) <= 1e-9 * h:
            return table[i]
        return direction * float(profile.scalar(t))

    return force


def _plants(r: Any, model: Any, h: float, sub: int) -> tuple:
    """The two plants of the loop: the MuJoCo arms and the toolkit's own model, at the same steps and wall."""
    from .plants import ModelPlant, MujocoPlant

    mm, ms = r.models
    env = r.scenario.environment
    return (
        MujocoPlant(model, mm.dof, mm.task_dim, sub, wall_normal=env.normal, wall_position=env.position),
        ModelPlant(
            mm,
            ms,
            h=h,
            substeps=sub,
            wall_normal=env.normal,
            wall_position=env.position,
            wall_stiffness=env.stiffness if r.wall else 0.0,
        ),
    )


def _mujoco_summary(
    h: float, integrator: str, sub: int, contact: Any, m_eff: Any, iw: Any, c_mj: float, cols: Any
) -> dict[str, Any]:
    """The ``mujoco`` part of the validation's summary: the engine's settings, the contact and the geometry."""
    import dataclasses

    return {
        "version": _mujoco_version(),
        "timestep": h,
        "integrator": integrator,
        "substeps_per_period": sub,
        "contact": None if contact is None else dataclasses.asdict(contact),
        "m_eff_initial": m_eff,
        "contact_inverse_weight": iw,
        "contact_damping_at_rest": c_mj,
        "geometry": {
            side: ("URDF collision primitives" if c is not None else "capsules between joint origins")
            for side, c in zip(("master", "slave"), cols)
        },
    }


def validate_mujoco(
    scenario: str | os.PathLike | Scenario,
    *,
    rate: float = 1000.0,
    timestep: float | None = None,
    controllers: str = "exported",
    export_dir: str | os.PathLike | None = None,
    horizon: float | None = None,
    integrator: str = "RK4",
    impedance: float = 0.95,
    base_dir: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
    prehistory: str = "none",
) -> ValidationResult:
    """Run ``scenario``'s controllers against MuJoCo arms and against our model, through the delayed channel.

    Parameters
    ----------
    scenario
        A :class:`~cac_design.spec.scenario.Scenario`, a preset name or a scenario TOML file.
    rate
        Control rate of both sides (Hz); packets are sent at every control instant.
    timestep
        MuJoCo's (and our model's) integration step (s), a divisor of the period; default 0.5 ms or the period.
    controllers
        ``"exported"``: the C controllers of ``cac_design.deploy`` (exported into ``export_dir``, or a
        temporary directory, unless it already holds ``master``/``slave``); ``"reference"``: the Python
        reference law of :mod:`.controller` (a stand-in, labelled so).
    horizon
        Override the scenario's horizon (s).
    integrator, impedance
        MuJoCo's integrator and the contact impedance d of :func:`~.mjcf.matched_contact`.
    prehistory
        What the channels carry before the first packet arrives: ``"none"`` (nothing: each controller runs its
        no-packet fallback until then, as on a real network) or ``"rest"`` (the other side at rest at its start,
        sent continuously before t = 0: the continuous-time simulator's assumption, for comparing with it).

    Returns
    -------
    ValidationResult

    Examples
    --------
    The first 50 ms of Scenario A at 4 kHz, with the Python reference law standing in for the exported C (which
    compiles first): before any contact MuJoCo and our model move alike to rounding.

    >>> import cac_design as cd
    >>> res = cd.validate_mujoco("A", rate=4000, horizon=0.05, controllers="reference")
    >>> res.summary["complete"], res.summary["free_motion"]["max_abs_dq"] < 1e-9
    (True, True)
    """
    import dataclasses

    from ..sim.resolve import resolve
    from ..spec.scenario import as_scenario as _scenario
    from .mjcf import contact_inverse_weight

    if not (np.isfinite(rate) and 1.0 <= rate <= 1e5):
        raise InputError("rate", rate, "must be a control rate in [1, 100000] Hz")
    sc = _scenario(scenario)
    if horizon is not None:
        sc = dataclasses.replace(sc, horizon=float(horizon))
    r = resolve(sc, base_dir=base_dir)
    sc = r.scenario
    mm, ms = r.models
    period = 1.0 / rate
    h = min(DEFAULT_TIMESTEP, period) if timestep is None else float(timestep)
    sub = int(round(period / h))
    if not (h > 0 and sub >= 1 and abs(sub * h - period) <= 1e-9 * period):
        raise InputError("timestep", timestep, f"must divide the control period {period:g} s")
    m_eff = effective_mass(ms, np.asarray(sc.initial.qs, float), sc.environment.normal)
    xml, model, contact, cols = _pair_model(r, base_dir, h, integrator, impedance)
    force = _force_table(sc, r.force, h, sub)
    plants = _plants(r, model, h, sub)
    q0 = (np.asarray(sc.initial.qm, float), np.asarray(sc.initial.qs, float))
    with tempfile.TemporaryDirectory(prefix="cac-validate-") as tmp:  # the export, unless export_dir is given
        cm, cs, kind = _controllers(r, controllers, rate, export_dir if export_dir is not None else tmp)
        recs = [
            run_loop(
                p,
                cm,
                cs,
                r.delays,
                force,
                rate=rate,
                horizon=sc.horizon,
                q0=q0,
                progress=progress,
                prehistory=prehistory,
            )
            for p in plants
        ]
    from .compare import compare

    iw = contact_inverse_weight(model)
    c_mj = contact.damping / (iw * (1.0 - contact.impedance)) if contact is not None else 0.0
    summary = compare(recs[0], recs[1], r, period=period, c_mujoco=c_mj)
    summary.update(
        controllers={"kind": kind, "master": cm.label, "slave": cs.label, "stand_in": kind == "reference"},
        mujoco=_mujoco_summary(h, integrator, sub, contact, m_eff, iw, c_mj, cols),
        rate_hz=rate,
        scenario=sc.name,
        horizon=sc.horizon,
        sampled_stability=_sampled_stability(r, period),
    )
    return ValidationResult(
        mujoco=recs[0],
        model=recs[1],
        summary=summary,
        xml=xml,
        controllers=kind,
        scenario=sc,
        info={"export_dir": str(export_dir) if export_dir is not None else ""},
    )


def _mujoco_version() -> str:
    import mujoco

    return str(mujoco.__version__)


def _sampled_stability(r: ResolvedRun, period: float) -> dict:
    """K Δ / λ_min(M(q0)) of each side: the held damping torque −K q̇ is stable only below 2."""
    out = {}
    for side, mf, q0 in (("master", r.models[0], r.scenario.initial.qm), ("slave", r.models[1], r.scenario.initial.qs)):
        K = np.max(np.atleast_1d(np.asarray(getattr(r.scenario.cac, side).K, float)))
        lam = float(np.linalg.eigvalsh(np.asarray(mf.M(np.asarray(q0, float)), float))[0])
        out[side] = {
            "K_dt_over_lambda_min_M": float(K * period / lam),
            "lambda_min_M": lam,
            "limit": 2.0,
            "note": "zero-order hold of -K dq on the lightest mode: stable below 2",
        }
    return out

"""Inputs of the LMIs Π (Theorem) and Ξ (Proposition) resolved from robots, a scenario and explicit values.

Entry points: :func:`lmi_inputs_for` → :class:`~cac_design.analysis.lmi_inputs.LmiInputs`, and
:func:`resolve_lmi_inputs` → :class:`ResolvedLmiInputs` (the same inputs with the provenance of every number).

Precedence, per quantity: an explicit keyword, else the scenario (gains, delay bounds, form, robots), else the
named robots (ρ_i^M, n), else the paper's operating point and robots.  Errors name the library field the value
came from (``h_m``, ``scenario.delay_master``, ``scenario.cac.master.K``, ``master`` …), never a CLI flag.

Delay bounds.  The Theorem and the Proposition assume 0 ≤ T_i(t) ≤ h_i and |Ṫ_i(t)| ≤ d_i < 1 for *all* t ≥ 0
(Assumption 1, eqs. (BoundofDelay), (BoundofDelaysderivative)).  The default ``delay_bounds="global"`` takes the
profile's bounds valid for all t (:attr:`~cac_design.spec.delays.DelayBounds.h_global`, ``d_global``): for a
sum of sinusoids h = offset + Σ|a_k| and d = Σ|a_k ω_k| (the triangle inequality), for a recorded trace the
exact maxima of its PCHIP interpolant (which holds its end values outside the record).  They are never below
the maxima measured on [0, horizon], and the LMI condition is monotone in every h_i and d_i (the closed form:
(h_m + h_s)² < α_m α_s with α_i decreasing in d_j), so a feasible verdict at these bounds also holds at the
true ones.  ``delay_bounds="horizon"`` uses the maxima measured on [0, horizon] instead — the bounds a
finite run actually meets, appropriate for checking one simulation, not for a stability claim.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from ..errors import CacError, InputError
from .lmi_inputs import PAPER_DOF, PAPER_POINT, PAPER_RHO_MAX, Form, LmiInputs

if TYPE_CHECKING:
    from ..spec.robot import RobotSpec
    from ..spec.scenario import Scenario

DelayBoundsChoice = Literal["global", "horizon"]

#: What each choice of delay bounds means (carried by every resolved record).
DELAY_BOUNDS_NOTE: dict[str, str] = {
    "global": "bounds of the delay profiles valid for all t ≥ 0, as Assumption 1 requires (sinusoids: "
    "h = offset + Σ|a_k|, d = Σ|a_k ω_k|; recorded traces: exact maxima of the PCHIP interpolant, end "
    "values held); never below the maxima on [0, horizon], and the LMI is monotone in h_i, d_i, so a "
    "feasible verdict holds at the true bounds",
    "horizon": "maxima of T and |dT/dt| measured on [0, horizon]: valid for a run of that length only",
}
BASELINE_NOTE = "the LMI was derived for the proposed controller; with the baseline's gains it is informative only"
_SIDES = (("m", "master"), ("s", "slave"))


class InertiaBounded(Protocol):
    """What the LMI needs of a robot model (e.g. :class:`~cac_design.codegen.ModelFunctions`)."""

    @property
    def dof(self) -> int: ...

    @property
    def rho_max(self) -> float: ...


@dataclass(frozen=True, kw_only=True)
class ResolvedLmiInputs:
    """:class:`LmiInputs` together with where each of its numbers came from.

    Attributes
    ----------
    inputs
        The validated inputs of Π, eq. (LMI_PI), or Ξ (Proposition).
    sources
        Quantity (``h_m`` … ``k_s``, ``rho_m``, ``rho_s``, ``dof``, ``form``) → one phrase naming its origin;
        ``"given"`` for an explicit keyword.
    robots
        Names of the master and slave models used for ρ_i^M and n (``None``: the paper robots' tabulated ρ^M).
    scenario, controller
        The scenario (its name, or the file as given) and the controller whose gains were taken (``None``
        without a scenario).
    delay_bounds
        Without a scenario ``None``; else ``{"choice", "note", "master", "slave"}`` with each channel's
        :meth:`~cac_design.spec.delays.DelayBounds.as_dict`.
    notes
        Caveats, e.g. that the LMI is informative only for the baseline's gains.
    ratio
        The ray h_s/h_m along which the largest delay bound is sought
        (:func:`~cac_design.analysis.margin.delay_margin`): with a scenario, its own ratio at the checked
        point (h_s/h_m of :attr:`inputs`), else ``None`` (h_m = h_s).
    """

    inputs: LmiInputs
    sources: dict[str, str]
    robots: tuple[str, str] | None = None
    scenario: str | None = None
    controller: str | None = None
    delay_bounds: dict[str, Any] | None = None
    notes: tuple[str, ...] = field(default=())
    ratio: float | None = None

    def provenance(self) -> dict[str, Any]:
        """JSON-ready ``robots``, ``scenario``, ``controller``, ``delay_bounds`` and ``notes``."""
        return {
            "robots": None if self.robots is None else {"master": self.robots[0], "slave": self.robots[1]},
            "scenario": self.scenario,
            "controller": self.controller,
            "delay_bounds": self.delay_bounds,
            "notes": list(self.notes),
        }


def _scoped(exc: InputError, prefix: str) -> InputError:
    """``exc`` with its field placed under ``prefix`` (``"kind"`` → ``"scenario.delay_master.kind"``)."""
    if exc.field == prefix or exc.field.startswith(prefix + "."):
        return exc
    if exc.field in ("--config", "--scenario") and prefix == "scenario":
        return exc.with_field("scenario")
    return exc.with_field(f"{prefix}.{'file' if exc.field == 'delays.file' else exc.field}")


def _load_scenario(
    scenario: Scenario | str | os.PathLike[str], base_dir: str | os.PathLike[str] | None
) -> tuple[Scenario, Path | None, str]:
    """(scenario, directory for its relative file names, label: its name, or the file as given)."""
    from ..spec.scenario import PRESETS, Scenario, load_scenario

    base = None if base_dir is None else Path(base_dir)
    if isinstance(scenario, Scenario):
        return scenario, base, scenario.name
    key = os.fspath(scenario)
    if key in PRESETS:
        return PRESETS[key], base, key
    path = Path(key)
    if not path.is_file():
        raise InputError("scenario", key, f"neither a preset ({', '.join(PRESETS)}) nor a scenario file")
    try:
        sc = load_scenario(path)
    except InputError as exc:
        raise _scoped(exc, "scenario") from None
    return sc, (base if base is not None else path.resolve().parent), key


def _robot_ref(robot: str | os.PathLike[str] | RobotSpec, base: Path | None) -> str | os.PathLike[str] | RobotSpec:
    """A robot named by a scenario file: a relative spec path is looked up beside the scenario first."""
    from ..spec.robot import PRESETS

    if not isinstance(robot, (str, os.PathLike)) or os.fspath(robot) in PRESETS or base is None:
        return robot
    path = Path(robot)
    if not path.is_absolute() and (base / path).is_file():
        return base / path
    return robot


def _robot_name(robot: Any) -> str:
    name = getattr(robot, "name", None)
    return str(name) if name else os.fspath(robot) if isinstance(robot, (str, os.PathLike)) else repr(robot)


def _build(robot: Any, field_: str) -> InertiaBounded:
    try:
        from ..codegen import build_model
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise CacError(f"cannot load the robot model {_robot_name(robot)} ({exc}); give rho_m, rho_s and dof") from None
    try:
        return build_model(robot)
    except InputError as exc:
        raise (exc.with_field(field_) if exc.field == "ROBOT" else _scoped(exc, field_)) from None


def _diag_gain(K: Any, n: int, field_: str) -> Any:
    """A scenario gain (scalar, or a tuple of diagonal entries, one or n of them) as the LMI's K."""
    if not isinstance(K, tuple):
        return float(K)
    if len(K) not in (1, n):
        raise InputError(field_, list(K), f"needs 1 or {n} diagonal entries for n = {n}")
    return np.diag(np.broadcast_to(np.asarray(K, dtype=float), (n,)))


def resolve_lmi_inputs(
    scenario: Scenario | str | os.PathLike[str] | None = None,
    *,
    master: str | os.PathLike[str] | RobotSpec | None = None,
    slave: str | os.PathLike[str] | RobotSpec | None = None,
    models: tuple[InertiaBounded, InertiaBounded] | None = None,
    controller: Literal["cac", "baseline"] | None = None,
    form: Form | Literal["theorem", "proposition"] | None = None,
    delay_bounds: DelayBoundsChoice = "global",
    base_dir: str | os.PathLike[str] | None = None,
    h_m: float | None = None,
    h_s: float | None = None,
    d_m: float | None = None,
    d_s: float | None = None,
    lam_m: float | None = None,
    lam_s: float | None = None,
    K_m: Any = None,
    K_s: Any = None,
    rho_m: float | None = None,
    rho_s: float | None = None,
    dof: int | None = None,
) -> ResolvedLmiInputs:
    """Resolve the data of Π, eq. (LMI_PI), or Ξ (Proposition) and record where each number came from.

    Parameters
    ----------
    scenario
        A :class:`~cac_design.spec.scenario.Scenario`, a preset name (``"A"``, ``"B"``) or a scenario TOML
        file.  Gives the robots, the gains K_i, λ_i of ``scenario.cac`` (or of ``scenario.baseline`` when the
        controller is the baseline), the delay bounds of its delay profiles and the form: Ξ when the slave
        meets a wall or an operator force acts (eqs. (dynamics) with F_h, F_e ≠ 0), else Π.
    master, slave
        Robots (preset name, robot spec file or :class:`~cac_design.spec.robot.RobotSpec`) whose models give
        ρ_i^M (property P1) and n; override the scenario's.  A robot named by a scenario file by a relative
        path is looked up beside that file first.
    models
        Already built models (anything with ``dof`` and ``rho_max``, e.g. ``build_model(...)``), instead of
        ``master``/``slave``.
    controller
        ``"cac"`` or ``"baseline"``: whose gains to take from the scenario (default ``scenario.controller``).
    form
        Override the form chosen from the scenario (without a scenario: the Theorem).
    delay_bounds
        ``"global"`` (default: bounds valid for all t ≥ 0, as the Theorem requires) or ``"horizon"`` (maxima
        on the scenario's horizon); see the module docstring.
    base_dir
        Directory against which a :class:`Scenario` object's relative file names are resolved (a scenario
        file's own directory by default).
    h_m, h_s, d_m, d_s, lam_m, lam_s, K_m, K_s, rho_m, rho_s, dof
        Explicit values; each overrides the scenario, the robots and the paper defaults
        (see :class:`~cac_design.analysis.lmi_inputs.LmiInputs` for their meaning).

    Returns
    -------
    ResolvedLmiInputs

    Raises
    ------
    cac_design.errors.InputError
        Naming the field the offending value came from: the keyword (``"h_m"``, ``"K_s"``), the scenario key
        (``"scenario.delay_master"``, ``"scenario.cac.slave.K"``), or the robot (``"master"``, ``"slave"``).

    Notes
    -----
    Without a scenario or robots, ρ_i^M are the paper robots' (:data:`~cac_design.analysis.lmi_inputs.PAPER_RHO_MAX`,
    equal to their models' bounds) and n = 2, so no model is built and SymPy is never imported; for any other n
    without robots, ``rho_m`` and ``rho_s`` must be given.

    Examples
    --------
    >>> r = resolve_lmi_inputs("A")            # T_m = 0.3 + 0.2 sin 2t + 0.1 sin 5t: h_m = 0.6, d_m = 0.9
    >>> r.inputs.form.matrix, round(r.inputs.h_m, 12), r.inputs.d_m
    ('Ξ', 0.6, 0.9)
    >>> r.sources["form"]
    'scenario A: operator force (pulse) ⇒ Proposition (Ξ)'
    >>> r.delay_bounds["choice"], round(r.delay_bounds["master"]["h"], 4)   # measured on [0, 20 s] below h_m
    ('global', 0.5926)
    """
    _check_arguments(delay_bounds, controller, dof, models, master, slave)
    given: dict[str, Any] = {
        k: v
        for k, v in (
            ("h_m", h_m),
            ("h_s", h_s),
            ("d_m", d_m),
            ("d_s", d_s),
            ("lam_m", lam_m),
            ("lam_s", lam_s),
            ("K_m", K_m),
            ("K_s", K_s),
            ("rho_m", rho_m),
            ("rho_s", rho_s),
        )
        if v is not None
    }
    acc = _Record()
    sc, base, label = (None, None, None) if scenario is None else _load_scenario(scenario, base_dir)
    if controller is not None and sc is None:
        raise InputError("controller", controller, "selects the gains of a scenario: give a scenario too")
    ctl = None
    bounds_rec: dict[str, Any] | None = None
    scenario_K: dict[str, tuple[Any, str]] = {}
    if sc is not None:
        ctl = controller or sc.controller
        bounds_rec, scenario_K = _from_scenario(sc, f"scenario {label}", base, ctl, delay_bounds, acc)
    built, robots, robot_field = _robots(models, master, slave, sc, base)
    n = _dof_and_inertia(built, robots, robot_field, models is None, given, dof, acc)
    _gains(sc, given, n, scenario_K, built is not None, acc)
    form_value = _form(form, sc, label, acc)
    try:
        x = LmiInputs(**acc.vals, form=form_value, dof=n)
    except InputError as exc:
        where, what = acc.blame.get(exc.field, (exc.field, ""))
        raise InputError(where, exc.value, f"{what} {exc.reason}" if what else exc.reason) from None
    ratio = x.h_s / x.h_m if sc is not None and x.h_m > 0 and x.h_s > 0 else None
    return ResolvedLmiInputs(
        inputs=x,
        sources=acc.src,
        robots=robots,
        scenario=label,
        controller=ctl,
        delay_bounds=bounds_rec,
        notes=tuple(acc.notes),
        ratio=ratio,
    )


@dataclass
class _Record:
    """What :func:`resolve_lmi_inputs` gathers: the values, where each came from, whom to blame in an error."""

    vals: dict[str, Any] = field(default_factory=dict)
    src: dict[str, str] = field(default_factory=dict)
    #: LmiInputs field -> (field to name in an error, what the value is)
    blame: dict[str, tuple[str, str]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _check_arguments(delay_bounds: Any, controller: Any, dof: Any, models: Any, master: Any, slave: Any) -> None:
    if delay_bounds not in ("global", "horizon"):
        raise InputError("delay_bounds", delay_bounds, "must be 'global' or 'horizon'")
    if controller is not None and controller not in ("cac", "baseline"):
        raise InputError("controller", controller, "must be 'cac' or 'baseline'")
    if dof is not None and (isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or dof < 1):
        raise InputError("dof", dof, "must be a positive integer")
    if models is not None and (master is not None or slave is not None):
        raise InputError("models", "models and master/slave", "give built models or robots, not both")


def _from_scenario(
    sc: Scenario, tag: str, base: Path | None, ctl: str, delay_bounds: str, acc: _Record
) -> tuple[dict[str, Any], dict[str, tuple[Any, str]]]:
    """The scenario's gains λ_i (K_i kept for later, once n is known) and delay bounds h_i, d_i."""
    group = "cac" if ctl == "cac" else "baseline"
    gains = sc.cac if ctl == "cac" else sc.baseline
    if ctl == "baseline":
        acc.notes.append(BASELINE_NOTE)
    bounds_rec: dict[str, Any] = {"choice": delay_bounds, "note": DELAY_BOUNDS_NOTE[delay_bounds]}
    scenario_K: dict[str, tuple[Any, str]] = {}
    for s, side in _SIDES:
        g = getattr(gains, side)
        acc.vals[f"lam_{s}"], acc.src[f"lam_{s}"] = g.lam, f"{tag}: {group}.{side}.lam"
        acc.blame[f"lam_{s}"] = (f"scenario.{group}.{side}.lam", "")
        scenario_K[s] = (g.K, f"scenario.{group}.{side}.K")
        acc.src[f"k_{s}"] = f"{tag}: {group}.{side}.K"
        key = f"delay_{side}"
        try:
            b = getattr(sc, key).profile(base).check(sc.horizon, f"scenario.{key}")
        except InputError as exc:
            raise _scoped(exc, f"scenario.{key}") from None
        bounds_rec[side] = b.as_dict()
        h, d = (b.h_global, b.d_global) if delay_bounds == "global" else (b.h, b.d)
        what = "global (all t ≥ 0)" if delay_bounds == "global" else f"[0, {sc.horizon:g} s]"
        acc.vals[f"h_{s}"], acc.src[f"h_{s}"] = h, f"{tag}: {key}, {what} bound of T"
        acc.vals[f"d_{s}"], acc.src[f"d_{s}"] = d, f"{tag}: {key}, {what} bound of |dT/dt|"
        acc.blame[f"h_{s}"] = (f"scenario.{key}", f"its {what} delay bound h")
        acc.blame[f"d_{s}"] = (f"scenario.{key}", f"its {what} delay-rate bound d")
    return bounds_rec, scenario_K


def _robots(
    models: Any, master: Any, slave: Any, sc: Scenario | None, base: Path | None
) -> tuple[tuple[InertiaBounded, InertiaBounded] | None, tuple[str, str] | None, tuple[str, str]]:
    """``(built, names, fields)``: the models, or the named robots (keywords first, then the scenario's), or none."""
    robot_field = ("models[0]", "models[1]")
    if models is not None:
        if len(models) != 2:
            raise InputError("models", models, "must be a (master, slave) pair")
        return (models[0], models[1]), (_robot_name(models[0]), _robot_name(models[1])), robot_field
    refs = [master, slave]
    fields_ = ["master", "slave"]
    if sc is not None:
        for i, side in enumerate(("master", "slave")):
            if refs[i] is None:
                refs[i], fields_[i] = _robot_ref(getattr(sc, side), base), f"scenario.{side}"
    if refs[0] is None and refs[1] is None:
        return None, None, robot_field
    refs = [refs[0] if refs[0] is not None else "paper-master", refs[1] if refs[1] is not None else "paper-slave"]
    robot_field = (fields_[0], fields_[1])
    built = (_build(refs[0], robot_field[0]), _build(refs[1], robot_field[1]))
    return built, (_robot_name(built[0]), _robot_name(built[1])), robot_field


def _dof_and_inertia(
    built: tuple[InertiaBounded, InertiaBounded] | None,
    robots: tuple[str, str] | None,
    robot_field: tuple[str, str],
    named: bool,
    given: dict[str, Any],
    dof: int | None,
    acc: _Record,
) -> int:
    """n and ρ_i^M (property P1): from the models, else from the given values or the paper robots' table."""
    if built is not None:
        n_m, n_s = int(built[0].dof), int(built[1].dof)
        if n_m != n_s:
            raise InputError(
                robot_field[1],
                robots[1] if robots else None,
                f"has {n_s} DOF and the master {n_m}: the LMI couples q̇_m with L_s, so both robots need the same n",
            )
        if dof is not None and dof != n_m:
            raise InputError("dof", dof, f"the robots have n = {n_m}")
        acc.src["dof"] = f"robots {robots[0]}, {robots[1]}: dof" if robots else "models: dof"
        for i, (s, _) in enumerate(_SIDES):
            acc.vals[f"rho_{s}"] = float(built[i].rho_max)
            acc.src[f"rho_{s}"] = (
                f"robot {robots[i]}: build_model().rho_max" if named and robots else f"models[{i}].rho_max"
            )
            acc.blame[f"rho_{s}"] = (robot_field[i], "its inertia bound rho_max")
        return n_m
    n_K = next((np.shape(given[k])[0] for k in ("K_m", "K_s") if k in given and np.ndim(given[k]) == 2), None)
    n = dof if dof is not None else n_K if n_K is not None else PAPER_DOF
    acc.src["dof"] = "given" if dof is not None else "K_m/K_s size" if n_K is not None else "paper robots' dof"
    for s, side in _SIDES:
        if f"rho_{s}" in given:
            continue
        if n != PAPER_DOF:
            raise InputError(
                f"rho_{s}",
                None,
                f"needed: no robot model gives ρ^M for n = {n}; name the robots or give both inertia bounds",
            )
        name = f"paper-{side}"
        acc.vals[f"rho_{s}"] = PAPER_RHO_MAX[name]
        acc.src[f"rho_{s}"] = f"paper robot {name}: ρ^M = λ_max(M) at q2 = 0 (tabulated)"
    return int(n)


def _gains(
    sc: Scenario | None,
    given: dict[str, Any],
    n: int,
    scenario_K: dict[str, tuple[Any, str]],
    have_models: bool,
    acc: _Record,
) -> None:
    """The paper's operating point (no scenario) or the scenario's K_i, then the explicitly given values."""
    if sc is None:  # the paper's operating point for whatever is not given
        for k in ("h_m", "h_s", "d_m", "d_s", "lam_m", "lam_s"):
            acc.vals[k], acc.src[k] = PAPER_POINT[k], "paper default"
        for s, _ in _SIDES:
            acc.vals[f"K_{s}"], acc.src[f"k_{s}"] = PAPER_POINT[f"k_{s}"], "paper default"
    else:
        for s, _ in _SIDES:
            if f"K_{s}" not in given:
                K, where = scenario_K[s]
                acc.vals[f"K_{s}"] = _diag_gain(K, n, where)
                acc.blame[f"K_{s}"] = (where, "")
    for k, v in given.items():
        acc.vals[k] = v
        acc.src["k_" + k[2:] if k.startswith("K_") else k] = "given"
        acc.blame.pop(k, None)
    if have_models:
        for k in ("K_m", "K_s"):
            if k in given and np.ndim(given[k]) == 2 and np.shape(given[k]) != (n, n):
                raise InputError(k, given[k], f"must be {n}x{n} for the robots' n = {n}")


def _form(form: Any, sc: Scenario | None, label: str | None, acc: _Record) -> Form:
    """Π (Theorem) or Ξ (Proposition): given, else Ξ when a wall or an operator force acts, else Π."""
    if form is not None:
        try:
            value, acc.src["form"] = Form(form), "given"
        except ValueError:
            raise InputError("form", form, "must be 'theorem' or 'proposition'") from None
        return value
    if sc is None:
        acc.src["form"] = "default: Theorem (free motion)"
        return Form.THEOREM
    why = []
    if sc.environment.kind == "wall":
        why.append(f"wall at {sc.environment.axis} = {sc.environment.position:g} m")
    if sc.operator.kind != "none" and sc.force_scale != 0.0:
        why.append(f"operator force ({sc.operator.kind})")
    acc.src["form"] = (
        f"scenario {label}: {' and '.join(why)} ⇒ Proposition (Ξ)"
        if why
        else f"scenario {label}: free motion, no operator force ⇒ Theorem (Π)"
    )
    return Form.PROPOSITION if why else Form.THEOREM


def lmi_inputs_for(
    scenario: Scenario | str | os.PathLike[str] | None = None,
    **kwargs: Any,
) -> LmiInputs:
    """The :class:`LmiInputs` of a scenario and/or robots: :func:`resolve_lmi_inputs` without the provenance.

    Takes the same arguments as :func:`resolve_lmi_inputs` (all but ``scenario`` keyword-only).

    Examples
    --------
    >>> from cac_design.analysis import check_lmi
    >>> x = lmi_inputs_for("B", K_m=50.0)          # Scenario B's delays and gains, K_m = 50 I
    >>> x.form.value, x.k_m, x.k_s
    ('proposition', 50.0, 100.0)
    >>> check_lmi(x, "closed-form").feasible
    True
    >>> lmi_inputs_for(h_m=0.3).h_s                # no scenario: the paper's operating point
    1.2
    """
    return resolve_lmi_inputs(scenario, **kwargs).inputs


def sources_as(sources: Mapping[str, str], given: Mapping[str, str]) -> dict[str, str]:
    """``sources`` with each ``"given"`` replaced by ``given[quantity]`` (e.g. the CLI flag that set it)."""
    return {k: given.get(k, v) if v == "given" else v for k, v in sources.items()}


__all__ = [
    "DELAY_BOUNDS_NOTE",
    "InertiaBounded",
    "ResolvedLmiInputs",
    "lmi_inputs_for",
    "resolve_lmi_inputs",
    "sources_as",
]

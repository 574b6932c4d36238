"""Drawing a batch: every run's complete scenario, decided before anything is integrated.

The plan is made in the calling process, from the :class:`~.spec.BatchSpec` alone: sample i draws its delays,
model error and force from ``default_rng([seed, i, aspect])`` (aspects: 0 the master's channel, 1 the
slave's, 2 the parameters, 3 the force), so it is the same draw at every point of the gain grid and
whatever the number of runs, the chunking or the executor.  A run is a :class:`RunRecipe`: a complete
:class:`~cac_design.spec.scenario.Scenario` (its TOML replays the run with ``cac-design simulate``; a
recorded channel names the CSV file written beside it) plus the data of its recorded traces and the
table columns known before it runs (gains, measured delay bounds, parameter factors, force settings,
the LMI's verdict at the run's delays and gains).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import DelaySpec, OperatorSpec, PlantSpec, Scenario
from .profiles import DelayBox, default_bounds, random_smooth_delay, resample_trace
from .spec import GAIN_AXES, BatchSpec, ParameterVariation, draw, grid_points

CHANNELS = (("delay_master", "m"), ("delay_slave", "s"))
#: aspects of a sample's random streams
ASPECT_DELAY_M, ASPECT_DELAY_S, ASPECT_PARAMS, ASPECT_FORCE = 0, 1, 2, 3


@dataclass(frozen=True, kw_only=True, eq=False)
class RunRecipe:
    """One run of a batch: its scenario, its recorded traces' data, its table columns known in advance."""

    run: int
    point: int
    sample: int
    scenario: Scenario
    traces: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


def trace_file(key: str) -> str:
    """The file name a run's recorded channel refers to (written beside its scenario on export)."""
    return f"{key}.csv"


def apply_gains(sc: Scenario, point: dict[str, float]) -> Scenario:
    """The scenario with the gains of a grid point set on its controller's sides."""
    if not point:
        return sc
    which = "cac" if sc.controller == "cac" else "baseline"
    spec = getattr(sc, which)
    sides = {"master": {}, "slave": {}}  # type: dict[str, dict[str, float]]
    for name, value in point.items():
        fld, on = GAIN_AXES[name]
        for side in on:
            sides[side][fld] = value
    try:
        new = dataclasses.replace(
            spec, **{side: dataclasses.replace(getattr(spec, side), **vals) for side, vals in sides.items() if vals}
        )
    except InputError as e:
        raise InputError("grid", point, f"{e.field}: {e.reason}") from None
    return dataclasses.replace(sc, **{which: new})


# ------------------------------------------------------------------------------------------------
# model error


@dataclass(frozen=True, kw_only=True, eq=False)
class ThetaSampler:
    """Draws one side's true θ: physical parameters perturbed and θ re-evaluated, or θ perturbed directly."""

    mode: str
    spread: float
    nominal: np.ndarray
    names: tuple[str, ...]  # perturbed quantities (physical parameter names, or θ names)
    values: np.ndarray  # their nominal values
    fixed: dict[str, float] = field(default_factory=dict)  # physical parameters that are not perturbed
    theta_fn: Any = None  # physical: θ(**params)

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(θ, factors): factors ~ U(1 − spread, 1 + spread), one per perturbed quantity."""
        f = rng.uniform(1.0 - self.spread, 1.0 + self.spread, len(self.names))
        if self.mode == "theta":
            return self.nominal * f, f
        vals = dict(self.fixed)
        vals.update({n: float(v) for n, v in zip(self.names, self.values * f)})
        return np.asarray(self.theta_fn(**vals), float).ravel(), f


def theta_sampler(key: str, model: Any, var: ParameterVariation) -> ThetaSampler:
    """The sampler of one side (``key`` = ``"master"`` or ``"slave"``), from the side's model alone (physical
    mode: the physical-parameter map the model carries, :func:`planar_sampler` or :func:`spatial_sampler`)."""
    nominal = np.asarray(model.theta, float)
    if var.mode == "theta":
        return ThetaSampler(
            mode="theta", spread=var.spread, nominal=nominal, names=tuple(model.theta_names), values=nominal
        )
    if getattr(model, "meta", {}).get("kind") == "spatial":
        return spatial_sampler(key, model, var)
    return planar_sampler(key, model, var, nominal)


#: the float operation of each binary node of a θ tree (:mod:`cac_design.symbolic.physical`)
_TREE_OPS = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": lambda a, b: a / b,
    "**": lambda a, b: a**b,
}


def evaluate_tree(tree: Any, values: dict[str, float]) -> float:
    """The value of a θ tree (``meta['physical_parameters']['theta']`` of a planar model) at ``values``.

    The tree is the Python code SymPy's ``lambdify`` prints for the θ entry, as plain lists (see
    :mod:`cac_design.symbolic.physical`); the same float operations in the same order give its values bit for bit.
    """
    if isinstance(tree, str):
        return values[tree]
    if not isinstance(tree, list):
        return tree
    if tree[0] == "neg":
        return -evaluate_tree(tree[1], values)
    return _TREE_OPS[tree[0]](evaluate_tree(tree[1], values), evaluate_tree(tree[2], values))


def planar_sampler(key: str, model: Any, var: ParameterVariation, nominal: np.ndarray) -> ThetaSampler:
    """The physical sampler of a planar robot, from the physical-parameter map its model carries
    (``meta['physical_parameters']``: names, values, the kinematic ones, θ as trees; no symbolic layer)."""
    phys = getattr(model, "meta", {}).get("physical_parameters")
    if not phys:
        raise InputError(
            "parameters.mode",
            "physical",
            f"the {key}'s model carries no map from its physical parameters to θ; use mode 'theta'",
        )
    params = list(phys["names"])
    value = dict(zip(params, (float(v) for v in phys["values"])))
    kin = set(phys["kinematic"])
    free = [p for p in params if p not in kin]
    if not free:
        raise InputError(
            "parameters.mode",
            "physical",
            f"every physical parameter of the {key} enters its "
            "kinematics (compiled into the simulator); use mode 'theta'",
        )
    trees = phys["theta"]

    def theta_fn(**kw: float) -> list[float]:
        return [evaluate_tree(t, kw) for t in trees]

    fixed = {p: value[p] for p in params if p in kin}
    vals = np.array([value[p] for p in free])
    th0 = np.asarray(theta_fn(**fixed, **{p: float(v) for p, v in zip(free, vals)}), float)
    if th0.shape != nominal.shape or not np.allclose(th0, nominal, rtol=1e-9, atol=1e-12):
        raise InputError(
            "parameters.mode",
            "physical",
            f"the {key}'s θ re-evaluated from its physical parameters "
            f"({th0.tolist()}) differs from its model's ({nominal.tolist()}); use mode 'theta'",
        )
    return ThetaSampler(
        mode="physical",
        spread=var.spread,
        nominal=nominal,
        names=tuple(free),
        values=vals,
        fixed=fixed,
        theta_fn=theta_fn,
    )


#: one body's inertial parameters in the model's order (about the body origin, tensor entries)
_BODY = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")


def _body_split(pi: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(m, c, I_c) of one body from (m, m c, I_o): the parallel-axis theorem I_o = I_c + m (cᵀc E − c cᵀ)."""
    m = float(pi[0])
    c = pi[1:4] / m if m > 0 else np.zeros(3)
    ixx, ixy, ixz, iyy, iyz, izz = pi[4:10]
    i_o = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], float)
    return m, c, i_o - m * (float(c @ c) * np.eye(3) - np.outer(c, c))


def _body_join(m: float, c: np.ndarray, i_c: np.ndarray) -> list[float]:
    """(m, m c, I_o) of one body from its mass, centre of mass and inertia about it (inverse of :func:`_body_split`)."""
    i_o = i_c + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return [m, *(m * c), i_o[0, 0], i_o[0, 1], i_o[0, 2], i_o[1, 1], i_o[1, 2], i_o[2, 2]]


def spatial_sampler(key: str, model: Any, var: ParameterVariation) -> ThetaSampler:
    """The physical sampler of a spatial arm, from its model's numbers alone (no symbolic layer).

    Every body's mass ``m<k>``, centre-of-mass coordinates ``cx<k>, cy<k>, cz<k>`` and the scale ``Ic<k>``
    of its inertia about the centre of mass (nominal 1) are perturbed, and the joints' armature and
    friction coefficients (``Ia<k>, Fv<k>, Fc<k>``) when modelled, so every draw is a physical body
    (m > 0, I_c positive definite when it was).  θ is recomputed as θ = A⁻¹ T π with the base-parameter
    map β = T π and β = A θ that the model carries (``meta['base_parameters']['T']``, ``meta['theta_map']``).
    """
    meta = model.meta
    try:
        names = list(meta["physical_parameters"]["names"])
        pi0 = np.asarray(meta["physical_parameters"]["values"], float)
        T = np.asarray(meta["base_parameters"]["T"], float)
        A = np.asarray(meta["theta_map"], float)
    except (KeyError, TypeError):
        raise InputError(
            "parameters.mode",
            "physical",
            f"the {key}'s model carries no physical parameters (a cache entry of an older version); use mode 'theta'",
        ) from None
    index = {n: k for k, n in enumerate(names)}
    bodies = sorted({int(n[1:]) for n in names if n.startswith("m") and n[1:].isdigit()})
    pert: list[tuple[str, float]] = []
    for b in bodies:
        m, c, _ = _body_split(np.array([pi0[index[f"{s}{b}"]] for s in _BODY]))
        pert += [(f"m{b}", m), (f"cx{b}", c[0]), (f"cy{b}", c[1]), (f"cz{b}", c[2]), (f"Ic{b}", 1.0)]
    pert += [(n, float(pi0[k])) for n, k in index.items() if n.rstrip("0123456789") in ("Ia", "Fv", "Fc")]

    def theta_fn(**kw: float) -> list[float]:
        pi = pi0.copy()
        for b in bodies:
            cols = [index[f"{s}{b}"] for s in _BODY]
            _, _, i_c = _body_split(pi0[cols])
            c = np.array([kw[f"cx{b}"], kw[f"cy{b}"], kw[f"cz{b}"]])
            pi[cols] = _body_join(kw[f"m{b}"], c, kw[f"Ic{b}"] * i_c)
        for n, k in index.items():
            if n in kw and n.rstrip("0123456789") in ("Ia", "Fv", "Fc"):
                pi[k] = kw[n]
        return [float(v) for v in np.linalg.solve(A, T @ pi)]

    vals = np.array([v for _, v in pert])
    th0 = np.asarray(theta_fn(**dict(pert)), float)
    if th0.shape != np.shape(model.theta) or not np.allclose(th0, model.theta, rtol=1e-9, atol=1e-12):
        raise InputError(
            "parameters.mode",
            "physical",
            f"the {key}'s θ re-evaluated from its physical parameters differs from its model's; use mode 'theta'",
        )
    return ThetaSampler(
        mode="physical",
        spread=var.spread,
        nominal=np.asarray(model.theta, float),
        names=tuple(n for n, _ in pert),
        values=vals,
        theta_fn=theta_fn,
    )


# ------------------------------------------------------------------------------------------------
# the plan


@dataclass(frozen=True, kw_only=True, eq=False)
class Plan:
    """A drawn batch: the recipes in run order and what they were drawn from."""

    spec: BatchSpec
    recipes: tuple[RunRecipe, ...]
    points: tuple[dict[str, float], ...]
    boxes: tuple[DelayBox, DelayBox] | None
    point_lmi: tuple[dict[str, Any], ...]  # the LMI for the box (h_i, d_i) at each grid point's gains
    base_bounds: tuple[Any, Any]
    samplers: dict[str, ThetaSampler]


def _read_trace(path: str, base_dir: Path | None) -> tuple[np.ndarray, np.ndarray, str]:
    from ..io import check_trace, read_two_column_csv

    p = Path(path)
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    t, v = read_two_column_csv(p, "delays.traces")
    ta, va = check_trace(t, v, "delays.traces", str(p), "delay values")
    if np.any(va < 0):
        raise InputError("delays.traces", str(p), "delay values must be >= 0")
    return ta, va, str(p)


def _lmi(inputs: Any, **kw: Any) -> dict[str, Any]:
    from ..analysis import check_lmi

    x = dataclasses.replace(inputs, **kw)
    res = check_lmi(x, "closed-form")
    return {"lmi_feasible": res.status.value == "feasible", "lmi_margin": float(res.margin)}


def make_plan(spec: BatchSpec) -> Plan:
    """Draw every run of ``spec`` (raises :class:`~cac_design.errors.InputError` for bad input, before any run).

    Examples
    --------
    >>> import cac_design as cd
    >>> from cac_design.study.spec import BatchSpec
    >>> plan = make_plan(BatchSpec(scenario=cd.scenario("A", horizon=5.0), runs=3, seed=4))
    >>> len(plan.recipes), plan.recipes[1].scenario.delay_master.kind, round(plan.boxes[1].h, 12)
    (3, 'sinusoids', 1.2)
    """
    from ..analysis import lmi_inputs_for
    from ..sim.resolve import resolve

    base_dir = Path(spec.base_dir) if spec.base_dir else None
    base = resolve(spec.scenario, base_dir=base_dir)
    sc0 = spec.scenario
    models = base.models
    dv, pv = spec.delays, spec.parameters
    boxes, traces = _delay_boxes(dv, base, base_dir)
    samplers: dict[str, ThetaSampler] = {}
    if pv is not None:
        for key, mf in zip(("master", "slave"), models):
            if pv.sides in ("both", key):
                samplers[key] = theta_sampler(key, mf, pv)
    points = grid_points(spec.gains)
    point_scenarios = [apply_gains(sc0, pt) for pt in points]
    lmi_base = [lmi_inputs_for(s, models=models, base_dir=base_dir) for s in point_scenarios]
    point_lmi = []
    for x in lmi_base:
        if boxes is None:
            bm, bs = base.bounds
            point_lmi.append(_lmi(x, h_m=bm.h_global, h_s=bs.h_global, d_m=bm.d_global, d_s=bs.d_global))
        else:
            point_lmi.append(_lmi(x, h_m=boxes[0].h, h_s=boxes[1].h, d_m=boxes[0].d, d_s=boxes[1].d))
    # the samples (drawn once, shared by every grid point)
    samples = [_draw_sample(spec, i, base, boxes, traces, samplers) for i in range(spec.runs)]
    recipes = []
    for g, (pt, scg, x) in enumerate(zip(points, point_scenarios, lmi_base)):
        for i, (repl, tr, info, bounds) in enumerate(samples):
            run = g * spec.runs + i
            try:
                sc = (
                    dataclasses.replace(scg, **repl, name=f"{sc0.name}-run{run:05d}")
                    if repl
                    else dataclasses.replace(scg, name=f"{sc0.name}-run{run:05d}")
                )
            except InputError as e:  # pragma: no cover - every drawn profile is admissible by construction
                raise InputError(f"run {run}.{e.field}", e.value, e.reason) from None
            row = {"run": run, "point": g, "sample": i, **pt, **info}
            bm, bs = bounds
            hm, hs = max(bm.h, 1e-12), max(bs.h, 1e-12)  # the LMI needs h_i > 0
            row.update(_lmi(x, h_m=hm, h_s=hs, d_m=bm.d, d_s=bs.d))
            recipes.append(RunRecipe(run=run, point=g, sample=i, scenario=sc, traces=tr, info=row))
    return Plan(
        spec=spec,
        recipes=tuple(recipes),
        points=tuple(points),
        boxes=boxes,
        point_lmi=tuple(point_lmi),
        base_bounds=base.bounds,
        samplers=samplers,
    )


def _delay_boxes(
    dv: Any, base: Any, base_dir: Path | None
) -> tuple[tuple[DelayBox, DelayBox] | None, list[tuple[np.ndarray, np.ndarray, str]]]:
    """The delay boxes (h_i, d_i) the draws stay in (the scenario's bounds where not given) and the traces read."""
    if dv is None or dv.kind == "scenario":
        return None, []
    (hm, dm), (hs, ds) = (default_bounds(b) for b in base.bounds)
    try:
        boxes = (
            DelayBox(h=dv.h_m if dv.h_m is not None else hm, d=dv.d_m if dv.d_m is not None else dm, floor=dv.floor),
            DelayBox(h=dv.h_s if dv.h_s is not None else hs, d=dv.d_s if dv.d_s is not None else ds, floor=dv.floor),
        )
    except InputError as e:
        raise InputError(f"delays.{e.field}", e.value, e.reason) from None
    traces: list[tuple[np.ndarray, np.ndarray, str]] = []
    if dv.kind == "recorded":
        traces = [_read_trace(p, base_dir) for p in dv.traces]
        if len(traces) == 1:
            traces = traces * 2
    return boxes, traces


def _draw_sample(
    spec: BatchSpec, i: int, base: Any, boxes: Any, traces: list, samplers: dict[str, ThetaSampler]
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], list[Any]]:
    """Sample ``i``: its scenario replacements, recorded traces, row columns and the delays' bounds."""
    repl: dict[str, Any] = {}
    tr: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
    info: dict[str, Any] = {}
    bounds = list(base.bounds)
    dv, H = spec.delays, spec.scenario.horizon
    if boxes is not None and dv is not None:
        for k, ((key, tag), box) in enumerate(zip(CHANNELS, boxes)):
            rng = np.random.default_rng([spec.seed, i, k])
            if dv.kind == "smooth":
                prof = random_smooth_delay(rng, box, H, harmonics=dv.harmonics, band=dv.band)
                repl[key] = (
                    DelaySpec(
                        kind="sinusoids",
                        offset=prof.offset,
                        amplitudes=prof.amplitudes,
                        frequencies=prof.frequencies,
                        phases=prof.phases,
                    )
                    if prof.amplitudes
                    else DelaySpec(kind="constant", value=prof.offset)
                )
                bounds[k] = prof.bounds(H)
            else:
                t, v, src = traces[k]
                rs = resample_trace(rng, t, v, box, H, source=src)
                tr[key] = (rs.profile.times, rs.profile.values)
                repl[key] = DelaySpec(kind="recorded", file=trace_file(key))
                bounds[k] = rs.profile.bounds(H)
                info[f"trace_start_{tag}"] = rs.start
                info[f"trace_scale_{tag}"] = rs.scale
    for (_, tag), b in zip(CHANNELS, bounds):
        info[f"h_{tag}_run"] = float(b.h)
        info[f"d_{tag}_run"] = float(b.d)
        info[f"T_min_{tag}_run"] = float(b.t_min)
    if samplers:
        _draw_plant(np.random.default_rng([spec.seed, i, ASPECT_PARAMS]), samplers, repl, info)
    if spec.force is not None:
        _draw_force(np.random.default_rng([spec.seed, i, ASPECT_FORCE]), spec.force, spec.scenario, repl, info)
    return repl, tr, info, bounds


def _draw_plant(
    rng: np.random.Generator, samplers: dict[str, ThetaSampler], repl: dict[str, Any], info: dict[str, Any]
) -> None:
    """The plant's θ of each varied side, drawn from its sampler (the factors and θ into the row)."""
    plant = {}
    for key, smp in samplers.items():
        th, f = smp.sample(rng)
        tag = key[0]
        plant[f"theta_{key}"] = tuple(float(x) for x in th)
        for name, fac in zip(smp.names, f):
            info[f"factor_{tag}_{name}"] = float(fac)
        for j, x in enumerate(th):
            info[f"theta_{tag}_{j + 1}"] = float(x)
    repl["plant"] = PlantSpec(**plant)


#: the operator-force fields each kind uses (the row records those)
_FORCE_FIELDS = {
    "pulse": ("amplitude", "onset", "duration"),
    "step": ("amplitude", "onset"),
    "ramp": ("amplitude", "onset", "rise_time"),
    "sine": ("amplitude", "onset", "frequency", "phase"),
}


def _draw_force(rng: np.random.Generator, fv: Any, sc0: Scenario, repl: dict[str, Any], info: dict[str, Any]) -> None:
    """The operator force of one sample: the scenario's, with the varied fields drawn."""
    op = sc0.operator
    kind = fv.kind or op.kind
    if kind not in _FORCE_FIELDS:
        raise InputError(
            "force.kind", kind, "the scenario's force is not a pulse, step, ramp or sine: give the kind to draw"
        )
    vals: dict[str, Any] = {
        name: draw(rng, getattr(fv, name), getattr(op, name))
        for name in ("amplitude", "onset", "duration", "frequency", "phase", "rise_time")
    }
    try:
        repl["operator"] = OperatorSpec(kind=kind, direction=op.direction, **vals)
    except InputError as e:
        raise InputError(f"force.{e.field}", e.value, e.reason) from None
    for name in _FORCE_FIELDS[kind]:
        info[f"force_{name}"] = vals[name]


__all__ = [
    "Plan",
    "RunRecipe",
    "ThetaSampler",
    "apply_gains",
    "make_plan",
    "spatial_sampler",
    "theta_sampler",
    "trace_file",
]

"""The library entry point: :func:`simulate` a scenario — resolve → build → integrate → measure (→ write).

Each stage is a function of its own, so a study that varies only numbers (gains, delays, forces,
model error, initial state) resolves and builds once per structure and integrates many times::

    r = resolve(scenario)                 # models, sized vectors, traces, Assumption 1   (InputError)
    b = build(r)                          # compiled kernels from the cache, the system's numbers
    s = integrate(b)                      # the Rosenbrock engine                          (SimStatus)
    result = measure(b, s)                # grids, Δ_J, convergence, the summary           (SimResult)
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..spec.scenario import Scenario
from .blocks import BlockLibrary, ParamLayout, build_libraries
from .names import describe_state, state_hint
from .resolve import ResolvedRun, resolve
from .solver import Rosenbrock, SimStatus, Solution
from .system import SLOT_DELAY_RATE, SLOT_DELAYED, SLOT_MODE, SLOT_SIGNAL, BlockInstance, Channel, DelaySystem, Slot

if TYPE_CHECKING:
    from ..codegen import ModelFunctions
    from ..spec.delays import DelayProfile
    from .measure import LoopHistory
    from .summary import SimSummary

__all__ = ["simulate", "resolve", "build", "integrate", "SimResult", "BuiltRun", "SimStatus"]


@dataclass(frozen=True, kw_only=True, eq=False)
class SimResult:
    """A simulated run.

    Attributes
    ----------
    status
        :class:`SimStatus` (``OK`` or ``FAILED``; a failed run keeps what it computed).
    message
        Failure message naming the time and the signal ('' when OK).
    t
        Output grid (s), uniform with step ``output.dt`` up to the last computed time.
    columns, data
        Column names and the array (len(t), len(columns)) of ``trajectory.csv``: the DESIGN.md columns, then extras.
    summary
        The :class:`~.summary.SimSummary` (configuration, measured delay bounds, Δ_J, errors, statistics);
        ``summary["key"]`` reads its JSON form.
    states, state_names, slices
        The full loop state on ``t``; ``slices`` maps ``"q_m"``, ``"th_s"``, … to columns of ``states``.
    history
        Query the dense history at any time: ``history.evaluate(times)`` (full state), ``history.query(times, idx)``.

    Examples
    --------
    >>> import numpy as np, cac_design as cd
    >>> run = cd.simulate(cd.scenario("A", horizon=2.0))
    >>> run.status.value, float(run.t[-1]), run.columns[:3]
    ('ok', 2.0, ('t', 'qm1', 'qm2'))
    >>> qm1 = run.column("qm1")                                     # a numpy array on run.t
    >>> x = run.history.evaluate(np.array([1.234]))[0]              # the whole loop state at any time
    >>> bool(np.isclose(x[run.slices["q_m"]][0], np.interp(1.234, run.t, qm1), atol=1e-6))
    True
    """

    status: SimStatus
    message: str
    t: np.ndarray
    columns: tuple[str, ...]
    data: np.ndarray
    summary: SimSummary
    loop_meta: dict = field(default_factory=dict)
    states: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    history: LoopHistory | None = None  # the dense history of the whole loop state (None: not kept)
    slices: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def columns_like(self, prefix: str) -> np.ndarray:
        idx = [i for i, c in enumerate(self.columns) if c.startswith(prefix) and c[len(prefix) :].isdigit()]
        return self.data[:, idx]


# ------------------------------------------------------------------------------------------------
# build


@dataclass(frozen=True, kw_only=True, eq=False)
class BuiltRun:
    """A resolved run with its kernels and the delayed system's numbers (the input of :func:`integrate`)."""

    resolved: ResolvedRun
    libraries: tuple[BlockLibrary, BlockLibrary]
    system: DelaySystem
    compiled: bool
    info: dict
    slices: dict  # "q_m", "th_s", ... -> slice into the whole state (master block, then slave block)
    state_names: tuple[str, ...]


def propagated_breakpoints(base: Iterable[float], Tm: DelayProfile, Ts: DelayProfile, t_end: float) -> list[float]:
    """Jumps of F_h at b, and where they reach the other robot (t − T(t) = b, first propagation level).

    t − T(t) is strictly increasing (|Ṫ| < 1, Assumption 1), so the arrival time is found by bisection.
    """
    out = {float(b) for b in base if 0 < b < t_end}
    for b in list(out):
        for T in (Tm, Ts):

            def g(t: float, T: DelayProfile = T, b: float = b) -> tuple[float, float]:
                v, d, _ = T.eval3(np.array([t]))
                return float(t - v[0] - b), float(1.0 - d[0])

            lo, hi = b, b + 2.0 + float(T.value(np.array([b]))[0]) * 4
            if not (g(lo)[0] < 0 < g(hi)[0]):
                continue
            t = b + float(T.value(np.array([b]))[0])  # Newton from the arrival at a frozen delay, kept in [lo, hi]
            for _ in range(60):
                f, df = g(t)
                if f < 0:
                    lo = t
                else:
                    hi = t
                step = f / df if df > 0 else np.inf
                t_new = t - step
                if not lo < t_new < hi:  # bisect where Newton would leave the bracket
                    t_new = 0.5 * (lo + hi)
                if abs(t_new - t) <= 1e-14 * max(1.0, abs(t)) or hi - lo <= 1e-13 * max(1.0, hi):
                    t = t_new
                    break
                t = t_new
            if t < t_end:
                out.add(t)
    return sorted(out)


def _want_compiled(sc: Scenario, compile: bool | None) -> bool:
    from ..codegen.compiler import have_compiler

    want = sc.integrator.compile if compile is None else compile
    if sc.integrator.method != "rodas4":
        return False  # the SciPy reference evaluates SX kernels
    return bool(want) and have_compiler()


def build(
    resolved: ResolvedRun,
    *,
    compile: bool | None = None,
    cache_dir: str | os.PathLike | None = None,
    libraries: tuple[BlockLibrary, BlockLibrary] | None = None,
) -> BuiltRun:
    """Load (or generate and compile, once per structure) the two sides' kernels and set the system's numbers.

    The kernels depend on the robots' kinematics and the controller's form only; gains, θ, the wall,
    the force and the delays are numbers of the returned system (a change of them never recompiles).
    ``libraries``: the kernels of an earlier ``build`` of the same structure (a study's many runs), reused
    without looking them up again.
    """
    t0 = time.perf_counter()
    r = resolved
    mm, ms = r.models
    libs, compiled = _libraries(r, compile, cache_dir, libraries)
    blocks = tuple(
        _block(r, i, mf, lib, side)
        for i, (mf, lib, side) in enumerate(((mm, libs[0], "master"), (ms, libs[1], "slave")))
    )
    sl = [{k: slice(*v) for k, v in lib.meta["slices"].items()} for lib in libs]
    tx = [np.r_[np.arange(s["q"].start, s["q"].stop), np.arange(s["dq"].start, s["dq"].stop)] for s in sl]
    Tm, Ts = r.delays
    system = DelaySystem(
        blocks=blocks,
        channels=(Channel(src=1, comps=tx[1], delay=1), Channel(src=0, comps=tx[0], delay=0)),
        signals=(Tm.signal(), Ts.signal(), r.force.signal()),
        breakpoints=tuple(propagated_breakpoints(r.force.breakpoints(), Tm, Ts, r.scenario.horizon)),
    )
    nxm = blocks[0].nx
    slices = {f"{k}_m": v for k, v in sl[0].items()}
    slices.update({f"{k}_s": slice(v.start + nxm, v.stop + nxm) for k, v in sl[1].items()})
    names = tuple(libs[0].meta["state_names"]) + tuple(libs[1].meta["state_names"])
    info = {
        "backend": "compiled-c" if compiled else "casadi-sx",
        "kernels": [lib.key for lib in libs],
        "shared_kernels": libs[0].key == libs[1].key,
        "build_s": time.perf_counter() - t0,
    }
    return BuiltRun(
        resolved=r, libraries=libs, system=system, compiled=compiled, info=info, slices=slices, state_names=names
    )


def _libraries(
    r: ResolvedRun,
    compile: bool | None,
    cache_dir: str | os.PathLike | None,
    libraries: tuple[BlockLibrary, BlockLibrary] | None,
) -> tuple[tuple[BlockLibrary, BlockLibrary], bool]:
    """The two sides' kernels (given, or loaded or built: compiled where wanted and possible) and if compiled."""
    if libraries is not None:
        libs = (libraries[0], libraries[1])
        return libs, all(lib.compiled for lib in libs)
    mm, ms = r.models
    ctl = r.controller
    compiled = _want_compiled(r.scenario, compile)
    if compiled:
        from .engine_c import prebuild

        prebuild(cache_dir)  # the engine compiles (once per machine) while the kernels are generated
    items = [
        (ctl.structure(mf), (lambda mf=mf, tag=tag: ctl.build_side(mf, tag)), f"{mf.name} {ctl.kind}")
        for mf, tag in ((mm, "m"), (ms, "s"))
    ]
    lib_m, lib_s = build_libraries(items, compiled=compiled, cache_dir=cache_dir)
    return (lib_m, lib_s), compiled


def _block(r: ResolvedRun, i: int, mf: ModelFunctions, lib: BlockLibrary, side: str) -> BlockInstance:
    """Side ``i`` (0: master, 1: slave) as a block of the delayed system: its kernels, numbers, state and inputs."""
    sc, ctl = r.scenario, r.controller
    env, op = sc.environment, sc.operator
    gains = sc.cac if ctl.kind == "cac" else sc.baseline
    n, w = r.models[0].dof, r.models[0].task_dim  # the pair's (resolve checked that both sides agree)
    lay = ParamLayout(names=tuple(lib.meta["params"]["names"]), sizes=tuple(lib.meta["params"]["sizes"]))
    vals = ctl.parameters(getattr(gains, side), mf)
    vals.update(
        theta=r.plant_theta[i],
        force_dir=np.asarray(op.direction, float) * sc.force_scale if i == 0 else np.zeros(w),
        wall_normal=np.asarray(env.normal, float),
        wall_position=env.position,
        wall_stiffness=env.stiffness if (i == 1 and r.wall) else 0.0,
    )
    if "filter_pole" in lay.names:
        vals["filter_pole"] = sc.cac.filter_pole
    if "tau_max" in lay.names:  # the actuators' limits (resolve refuses saturation without them)
        vals["tau_max"] = r.effort[i]
    ini = sc.initial
    x0 = ctl.initial_state(lib.meta, ini.qm if i == 0 else ini.qs, ini.theta_hat_m if i == 0 else ini.theta_hat_s)
    ch = 0 if i == 0 else 1  # the master receives the slave's signals through channel 0, and vice versa
    slots = (
        Slot(kind=SLOT_DELAYED, arg=ch, offset=0),
        Slot(kind=SLOT_DELAY_RATE, arg=ch, offset=2 * n),
        Slot(kind=SLOT_SIGNAL, arg=2 if i == 0 else -1, offset=2 * n + 1),
        Slot(kind=SLOT_MODE, arg=0, offset=2 * n + 2),
    )
    return BlockInstance(
        name=side,
        lib=lib,
        par=lay.pack(vals),
        x0=x0,
        slots=slots,
        events=(i == 1 and r.wall),
        aux_kind=getattr(ctl, "aux_kind", "none"),
    )


# ------------------------------------------------------------------------------------------------
# integrate


def integrate(
    built: BuiltRun, *, progress: Callable[[float], None] | None = None, cache_dir: str | os.PathLike | None = None
) -> Solution:
    """Integrate the built loop over the scenario's horizon (never raises for a numerical failure)."""
    sc = built.resolved.scenario
    it = sc.integrator
    if it.method in ("scipy-bdf", "scipy-radau"):
        from .reference import integrate_scipy

        return integrate_scipy(
            built.system,
            t_end=sc.horizon,
            rtol=it.rtol,
            atol=it.atol,
            method="BDF" if it.method == "scipy-bdf" else "Radau",
            max_step=it.hmax,
        )
    solver = Rosenbrock(
        rtol=it.rtol,
        atol=it.atol,
        h0=it.h0,
        hmax=it.hmax,
        max_steps=it.max_steps,
        backend="compiled" if built.compiled else "python",
    )
    return solver.integrate(built.system, sc.horizon, progress=progress, cache_dir=cache_dir)


def _readable_state(built: BuiltRun, raw: str | None) -> str | None:
    """A state's internal name in the paper's symbols, the internal name kept in brackets (e.g. ``[Pdm622]``)."""
    if raw is None:
        return None
    tag = raw.rstrip("0123456789")[-1:]
    pd = built.slices.get(f"Pd_{tag}")
    p = None
    if pd is not None:  # P_d holds p(p + 1)/2 entries
        p = int(round((np.sqrt(8 * (pd.stop - pd.start) + 1) - 1) / 2))
    text = describe_state(raw, p)
    return raw if text == raw else f"{text} [{raw}]"


def failure_message(built: BuiltRun, sol: Solution) -> str:
    """One sentence naming what failed, when and in which signal."""
    if sol.failure is None:
        return ""
    kind, t, h, idx = sol.failure
    raw = built.state_names[idx] if 0 <= idx < len(built.state_names) else None
    name = _readable_state(built, raw)
    it = built.resolved.scenario.integrator
    if kind == "max_steps":
        return (
            f"too many steps ({it.max_steps}) before t = {t:.6g} s (integrator.max_steps); fastest-changing "
            f"signal '{name}' (h = {h:.3g} s)"
        )
    if kind == "delay_iteration":
        return (
            f"delayed-input iteration did not converge at t = {t:.9g} s (delay shorter than the step; "
            "step size underflow)"
        )
    if kind == "nonfinite":
        return f"non-finite value of '{name or 'error estimate'}' at t = {t:.9g} s (step size underflow)"
    if kind == "underflow":
        return f"step size underflow at t = {t:.9g} s (h = {h:.3g} s); largest state '{name}'"
    if kind == "blowup":
        hint = state_hint(raw or "")
        return f"blow-up: |{name}| > {1e8:g} at t = {t:.9g} s" + (f"; {hint}" if hint else "")
    if kind == "scipy":
        return f"SciPy integrator failed at t = {t:.6g} s"
    return f"integration failed ({kind}) at t = {t:.6g} s"


# ------------------------------------------------------------------------------------------------
# the whole call


def simulate(
    scenario: Scenario | str | os.PathLike,
    *,
    controller: str | None = None,
    variant: str | None = None,
    prediction: str | None = None,
    force_scale: float | None = None,
    models: tuple[ModelFunctions, ModelFunctions] | None = None,
    compile: bool | None = None,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[float], None] | None = None,
    base_dir: str | Path | None = None,
    allow_outside_limits: bool = False,
) -> SimResult:
    """Simulate the delayed teleoperation loop of ``scenario``.

    Parameters
    ----------
    scenario
        A :class:`~cac_design.spec.scenario.Scenario` (e.g. ``cac_design.scenario("A")``), a preset name or
        a scenario TOML file (its directory is then the ``base_dir``).
    controller
        ``"cac"`` (proposed, eqs. (taum)–(update_lambda)) or ``"baseline"`` (reconstruction of
        Sarras et al. 2014); default ``scenario.controller``.
    variant, prediction, force_scale
        Override ``scenario.cac.variant`` (``"printed"``/``"exact"``), ``scenario.cac.prediction``
        (``"ideal"``/``"filtered"``) and ``scenario.force_scale``.
    models
        Optional ``(master, slave)`` :class:`~cac_design.codegen.ModelFunctions`; default built from
        ``scenario.master`` and ``scenario.slave``.
    compile
        Compiled C kernels and engine (cached by structure); default ``scenario.integrator.compile``
        (without a C compiler: the Python engine).
    progress
        Optional callable ``progress(t)`` called during integration.
    base_dir
        Directory against which the scenario's relative file names are resolved.
    allow_outside_limits
        Run from a start posture outside the joint limits (a warning instead of an InputError).  Either way a
        run that leaves the robots' certified joint ranges warns and says when in ``summary["joint_ranges"]``.

    Returns
    -------
    SimResult
        Never raises for a numerical failure: the result has status FAILED and a message.  Bad input
        raises :class:`~cac_design.errors.InputError` naming the scenario field.

    Examples
    --------
    >>> import cac_design as cd
    >>> r = cd.simulate(cd.scenario("A"))
    >>> r.status.value, r.summary["lmi"]["feasible"], r.summary["final"]["theta_rel_error_m"] < 0.05
    ('ok', True, True)
    """
    from .measure import measure

    t0 = time.perf_counter()
    if not isinstance(scenario, Scenario):
        from ..spec.scenario import as_scenario as _scenario

        path = Path(scenario)
        if base_dir is None and path.is_file():
            base_dir = path.resolve().parent
        scenario = _scenario(scenario)
    if models is None and _want_compiled(scenario, compile):
        from .engine_c import prebuild

        prebuild(cache_dir)  # model-independent: on a first run it compiles while the models are derived
    res = resolve(
        scenario,
        controller=controller,
        variant=variant,
        prediction=prediction,
        force_scale=force_scale,
        models=models,
        base_dir=base_dir,
        allow_outside_limits=allow_outside_limits,
    )
    built = build(res, compile=compile, cache_dir=cache_dir)
    setup = time.perf_counter() - t0
    sol = integrate(built, progress=progress, cache_dir=cache_dir)
    from ..progress import Stages

    with Stages(f"measuring the run of {scenario.name}") as st:  # says so when it takes more than a second
        st.stage("trajectories, the paper's measures and the excitation diagnostics")
        return measure(built, sol, setup_s=setup, t_start=t0)


def __getattr__(name: str) -> Any:
    if name == "measure":
        from .measure import measure

        return measure
    raise AttributeError(name)

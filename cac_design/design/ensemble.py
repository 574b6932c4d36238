"""The evaluation ensemble: admissible delay profiles every candidate is simulated with, and one member's measures.

Members, all inside the design's boxes floor ≤ T_i ≤ h_i, |Ṫ_i| ≤ d_i (Assumption 1): the scenario's own
delays (``nominal``), the constant delays at the bounds T_i ≡ h_i (``constant``), random smooth profiles as
``batch runs`` draws them (:func:`cac_design.study.profiles.random_smooth_delay`, seeded), and the worst case
:func:`cac_design.study.worstcase.worst_case_delays` finds for the initial gains (``worst``).  Each member is a
pair of :class:`~cac_design.spec.scenario.DelaySpec` that a scenario file replays exactly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec.scenario import DelaySpec, PlantSpec, Scenario
from ..study.profiles import DelayBox, random_smooth_delay
from ..study.search import delay_spec
from ..study.worker import RunContext, build_recipe, models_for


@dataclass(frozen=True, kw_only=True)
class Member:
    """One delay profile pair of the ensemble."""

    name: str
    delay_master: DelaySpec
    delay_slave: DelaySpec
    plant: PlantSpec | None = None  # the true robots' θ when they differ from the models' (model error)

    def on(self, sc: Scenario) -> Scenario:
        repl: dict[str, Any] = {"delay_master": self.delay_master, "delay_slave": self.delay_slave}
        if self.plant is not None:
            repl["plant"] = self.plant
        return dataclasses.replace(sc, **repl)


def make_ensemble(
    sc: Scenario,
    boxes: tuple[DelayBox, DelayBox],
    *,
    random: int = 2,
    seed: int = 0,
    worst: Member | None = None,
    params: Any = None,
    models: Any = None,
    base_dir: str | None = None,
) -> tuple[Member, ...]:
    """nominal, constant at the bounds, ``random`` random smooth profiles (seeded), and ``worst`` if given.

    ``params`` (a :class:`~cac_design.study.spec.ParameterVariation`): each random member's true robots are
    drawn as ``batch`` draws them (the controllers keep the models' θ); the other members keep the models.
    """
    rng = np.random.default_rng([seed, 24])
    samplers = _samplers(sc, params, models, base_dir)
    out = [
        Member(name="nominal", delay_master=sc.delay_master, delay_slave=sc.delay_slave),
        Member(
            name="constant",
            delay_master=DelaySpec(kind="constant", value=boxes[0].h),
            delay_slave=DelaySpec(kind="constant", value=boxes[1].h),
        ),
    ]
    for k in range(random):
        Tm, Ts = (random_smooth_delay(rng, b, sc.horizon) for b in boxes)
        plant = None
        if samplers is not None:
            th = [s.sample(rng)[0] if s is not None else np.asarray(mf.theta, float) for s, mf in zip(samplers, models)]
            plant = PlantSpec(theta_master=tuple(map(float, th[0])), theta_slave=tuple(map(float, th[1])))
        out.append(Member(name=f"random {k + 1}", delay_master=delay_spec(Tm), delay_slave=delay_spec(Ts), plant=plant))
    if worst is not None:
        out.append(worst)
    return tuple(out)


def _samplers(sc: Scenario, params: Any, models: Any, base_dir: str | None) -> tuple | None:
    """The θ samplers of both sides (None where a side is not perturbed), or None without model error."""
    if params is None or params.spread == 0:
        return None
    from ..study.plan import theta_sampler

    return tuple(
        theta_sampler(key, mf, params) if params.sides in ("both", key) else None
        for key, mf in zip(("master", "slave"), models)
    )


def member_measures(sc: Scenario, ctx: RunContext) -> dict[str, Any]:
    """Simulate one scenario and measure what the design needs (never raises for a numerical failure).

    ``position`` (mean over joints of the robust relative tracking measure
    ∫|q_m(t − T_m) − q_s| / ∫|q_m(t − T_m)|, the summary's ``robust_position``), ``rms_tracking`` (rad: RMS of
    ‖q_s(t) − q_m(t − T_m(t))‖ over [0, H], as ``batch`` reports it), ``motion`` (rad: RMS of ‖q_m(t)‖, to show
    whether an error is small because the master hardly moves), ``force`` (mean over joints of the robust force-reflection measure, where a wall acts), ``parameter``
    (time average of ‖θ̃_i‖/‖θ_i‖ over both sides), ``effort`` (RMS of τ_ij/τ̄_ij), ``peak_torque`` and
    ``saturated_time`` (as the run's summary reports them, on the output grid).
    """
    from ..sim.measure import LoopSignals, actuator_report, commanded_torques, output_grid, tracking_measures
    from ..sim.resolve import resolve
    from ..sim.run import integrate
    from ..study.measures import run_measures

    r = resolve(sc, models=models_for(sc, ctx.base_dir))
    built = build_recipe(r, ctx)
    sol = integrate(built, cache_dir=ctx.cache_dir)
    row = run_measures(built, sol, ctx.criteria, torques=False)  # its own actuator report below
    out: dict[str, Any] = {
        k: row[k] for k in ("status", "behaviour", "message", "rms_tracking", "theta_err_m", "theta_err_s")
    }
    ok = row["status"] == "ok"
    tg, Xb, Yb = output_grid(built, sol)
    taus = (commanded_torques(built, Yb[0]), commanded_torques(built, Yb[1]))
    act = actuator_report(built, tg, taus)
    out["peak_torque"], out["saturated_time"] = act["peak_torque"], act["saturated_time"]
    lims = [lim if lim is not None else np.ones(t.shape[1]) for lim, t in zip(r.effort, taus)]
    out["effort"] = float(np.sqrt(np.mean(np.concatenate([(t / lim) ** 2 for t, lim in zip(taus, lims)], axis=1))))
    out["parameter"] = _parameter_error(built, tg, Xb)
    n = r.models[0].dof
    out["position"] = float(np.mean([row[f"robust_{i + 1}"] for i in range(n)])) if ok else math.nan
    out["motion"] = float(np.sqrt(np.mean(np.sum(Xb[0][:, :n] ** 2, axis=1))))
    out["force"] = math.nan
    if ok and r.wall:
        tm = tracking_measures(LoopSignals(built, sol), full=False, refine=False)
        w = [m.weighted for m in tm["force_reflection"]]
        out["force"] = math.nan if any(v is None for v in w) else float(np.mean(w))  # None: no contact at all
    if not ok:
        out["rms_tracking"] = math.nan
    return out


def _parameter_error(built: Any, tg: np.ndarray, Xb: list[np.ndarray]) -> float:
    """Time average over [0, t_final] of (‖θ̃_m‖/‖θ_m‖ + ‖θ̃_s‖/‖θ_s‖)/2 on the output grid."""
    from ..analysis import metrics

    sl, offs = built.slices, built.system.offsets()
    errs = []
    for k, tag in enumerate(("m", "s")):
        s = sl[f"th_{tag}"]
        th = Xb[k][:, s.start - offs[k] : s.stop - offs[k]]
        true = built.resolved.plant_theta[k]
        errs.append(metrics.parameter_error(th, true) / np.linalg.norm(true))
    e = 0.5 * (errs[0] + errs[1])
    span = float(tg[-1] - tg[0]) if tg.size > 1 else 1.0
    return float(metrics.trapezoid(tg, e) / span) if tg.size > 1 else float(e[0])


__all__ = ["Member", "make_ensemble", "member_measures"]

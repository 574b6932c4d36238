"""The reproduction's simulations and the open settings they are run at.

A :class:`Run` names what is simulated (scenario, controller, law); a :class:`Settings` holds the numbers the
paper leaves open (force amplitude and duration, Γ_i, μ_i0, the filter pole, the baseline's Γ_i).
:func:`scenario_for` combines both into a complete :class:`~cac_design.spec.scenario.Scenario`; only numbers
differ between settings, so a study over them compiles nothing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

#: the reproduction integrates tighter than the simulator's default (rtol 1e-4, chosen for q to 1e-6): the
#: baseline's Table entries converge only as 1.8e-3 relative at 1e-4 and 4e-5 at 1e-6 (tests/bench_sim.py accuracy)
REPRO_RTOL = 1e-6


@dataclass(frozen=True, kw_only=True)
class Run:
    """One simulation of the reproduction."""

    id: str
    scenario: str  # "A" or "B"
    controller: str  # "cac" or "baseline"
    variant: str = "printed"  # composite law: "printed" or "exact"
    prediction: str = "ideal"  # prediction error from accelerations ("ideal") or the Remark's filter ("filtered")
    force_scale: float = 1.0
    label: str = ""


RUNS: tuple[Run, ...] = (
    Run(id="A-cac", scenario="A", controller="cac", label="proposed (law as printed), Scenario A"),
    Run(
        id="A-cac-exact", scenario="A", controller="cac", variant="exact", label="proposed (exact variant), Scenario A"
    ),
    Run(
        id="A-cac-filtered",
        scenario="A",
        controller="cac",
        prediction="filtered",
        label="proposed (law as printed, filtered prediction error of the Remark), Scenario A",
    ),
    Run(
        id="A-cac-exact-filtered",
        scenario="A",
        controller="cac",
        variant="exact",
        prediction="filtered",
        label="proposed (exact variant, filtered prediction error of the Remark), Scenario A",
    ),
    Run(id="A-baseline", scenario="A", controller="baseline", label="baseline (reconstruction), Scenario A"),
    Run(id="B-cac", scenario="B", controller="cac", label="proposed (law as printed), Scenario B"),
    Run(
        id="B-cac-exact", scenario="B", controller="cac", variant="exact", label="proposed (exact variant), Scenario B"
    ),
    Run(
        id="B-baseline-10Fh",
        scenario="B",
        controller="baseline",
        force_scale=10.0,
        label="baseline (reconstruction), Scenario B, 10 F_h as in the paper",
    ),
    Run(
        id="B-baseline",
        scenario="B",
        controller="baseline",
        label="baseline (reconstruction), Scenario B, F_h (like for like)",
    ),
)
RUNS_BY_ID = {r.id: r for r in RUNS}


@dataclass(frozen=True, kw_only=True)
class Settings:
    """The settings the paper leaves open, as the reproduction varies them (defaults: :data:`NOMINAL`).

    Γ and μ₀ are set alike on both sides (Γ_m = Γ_s = γ I, μ_m0 = μ_s0); the baseline's Γ likewise.
    """

    amplitude: float = 100.0  # N, F_h in y
    onset: float = 2.0  # s
    duration: float = 6.0  # s
    gamma: float = 1.0  # Γ_i = γ I of the proposed controller
    mu0: float = 1.0  # 1/s
    filter_pole: float = 20.0  # 1/s, W(s) = a/(s + a) of the Remark
    gamma_baseline: float = 1.0
    delta: float = 1.0  # δ_i of eq. (updatelaw_m)
    kappa0: float = 0.1  # κ_i0 of eq. (update_lambda)
    p0: float = 1.0  # P_i(0) = p0 I
    horizon: float = 20.0  # s

    @property
    def release(self) -> float:
        return self.onset + self.duration


#: the reproduction's settings (the reasons are in :data:`REASONS`)
NOMINAL = Settings()

#: why each nominal value; the sensitivity study reports every verdict over a range of each
REASONS = {
    "operator.onset": "the paper: the estimates converge 'after t = 2 s, when the external human force starts'",
    "operator.duration": "Scenario B as the paper describes it (5.2): the robots 'move forward when the human force "
    "takes action and stop moving when the slave contact the wall', and 'the master's positions "
    "gradually converge to the slave's positions when the human operator stops exerting forces' "
    "- contact while the operator pushes, then release. A 6 s rectangle (2 s to 8 s) brings the "
    "proposed controller's slave to the wall before the release, keeps it pushed against it for a "
    "while, and leaves 12 s of the 20 s run after the release; the 4 s of the first reproduction "
    "released the operator before contact. The same F_h drives Scenario A (the paper has one "
    "force figure, fhy_free, for both)",
    "operator.amplitude": "not given. 100 N, kept from the first reproduction, where it was picked as the smallest "
    "round amplitude at which the proposed slave reaches the wall in a 4 s push - a choice "
    "made with the outcome in view, so every verdict that depends on it is reported as such",
    "cac.Gamma": "not given; Gamma_i = I on both sides",
    "cac.mu0": "not given; mu_i0 = 1 1/s, a memory of about 1 s",
    "cac.filter_pole": "not given; W(s) = a/(s + a) with a = 20 1/s: faster than the motion (< 1 Hz), slower than "
    "the closed loop's stiff modes",
    "baseline.Gamma": "not given; Gamma_i = I like the proposed controller",
    "cac.delta": "not given; delta_i = 1",
    "cac.kappa0": "not given; kappa_i0 = 0.1 <= lambda_min(P_i0) so that mu >= 0",
    "cac.P0": "not given; P_i0 = I",
    "horizon": "not given; 20 s shows the paper's synchronisation 'around t = 10 s' and the decay",
}


def scenario_for(run: Run, settings: Settings = NOMINAL, *, rtol: float = REPRO_RTOL):
    """The complete scenario of ``run`` at ``settings`` (the preset, the settings, ``rtol``, atol = rtol/100)."""
    from ..spec.scenario import BaselineGains, CacGains, IntegratorSpec, get_scenario

    sc = get_scenario(run.scenario)
    op = dataclasses.replace(
        sc.operator, kind="pulse", amplitude=settings.amplitude, onset=settings.onset, duration=settings.duration
    )
    cg = CacGains(Gamma=settings.gamma, mu0=settings.mu0, delta=settings.delta, kappa0=settings.kappa0, P0=settings.p0)
    bg = BaselineGains(Gamma=settings.gamma_baseline)
    cac = dataclasses.replace(
        sc.cac, variant=run.variant, prediction=run.prediction, filter_pole=settings.filter_pole, master=cg, slave=cg
    )
    base = dataclasses.replace(sc.baseline, master=bg, slave=bg)
    return dataclasses.replace(
        sc,
        horizon=settings.horizon,
        operator=op,
        cac=cac,
        baseline=base,
        controller=run.controller,
        force_scale=run.force_scale,
        integrator=IntegratorSpec(rtol=rtol, atol=rtol * 1e-2),
    )

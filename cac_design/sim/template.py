"""A complete, runnable scenario for a pair of robots: posture, force, wall and gains sized from the robots themselves.

:func:`scenario_from_robots` chooses, from the two robots' :class:`~cac_design.codegen.ModelFunctions`
(no bound certification needed):

- **the start posture**: among :data:`CANDIDATES` postures inside the inner 80 % of the joint limits
  (the middle of the limits, then random ones, seed 0; ±π for a joint without limits), the one that
  maximises the smallest singular value of the tip position Jacobian J(q) within its generic rank (2
  for an arm that moves in a plane of 3-D space; the master's and the slave's together when they
  differ): away from singularities and from the limits;
- **the gains** K_i = k_i I with k_i = :data:`K_PER_INERTIA` · λ_max(M_i(q0)) (the paper's ratio:
  K = 100 I for its slave with λ_max(M_s) = 1.67 kg m² at q = 0), two significant digits; λ, Γ, δ, α,
  μ₀, κ₀, P₀ and the delays are the paper's (the defaults of :class:`~cac_design.spec.scenario.Scenario`);
- **the operator force**: a pulse along ``direction`` (default y, the paper's, or the axis the tips move along
  most when they barely move along y) from 10 % to 40 % of the
  horizon (the paper's 2 s to 8 s of 20 s), whose amplitude would move the slave's tip at the speed
  that reaches the wall :data:`REACH_FRACTION` into the push, through the loop's damping K:
  q̇ ≈ K⁻¹ Jᵀ d F / 2 (the two robots share the push), so F = 2 k v / ‖Jᵀ d‖²; capped so that the
  joint torques Jᵀ d F stay within half of each joint's effort limit where the robot gives one;
- **the wall**: the plane normal to ``direction`` ``wall_ahead`` beyond the slave's tip at q0, with a
  stiffness that lets the force press it 1 cm (the paper's 100 N on 10⁴ N/m).

Examples
--------
>>> sc = scenario_from_robots("paper-master", "paper-slave", horizon=10.0)
>>> sc.environment.kind, sc.operator.onset, sc.operator.onset + sc.operator.duration
('wall', 1.0, 4.0)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..spec.scenario import (
    BaselineGains,
    BaselineSpec,
    CacGains,
    CacSpec,
    EnvironmentSpec,
    InitialSpec,
    OperatorSpec,
    Scenario,
    scenario_to_toml,
)

#: start postures tried (the middle of the limits first)
CANDIDATES = 256
#: K_i = K_PER_INERTIA · λ_max(M_i(q0)) I: the paper's K = 100 I against its slave's λ_max(M) = 1.67 at q = 0
K_PER_INERTIA = 60.0
#: the slave's tip reaches the wall this far into the push (sizing the force)
REACH_FRACTION = 1.0 / 3.0
#: the wall's stiffness lets the operator's force press it this deep (m): the paper's 100 N on 10⁴ N/m
WALL_PRESS = 0.01
#: a direction along which ‖Jᵀd‖ < MOBILITY σ_max(J) at the start posture is one the tips barely follow
MOBILITY = 0.1
#: joint torques from the operator's force stay within this fraction of the effort limits
EFFORT_FRACTION = 0.5


@dataclass(frozen=True, kw_only=True)
class TemplateChoices:
    """What :func:`choose` decided and why (the comments of the written TOML)."""

    q0: tuple[tuple[float, ...], tuple[float, ...]]
    sigma_min: float
    k: tuple[float, float]
    lam_max: tuple[float, float]
    direction: tuple[float, ...]
    amplitude: float
    amplitude_note: str
    wall_position: float
    wall_stiffness: float
    tip: tuple[float, ...]


def _sig2(x: float) -> float:
    """x to two significant digits."""
    return float(f"{x:.2g}")


def _box(mf: Any) -> np.ndarray:
    """The inner 80 % of the joint limits (±π where a joint has none)."""
    lim = np.asarray(mf.joint_limits, float).copy()
    lim[~np.isfinite(lim[:, 0]), 0] = -math.pi
    lim[~np.isfinite(lim[:, 1]), 1] = math.pi
    mid, half = lim.mean(axis=1), 0.4 * (lim[:, 1] - lim[:, 0])
    return np.column_stack([mid - half, mid + half])


def _singular_values(mf: Any, q: np.ndarray) -> np.ndarray:
    return np.linalg.svd(np.asarray(mf.J(q), float), compute_uv=False)


def _rank(svs: list[np.ndarray]) -> int:
    """The tip Jacobian's generic rank over the candidates (2 for an arm moving in a plane of 3-D space)."""
    return max(int(np.sum(s > 1e-9 * max(s[0], 1e-300))) for s in svs)


def start_posture(mm: Any, ms: Any, candidates: int = CANDIDATES) -> tuple[np.ndarray, np.ndarray, float]:
    """(q_m0, q_s0, σ): the candidate postures maximising min σ_min(J) of both robots (module docstring)."""
    rng = np.random.default_rng(0)
    same = mm is ms or (mm.cache_key and mm.cache_key == ms.cache_key)
    boxes = [_box(mm), _box(ms)]
    cands = []
    for c in range(candidates):
        qs = [b.mean(axis=1) if c == 0 else rng.uniform(b[:, 0], b[:, 1]) for b in boxes]
        if same:
            qs[1] = qs[0]
        cands.append((qs[0], qs[1], _singular_values(mm, qs[0]), _singular_values(ms, qs[1])))
    rm, rs = _rank([c[2] for c in cands]), _rank([c[3] for c in cands])
    # the smallest of the generic rank's singular values: zero at a singularity of the motion the arm has
    scores = [min(c[2][rm - 1], c[3][rs - 1]) for c in cands]
    k = int(np.argmax(scores))
    return cands[k][0], cands[k][1], float(scores[k])


def _efforts(mf: Any) -> np.ndarray:
    """Each joint's effort limit (inf where the robot gives none)."""
    bodies = ((mf.meta or {}).get("spec") or {}).get("bodies") or []
    out = np.full(mf.dof, np.inf)
    for k, b in enumerate(bodies[: mf.dof]):
        e = (b.get("joint") or {}).get("effort")
        if e:
            out[k] = float(e)
    return out


def _direction(given: tuple[float, ...], Js: np.ndarray, Jm: np.ndarray) -> np.ndarray:
    """The force direction: the one given, else y (the paper's) unless the tips barely move along it at q0
    (‖Jᵀ e_y‖ < :data:`MOBILITY` σ_max(J), e.g. an arm in the xz plane), then the axis they move along most."""
    w = Js.shape[0]
    if given:
        d = np.asarray(given, float) / np.linalg.norm(given)
        if min(np.linalg.norm(J.T @ d) for J in (Js, Jm)) < MOBILITY * min(np.linalg.norm(J, 2) for J in (Js, Jm)):
            raise InputError(
                "direction",
                list(given),
                "the tips barely move along it at the start posture "
                "(J^T d ~ 0): choose a direction the arms can follow",
            )
        return d
    axes = np.eye(w)
    mob = [min(np.linalg.norm(J.T @ e) for J in (Js, Jm)) for e in axes]
    scale = min(np.linalg.norm(J, 2) for J in (Js, Jm))
    return axes[1] if mob[1] >= MOBILITY * scale else axes[int(np.argmax(mob))]


def choose(
    mm: Any, ms: Any, *, direction: tuple[float, ...] = (), wall_ahead: float = 0.05, horizon: float = 20.0
) -> TemplateChoices:
    """The sized settings of a pair (module docstring); raises InputError for robots that cannot pair."""
    if mm.dof != ms.dof or mm.task_dim != ms.task_dim:
        raise InputError(
            "slave",
            ms.name,
            f"{ms.dof} joints in a {ms.task_dim}-D task space, the master "
            f"{mm.dof} in {mm.task_dim}-D: a teleoperator pairs robots of the same size",
        )
    w = mm.task_dim
    if direction and (len(direction) != w or not np.all(np.isfinite(direction)) or np.linalg.norm(direction) == 0):
        raise InputError("direction", list(direction), f"must be a nonzero vector of {w} entries")
    qm, qs, sigma = start_posture(mm, ms)
    d = _direction(direction, np.asarray(ms.J(qs), float), np.asarray(mm.J(qm), float))
    lam_m, lam_s = (float(np.linalg.eigvalsh(np.asarray(mf.M(q), float)).max()) for mf, q in ((mm, qm), (ms, qs)))
    lam = (lam_m, lam_s)
    k = (_sig2(K_PER_INERTIA * lam[0]), _sig2(K_PER_INERTIA * lam[1]))
    Jm, Js = np.asarray(mm.J(qm), float), np.asarray(ms.J(qs), float)
    gain2 = max(float(np.sum((Js.T @ d) ** 2)), 1e-12)  # ‖J_sᵀ d‖²
    v = wall_ahead / (REACH_FRACTION * 0.3 * horizon)
    amp = 2.0 * k[1] * v / gain2
    note = (
        f"would move the slave's tip at {v:.3g} m/s through the damping K, reaching the wall a third into "
        "the push (an estimate: gravity and the delays slow it)"
    )
    tau = np.abs(Jm.T @ d)
    eff = _efforts(mm)
    cap = float(np.min(np.where(tau > 0, EFFORT_FRACTION * eff / np.maximum(tau, 1e-300), np.inf)))
    if amp > cap:
        amp, note = cap, f"capped at half the master's effort limits (the speed sizing gave {_sig2(amp):g} N)"
    amp = _sig2(amp)
    tip = np.asarray(ms.fk(qs), float).ravel()
    return TemplateChoices(
        q0=(tuple(map(float, qm)), tuple(map(float, qs))),
        sigma_min=sigma,
        k=k,
        lam_max=lam,
        direction=tuple(map(float, d)),
        amplitude=amp,
        amplitude_note=note,
        wall_position=float(d @ tip) + wall_ahead,
        wall_stiffness=_sig2(amp / WALL_PRESS),
        tip=tuple(map(float, tip)),
    )


def scenario_from_robots(
    master: str | os.PathLike,
    slave: str | os.PathLike,
    *,
    wall_ahead: float = 0.05,
    direction: tuple[float, ...] = (),
    horizon: float = 20.0,
    name: str = "",
    models: tuple[Any, Any] | None = None,
) -> Scenario:
    """A complete scenario for ``master`` and ``slave`` that ``cac-design simulate`` runs as it is.

    Parameters
    ----------
    master, slave
        Built-in robot names or robot files (URDF, TOML), as :func:`cac_design.build_model` takes them.
    wall_ahead
        Distance of the wall beyond the slave's start tip, along ``direction`` (m); 0 or less: free motion.
    direction
        The operator's force direction in the task space (default: y, the paper's).
    horizon
        Simulated time (s); the push lasts from 10 % to 40 % of it.
    name
        The scenario's name (default ``"<master>-<slave>"``).
    models
        The two robots' ModelFunctions when already built.

    Returns
    -------
    Scenario
        Every choice is stated in :func:`template_toml`'s comments (module docstring for the rules).

    Examples
    --------
    >>> import cac_design as cd
    >>> sc = cd.scenario_from_robots("paper-master", "paper-slave", wall_ahead=0.05)
    >>> sc.environment.kind, sc.initial.qm == sc.initial.qs, sc.cac.master.K > 0
    ('wall', False, True)
    """
    return template(
        master, slave, wall_ahead=wall_ahead, direction=direction, horizon=horizon, name=name, models=models
    )[0]


def template(
    master: str | os.PathLike,
    slave: str | os.PathLike,
    *,
    wall_ahead: float = 0.05,
    direction: tuple[float, ...] = (),
    horizon: float = 20.0,
    name: str = "",
    models: tuple[Any, Any] | None = None,
) -> tuple[Scenario, TemplateChoices]:
    """:func:`scenario_from_robots` with the choices made (for :func:`template_toml`'s comments)."""
    from ..codegen import build_model

    if not (isinstance(wall_ahead, (int, float)) and math.isfinite(wall_ahead)):
        raise InputError("wall_ahead", wall_ahead, "must be a finite distance (m)")
    if not (isinstance(horizon, (int, float)) and math.isfinite(horizon) and horizon > 0):
        raise InputError("horizon", horizon, "must be > 0")
    mm, ms = models if models is not None else (build_model(master), build_model(slave))
    ch = choose(mm, ms, direction=direction, wall_ahead=wall_ahead if wall_ahead > 0 else 0.05, horizon=horizon)
    sc = _scenario(
        master,
        slave,
        ch,
        wall_ahead=wall_ahead,
        horizon=horizon,
        name=name or f"{Path(str(master)).stem}-{Path(str(slave)).stem}",
    )
    return sc, ch


def _scenario(
    master: str | os.PathLike,
    slave: str | os.PathLike,
    ch: TemplateChoices,
    *,
    wall_ahead: float,
    horizon: float,
    name: str,
) -> Scenario:
    op = OperatorSpec(
        kind="pulse",
        amplitude=ch.amplitude,
        onset=_sig2(0.1 * horizon),
        duration=_sig2(0.3 * horizon),
        direction=ch.direction,
    )
    env = (
        EnvironmentSpec(
            kind="wall", position=round(ch.wall_position, 6), stiffness=ch.wall_stiffness, normal=ch.direction
        )
        if wall_ahead > 0
        else EnvironmentSpec()
    )
    km, ks = ch.k
    return Scenario(
        name=name,
        description=f"{name}: template from the robots (cac-design scenario new)",
        master=str(master),
        slave=str(slave),
        horizon=float(horizon),
        operator=op,
        environment=env,
        initial=InitialSpec(
            qm=tuple(round(v, 6) for v in ch.q0[0]), qs=tuple(round(v, 6) for v in ch.q0[1]), theta_hat_factor=0.8
        ),
        cac=CacSpec(master=CacGains(K=km), slave=CacGains(K=ks)),
        baseline=BaselineSpec(master=BaselineGains(K=km), slave=BaselineGains(K=ks)),
    )


def template_toml(sc: Scenario, ch: TemplateChoices) -> str:
    """``sc`` as TOML with a comment on every choice (what :func:`choose` decided and why)."""
    d = np.asarray(ch.direction)
    head = [
        f"# cac-design scenario '{sc.name}': a template sized from the robots {sc.master} and {sc.slave}",
        "# (cac-design scenario new). Edit freely; 'cac-design scenario validate FILE' checks it.",
        "#",
        f"# start posture: inside the inner 80 % of the joint limits, the best of {CANDIDATES} candidates for the",
        f"#   smallest singular value of the tip Jacobian (sigma_min(J) = {ch.sigma_min:.3g}: away from singularities)",
        f"# gains: K = {K_PER_INERTIA:g} * lambda_max(M(q0)) I (the paper's K = 100 I for lambda_max(M_s) = 1.67):",
        f"#   lambda_max = {ch.lam_max[0]:.3g} (master), {ch.lam_max[1]:.3g} (slave) kg m^2 -> K = {ch.k[0]:g}, "
        f"{ch.k[1]:g}; lam, Gamma, delta, alpha, mu0, kappa0, P0 the paper's",
        f"# operator: {sc.operator.amplitude:g} N at the master's tip along {np.round(d, 6).tolist()}, a pulse "
        f"from {sc.operator.onset:g} s to {sc.operator.onset + sc.operator.duration:g} s; the amplitude "
        f"{ch.amplitude_note}",
    ]
    if sc.environment.kind == "wall":
        head.append(
            f"# wall: the plane n.p = {sc.environment.position:g} m with n = the force direction, "
            f"beyond the slave's tip at q0 ({', '.join(f'{v:.4g}' for v in ch.tip)}); stiffness "
            f"{sc.environment.stiffness:g} N/m lets the force press it {WALL_PRESS * 100:g} cm"
        )
    else:
        head.append("# environment: free motion")
    head += ["# delays: the paper's (Section 5: h_m = 0.6 s, h_s = 1.2 s, d_m = 0.9, d_s = 0.95)", ""]
    body = scenario_to_toml(sc).split("\n", 1)[1]  # its own head line replaced by the comments above
    return "\n".join(head) + body


__all__ = ["TemplateChoices", "choose", "scenario_from_robots", "start_posture", "template", "template_toml"]

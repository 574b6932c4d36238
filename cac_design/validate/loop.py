"""The sampled-data teleoperation loop: two controllers at their rate, two delay channels, one plant.

At every control instant t_k = k/rate::

    each side samples (q, q̇) and sends (t_k, q, q̇) into its channel
    each side takes the newest packet delivered by t_k (or None) and its external force
    τ_m, status_m = master.step(t_k, q_m, q̇_m, packet_from_slave, F_h(t_k))
    τ_s, status_s = slave.step(t_k, q_s, q̇_s, packet_from_master, F_e)
    the plant advances one period with τ held

The master receives the slave's packets through the channel with delay T_s and the slave the master's
through T_m, as in the simulator (the paper's e_m = q_m − q_s(t − T_s), e_s = q_s − q_m(t − T_m)).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .channel import DelayChannel


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopRecord:
    """Everything sampled at the control instants (rows) of one run."""

    plant: str
    t: np.ndarray
    qm: np.ndarray
    dqm: np.ndarray
    qs: np.ndarray
    dqs: np.ndarray
    taum: np.ndarray
    taus: np.ndarray
    fh: np.ndarray  # operator force at the master's tip (task space)
    fe: np.ndarray  # contact force on the slave's tip (task space)
    Fm: np.ndarray  # J_m^T F_h (joint torques handed to the master's controller)
    Fs: np.ndarray  # J_s^T F_e
    depth: np.ndarray  # the plant's own penetration (MuJoCo: contact depth; model: max(gap, 0))
    gap: np.ndarray  # the slave tip's n^T p - c
    status_m: np.ndarray
    status_s: np.ndarray
    thm: np.ndarray
    ths: np.ndarray
    Tm: np.ndarray  # age of the packet the slave used (t - t_send), nan before the first
    Ts: np.ndarray
    wall_s: float = 0.0
    info: dict = field(default_factory=dict)


def _theta(ctl) -> np.ndarray:
    est = ctl.estimates()
    return np.asarray(est["theta_hat"] if isinstance(est, dict) else est, float)


#: the recorded signals of the loop, one row per control step, in :class:`LoopRecord`'s order
_COLUMNS = (
    "t",
    "qm",
    "dqm",
    "qs",
    "dqs",
    "taum",
    "taus",
    "fh",
    "fe",
    "Fm",
    "Fs",
    "depth",
    "gap",
    "status_m",
    "status_s",
    "thm",
    "ths",
    "Tm",
    "Ts",
)


def run_loop(
    plant,
    master,
    slave,
    delays,
    force,
    *,
    rate: float,
    horizon: float,
    q0: tuple,
    progress=None,
    prehistory: str = "none",
) -> LoopRecord:
    """Run the loop for ``horizon`` seconds; ``force(t)`` the operator's Cartesian force, ``delays`` (T_m, T_s)."""
    dt = 1.0 / float(rate)
    steps = int(round(horizon * rate))
    if prehistory not in ("none", "rest"):
        raise ValueError(f"prehistory: {prehistory!r} must be 'none' or 'rest'")
    rest = prehistory == "rest"  # the simulator's assumption: both sides sat at rest at q0 before t = 0
    to_slave = DelayChannel(delays[0], rest=q0[0] if rest else None)
    to_master = DelayChannel(delays[1], rest=q0[1] if rest else None)
    plant.set_state(*q0)
    master.reset()
    slave.reset()
    n = len(q0[0])
    rows: dict[str, list] = {k: [] for k in _COLUMNS}
    grid = np.arange(steps + 1) * dt
    sent_by_m = grid - np.asarray(delays[0].value(grid), float)  # t - T_m(t): what the slave may have received
    sent_by_s = grid - np.asarray(delays[1].value(grid), float)
    t0, cpu0 = time.perf_counter(), time.process_time()
    ctl_s = 0.0
    for k in range(steps + 1):
        t = grid[k]
        qm, dqm, qs, dqs = plant.state()
        to_slave.send(t, qm, dqm)
        to_master.send(t, qs, dqs)
        pm, ps = to_master.receive_sent_by(sent_by_s[k]), to_slave.receive_sent_by(sent_by_m[k])
        fh = np.asarray(force(t), float)
        ext_m, ext_s, fe, depth, gap = plant.external(fh)
        c0 = time.perf_counter()
        tau_m, st_m = master.step(t, qm, dqm, pm, ext_m)
        tau_s, st_s = slave.step(t, qs, dqs, ps, ext_s)
        ctl_s += time.perf_counter() - c0
        values = (t, qm, dqm, qs, dqs, tau_m, tau_s, fh, fe, ext_m, ext_s, depth, gap, st_m, st_s)
        for key, v in zip(_COLUMNS, values):
            rows[key].append(v)
        rows["thm"].append(_theta(master))
        rows["ths"].append(_theta(slave))
        rows["Tm"].append(np.nan if ps is None else t - ps[0])
        rows["Ts"].append(np.nan if pm is None else t - pm[0])
        if k < steps:
            if not np.isfinite(np.sum(tau_m) + np.sum(tau_s) + np.sum(qs)):  # one test: a nan or inf anywhere
                break
            plant.advance(t, np.asarray(tau_m, float), np.asarray(tau_s, float), force)
            if plant.failed:
                break
        if progress is not None and k % 1000 == 0:
            progress(t)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    arr: dict[str, Any] = {k: np.asarray(v, float) for k, v in rows.items()}
    info = _info(arr["t"], wall, cpu, ctl_s, rate, n, steps, plant.failed)
    return LoopRecord(plant=plant.name, info=info, **arr)


def _info(t: np.ndarray, wall: float, cpu: float, ctl_s: float, rate: float, n: int, steps: int, failed: str) -> dict:
    """The loop's timing (wall, CPU, the controllers' share, real-time factors) and how it ended."""
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "controller_s": ctl_s,
        "steps": len(t),
        "rate_hz": float(rate),
        "real_time_factor": (t[-1] / wall) if wall > 0 else float("inf"),
        "real_time_factor_cpu": (t[-1] / cpu) if cpu > 0 else float("inf"),
        "n": n,
        "failure": failed or ("" if len(t) == steps + 1 else f"non-finite at t = {t[-1]:.6g} s"),
    }

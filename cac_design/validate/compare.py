"""The comparison of a MuJoCo run with the model run: free motion, contact, tracking, transparency, the guard.

Measures (each for both runs):

- tracking: e_s(t) = q_s(t) − q_m(t − T_m(t)), RMS and max of ‖e_s‖ over the run;
- force transparency: ∫‖F_m(t) + F_s(t − T_s(t))‖ dt / ∫‖F_m‖ dt with joint torques F_m = J_mᵀF_h,
  F_s = J_sᵀF_e (the simulator's weighted Δ_f; 0 for perfect reflection F_m = −F_s);
- contact: first contact time (tip gap nᵀp − c > 0), largest gap, peak and mean normal force, and the
  effective stiffness (normal force / gap, median over samples with gap above 0.1 mm).
"""

from __future__ import annotations

import numpy as np


def _delayed(t: np.ndarray, x: np.ndarray, delay) -> np.ndarray:
    """x(t − T(t)) by linear interpolation of the sampled record (the rest value before t = 0)."""
    td = t - np.asarray(delay.value(t), float)
    return np.column_stack([np.interp(td, t, x[:, j], left=x[0, j]) for j in range(x.shape[1])])


def _first(mask: np.ndarray, t: np.ndarray) -> float | None:
    i = np.flatnonzero(mask)
    return float(t[i[0]]) if i.size else None


def _integral(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if t.size > 1 else 0.0


def measures(rec, delays, normal) -> dict:
    """Tracking, transparency and contact measures of one run."""
    t = rec.t
    es = rec.qs - _delayed(t, rec.qm, delays[0])
    ne = np.linalg.norm(es, axis=1)
    fs_d = _delayed(t, rec.Fs, delays[1])
    num = _integral(t, np.linalg.norm(rec.Fm + fs_d, axis=1))
    den = _integral(t, np.linalg.norm(rec.Fm, axis=1))
    fn = -(rec.fe @ np.asarray(normal, float))  # normal force pushing the tip back, >= 0
    inside = rec.gap > 0
    stiff = rec.gap > 1e-4
    return {
        "tracking_rms": float(np.sqrt(np.mean(ne**2))),
        "tracking_max": float(ne.max()),
        "transparency_weighted": num / den if den > 0 else None,
        "first_contact_s": _first(inside, t),
        "max_gap_m": float(max(rec.gap.max(), 0.0)),
        "max_depth_m": float(np.max(rec.depth)),
        "peak_normal_force": float(fn.max()),
        "mean_normal_force_in_contact": float(fn[inside].mean()) if inside.any() else 0.0,
        "contact_time_s": float(inside.sum() * (t[1] - t[0])) if t.size > 1 else 0.0,
        "effective_stiffness": float(np.median(fn[stiff] / rec.gap[stiff])) if stiff.any() else None,
        "final_theta_hat_m": rec.thm[-1].tolist(),
        "final_theta_hat_s": rec.ths[-1].tolist(),
        "steps": int(t.size),
        "t_final": float(t[-1]),
        "failure": rec.info.get("failure", ""),
        "wall_s": rec.info["wall_s"],
        "real_time_factor": float(rec.info["real_time_factor"]),
        "cpu_s": rec.info.get("cpu_s"),
        "real_time_factor_cpu": rec.info.get("real_time_factor_cpu"),
    }


def _guard(rec) -> dict:
    out = {}
    for side, st in (("master", rec.status_m), ("slave", rec.status_s)):
        s = st.astype(np.int64)
        on = s != 0
        bits = int(np.bitwise_or.reduce(s)) if s.size else 0
        out[side] = {
            "fraction_nonzero": float(on.mean()) if s.size else 0.0,
            "bits_seen": bits,
            "first_nonzero_s": _first(on, rec.t),
            "last_nonzero_s": float(rec.t[np.flatnonzero(on)[-1]]) if on.any() else None,
        }
    return out


def contact_phase(mj, mo, normal, k: int, *, k_wall: float = 0.0, c_mujoco: float = 0.0) -> dict | None:
    """Side by side over the samples where both slave tips are in the wall (gap > 0); None without contact.

    ``steady``: the samples whose contact force changed by less than 0.1 % of its peak per ms in both
    runs (quasi-static pressing), where the two walls should give the same force at the same gap.
    ``mujoco_minus_spring_rms``: MuJoCo's force less k_wall·gap over those samples;
    ``mujoco_minus_spring_damper_rms``: less k_wall·gap + c·d(gap)/dt, c = ``c_mujoco`` its contact
    damping felt at rest (N s/m).
    """
    both = (mj.gap[:k] > 0) & (mo.gap[:k] > 0)
    if not both.any():
        return None
    n = np.asarray(normal, float)
    f1, f2 = -(mj.fe[:k] @ n), -(mo.fe[:k] @ n)
    dt = float(mj.t[1] - mj.t[0]) if k > 1 else 1.0
    peak = max(float(f1.max()), float(f2.max()), 1e-12)
    quiet = (np.abs(np.gradient(f1, dt)) < peak) & (np.abs(np.gradient(f2, dt)) < peak) & both
    dq = np.abs(np.concatenate([mj.qm[:k] - mo.qm[:k], mj.qs[:k] - mo.qs[:k]], axis=1)).max(axis=1)
    out = {
        "samples": int(both.sum()),
        "from_s": float(mj.t[:k][both][0]),
        "to_s": float(mj.t[:k][both][-1]),
        "mean_force_mujoco": float(f1[both].mean()),
        "mean_force_model": float(f2[both].mean()),
        "rms_force_difference": float(np.sqrt(np.mean((f1 - f2)[both] ** 2))),
        "max_force_difference": float(np.abs(f1 - f2)[both].max()),
        "mean_gap_mujoco": float(mj.gap[:k][both].mean()),
        "mean_gap_model": float(mo.gap[:k][both].mean()),
        "max_abs_dq": float(dq[both].max()),
        "steady_samples": int(quiet.sum()),
    }
    gap = mj.gap[:k]
    spring = f1 - k_wall * gap
    if quiet.any():
        damper = spring - c_mujoco * np.gradient(gap, dt)
        out.update(
            mujoco_minus_spring_rms=float(np.sqrt(np.mean(spring[quiet] ** 2))),
            mujoco_minus_spring_damper_rms=float(np.sqrt(np.mean(damper[quiet] ** 2))),
            c_mujoco=c_mujoco,
        )
    if quiet.any():
        out.update(
            steady_force_mujoco=float(f1[quiet].mean()),
            steady_force_model=float(f2[quiet].mean()),
            steady_gap_mujoco=float(mj.gap[:k][quiet].mean()),
            steady_gap_model=float(mo.gap[:k][quiet].mean()),
        )
    return out


def compare(mj, mo, r, *, period: float, c_mujoco: float = 0.0) -> dict:
    """The summary: free-motion agreement, both runs' measures, their differences, the guard's status."""
    normal = np.asarray(r.scenario.environment.normal, float)
    k = min(mj.t.size, mo.t.size)
    contact = [c for c in (_first(mj.gap[:k] > 0, mj.t[:k]), _first(mo.gap[:k] > 0, mo.t[:k])) if c is not None]
    t_c = min(contact) if contact else None
    free = mj.t[:k] < t_c if t_c is not None else np.ones(k, bool)
    dq = np.abs(np.concatenate([mj.qm[:k] - mo.qm[:k], mj.qs[:k] - mo.qs[:k]], axis=1))
    dq_all = float(dq.max()) if k else 0.0
    m1, m2 = measures(mj, r.delays, normal), measures(mo, r.delays, normal)
    diffs = {key: (m1[key] - m2[key]) for key in ("tracking_rms", "tracking_max", "max_gap_m", "peak_normal_force")}
    return {
        "free_motion": {
            "until_s": t_c if t_c is not None else float(mj.t[k - 1]),
            "max_abs_dq": float(dq[free].max()) if free.any() else 0.0,
            "first_contact_s": t_c,
        },
        "whole_run_max_abs_dq": dq_all,
        "contact_phase": contact_phase(
            mj, mo, normal, k, k_wall=float(r.scenario.environment.stiffness) if r.wall else 0.0, c_mujoco=c_mujoco
        ),
        "mujoco_run": m1,
        "model_run": m2,
        "differences": diffs,
        "guard": {"mujoco": _guard(mj), "model": _guard(mo)},
        "complete": bool(
            mj.t[-1] >= r.scenario.horizon - 0.5 * period and mo.t[-1] >= r.scenario.horizon - 0.5 * period
        ),
    }

"""Tracking and estimation measures of a simulated run (Section "New tracking performance measures").

Conventions (stated in every report):

- Δ_pⁱ(t) = |q_mⁱ(t − T_m) − q_sⁱ(t)| / |q_mⁱ(t − T_m)|, and 0 where q_mⁱ(t − T_m) = 0.  The
  paper's second branch reads "≠ 0", a misprint for "= 0".
- Δ_fⁱ(t) = |F_mⁱ(t) − F_sⁱ(t − T_s)| / |F_sⁱ(t − T_s)|, 0 where F_sⁱ(t − T_s) = 0, with F the
  *joint* torques F_m = J_mᵀF_h, F_s = J_sᵀF_e (the index i = 1..n runs over joints).
- Δ_J = ∫₀^T |Δ(t)| dt by the composite trapezoidal rule on a uniform grid of the dense output.
  Where q_mⁱ(t − T_m) changes sign while q_sⁱ does not follow exactly, Δ_pⁱ ~ 1/|t − t₀| is not
  integrable: the paper's Δ_J then depends on the grid.  Hence the robust measure
  R_pⁱ = ∫|q_mⁱ(t − T_m) − q_sⁱ| dt / ∫|q_mⁱ(t − T_m)| dt (a relative L¹ tracking error: scale-free
  like Δ_p, finite whenever the master moves, a |q_m|-weighted time average of Δ_p).
"""

from __future__ import annotations

import numpy as np


def ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """|num| / |den| with the paper's convention 0 where den = 0."""
    num = np.abs(np.asarray(num, float))
    den = np.abs(np.asarray(den, float))
    out = np.zeros(np.broadcast(num, den).shape)
    nz = den != 0
    np.divide(num, den, out=out, where=nz)
    return out


def delta_p(qm_delayed: np.ndarray, qs: np.ndarray) -> np.ndarray:
    """Δ_pⁱ(t) (per joint, columns) from q_m(t − T_m) and q_s(t)."""
    return ratio(np.asarray(qm_delayed) - np.asarray(qs), qm_delayed)


def delta_f(Fm: np.ndarray, Fs_delayed: np.ndarray) -> np.ndarray:
    """Δ_fⁱ(t) from the master's joint torque F_m(t) and the slave's F_s(t − T_s)."""
    return ratio(np.asarray(Fm) - np.asarray(Fs_delayed), Fs_delayed)


def trapezoid(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """∫ y dt by the composite trapezoidal rule along axis 0."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    dt = np.diff(t)
    return (0.5 * (y[1:] + y[:-1]) * dt.reshape((-1,) + (1,) * (y.ndim - 1))).sum(axis=0)


def robust_tracking(t: np.ndarray, qm_delayed: np.ndarray, qs: np.ndarray) -> np.ndarray:
    """R_pⁱ = ∫|q_mⁱ(t−T_m) − q_sⁱ| dt / ∫|q_mⁱ(t−T_m)| dt (NaN if the master never moves)."""
    num = trapezoid(t, np.abs(np.asarray(qm_delayed) - np.asarray(qs)))
    den = trapezoid(t, np.abs(qm_delayed))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def convergence_time(t: np.ndarray, rel_err: np.ndarray, threshold: float) -> float | None:
    """First time after which ``rel_err`` stays below ``threshold`` until the end; None if never."""
    rel_err = np.asarray(rel_err, float)
    above = np.where(~(rel_err < threshold))[0]
    if above.size == 0:
        return float(t[0])
    k = above[-1] + 1
    return float(t[k]) if k < len(t) else None


def parameter_error(theta_hat: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """‖θ̃(t)‖ = ‖θ − θ̂(t)‖ per row."""
    return np.linalg.norm(np.asarray(theta)[None, :] - np.asarray(theta_hat), axis=1)


def eig_extremes(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """λ_min(P(t)), λ_max(P(t)) for a stack of symmetric matrices (LAPACK)."""
    w = np.linalg.eigvalsh(P)
    return w[:, 0], w[:, -1]

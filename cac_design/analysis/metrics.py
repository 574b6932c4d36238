"""Tracking and estimation measures of a simulated run (Section "New tracking performance measures").

Conventions (stated in every report):

- Δ_pⁱ(t) = |q_mⁱ(t − T_m) − q_sⁱ(t)| / |q_mⁱ(t − T_m)|, and 0 where q_mⁱ(t − T_m) = 0.  The
  paper's second branch reads "≠ 0", a misprint for "= 0".
- Δ_fⁱ(t) = |F_mⁱ(t) − F_sⁱ(t − T_s)| / |F_sⁱ(t − T_s)|, 0 where F_sⁱ(t − T_s) = 0, with F the
  *joint* torques F_m = J_mᵀF_h, F_s = J_sᵀF_e (the index i = 1..n runs over joints).
- Δ_J = ∫₀^T |Δ(t)| dt.  Where the denominator has a zero t₀ at which the numerator does not
  vanish, Δ ~ |t − t₀|^(−p) with p ≥ 1 and Δ_J is infinite: at a sign change of q_mⁱ(t − T_m)
  (p = 1), where q_mⁱ(t − T_m) leaves an identically-zero stretch from rest (p = 2), where a contact
  force starts while the operator pushes (p = 1).  :func:`ratio_measures` locates these zeros,
  says whether Δ_J is integrable, gives it (converged) where it is, and otherwise the converged
  truncated integrals over {|den| ≥ ε} that show the divergence; :func:`trapezoid` on a grid gives
  a grid-dependent number there.
- The weighted measure R = ∫_{den≠0} |num| dt / ∫ |den| dt, the |den|-weighted time average of Δ
  (for Δ_p: a relative L¹ tracking error), is finite whenever the denominator is not identically
  zero; the verdicts rest on it.
- :func:`gram_matrix`: the excitation ∫ Y_oᵀY_o dt without forgetting, from the simulation's P_d.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from .quadrature import Root, graded, integrate, integrate_refined, locate, panels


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
    """R_pⁱ = ∫|q_mⁱ(t−T_m) − q_sⁱ| dt / ∫|q_mⁱ(t−T_m)| dt on a given grid (NaN if the master never moves).

    The grid version over the whole interval; :func:`ratio_measures` gives the weighted measure by
    event-located quadrature (numerator counted where q_m(t − T_m) ≠ 0, the paper's second branch).
    """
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


# ------------------------------------------------------------------------------------------------
# Δ_J as an integral: event-located quadrature, integrability, and the robust (weighted) measure

#: truncation levels ε of :func:`ratio_measures` (in the denominator's unit): Δ_J(ε) = ∫_{|den| ≥ ε} Δ dt
TRUNCATIONS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)


@dataclass(frozen=True, kw_only=True)
class Singularity:
    """A zero t₀ of the denominator of Δ = |num|/|den| where the numerator does not vanish: Δ ~ |t − t₀|^(−order).

    ``kind`` is ``"crossing"`` (den changes sign: two-sided), ``"onset"`` (den leaves an identically-zero
    stretch, e.g. q_m(t − T_m) once t − T_m(t) > 0, or a contact force at first contact) or ``"offset"``.
    With ``order`` ≥ 1 the integral diverges: logarithmically for a simple zero, like ε^(1/order − 1) else.
    """

    t: float
    kind: str
    numerator: float
    order: float
    divergent: bool

    def as_dict(self) -> dict:
        return {
            "t": self.t,
            "kind": self.kind,
            "numerator": self.numerator,
            "order": self.order,
            "divergent": self.divergent,
        }


@dataclass(frozen=True, kw_only=True)
class RatioMeasures:
    """One joint's Δ_J = ∫|num|/|den| dt (Section 4) analysed, and the weighted measure beside it.

    Attributes
    ----------
    integrable
        No divergent singularity: then ``value`` is the converged integral (``error`` from panel halving).
    singularities
        The zeros of the denominator at which the numerator does not vanish (each makes Δ_J infinite).
    truncated
        ``(ε, Δ_J(ε), error)``: the integral over {t : |den(t)| ≥ ε}, converged for each ε; it grows without
        bound as ε → 0 where Δ_J is not integrable.
    trapezoid
        ``(h, value)``: the composite trapezoidal rule on a uniform grid of step h (grid-dependent where Δ_J is
        not integrable).
    weighted, weighted_error
        R = ∫_{den ≠ 0} |num| dt / ∫ |den| dt, the |den|-weighted time average of Δ: always finite.
    """

    integrable: bool
    value: float | None
    error: float | None
    singularities: tuple[Singularity, ...]
    truncated: tuple[tuple[float, float, float | None], ...]
    trapezoid: tuple[tuple[float, float], ...]
    weighted: float | None
    weighted_error: float | None

    def as_dict(self) -> dict:
        return {
            "integrable": self.integrable,
            "value": self.value,
            "error": self.error,
            "singularities": [s.as_dict() for s in self.singularities],
            "truncated": [list(x) for x in self.truncated],
            "trapezoid": [list(x) for x in self.trapezoid],
            "weighted": self.weighted,
            "weighted_error": self.weighted_error,
        }


def _local_order(den_fun: Callable[[np.ndarray], np.ndarray], t0: float, kind: str, h: float, col: int) -> float:
    """Order p of the zero of the denominator at t₀ (|den| ~ |t − t₀|^p), from two one-sided samples."""
    d = h * 1e-3
    side = -1.0 if kind == "offset" else 1.0
    v = np.abs(np.asarray(den_fun(np.array([t0 + side * d, t0 + side * 2 * d])), float)[:, col])
    if v[0] <= 0 or v[1] <= 0:
        return float("nan")
    return float(np.log2(v[1] / v[0]))


def ratio_measures(
    pair: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    t0: float,
    t1: float,
    *,
    h: float = 1e-3,
    breaks: Iterable[float] = (),
    eps: Iterable[float] = TRUNCATIONS,
    num_tol: float = 1e-6,
    trapezoid_steps: Iterable[float] = (),
    weighted_only: bool = False,
    refine: bool = True,
) -> list[RatioMeasures]:
    """Δ_J = ∫|num|/|den| dt per column of ``pair(t) -> (num, den)``, by event-located quadrature.

    The zeros of ``den`` and ``num`` and the cuts |den| = ε are located on the grid of step ``h`` (split at
    ``breaks``: jumps of the signals) and refined by bisection; panels end on every one of them and are graded
    geometrically towards the zeros of ``den`` and the cuts, so the composite Gauss rule keeps its order on each
    panel and every integral is converged (error from halving every panel).  A zero of ``den`` where
    |num| > ``num_tol`` (the solution's accuracy) makes Δ_J infinite: it is reported as not integrable, with the
    truncated integrals Δ_J(ε) showing the divergence.

    Parameters
    ----------
    pair
        Vectorised ``pair(t) -> (num, den)``, arrays (len(t), k); Δ = 0 where den = 0 (the paper's second branch).
    t0, t1, h, breaks
        Interval, location grid step and the signals' known jumps.
    eps
        Truncation levels ε (den's unit).
    num_tol
        A numerator below this at a zero of den counts as vanishing (integrability undecidable at the
        solution's accuracy; the singularity is then not counted as divergent).
    trapezoid_steps
        Grid steps at which the plain trapezoidal rule is evaluated too (its grid dependence).
    weighted_only
        Only the weighted measure R (skips the truncations and the trapezoid table).
    refine
        Estimate the quadrature errors by halving every panel (else the errors are None: a study that relies
        on the error shown for the same quadrature elsewhere).

    Notes
    -----
    Near a simple zero t₀ of den with num(t₀) ≠ 0, Δ ≈ |num(t₀)| / (|den'(t₀)| |t − t₀|), so Δ_J(ε) grows like
    (|num(t₀)|/|den'(t₀)|) ln(1/ε) per side; where den leaves zero like (t − t₀)², like ε^(−1/2).
    """
    grid = panels(t0, t1, h, breaks)
    cuts = () if weighted_only else tuple(eps)

    breaks = tuple(breaks)

    def stacked(t: np.ndarray) -> np.ndarray:  # every signal whose zeros are panel edges, located in one pass
        num, den = pair(t)
        return np.concatenate([num, den] + [den - sg * e for e in cuts for sg in (1.0, -1.0)], axis=1)

    k = np.asarray(pair(np.array([t0])))[1].shape[1]
    roots = locate(stacked, grid)
    num_roots = [r for r in roots if r.column < k]
    den_roots = [Root(t=r.t, column=r.column - k, kind=r.kind) for r in roots if k <= r.column < 2 * k]
    cut_pts = [r.t for r in roots if r.column >= 2 * k]
    zero_pts = [r.t for r in den_roots]
    pts = np.concatenate(
        [
            np.asarray(zero_pts + cut_pts, float),
            graded(zero_pts + cut_pts, h, t0, t1),
            np.asarray([r.t for r in num_roots], float),
            np.asarray(list(breaks), float),
        ]
    )
    edges = panels(t0, t1, h, pts)
    levels = [0.0, *cuts]

    def integrands(t: np.ndarray) -> np.ndarray:
        num, den = pair(t)
        a_num, a_den = np.abs(num), np.abs(den)
        nz = a_den > 0
        out = [np.where(nz, a_num, 0.0), a_den]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio_ = np.where(nz, a_num / np.where(nz, a_den, 1.0), 0.0)
        for e in levels:
            out.append(np.where(a_den >= e, ratio_, 0.0) if e > 0 else ratio_)
        return np.concatenate(out, axis=1)

    if refine:
        ref = integrate_refined(integrands, edges)
        val, err = ref.value.reshape(-1, k), ref.error.reshape(-1, k)
    else:
        val = integrate(integrands, edges).reshape(-1, k)
        err = np.full_like(val, np.nan)
    sing = _singularities(pair, den_roots, k, h, num_tol)
    traps = []
    for hs in trapezoid_steps if not weighted_only else ():
        tg = np.linspace(t0, t1, int(round((t1 - t0) / hs)) + 1)
        num, den = pair(tg)
        traps.append((hs, trapezoid(tg, ratio(num, den))))
    return [_column_measures(c, val, err, sing[c], levels, traps, weighted_only, refine) for c in range(k)]


def _singularities(
    pair: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], den_roots: list[Root], k: int, h: float, num_tol: float
) -> dict[int, list[Singularity]]:
    """Per column, the zeros of den with the numerator there, divergent where it exceeds ``num_tol``."""

    def den_f(t: np.ndarray) -> np.ndarray:
        return pair(t)[1]

    sing: dict[int, list[Singularity]] = {c: [] for c in range(k)}
    for r in den_roots:
        num_at = float(np.abs(pair(np.array([r.t]))[0])[0, r.column])
        div = num_at > num_tol
        order = _local_order(den_f, r.t, r.kind, h, r.column) if div else float("nan")
        sing[r.column].append(Singularity(t=r.t, kind=r.kind, numerator=num_at, order=order, divergent=div))
    return sing


def _column_measures(
    c: int,
    val: np.ndarray,
    err: np.ndarray,
    sing: list[Singularity],
    levels: list[float],
    traps: list,
    weighted_only: bool,
    refine: bool,
) -> RatioMeasures:
    """Column ``c``'s measures from the integrals ``val`` (rows: ∫|num|, ∫|den|, Δ_J, Δ_J(ε) …) and their errors."""
    integrable = not any(s.divergent for s in sing)
    den_int = val[1, c]
    weighted: float | None = None
    w_err: float | None = None
    if den_int > 0:
        weighted = float(val[0, c] / den_int)
        w_err = float((err[0, c] + weighted * err[1, c]) / den_int) if refine else None
    full = integrable and not weighted_only
    return RatioMeasures(
        integrable=integrable,
        value=float(val[2, c]) if full else None,
        error=float(err[2, c]) if (full and refine) else None,
        singularities=tuple(sing),
        truncated=tuple(
            (float(e), float(val[3 + j, c]), float(err[3 + j, c]) if refine else None) for j, e in enumerate(levels[1:])
        ),
        trapezoid=tuple((float(hs), float(v[c])) for hs, v in traps),
        weighted=weighted,
        weighted_error=w_err,
    )


def gram_matrix(t: np.ndarray, Pd: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """∫₀ᵗ Y_oᵀY_o dτ from the forgetting data part of eq. (update_P) (no separate integration).

    P_d of the simulation solves Ṗ_d = −μ P_d + Y_oᵀY_o with P_d(0) = 0, hence
    ∫₀ᵗ Y_oᵀY_o dτ = P_d(t) + ∫₀ᵗ μ(τ) P_d(τ) dτ exactly; the integral of the continuous μ P_d is taken by the
    cumulative trapezoidal rule on ``t`` (second order; callers show it converged by halving the grid).
    ``Pd`` is (N, p, p), ``mu`` (N,).
    """
    t = np.asarray(t, float)
    f = np.asarray(mu, float)[:, None, None] * np.asarray(Pd, float)
    acc = np.zeros_like(f)
    acc[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t)[:, None, None], axis=0)
    return Pd + acc

r"""Exact solution of the LMI Π ≺ 0 (eq. (LMI_PI)) and Ξ ≺ 0 (Proposition): condition, margin, delay margin.

Notation: α_m = 1/λ_m − ν_m, α_s = 1/λ_s − ν_s (ν_i as in the proof of the Theorem, doubled for Ξ),
H = h_m + h_s, a_i = 1 + h_i².

Reduction
---------
Permuting ξ = col(q̇_m, q̇_s, L_m, L_s) to col(q̇_m, L_s, q̇_s, L_m) makes Π block diagonal with

    A = [[h_m R_m − α_m I, −I], [−I, −R_s/h_s]],     B = [[h_s R_s − α_s I, −I], [−I, −R_m/h_m]],

so λ_max(Π) = max(λ_max(A), λ_max(B)).  Every term of Π besides R_i is a multiple of I (the LMI uses only
k_i = λ_min(K_i) and scalar λ_i), hence Π(U R_m Uᵀ, U R_s Uᵀ) = (I₄ ⊗ U) Π(R_m, R_s) (I₄ ⊗ U)ᵀ for every
orthogonal U and R ↦ λ_max(Π(R)) is invariant under this action.  It is also convex (λ_max of an affine map).
Averaging over the finite group of signed permutation matrices maps R_i to (tr R_i / n) I and, by Jensen,
does not increase λ_max(Π); the constraint set {R_i ⪰ εI} is invariant too.  So

    t* = min_{R_m, R_s ⪰ εI} λ_max(Π)   is attained at   R_i = r_i I,

and with scalar r_i each block is a 2×2 matrix ⊗ I_n whose largest eigenvalue is explicit,
λ_max([[a, −1], [−1, c]]) = (a + c)/2 + √(((a − c)/2)² + 1).

Exact margin
------------
λ_max([[a, −1], [−1, c]]) ≤ t  ⇔  t − a ≥ 0, t − c ≥ 0, (t − a)(t − c) ≥ 1.  With U = t h_m² + h_m r_m,
V = t h_s² + h_s r_s, P(t) = α_m + t a_m, Q(t) = α_s + t a_s this reads (P − U) V ≥ h_s², (Q − V) U ≥ h_m²,
0 < U < P, 0 < V < Q.  Writing U = wP and minimising h_m²/w + h_s²/(1 − w) over w ∈ (0, 1) (value H², at
w = h_m/H) shows that such (U, V) exist iff P, Q > 0 and P Q ≥ H².  Hence, over r_i ∈ ℝ,

    t* = the larger root of a_m a_s t² + (α_m a_s + α_s a_m) t + α_m α_s − H² = 0
       = [−(α_m a_s + α_s a_m) + √((α_m a_s − α_s a_m)² + 4 a_m a_s H²)] / (2 a_m a_s),

attained uniquely at r_m* = (α_m + t*(1 − h_m h_s))/H, r_s* = (α_s + t*(1 − h_m h_s))/H.  If t* ≤ 0 then
r_i* = P/H − t* h_i > 0, so a strictly feasible LMI always has its optimum inside {R ≻ 0}.  When t* > 0 and
some r_i* < ε the optimum over R ⪰ εI lies on a face r_i = ε, where it is the root of a convex decreasing scalar
function (see :func:`_face`), found by monotone Newton iteration to machine precision.

Feasibility condition (necessary and sufficient)
------------------------------------------------
t* < 0  ⇔  α_m > 0, α_s > 0 and (h_m + h_s)² < α_m α_s, i.e.

    h_m + h_s < √((1/λ_m − ν_m)(1/λ_s − ν_s)),   ν_m = c λ_s (ρ_s^M)² d_m² / ((1 − d_m) k_s²),
                                                  ν_s = c λ_m (ρ_m^M)² d_s² / ((1 − d_s) k_m²),

with c = 1 for Π (Theorem) and c = 2 for Ξ (Proposition); the minimiser is then R_i = r_i* I.  The gains must
first satisfy k_s² > c λ_m λ_s (ρ_s^M)² d_m²/(1 − d_m) and k_m² > c λ_m λ_s (ρ_m^M)² d_s²/(1 − d_s) (α_i > 0); the
delay bounds enter only through their sum, and for d = 0 the condition is h_m + h_s < 1/√(λ_m λ_s).

Delay margin
------------
The ν_i do not depend on h, so along h_s = ρ h_m the LMI is strictly feasible exactly for
h_m < h_m^max = √(α_m α_s)/(1 + ρ) (and never if some α_i ≤ 0); for h_m = h_s the bound is √(α_m α_s)/2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: Lower bound ε in R_i ⪰ εI (shared with the SDP so that the margins are the same quantity).
EPS_R = 1e-6
#: |t*| below this is reported as on the boundary by the closed-form path (floating point of the formula).
CF_TOL = 1e-12
_NEWTON_ITERS = 100


def lam2(a: ArrayLike, c: ArrayLike) -> np.ndarray:
    """λ_max([[a, −1], [−1, c]]) = (a + c)/2 + √(((a − c)/2)² + 1), vectorised."""
    a, c = np.asarray(a, dtype=float), np.asarray(c, dtype=float)
    return 0.5 * (a + c) + np.hypot(0.5 * (a - c), 1.0)


def block_eigs(
    h_m: ArrayLike, h_s: ArrayLike, alpha_m: ArrayLike, alpha_s: ArrayLike, r_m: ArrayLike, r_s: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """λ_max of the two 2×2 blocks A (q̇_m, L_s) and B (q̇_s, L_m) of Π at R_i = r_i I."""
    h_m, h_s, alpha_m, alpha_s, r_m, r_s = (np.asarray(x, dtype=float) for x in (h_m, h_s, alpha_m, alpha_s, r_m, r_s))
    lam_a = lam2(h_m * r_m - alpha_m, -r_s / h_s)
    lam_b = lam2(h_s * r_s - alpha_s, -r_m / h_m)
    return lam_a, lam_b


def feasible_closed_form(h_m: ArrayLike, h_s: ArrayLike, alpha_m: ArrayLike, alpha_s: ArrayLike) -> np.ndarray:
    """The exact strict-feasibility test of Π ≺ 0, eq. (LMI_PI) (or Ξ ≺ 0), vectorised.

    Necessary and sufficient: α_m > 0, α_s > 0 and (h_m + h_s)² < α_m α_s, α_i = 1/λ_i − ν_i (module docstring).

    Examples
    --------
    >>> feasible_closed_form([0.6, 1.5], 1.2, 2.0, 2.0)      # (0.6 + 1.2)² < 4, (1.5 + 1.2)² > 4
    array([ True, False])
    """
    h_m, h_s, alpha_m, alpha_s = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (h_m, h_s, alpha_m, alpha_s))
    )
    return (alpha_m > 0) & (alpha_s > 0) & ((h_m + h_s) ** 2 < alpha_m * alpha_s)


def _unconstrained(
    h_m: np.ndarray, h_s: np.ndarray, alpha_m: np.ndarray, alpha_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a1, a2, H = 1.0 + h_m**2, 1.0 + h_s**2, h_m + h_s
    b = alpha_m * a2 + alpha_s * a1
    c = alpha_m * alpha_s - H**2
    sq = np.sqrt((alpha_m * a2 - alpha_s * a1) ** 2 + 4.0 * a1 * a2 * H**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        # larger root; the two algebraically equal forms avoid cancellation on either sign of b
        t = np.where(b > 0, -2.0 * c / (b + sq), (sq - b) / (2.0 * a1 * a2))
    g = 1.0 - h_m * h_s
    return t, (alpha_m + t * g) / H, (alpha_s + t * g) / H


def _face(
    h_m: np.ndarray, h_s: np.ndarray, alpha_m: np.ndarray, alpha_s: np.ndarray, eps: float, fixed: str, t_lo: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum of max(λ_A, λ_B) on the face r_fixed = ε (the other r ≥ ε), exactly.

    On the face r_m = ε both blocks are active at the optimum: (t − a)(t − c_A) = 1 and (t − b)(t − c_B) = 1 with
    a = h_m ε − α_m, c_B = −ε/h_m fixed.  Eliminating r_s gives g(t) = h_s²/(t − a) + 1/(t − c_B) − (1 + h_s²) t
    − α_s = 0, with g strictly decreasing and convex on t > max(a, c_B): Newton from a point left of the root
    (the unconstrained optimum ``t_lo`` ≤ face optimum) converges monotonically.  Then r_s = h_s(1/(t − a) − t);
    if r_s < ε the optimum is the corner r_m = r_s = ε.  The face r_s = ε is the mirror image.
    """
    if fixed == "m":
        a, c, h, alpha, g_var = h_m * eps - alpha_m, -eps / h_m, h_s, alpha_s, h_s
    else:
        a, c, h, alpha, g_var = h_s * eps - alpha_s, -eps / h_s, h_m, alpha_m, h_m
    t0 = np.maximum(a, c)
    t = np.maximum(t_lo, t0 + 1e-9 * (1.0 + np.abs(t0)))
    for _ in range(_NEWTON_ITERS):
        pa, pc = t - a, t - c
        g = h * h / pa + 1.0 / pc - (1.0 + h * h) * t - alpha
        dg = -h * h / pa**2 - 1.0 / pc**2 - (1.0 + h * h)
        step = -g / dg
        t_new = np.maximum(t + step, 0.5 * (t + t0))  # stay inside the domain (only if g < 0 at the start)
        done = np.abs(t_new - t) <= 4e-16 * (1.0 + np.abs(t))
        t = t_new
        if np.all(done):
            break
    x = g_var * (1.0 / (t - a) - t)
    corner = x < eps
    x = np.where(corner, eps, x)
    r_m, r_s = (np.full_like(x, eps), x) if fixed == "m" else (x, np.full_like(x, eps))
    la, lb = block_eigs(h_m, h_s, alpha_m, alpha_s, r_m, r_s)
    t = np.where(corner, np.maximum(la, lb), t)
    return t, r_m, r_s


def margin_closed_form(
    h_m: ArrayLike, h_s: ArrayLike, alpha_m: ArrayLike, alpha_s: ArrayLike, eps: float = EPS_R
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact optimal margin t* = min over R_i ⪰ εI of λ_max(Π) and its minimiser R_i = r_i I (vectorised).

    Parameters
    ----------
    h_m, h_s
        Delay bounds (> 0), arrays or scalars (broadcast).
    alpha_m, alpha_s
        α_i = 1/λ_i − ν_i (see :class:`cac_design.analysis.lmi_inputs.LmiInputs`).
    eps
        ε of the constraint R_i ⪰ εI (only matters when t* > 0 and the unconstrained r_i* < ε).

    Returns
    -------
    t, r_m, r_s, on_face : numpy arrays
        Margin, minimiser, and whether the bound R ⪰ εI is active.

    Notes
    -----
    See the module docstring for the derivation; t* < 0 ⇔ (h_m + h_s)² < α_m α_s with α_i > 0.

    Examples
    --------
    At λ = 0.5 and d = 0 (α_i = 2), h_m = h_s = 0.5 is feasible and h_m = h_s = 1.2 is not; for h = 0.5 the
    quadratic is 1.5625 t² + 5 t + 3 = 0, whose larger root is −0.8:

    >>> t, r_m, r_s, on_face = margin_closed_form([0.5, 1.2], [0.5, 1.2], 2.0, 2.0)
    >>> t.round(6), bool(on_face.any())
    (array([-0.8     ,  0.163934]), False)
    """
    h_m, h_s, alpha_m, alpha_s = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(x, dtype=float)) for x in (h_m, h_s, alpha_m, alpha_s))
    )
    t, r_m, r_s = _unconstrained(h_m, h_s, alpha_m, alpha_s)
    on_face = (r_m < eps) | (r_s < eps)
    if np.any(on_face):
        idx = np.nonzero(on_face)
        args = (h_m[idx], h_s[idx], alpha_m[idx], alpha_s[idx])
        tm, rmm, rsm = _face(*args, eps, "m", t[idx])
        ts, rms, rss = _face(*args, eps, "s", t[idx])
        use_m = tm <= ts
        t, r_m, r_s = t.copy(), r_m.copy(), r_s.copy()
        t[idx] = np.where(use_m, tm, ts)
        r_m[idx] = np.where(use_m, rmm, rms)
        r_s[idx] = np.where(use_m, rsm, rss)
    return t, r_m, r_s, on_face


def delay_margin_closed_form(alpha_m: ArrayLike, alpha_s: ArrayLike, ratio: ArrayLike = 1.0) -> np.ndarray:
    """Largest h_m with h_s = ratio · h_m keeping the LMI strictly feasible: √(α_m α_s)/(1 + ratio).

    The supremum is not attained (at h_m^max the margin is exactly 0); 0 when some α_i ≤ 0.

    Examples
    --------
    >>> float(delay_margin_closed_form(2.0, 2.0))          # d = 0, λ = 0.5: h_m = h_s < 1
    1.0
    >>> float(delay_margin_closed_form(2.0, -0.1))         # the gains alone already fail
    0.0
    """
    alpha_m, alpha_s, ratio = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (alpha_m, alpha_s, ratio)))
    ok = (alpha_m > 0) & (alpha_s > 0)
    return np.where(ok, np.sqrt(np.where(ok, alpha_m * alpha_s, 0.0)) / (1.0 + ratio), 0.0)

"""Certificates of the structural properties the theory needs (P1–P4) and their bounds.

Each certificate is computed, not assumed:

- symmetry M = Mᵀ and the skew-symmetry of Ṁ − 2C (P2) are exact symbolic identities;
- the regressor identities (P4, eq. (linearparametrization), the Remark's pieces) are
  exact identities in the physical parameters;
- the bounds ρ^m ≤ λ(M(q)) ≤ ρ^M (P1) and ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (P3) are numbers that hold
  for *all* q.  ρ^M is exact for planar chains: the kinetic energy is largest at one of the
  2^(n−1) stretched/folded poses (see :func:`inertia_bounds`).  Where M depends on one joint
  angle only, through cos, M is affine in that cosine and λ_min concave in it, so ρ^m sits at
  cos = ±1: exact.  Otherwise ρ^m is the better of a branch and bound over the relative angles
  with the Lipschitz margin of Weyl's inequality, |λ(M(q)) − λ(M(q'))| ≤ Σ_k |q_k − q'_k|
  max‖∂M/∂q_k‖₂, the configuration-free floor of :func:`chain_inertia_floor` and, for M
  depending on up to three angles (n ≤ 4), the branch and bound of :mod:`.spatial_bounds` on
  the same chain (0.97 of the sampled minimum, against 0.83–0.95 for the floor); all are
  guaranteed, and the smallest value attained is reported beside them.
  For P3 the certified number is max_q ‖Γ(q)‖_F with Γ_kji the Christoffel tensor
  (C(q, x)y = Σ_ij c_ijk x_i y_j, Cauchy–Schwarz), which bounds the tight constant; a sampled
  estimate of the tight constant is reported beside it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .bound import Bound
from .dynamics import time_derivative
from .model import DerivedModel


@dataclass(frozen=True, kw_only=True)
class Certificate:
    name: str
    holds: bool
    method: str
    detail: str = ""


@dataclass(frozen=True, kw_only=True)
class Certification:
    certificates: tuple[Certificate, ...]
    rho_min: Bound
    rho_max: Bound
    c: Bound

    @property
    def all_hold(self) -> bool:
        return all(c.holds for c in self.certificates) and self.rho_min.value > 0 and self.rho_min.guaranteed


def _is_zero_matrix(Mx: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in Mx)


def _is_zero_trig(e: sp.Expr) -> bool:
    e = sp.expand(e)
    return e == 0 or sp.expand(sp.expand_trig(e)) == 0


def structural_certificates(model: DerivedModel) -> list[Certificate]:
    M, C = model.M, model.C
    q, dq = model.q, model.dq
    out = [Certificate(name="M symmetric", holds=_is_zero_matrix(M - M.T), method="exact: M - M^T expands to 0")]
    N = time_derivative(M, q, dq) - 2 * C
    out.append(
        Certificate(
            name="Mdot - 2C skew-symmetric (P2)",
            holds=all(_is_zero_trig(e) for e in (N + N.T)),
            method="exact: N + N^T expands to 0, N = sum_k dM/dq_k dq_k - 2C",
        )
    )
    th = sp.Matrix(model.theta)
    checks = [
        ("Yo theta = M ddq + C dq + G (P4)", model.Yo * th - model.tau),
        (
            "Y theta = M a + C b - G (eq. linearparametrization)",
            model.Y * th - (model.M * sp.Matrix(model.a) + C * sp.Matrix(model.b) - model.G),
        ),
        ("Y_Mdq theta = M dq", model.Y_Mdq * th - M * sp.Matrix(dq)),
        ("Y_CtG theta = C^T dq - G", model.Y_CtG * th - (C.T * sp.Matrix(dq) - model.G)),
    ]
    for name, diff in checks:
        out.append(
            Certificate(
                name=name,
                holds=_is_zero_matrix(diff),
                method="exact: difference expands to 0 in the physical parameters",
            )
        )
    ncols = model.Yo.shape[1]
    out.append(
        Certificate(
            name="theta minimal (no zero or dependent regressor column)",
            holds=ncols == len(model.base.beta),
            method="numerical rank of sampled columns, dependencies verified exactly",
            detail=f"{ncols} parameters, {len(model.base.beta)} base parameters",
        )
    )
    return out


def _angles(model: DerivedModel, expr_mat: sp.Matrix) -> list[sp.Symbol]:
    free = set().union(*(e.free_symbols for e in expr_mat))
    return [qi for qi in model.q if qi in free]


def _matrix_evaluator(Mnum: sp.Matrix, angles):
    """Vectorised evaluation of a numeric matrix function of ``angles``: (N, k) -> (N, n, n)."""
    n = Mnum.shape[0]
    fs = [[sp.lambdify(angles, Mnum[i, j], modules="numpy") for j in range(n)] for i in range(n)]

    def ev(points: np.ndarray) -> np.ndarray:
        cols = [points[:, k] for k in range(len(angles))]
        out = np.empty((points.shape[0], n, n))
        for i in range(n):
            for j in range(n):
                out[:, i, j] = np.broadcast_to(np.asarray(fs[i][j](*cols), dtype=float), points.shape[0])
        return out

    return ev


def _affine_single_cos(Mnum: sp.Matrix, angles) -> bool:
    if len(angles) != 1:
        return False
    x = sp.Symbol("x_cos")
    sub = Mnum.subs(sp.cos(angles[0]), x)
    if any(angles[0] in e.free_symbols for e in sub):
        return False
    return all(sp.degree(sp.expand(e), x) <= 1 for e in sub if e.has(x))


def _folded_rho_max(ev, n_angles: int) -> Bound:
    """ρ^M exactly: for a planar chain with centres of mass on the link axes,
    q̇ᵀM(q)q̇ = Σ_k m_k |Σ_a r_a φ̇_a e⊥(φ_a)|² + Σ_k I_k φ̇_k² ≤ Σ_k m_k (Σ_a r_a |φ̇_a|)² + Σ_k I_k φ̇_k²,
    and the right side is q̇ᵀM(q_s)q̇ at the stretched/folded pose with absolute angles
    φ_a ∈ {0, π} matching sign(φ̇_a); so max_q λ_max(M) is attained at one of the 2^(n-1)
    poses with q_2, …, q_n ∈ {0, π}."""
    folds = np.array(list(itertools.product((0.0, np.pi), repeat=n_angles)))
    rho_max = float(np.linalg.eigvalsh(ev(folds))[:, -1].max())
    return Bound(
        value=rho_max,
        exact=True,
        method=f"exact: max over the {len(folds)} stretched/folded poses "
        "(q_k in {0, pi}), where the kinetic energy bound |sum r_a phidot_a e(phi_a)| <= sum r_a |phidot_a| is attained",
    )


def inertia_bounds(
    model: DerivedModel, *, grid: int | None = None, rel_tol: float = 1e-3, max_evals: int = 400_000
) -> tuple[Bound, Bound]:
    """ρ^m, ρ^M of property P1 for the spec's numbers (module docstring)."""
    Mnum = model.numeric(model.M)
    angles = _angles(model, Mnum)
    if not angles:
        ev = np.linalg.eigvalsh(np.array(Mnum, dtype=float))
        return (
            Bound(value=float(ev[0]), exact=True, method="constant M"),
            Bound(value=float(ev[-1]), exact=True, method="constant M"),
        )
    if _affine_single_cos(Mnum, angles):
        lows, highs = [], []
        for cval in (1, -1):
            ev = np.linalg.eigvalsh(np.array(Mnum.subs(sp.cos(angles[0]), cval), dtype=float))
            lows.append(ev[0])
            highs.append(ev[-1])
        method = f"exact: M affine in cos({angles[0]}), extremes at cos = ±1 (convexity of lambda_max)"
        return (
            Bound(value=float(min(lows)), exact=True, method=method, attained=float(min(lows))),
            Bound(value=float(max(highs)), exact=True, method=method, attained=float(max(highs))),
        )
    ev = _matrix_evaluator(Mnum, angles)
    hi = _folded_rho_max(ev, len(angles))
    lips = np.array([np.sqrt(sum(_abs_coeff_sum(sp.expand(e)) ** 2 for e in Mnum.diff(ang))) for ang in angles])
    val, attained, boxes, evals = _branch_and_bound(ev, lips, "min", grid=grid, rel_tol=rel_tol, max_evals=max_evals)
    names = ", ".join(map(str, angles))
    floor, floor_method = chain_inertia_floor(model)
    spatial = _spatial_floor(model) if len(angles) <= SPATIAL_BB_MAX_ANGLES else None
    if spatial is not None and spatial.guaranteed and spatial.value >= max(val, floor):
        lo = Bound(
            value=float(spatial.value),
            exact=False,
            guaranteed=True,
            attained=float(min(attained, spatial.attained)),
            method=spatial.method + " (the planar chain as a spatial one, joints about z)",
        )
    elif val > 0 and val >= floor:
        lo = Bound(
            value=float(val),
            exact=False,
            guaranteed=True,
            attained=float(attained),
            method=(
                f"guaranteed: branch and bound over {names} with the Lipschitz margin of Weyl's inequality "
                f"({boxes} boxes, gap {abs(attained - val):.2g} to the smallest value attained)"
            ),
        )
    elif floor > 1e-12:
        lo = Bound(
            value=floor,
            exact=False,
            guaranteed=True,
            attained=float(attained),
            method=(
                f"guaranteed, configuration-free: {floor_method} (smallest value attained over {names}: {attained:.6g})"
            ),
        )
    else:
        lo = Bound(
            value=float(attained),
            exact=False,
            guaranteed=False,
            attained=float(attained),
            method=(
                f"NOT guaranteed: smallest value attained by branch and bound over {names} "
                f"({evals} evaluations) - the Lipschitz margin was too wide to certify a positive bound"
            ),
        )
    return lo, hi


#: Planar chains whose M depends on at most this many angles also get the spatial branch and
#: bound (:mod:`.spatial_bounds`), which is tighter than the configuration-free floor but grows
#: quickly with the dimension (measured, ``tests/bench_bounds.py``: three angles about 1 s; four
#: angles over full turns need more than the default budget, and the floor is 0.85–0.95 there).
SPATIAL_BB_MAX_ANGLES = 3
#: The same for the Coriolis bound c (the Christoffel tensor's norm bound of :func:`.spatial_bounds.coriolis_bound` against the termwise
#: Frobenius bound, 0.64–0.75 of the sampled tight constant for 3–5 links): 0.9 in a few seconds.
SPATIAL_C_MAX_ANGLES = 4


def _spatial_floor(model: DerivedModel):
    """The guaranteed ρ^m of :mod:`.spatial_bounds` for the planar chain."""
    from ..spec.spatial import planar_as_spatial
    from .spatial_bounds import eigenvalue_bound
    from .spatial_model import derive_spatial

    return eigenvalue_bound(derive_spatial(planar_as_spatial(model.spec)), "min")


def chain_inertia_floor(model: DerivedModel) -> tuple[float, str]:
    """A lower bound on λ_min(M(q)) valid for every q (planar chain, centres of mass on the link axes).

    With u_k = l_k φ̇_k e⊥(φ_k) (so |u_k| = l_k|φ̇_k|), the centre-of-mass velocities are
    v_k = Σ_{i<k} u_i + (c_k/l_k) u_k = (L_c u)_k, L_c lower-triangular with ones below the diagonal
    and c_k/l_k on it.  Hence

        q̇ᵀMq̇ = Σ m_k|v_k|² + Σ I_k φ̇_k² = uᵀ(L_cᵀ diag(m) L_c + diag(I_k/l_k²))u ≥ λ_min(A) Σ l_k² φ̇_k²
              = λ_min(A) q̇ᵀ Sᵀ diag(l²) S q̇ ≥ λ_min(A) λ_min(Sᵀ diag(l²) S) |q̇|²,

    with S lower-triangular ones (φ̇ = S q̇).  For the paper's master this gives 0.0268 against
    the exact 0.0283.  The rotational floor λ_min(Sᵀ diag(I) S) is used when it is larger.
    """
    n = model.dof
    vals = {p.name: float(model.values[p]) for p in model.params}
    m = np.array([vals[f"m{k}"] for k in range(1, n + 1)])
    l = np.array([vals[f"l{k}"] for k in range(1, n + 1)])
    c = np.array([vals.get(f"c{k}", vals[f"l{k}"]) for k in range(1, n + 1)])
    inertia = np.array([vals.get(f"I{k}", 0.0) for k in range(1, n + 1)])
    S = np.tril(np.ones((n, n)))
    Lc = np.tril(np.ones((n, n)), -1) + np.diag(c / l)
    A = Lc.T @ np.diag(m) @ Lc + np.diag(inertia / l**2)
    kinetic = float(np.linalg.eigvalsh(A)[0] * np.linalg.eigvalsh(S.T @ np.diag(l**2) @ S)[0])
    rotational = float(np.linalg.eigvalsh(S.T @ np.diag(inertia) @ S)[0])
    if rotational > kinetic:
        return rotational, "lambda_min(S^T diag(I) S) from the links' rotational inertia"
    return kinetic, "lambda_min(L_c^T diag(m) L_c + diag(I/l^2)) * lambda_min(S^T diag(l^2) S) (chain_inertia_floor)"


def _branch_and_bound(
    ev, lips: np.ndarray, side: str, *, grid: int | None, rel_tol: float, max_evals: int = 3_000_000
) -> tuple[float, float, int, int]:
    """Certified min of λ_min (or max of λ_max) of M over the torus of the relative angles.

    A cube of half-width w centred at c satisfies |λ(M(q)) − λ(M(c))| ≤ w Σ_k L_k, so the
    cube's guaranteed bound is λ(M(c)) ∓ w ΣL.  Cubes whose guaranteed bound could still
    beat the best value attained so far (by more than ``rel_tol``) are split into 2^k.
    """
    k = len(lips)
    L = float(lips.sum())
    if grid is None:
        grid = max(4, int(round(20_000 ** (1.0 / k))))
    axis = -np.pi + (np.arange(grid) + 0.5) * (2 * np.pi / grid)
    centers = np.array(list(itertools.product(axis, repeat=k)))
    w = np.pi / grid
    sign = 1.0 if side == "min" else -1.0  # work on sign*λ and minimise
    best = np.inf
    certified = np.inf
    evals, nboxes = 0, 0
    offsets = np.array(list(itertools.product((-0.5, 0.5), repeat=k)))
    while centers.shape[0]:
        ew = np.linalg.eigvalsh(ev(centers))
        vals = sign * (ew[:, 0] if side == "min" else ew[:, -1])
        evals += centers.shape[0]
        nboxes += centers.shape[0]
        best = min(best, float(vals.min()))
        lower = vals - w * L
        tol = rel_tol * max(abs(best), 1e-12)
        split = lower < best - tol
        done_lower = lower[~split]
        if done_lower.size:
            certified = min(certified, float(done_lower.min()))
        if not split.any():
            break
        if evals + int(split.sum()) * offsets.shape[0] > max_evals:
            certified = min(certified, float(lower[split].min()))
            break
        parents = centers[split]
        w = w / 2
        centers = (parents[:, None, :] + offsets[None, :, :] * (2 * w)).reshape(-1, k)
    certified = min(certified, best)
    return sign * certified, sign * best, nboxes, evals


def _abs_coeff_sum(e: sp.Expr) -> float:
    """Σ |coefficient| over the terms of e: a bound on |e| when every term is coeff·(products of sin/cos)."""
    total = 0.0
    for term in sp.Add.make_args(e):
        coeff, _rest = term.as_coeff_Mul()
        total += abs(float(coeff))
    return total


def coriolis_bound(model: DerivedModel, *, samples: int = 4000, seed: int = 7) -> Bound:
    """Property P3: c with ‖C(q, x)y‖ ≤ c‖x‖‖y‖ for all q (module docstring)."""
    n = model.dof
    gam = sp.Matrix(
        n * n * n, 1, [model.numeric(model.christoffel[i][j][k]) for k in range(n) for j in range(n) for i in range(n)]
    )
    angles = _angles(model, gam) if any(e != 0 for e in gam) else []
    fro2 = sp.expand(sum(e**2 for e in gam))
    if not angles:
        val = float(sp.sqrt(fro2))
        return Bound(value=val, exact=val == 0.0, method="constant Christoffel symbols (Frobenius)")
    rng = np.random.default_rng(seed)
    f_gam = sp.lambdify(model.q, list(gam), modules="numpy")
    # tight constant: max over q, unit x, y of ||Σ c_ijk x_i y_j||, sampled with local power iterations
    best_tight = 0.0
    for _ in range(min(samples, 400)):
        qv = rng.uniform(-np.pi, np.pi, n)
        T = np.array(f_gam(*qv), dtype=float).reshape(n, n, n)  # T[k, j, i]
        x = rng.normal(size=n)
        x /= np.linalg.norm(x)
        y = rng.normal(size=n)
        y /= np.linalg.norm(y)
        for _it in range(30):
            B = np.einsum("kji,i->kj", T, x)  # output k, input y_j
            u, s, vt = np.linalg.svd(B)
            y = vt[0]
            Bx = np.einsum("kji,j->ki", T, y)
            u2, s2, vt2 = np.linalg.svd(Bx)
            x = vt2[0]
        best_tight = max(best_tight, float(s2[0]))
    # certified Frobenius bound over all q
    if len(angles) == 1:
        ang = angles[0]
        fnum = sp.lambdify(ang, fro2, modules="numpy")
        crit = [float(r) for r in sp.solve(sp.diff(fro2, ang), ang) if r.is_real]
        cand = [0.0, np.pi / 2, np.pi, -np.pi / 2] + crit
        val = float(np.sqrt(max(float(fnum(c)) for c in cand)))
        return Bound(
            value=val,
            exact=False,
            method=f"max over {ang} of the Christoffel tensor's Frobenius norm (exact critical points); tight constant sampled {best_tight:.6g}",
            attained=best_tight,
        )
    bound = float(np.sqrt(sum(_abs_coeff_sum(sp.expand(e)) ** 2 for e in gam)))
    if len(angles) <= SPATIAL_C_MAX_ANGLES:
        from ..spec.spatial import planar_as_spatial
        from .spatial_bounds import coriolis_bound as spatial_coriolis_bound
        from .spatial_model import derive_spatial

        sc = spatial_coriolis_bound(derive_spatial(planar_as_spatial(model.spec)))
        if sc.guaranteed and sc.value < bound:
            return Bound(
                value=float(sc.value),
                exact=False,
                attained=float(max(best_tight, sc.attained)),
                method=sc.method + " (the planar chain as a spatial one, joints about z)",
            )
    return Bound(
        value=bound,
        exact=False,
        method=f"Frobenius norm with |sin|,|cos| <= 1 termwise; tight constant sampled {best_tight:.6g}",
        attained=best_tight,
    )


def certify(model, *, time_limit: float | None = None) -> Certification:
    """Structural certificates and bounds of a derived model (planar or spatial).

    ``time_limit`` (seconds per bound) caps the branch and bound of spatial arms; a bound
    that does not close in time is reported as not guaranteed (with its sampled value).

    :attr:`Certification.all_hold` is the verdict: every identity holds *and* ρ^m > 0 is
    proven (a singular M — a link with neither mass offset nor inertia — fails it).
    """
    from .spatial_model import SpatialModel

    if isinstance(model, SpatialModel):
        from .spatial_certify import certify_spatial

        return certify_spatial(model, time_limit=time_limit)
    from ..progress import Stages

    with Stages(f"certifying {model.spec.name} ({model.spec.dof} joints)") as st:
        st.stage("inertia bounds")
        rmin, rmax = inertia_bounds(model)
        st.stage("structural certificates")
        certs = tuple(structural_certificates(model))
        st.stage("Coriolis bound")
        c = coriolis_bound(model)
    # (ρ^m > 0 proven is part of all_hold, not a listed certificate: the planar lists stay as the reproduction records them)
    return Certification(certificates=certs, rho_min=rmin, rho_max=rmax, c=c)

"""Certificates of a spatial arm's model (P1–P4) and its guaranteed bounds.

The identities are checked numerically at random states (``STATES`` of them, in the joint
ranges, velocities and accelerations of unit scale), each between two *different*
computations, so that any error in either shows:

- M symmetric positive definite: the composite-rigid-body M;
- Ṁ − 2C skew: Ṁ by dual numbers through the CRBA, C by polarisation of the Newton–Euler
  velocity products (C(q, q̇)y = ¼[h(q̇ + y) − h(q̇ − y)]);
- Yo θ = M q̈ + C q̇ + G + D: the regressor recursion against CRBA, RNEA and friction;
- Y θ = M a + C b − G − D, Y_Mdq θ = M q̇, Y_CtG θ = Cᵀ q̇ − G − D: the regressor pieces
  (Y_CtG from the derivative of the kinetic-energy regressor) against the same;
- θ minimal: the rank of Yo over fresh states equals its number of columns.

Tolerance: 1e-9 relative to the size of each quantity over the states.  The bounds
ρ^m, ρ^M, c are those of :mod:`.spatial_bounds`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .certify import Bound, Certificate, Certification
from .spatial_bounds import BoundSettings, coriolis_bound, eigenvalue_bound, kinetic_energy_ceiling

STATES = 200
RTOL = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def structural_certificates(model, *, states: int = STATES, seed: int = 5) -> list[Certificate]:
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    n = model.dof
    Q = rng.uniform(R[:, 0], R[:, 1], (states, n))
    DQ, DDQ, A, B = (rng.normal(size=(states, n)) for _ in range(4))
    bt = model.batch(Q, DQ, DDQ)
    M, G = bt["M"], bt["G"]
    C = model.coriolis_batch(Q, DQ)
    D = model.friction_batch(DQ)
    th = model.theta_vector
    pieces = model.regressor_pieces_batch(Q, DQ, A, B)
    mv = lambda X, v: np.einsum("nij,nj->ni", X, v)  # noqa: E731
    out = []
    sym = float(np.abs(M - np.swapaxes(M, 1, 2)).max())
    lam = np.linalg.eigvalsh(M)[:, 0]
    out.append(
        Certificate(
            name="M symmetric positive definite at sampled states",
            holds=sym == 0.0 and bool(lam.min() > 0),
            method=f"composite-rigid-body M at {states} random states",
            detail=f"smallest eigenvalue {lam.min():.6g}",
        )
    )
    Nm = model.mdot_batch(Q, DQ) - 2 * C
    skew = _rel(Nm, -np.swapaxes(Nm, 1, 2)) if np.abs(Nm).max() > 0 else 0.0
    out.append(
        Certificate(
            name="Mdot - 2C skew-symmetric (P2)",
            holds=skew <= RTOL,
            method=f"numerical at {states} random states: Mdot by dual numbers through the CRBA, C by polarisation "
            "of the Newton-Euler velocity products",
            detail=f"relative residual {skew:.2g}",
        )
    )
    tau = mv(M, DDQ) + mv(C, DQ) + G + D
    checks = [
        ("Yo theta = M ddq + C dq + G + D (P4)", bt["Yo"] @ th, tau),
        ("Y theta = M a + C b - G - D (eq. linearparametrization)", pieces["Y"] @ th, mv(M, A) + mv(C, B) - G - D),
        ("Y_Mdq theta = M dq", pieces["Y_Mdq"] @ th, mv(M, DQ)),
        ("Y_CtG theta = C^T dq - G - D", pieces["Y_CtG"] @ th, mv(np.swapaxes(C, 1, 2), DQ) - G - D),
    ]
    for name, lhs, rhs in checks:
        r = _rel(lhs, rhs)
        out.append(
            Certificate(
                name=name,
                holds=r <= RTOL,
                method=f"numerical at {states} random states: regressor recursion against CRBA, RNEA and friction",
                detail=f"relative residual {r:.2g}",
            )
        )
    rng2 = np.random.default_rng(seed + 1)
    Q2 = rng2.uniform(R[:, 0], R[:, 1], (max(40, 2 * model.n_params), n))
    Yo2 = model.batch(Q2, rng2.normal(size=Q2.shape), rng2.normal(size=Q2.shape))["Yo"].reshape(-1, model.n_params)
    sv = np.linalg.svd(Yo2 / np.linalg.norm(Yo2, axis=0), compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    out.append(
        Certificate(
            name="theta minimal (no zero or dependent regressor column)",
            holds=rank == model.n_params,
            method="numerical rank of Yo at fresh random states (QR-based base set, grouping verified)",
            detail=f"{model.n_params} parameters, rank {rank}, {len(model.param_names)} physical parameters, "
            f"{len(model.base.dependent)} dropped directions",
        )
    )
    return out


def _bound(res, what: str) -> Bound:
    if res.guaranteed:
        return Bound(
            value=float(res.value),
            exact=False,
            method=res.method,
            attained=float(res.attained),
            guaranteed=True,
            proof=res.proof,
        )
    return Bound(
        value=float(res.attained), exact=False, method=res.method, attained=float(res.attained), guaranteed=False
    )


def spatial_bound(
    model,
    quantity: str,
    *,
    budget: int | None = None,
    time_limit: float | None = None,
    workers: int | None = None,
    settings: BoundSettings | None = None,
) -> Bound:
    """One guaranteed bound of a spatial arm: ``"rho_min"``, ``"rho_max"`` or ``"c"`` (:mod:`.spatial_bounds`).

    ρ^M falls back to the configuration-free kinetic-energy ceiling when its branch and bound does not close (or
    closes above the ceiling); a ρ^m or c that does not close is reported sampled, not guaranteed.  ``workers``:
    processes that evaluate the boxes (the same numbers as serial).  ``budget`` (boxes) and ``settings`` (the
    search's tuning, :class:`.spatial_bounds.BoundSettings`) default to :data:`.spatial_bounds.SETTINGS`.
    """
    kw: dict[str, Any] = {"workers": workers, "settings": settings}
    if budget is not None:
        kw["budget"] = budget
    if time_limit is not None:
        kw["time_limit"] = time_limit
    if quantity == "rho_min":
        return _bound(eigenvalue_bound(model, "min", **kw), "rho_min")
    if quantity == "c":
        return _bound(coriolis_bound(model, **kw), "c")
    rmax_bb = eigenvalue_bound(model, "max", **kw)
    ceiling, how = kinetic_energy_ceiling(model)
    if rmax_bb.guaranteed and rmax_bb.value <= ceiling:
        return _bound(rmax_bb, "rho_max")
    return Bound(
        value=ceiling,
        exact=False,
        attained=float(rmax_bb.attained),
        guaranteed=True,
        method=f"{how}; sampled {rmax_bb.attained:.6g} (branch and bound: {rmax_bb.method})",
    )


def positive_definite_certificate(rmin: Bound) -> Certificate:
    """P1's "M ≻ 0 over the joint ranges" from a lower bound ρ^m (proven only when the bound is guaranteed)."""
    return Certificate(
        name="M positive definite for all q in the joint ranges (P1)",
        holds=rmin.guaranteed and rmin.value > 0,
        method="guaranteed lower bound rho_min > 0 by branch and bound",
        detail=f"rho_min = {rmin.value:.6g}" + ("" if rmin.guaranteed else " (sampled only, not proven)"),
    )


def certify_spatial(model, *, budget: int | None = None, time_limit: float | None = None) -> Certification:
    """Structural certificates and the bounds ρ^m, ρ^M, c of a spatial arm (effort per bound as given)."""
    from ..progress import Stages

    kw: dict[str, Any] = {"budget": budget, "time_limit": time_limit}
    with Stages(f"certifying {model.spec.name} ({model.spec.dof} joints)") as st:
        st.stage("rho_min by branch and bound")
        rmin = spatial_bound(model, "rho_min", **kw)
        st.stage("rho_max by branch and bound")
        rmax = spatial_bound(model, "rho_max", **kw)
        st.stage("Coriolis bound and structural certificates")
        c = spatial_bound(model, "c", **kw)
        certs = structural_certificates(model)
    certs.append(positive_definite_certificate(rmin))
    return Certification(certificates=tuple(certs), rho_min=rmin, rho_max=rmax, c=c)


__all__ = ["certify_spatial", "positive_definite_certificate", "spatial_bound", "structural_certificates"]

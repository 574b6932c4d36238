"""The closed loop's right-hand side ẋ = f(x, u) for the proposed controller and the baseline, as CasADi SX.

``x`` stacks the master's then the slave's states; ``u`` carries what arrives from outside the
robots at the evaluation time t (the engine fills it from the delayed history and the profiles)::

    u = [q_s(t−T_s), q̇_s(t−T_s), q_m(t−T_m), q̇_m(t−T_m), Ṫ_m(t), Ṫ_s(t), F_h(t) (w), contact]

Proposed controller (per side i, remote j), eqs. (taum)/(taus), (updatelaw_m), (updatelaw_z),
(update_P), (update_lambda)::

    e = q − q_j(t−T_j), e_v = q̇ − q̇_j(t−T_j), η = q̇ + λe,   Yθ = M λe_v + C λe − G
    τ = −Y θ̂ − K η
    θ̂̇ = Γ (Yᵀη + (ξ + δ) z),  ξ = α ‖Yᵀη‖ / κ₀
    ż = −μ z + Y_oᵀ e_o − P♯ θ̂̇,  Ṗ_d = −μ P_d + Y_oᵀY_o,  ṡ = −μ s,  P = P_d + s P₀
    μ = μ₀ (1 − κ₀ ‖P⁻¹‖)

P is stored as its data part P_d (packed upper triangle, P_d(0) = 0) and the scalar s = exp(−∫μ)
(s(0) = 1), so P = P_d + s P₀ solves eq. (update_P) with P(0) = P₀ exactly.  ``variant="printed"``
uses P♯ = P (the paper; then z − Pθ̃ = −s P₀ θ̃(0)); ``variant="exact"`` uses P♯ = P_d, which with
z(0) = 0 = P_d(0) θ̃(0) gives z ≡ P_d θ̃ for all t (proof: d/dt(P_d θ̃) obeys the same linear ODE).

Prediction error: ``"ideal"`` e_o = τ + F − Y_o(q, q̇, q̈) θ̂ with q̈ from the plant (no algebraic
loop: τ depends on θ̂, q, q̇ and the delayed signals only, so τ and then q̈ are computed in
order); ``"filtered"`` (the Remark) e_w = W[τ + F] − Y_w θ̂ with W(s) = a/(s + a) and
Y_w = a Y_Mdq − a W[Y_Mdq] − W[Y_CtG], three filter states per side.

Baseline (a reconstruction of Sarras, Nuño, Basañez 2014, see DESIGN.md)::

    ε = q̇ + λe,  ė = q̇ − (1 − Ṫ_j) q̇_j(t−T_j),  Yθ = λ M ė + λ C e − G
    τ = −Y θ̂ − K ε,  θ̂̇ = Γ Yᵀ ε
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..codegen.functions import ModelFunctions
from ..spec.scenario import BaselineGains, CacGains, CacSpec
from .symlinalg import inv_norm, jacobi_eig_min, lambda_min_grad_packed, tri_size, unpack_sym

#: ‖Yᵀη‖ is evaluated as sqrt(‖Yᵀη‖² + ε²) − ε: exact to ε, smooth at Yᵀη = 0 (e.g. t = 0)
NORM_EPS = 1e-10


def _diag(v, n, name):
    a = np.atleast_1d(np.asarray(v, float))
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n:
        raise ValueError(f"{name}: needs 1 or {n} entries, got {a.size}")
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopModel:
    """The closed loop: symbolic RHS, state layout and what travels through the channel."""

    controller: str
    n: int
    p_m: int
    p_s: int
    w: int
    x: ca.SX
    u: ca.SX
    xdot: ca.SX  # in terms of x, u and the auxiliary symbols ``aux``
    outputs: ca.SX  # in terms of x and u only
    aux: ca.SX  # μ_m, μ_s of eq. (update_lambda) (empty for the baseline)
    aux_expr: ca.SX  # their values as functions of x
    aux_jac: ca.SX  # ∂aux/∂x (analytic for the spectral norm: λ_min is not differentiated by AD)
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]
    x0: np.ndarray
    tx_m: np.ndarray  # indices of [q_m, q̇_m] in x (sent to the slave)
    tx_s: np.ndarray  # indices of [q_s, q̇_s] in x (sent to the master)
    slices: dict = field(default_factory=dict)  # name -> slice into x
    meta: dict = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return int(self.x.numel())

    @property
    def nu(self) -> int:
        return int(self.u.numel())

    def u_layout(self) -> dict[str, slice]:
        n, w = self.n, self.w
        return {"qs_d": slice(0, n), "dqs_d": slice(n, 2 * n), "qm_d": slice(2 * n, 3 * n),
                "dqm_d": slice(3 * n, 4 * n), "Tdot_m": slice(4 * n, 4 * n + 1),
                "Tdot_s": slice(4 * n + 1, 4 * n + 2), "Fh": slice(4 * n + 2, 4 * n + 2 + w),
                "contact": slice(4 * n + 2 + w, 4 * n + 3 + w)}

    def xdot_full(self) -> ca.SX:
        """ẋ(x, u) with the auxiliary symbols substituted."""
        if self.aux.numel() == 0:
            return self.xdot
        return ca.substitute(self.xdot, self.aux, self.aux_expr)

    def function(self) -> ca.Function:
        return ca.Function("loop_rhs", [self.x, self.u], [self.xdot_full()], ["x", "u"], ["xdot"])

    def jacobian_x(self) -> ca.SX:
        """∂ẋ/∂x by the chain rule ∂f/∂x|_aux + ∂f/∂aux · ∂aux/∂x (aux substituted)."""
        J = ca.jacobian(self.xdot, self.x)
        if self.aux.numel():
            J = J + ca.mtimes(ca.jacobian(self.xdot, self.aux), self.aux_jac)
            J = ca.substitute(J, self.aux, self.aux_expr)
        return J

    def output_function(self) -> ca.Function:
        return ca.Function("loop_out", [self.x, self.u], [self.outputs], ["x", "u"], ["y"])


def _cac_side(mf: ModelFunctions, g: CacGains, spec: CacSpec, tag: str, Fext, qr, dqr):
    n, p = mf.dof, mf.n_params
    nt = tri_size(p)
    filt = spec.prediction == "filtered"
    parts = [("q", n), ("dq", n), ("th", p), ("z", p), ("Pd", nt), ("s", 1)]
    if filt:
        parts += [("yw", n), ("Wm", n * p), ("Wc", n * p)]
    syms = {k: ca.SX.sym(f"{k}_{tag}", m) for k, m in parts}
    q, dq, th, z, pd, s = (syms[k] for k in ("q", "dq", "th", "z", "Pd", "s"))
    lam = float(g.lam)
    K = ca.diag(_diag(g.K, n, "K"))
    Gam = ca.diag(_diag(g.Gamma, p, "Gamma"))
    P0 = ca.diag(_diag(g.P0, p, "P0"))
    e, ev = q - qr, dq - dqr
    eta = dq + lam * e
    Y = mf.Y(q, dq, lam * ev, lam * e)
    tau = -ca.mtimes(Y, th) - ca.mtimes(K, eta)
    F = Fext(q)
    M, C, G = mf.M(q), mf.C(q, dq), mf.G(q)
    ddq = ca.solve(M, tau + F - ca.mtimes(C, dq) - G)
    if not filt:
        Yo = mf.Yo(q, dq, ddq)
        yv = tau + F
        fdot = []
    else:
        a = float(spec.filter_pole)
        yw = syms["yw"]
        Wm = ca.reshape(syms["Wm"], n, p)
        Wc = ca.reshape(syms["Wc"], n, p)
        Ymdq, Yctg = mf.Y_Mdq(q, dq), mf.Y_CtG(q, dq)
        Yo = a * Ymdq - a * Wm - Wc
        yv = yw
        fdot = [a * (tau + F - yw), ca.vec(a * (Ymdq - Wm)), ca.vec(a * (Yctg - Wc))]
    eo = yv - ca.mtimes(Yo, th)
    Pd = unpack_sym(pd, p)
    P = Pd + s * P0
    kap = float(g.kappa0)
    mu_expr = float(g.mu0) * (1 - kap * inv_norm(P, p, spec.norm))
    mu = ca.SX.sym(f"mu_{tag}")  # auxiliary symbol: the engine differentiates mu_expr separately
    if spec.norm == "spectral":
        # ∂μ/∂x analytically: μ = μ0 (1 − κ0/λ), ∂λ/∂P = v vᵀ (simple eigenvalue), P = P_d + s P0
        lam_min, vmin = jacobi_eig_min(P, p)
        dmu_dlam = float(g.mu0) * kap / (lam_min * lam_min)
        grad_pd = dmu_dlam * lambda_min_grad_packed(vmin, p)
        grad_s = dmu_dlam * ca.mtimes(vmin.T, ca.mtimes(P0, vmin))
        mu_grad = {"Pd": grad_pd, "s": grad_s}
    else:
        mu_grad = {"Pd": ca.gradient(mu_expr, pd), "s": ca.gradient(mu_expr, s)}
    Yte = ca.mtimes(Y.T, eta)
    xi = float(g.alpha) * (ca.sqrt(ca.sumsqr(Yte) + NORM_EPS**2) - NORM_EPS) / kap
    thdot = ca.mtimes(Gam, Yte + (xi + float(g.delta)) * z)
    Psharp = P if spec.variant == "printed" else Pd
    zdot = -mu * z + ca.mtimes(Yo.T, eo) - ca.mtimes(Psharp, thdot)
    Pddot = -mu * Pd + ca.mtimes(Yo.T, Yo)
    pddot = ca.vertcat(*[Pddot[i, j] for i in range(p) for j in range(i, p)])
    sdot = -mu * s
    xdot = ca.vertcat(dq, ddq, thdot, zdot, pddot, sdot, *fdot)
    x = ca.vertcat(*[syms[k] for k, _ in parts])
    grad = ca.vertcat(*[mu_grad[k] if k in mu_grad else ca.SX(m, 1) for k, m in parts]).T
    return dict(x=x, xdot=xdot, parts=parts, tau=tau, F=F, mu=mu, mu_expr=mu_expr, mu_grad=grad, xi=xi, q=q)


def _baseline_side(mf: ModelFunctions, g: BaselineGains, tag: str, Fext, qr, dqr, Tdot_r):
    n, p = mf.dof, mf.n_params
    parts = [("q", n), ("dq", n), ("th", p)]
    syms = {k: ca.SX.sym(f"{k}_{tag}", m) for k, m in parts}
    q, dq, th = syms["q"], syms["dq"], syms["th"]
    lam = float(g.lam)
    K = ca.diag(_diag(g.K, n, "K"))
    Gam = ca.diag(_diag(g.Gamma, p, "Gamma"))
    e = q - qr
    edot = dq - (1 - Tdot_r) * dqr  # eqs. (dem)/(des)
    eps = dq + lam * e
    Y = mf.Y(q, dq, lam * edot, lam * e)
    tau = -ca.mtimes(Y, th) - ca.mtimes(K, eps)
    F = Fext(q)
    ddq = ca.solve(mf.M(q), tau + F - ca.mtimes(mf.C(q, dq), dq) - mf.G(q))
    thdot = ca.mtimes(Gam, ca.mtimes(Y.T, eps))
    x = ca.vertcat(q, dq, th)
    return dict(x=x, xdot=ca.vertcat(dq, ddq, thdot), parts=parts, tau=tau, F=F, q=q)


def build_loop(master: ModelFunctions, slave: ModelFunctions, *, controller: str, cac: CacSpec | None = None,
               baseline_master: BaselineGains | None = None, baseline_slave: BaselineGains | None = None,
               wall_position: float = 0.6, wall_stiffness: float = 0.0, wall_axis: int = 1,
               q0_m=None, q0_s=None, th0_m=None, th0_s=None) -> LoopModel:
    """Assemble the symbolic closed loop of the master, the slave and the chosen controller.

    Parameters
    ----------
    master, slave
        The robots (:class:`~cac_design.codegen.ModelFunctions`), true parameters inside.
    controller
        ``"cac"`` (the proposed composite adaptive controller) or ``"baseline"``.
    cac
        Options and gains of the proposed controller (variant, prediction, norm, filter pole).
    wall_position, wall_stiffness, wall_axis
        The slave's wall (stiffness 0 = free motion); its force is switched by ``u["contact"]``.
    q0_m, q0_s, th0_m, th0_s
        Initial joint positions and estimates (velocities start at zero).
    """
    if master.dof != slave.dof:
        raise ValueError("master and slave must have the same number of joints")
    n, w = master.dof, master.task_dim
    u = ca.SX.sym("u", 4 * n + 3 + w)
    qs_d, dqs_d, qm_d, dqm_d = u[0:n], u[n:2 * n], u[2 * n:3 * n], u[3 * n:4 * n]
    Tdot_m, Tdot_s = u[4 * n], u[4 * n + 1]
    Fh = u[4 * n + 2:4 * n + 2 + w]
    contact = u[4 * n + 2 + w]

    def f_master(q):
        return ca.mtimes(master.J(q).T, Fh)

    def wall_force(q):
        pos = slave.fk(q)[wall_axis]
        fe = ca.SX.zeros(w)
        fe[wall_axis] = -contact * wall_stiffness * (pos - wall_position)
        return fe

    def f_slave(q):
        return ca.mtimes(slave.J(q).T, wall_force(q))

    if controller == "cac":
        cac = cac or CacSpec()
        sm = _cac_side(master, cac.master, cac, "m", f_master, qs_d, dqs_d)
        ss = _cac_side(slave, cac.slave, cac, "s", f_slave, qm_d, dqm_d)
    elif controller == "baseline":
        sm = _baseline_side(master, baseline_master or BaselineGains(), "m", f_master, qs_d, dqs_d, Tdot_s)
        ss = _baseline_side(slave, baseline_slave or BaselineGains(), "s", f_slave, qm_d, dqm_d, Tdot_m)
    else:
        raise ValueError(controller)

    x = ca.vertcat(sm["x"], ss["x"])
    xdot = ca.vertcat(sm["xdot"], ss["xdot"])
    slices, names, off = {}, [], 0
    for side, tag, mf in ((sm, "m", master), (ss, "s", slave)):
        for k, m in side["parts"]:
            slices[f"{k}_{tag}"] = slice(off, off + m)
            names += [f"{k}{tag}{i + 1}" for i in range(m)]
            off += m
    gap = slave.fk(ss["q"])[wall_axis] - wall_position
    outs = [sm["tau"], ss["tau"], sm["F"], ss["F"], gap]
    onames = [f"taum{i + 1}" for i in range(n)] + [f"taus{i + 1}" for i in range(n)] + \
             [f"Fm{i + 1}" for i in range(n)] + [f"Fs{i + 1}" for i in range(n)] + ["wall_gap"]
    if controller == "cac":
        aux = ca.vertcat(sm["mu"], ss["mu"])
        aux_expr = ca.vertcat(sm["mu_expr"], ss["mu_expr"])
        aux_jac = ca.diagcat(sm["mu_grad"], ss["mu_grad"])
        outs += [sm["mu_expr"], ss["mu_expr"], sm["xi"], ss["xi"]]
        onames += ["mum", "mus", "xim", "xis"]
    else:
        aux = ca.SX.sym("aux", 0)
        aux_expr = ca.SX.sym("aux", 0)
        aux_jac = ca.SX(0, sm["x"].numel() + ss["x"].numel())
    x0 = np.zeros(off)
    x0[slices["q_m"]] = np.zeros(n) if q0_m is None else q0_m
    x0[slices["q_s"]] = np.zeros(n) if q0_s is None else q0_s
    x0[slices["th_m"]] = master.theta if th0_m is None else th0_m
    x0[slices["th_s"]] = slave.theta if th0_s is None else th0_s
    if controller == "cac":
        x0[slices["s_m"]] = 1.0
        x0[slices["s_s"]] = 1.0
    idx = np.arange(off)
    tx_m = np.concatenate([idx[slices["q_m"]], idx[slices["dq_m"]]])
    tx_s = np.concatenate([idx[slices["q_s"]], idx[slices["dq_s"]]])
    meta = {"controller": controller}
    if controller == "cac":
        meta.update(variant=cac.variant, prediction=cac.prediction, norm=cac.norm)
    return LoopModel(controller=controller, n=n, p_m=master.n_params, p_s=slave.n_params, w=w, x=x, u=u,
                     xdot=xdot, outputs=ca.vertcat(*outs), aux=aux, aux_expr=aux_expr, aux_jac=aux_jac, output_names=tuple(onames), state_names=tuple(names),
                     x0=x0, tx_m=tx_m, tx_s=tx_s, slices=slices, meta=meta)

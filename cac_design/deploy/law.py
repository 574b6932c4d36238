"""The proposed controller of one side as two CasADi Functions: the torque and the adaptation's rates.

The deployed law is the simulator's (:class:`~cac_design.sim.controllers.ProposedController`), split where
a real loop needs it split: the torque first (eq. (taum)/(taus)), then the rates of the adaptation states
(eqs. (updatelaw_m), (updatelaw_z), (update_P), and the Remark's filters), so that the prediction error
uses the torque that was actually applied.  Both Functions carry only kinematics and gravity (θ̂ is an
input, the gains a parameter vector), so C generated from them never changes with a number::

    torque(q, dq, q_r, dq_r, c, th, par) → (tau, Yte)
        e = c (q − q_r), e_v = c (q̇ − q̇_r), η = q̇ + λ e,  τ = −Y(q, q̇, λ e_v, λ e) θ̂ − K η,  Yte = Yᵀη
    rates(q, dq, ddq, th, z, pd, s, yw, V, tau_y, f_ext, Yte, mu, par) → (thdot, zdot, pddot, ywdot, Vdot, xi)

c ∈ {0, 1} couples the side to the remote one (c = 0: the guard's fallback, τ = Ĝ(q) − K q̇).  ``prediction``
``"ideal"``: e_o = τ_y + f_ext − Y_o(q, q̇, q̈) θ̂ with a measured acceleration; ``"filtered"``: the Remark's
e_w = y_w − (a Y_Mdq − V) θ̂ with ẏ_w = a (τ_y + f_ext − y_w), V̇ = a (a Y_Mdq + Y_CtG − V), no acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..codegen.functions import ModelFunctions
from ..sim.blocks import ParamBuilder, ParamLayout
from ..sim.controllers import NORM_EPS, tri_indices, tri_size, unpack_sym


@dataclass(frozen=True, kw_only=True, eq=False)
class LawFunctions:
    """The two Functions of one side and the layout of their parameter vector ``par``."""

    torque: ca.Function
    rates: ca.Function
    params: ParamLayout
    n: int
    p: int
    variant: str
    prediction: str

    @property
    def nt(self) -> int:
        return tri_size(self.p)


def law_functions(mf: ModelFunctions, *, variant: str, prediction: str, name: str) -> LawFunctions:
    """The Functions ``<name>_torque`` and ``<name>_rates`` of the proposed law for the robot ``mf``."""
    n, p = mf.dof, mf.n_params
    nt = tri_size(p)
    pb = ParamBuilder(name)
    K = pb.add("K", n)
    lam = pb.add("lambda")
    Gam = pb.add("Gamma", p)
    delta = pb.add("delta")
    alpha = pb.add("alpha")
    kap = pb.add("kappa0")
    P0 = pb.add("P0", p)
    a = pb.add("filter_pole")
    par = pb.vector()
    q, dq, ddq, qr, dqr, th, z = (
        ca.SX.sym(k, m) for k, m in (("q", n), ("dq", n), ("ddq", n), ("q_r", n), ("dq_r", n), ("th", p), ("z", p))
    )
    c = ca.SX.sym("c")
    e, ev = c * (q - qr), c * (dq - dqr)
    eta = dq + lam * e
    Y = mf.Y(q, dq, lam * ev, lam * e)
    tau = -ca.mtimes(Y, th) - K * eta
    yte_out = ca.mtimes(Y.T, eta)
    torque = ca.Function(
        f"{name}_torque",
        [q, dq, qr, dqr, c, th, par],
        [tau, yte_out],
        ["q", "dq", "q_r", "dq_r", "c", "th", "par"],
        ["tau", "Yte"],
        {"cse": True},
    )
    pd, s, yw, V, tau_y, fext, yte, mu = (
        ca.SX.sym(k, m)
        for k, m in (("pd", nt), ("s", 1), ("yw", n), ("V", n * p), ("tau_y", n), ("f_ext", n), ("Yte", p), ("mu", 1))
    )
    if prediction == "filtered":
        Vm = ca.reshape(V, n, p)
        Ymdq = mf.Y_Mdq(q, dq)
        Yo = a * Ymdq - Vm
        yv = yw
        ywdot = a * (tau_y + fext - yw)
        Vdot = ca.vec(a * (a * Ymdq + mf.Y_CtG(q, dq) - Vm))
    else:
        Yo = mf.Yo(q, dq, ddq)
        yv = tau_y + fext
        ywdot, Vdot = ca.SX.zeros(n), ca.SX.zeros(n * p)
    eo = yv - ca.mtimes(Yo, th)
    xi = alpha * (ca.sqrt(ca.sumsqr(yte) + NORM_EPS**2) - NORM_EPS) / kap
    thdot = Gam * (yte + (xi + delta) * z)
    Pd = unpack_sym(pd, p)
    Psharp = Pd + s * ca.diag(P0) if variant == "printed" else Pd
    zdot = -mu * z + ca.mtimes(Yo.T, eo) - ca.mtimes(Psharp, thdot)
    YtY = ca.mtimes(Yo.T, Yo)
    pddot = -mu * pd + ca.vertcat(*[YtY[i, j] for (i, j) in tri_indices(p)])
    rates = ca.Function(
        f"{name}_rates",
        [q, dq, ddq, th, z, pd, s, yw, V, tau_y, fext, yte, mu, par],
        [thdot, zdot, pddot, ywdot, Vdot, xi],
        ["q", "dq", "ddq", "th", "z", "pd", "s", "yw", "V", "tau_y", "f_ext", "Yte", "mu", "par"],
        ["thdot", "zdot", "pddot", "ywdot", "Vdot", "xi"],
        {"cse": True},
    )
    return LawFunctions(
        torque=torque, rates=rates, params=pb.layout(), n=n, p=p, variant=variant, prediction=prediction
    )

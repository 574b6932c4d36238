"""The two controllers of the comparison, each building one side of the loop as a :class:`~.blocks.BlockStructure`.

Every side (master or slave, own index i, remote index j) receives through its channel the remote
position and velocity and the rate of the channel's delay, and from outside the operator force
signal and its contact mode::

    u = [q_j(t − T_j), q̇_j(t − T_j), Ṫ_j(t), f_h(t), contact]

Both sides carry the same external-force model, so that a master and a slave of the same
kinematics share one compiled block: F = J(q)ᵀ (d f_h(t) − contact · k (nᵀ fk(q) − c) n), with the
force direction d (scaled), the wall normal n, position c and stiffness k as parameters (the master
has k = 0, the slave d = 0).  The plant is rebuilt from the regressor and the true parameters θ
(a parameter too): M(q) = ∂(Y_o(q, 0, a) θ)/∂a, C(q, q̇)q̇ + G(q) = Y_o(q, q̇, 0) θ, so the
robots' inertial numbers never enter the generated code.

Proposed controller (eqs. (taum)/(taus), (updatelaw_m), (updatelaw_z), (update_P), (update_lambda))::

    e = q − q_j(t−T_j), e_v = q̇ − q̇_j(t−T_j), η = q̇ + λe,   Yθ = M λe_v + C λe − G
    τ = −Y θ̂ − K η
    θ̂̇ = Γ (Yᵀη + (ξ + δ) z),  ξ = α ‖Yᵀη‖ / κ₀
    ż = −μ z + Y_oᵀ e_o − P♯ θ̂̇,  Ṗ_d = −μ P_d + Y_oᵀY_o,  ṡ = −μ s,  P = P_d + s P₀
    μ = μ₀ (1 − κ₀ ‖P⁻¹‖)

P is stored as its data part P_d (packed upper triangle, P_d(0) = 0) and the scalar s = exp(−∫μ)
(s(0) = 1), so P = P_d + s P₀ solves eq. (update_P) with P(0) = P₀ exactly.  ``variant="printed"``
uses P♯ = P (the paper; then z − Pθ̃ = −s P₀ θ̃(0)); ``variant="exact"`` uses P♯ = P_d, which with
z(0) = 0 = P_d(0) θ̃(0) gives z ≡ P_d θ̃ for all t (proof: d/dt(P_d θ̃) obeys the same linear ODE).
The core of the block is (q, q̇, θ̂, z) and the tail (P_d, s): the structure the engine exploits.

Prediction error: ``"ideal"`` e_o = τ + F − Y_o(q, q̇, q̈) θ̂ with q̈ from the plant (no algebraic
loop: τ depends on θ̂, q, q̇ and the delayed signals only); ``"filtered"`` (the Remark)
e_w = W[τ + F] − Y_w θ̂ with W(s) = a/(s + a) and Y_w = a Y_Mdq − V, V = W[a Y_Mdq + Y_CtG]
(= a W[Y_Mdq] + W[Y_CtG]), filter states y_w (n) and V (n·p, column-major) in the core.

Actuator saturation (optional, scenario ``[actuators]``): with ``saturate=True`` the plant receives
τ_a = min(max(τ, −τ_max), τ_max) per joint (τ_max a parameter: the effort limits), and so does the
prediction error (y = τ_a + F: the estimator is told the torque that acts).  The outputs then carry the
applied τ_a first and the commanded τ appended at the end.  The Theorem does not cover a saturated loop.
Without saturation the block is exactly the unsaturated one (same structure key, same kernels).

Baseline (a reconstruction of Sarras, Nuño, Basañez 2014, see DESIGN.md)::

    ε = q̇ + λe,  ė = q̇ − (1 − Ṫ_j) q̇_j(t−T_j),  Yθ = λ M ė + λ C e − G
    τ = −Y θ̂ − K ε,  θ̂̇ = Γ Yᵀ ε
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..codegen.functions import ModelFunctions
from .blocks import AuxLayout, BlockStructure, ParamBuilder

#: ‖Yᵀη‖ is evaluated as sqrt(‖Yᵀη‖² + ε²) − ε: exact to ε, smooth at Yᵀη = 0 (e.g. t = 0)
NORM_EPS = 1e-10

#: the model Functions a block is built from (its structure fingerprint)
STRUCTURE_FUNCTIONS = ("Yo", "Y", "Y_Mdq", "Y_CtG", "fk", "J")


def tri_size(p: int) -> int:
    return p * (p + 1) // 2


def tri_indices(p: int) -> list[tuple[int, int]]:
    """Row-major upper triangle (i ≤ j): the packed order of P_d in the state."""
    return [(i, j) for i in range(p) for j in range(i, p)]


def unpack_sym(v, p: int):
    """Symmetric p×p SX matrix from its packed upper triangle."""
    m = ca.SX.zeros(p, p)
    for k, (i, j) in enumerate(tri_indices(p)):
        m[i, j] = v[k]
        m[j, i] = v[k]
    return m


def unpack_sym_np(v: np.ndarray, p: int) -> np.ndarray:
    """Numeric unpacking; ``v`` may carry leading batch dimensions."""
    return np.asarray(v, float)[..., _unpack_map(p)]


@functools.lru_cache(maxsize=16)
def _unpack_map(p: int) -> np.ndarray:
    """(p, p) indices into the packed upper triangle: M[i, j] = M[j, i] = k of (i, j) in :func:`tri_indices`."""
    out = np.empty((p, p), dtype=np.intp)
    for k, (i, j) in enumerate(tri_indices(p)):
        out[i, j] = out[j, i] = k
    return out


def pack_sym_np(m: np.ndarray) -> np.ndarray:
    p = m.shape[-1]
    return np.stack([m[..., i, j] for (i, j) in tri_indices(p)], axis=-1)


def model_fingerprint(mf: ModelFunctions) -> str:
    """What of a robot model the generated block depends on: its parameter-free Functions, serialised
    (kinematics and g are inside them; the inertial numbers θ are not)."""
    import hashlib

    fn = mf.functions()
    h = hashlib.sha256()
    for k in STRUCTURE_FUNCTIONS:
        h.update(k.encode())
        h.update(fn[k].serialize().encode())
    return f"{mf.dof}x{mf.n_params}x{mf.task_dim}:{h.hexdigest()[:32]}"


@dataclass(frozen=True)
class _Side:
    """Symbolic pieces shared by both controllers."""

    n: int
    p: int
    w: int
    u: ca.SX
    qr: ca.SX
    dqr: ca.SX
    Tdot: ca.SX
    fsig: ca.SX
    contact: ca.SX


def _inputs(n: int, tag: str) -> tuple[ca.SX, dict]:
    u = ca.SX.sym(f"u_{tag}", 2 * n + 3)
    return u, {"qr": u[0:n], "dqr": u[n : 2 * n], "Tdot": u[2 * n], "fsig": u[2 * n + 1], "contact": u[2 * n + 2]}


U_NAMES = ("q_remote", "dq_remote", "Tdot_remote", "force_signal", "contact")


def _side(mf: ModelFunctions, tag: str, parts: list[tuple[str, int]]):
    """State symbols of ``parts``, the inputs, the parameter builder and the plant/force pieces of one side."""
    syms = {k: ca.SX.sym(f"{k}_{tag}", m) for k, m in parts}
    u, uu = _inputs(mf.dof, tag)
    pb = ParamBuilder(tag)
    plant = _plant_and_force(mf, pb, syms["q"], syms["dq"], uu)
    return syms, u, uu, pb, plant


def kinematics(mf: ModelFunctions) -> ca.Function:
    """``kin(q) → (fk(q), J(q))``, both dense: the tip and its Jacobian in one kernel (the measures' forces)."""
    q = ca.SX.sym("q", mf.dof)
    return ca.Function("kin", [q], [ca.densify(mf.fk(q)), ca.densify(mf.J(q))], ["q"], ["fk", "J"])


def _layout(parts, tag):
    """Slices and state names of a side's parts, in order."""
    slices, names, off = {}, [], 0
    for k, m in parts:
        slices[k] = slice(off, off + m)
        names += [f"{k}{tag}{i + 1}" for i in range(m)]
        off += m
    return slices, names


def _plant_and_force(mf: ModelFunctions, pb: ParamBuilder, q, dq, uu):
    """Parameters θ, d, n, c, k; the external joint torque F(q); M(q) and C(q, q̇)q̇ + G(q) of the plant."""
    n, w = mf.dof, mf.task_dim
    theta = pb.add("theta", mf.n_params)
    fdir = pb.add("force_dir", w)
    normal = pb.add("wall_normal", w)
    wpos = pb.add("wall_position")
    wk = pb.add("wall_stiffness")
    gap = ca.dot(normal, mf.fk(q)) - wpos
    fext = fdir * uu["fsig"] - uu["contact"] * wk * gap * normal
    F = ca.mtimes(mf.J(q).T, fext)
    a = ca.SX.sym("a", n)
    zero = ca.SX.zeros(n)
    M = ca.substitute(ca.jacobian(ca.mtimes(mf.Yo(q, zero, a), theta), a), a, zero)
    h = ca.mtimes(mf.Yo(q, dq, zero), theta)  # C(q, q̇) q̇ + G(q)
    return theta, F, gap, M, h


def _saturated(pb: ParamBuilder, tau, n: int, on: bool):
    """(applied torque, extra outputs): τ clipped at the parameter ``tau_max`` when ``on``, else τ itself."""
    if not on:
        return tau, []
    tmax = pb.add("tau_max", n)
    return ca.fmin(ca.fmax(tau, -tmax), tmax), [tau]


class Controller(ABC):
    """One controller law: builds a side of the loop and fills its parameters from a scenario."""

    kind: str
    label: str

    @abstractmethod
    def structure(self, mf: ModelFunctions) -> tuple:
        """Hashable key of everything that changes the form of the side's equations."""

    @abstractmethod
    def build_side(self, mf: ModelFunctions, tag: str) -> BlockStructure:
        """The side as a block (symbolic; parameters as symbols)."""

    @abstractmethod
    def parameters(self, gains, mf: ModelFunctions) -> dict:
        """Controller parameter values of one side by name (the plant, force and wall are added by the caller)."""

    @abstractmethod
    def initial_state(self, bs_meta: dict, q0, theta_hat0) -> np.ndarray:
        """x(0) of the side (velocities zero, the rest history)."""

    aux_kind: str = "none"


def _diag(v, m: int) -> np.ndarray:
    a = np.atleast_1d(np.asarray(v, float))
    return np.full(m, float(a[0])) if a.size == 1 else a


class ProposedController(Controller):
    """The paper's composite adaptive controller (eqs. (taum)–(update_lambda)); see the module docstring."""

    kind = "cac"
    label = "proposed composite adaptive controller (eqs. taum-update_lambda)"

    def __init__(
        self, *, variant: str = "printed", prediction: str = "ideal", norm: str = "spectral", saturate: bool = False
    ):
        self.variant, self.prediction, self.norm = variant, prediction, norm
        self.aux_kind = norm
        self.saturate = saturate

    def structure(self, mf):
        return ("cac", self.variant, self.prediction, model_fingerprint(mf)) + (("saturated",) if self.saturate else ())

    def build_side(self, mf: ModelFunctions, tag: str) -> BlockStructure:
        n, p = mf.dof, mf.n_params
        nt = tri_size(p)
        filt = self.prediction == "filtered"
        core = [("q", n), ("dq", n), ("th", p), ("z", p)] + ([("yw", n), ("V", n * p)] if filt else [])
        parts = core + [("Pd", nt), ("s", 1)]
        syms, u, uu, pb, (theta, F, gap, M, hh) = _side(mf, tag, parts)
        q, dq, th, z, pd, s = (syms[k] for k in ("q", "dq", "th", "z", "Pd", "s"))
        K = pb.add("K", n)
        lam = pb.add("lambda")
        Gam = pb.add("Gamma", p)
        delta = pb.add("delta")
        alpha = pb.add("alpha")
        pb.add("mu0")  # read by the engine, which computes mu (eq. (update_lambda)) from the tail
        kap = pb.add("kappa0")
        P0 = pb.add("P0", p)
        fpole = pb.add("filter_pole")
        mu = ca.SX.sym(f"mu_{tag}")
        e, ev = q - uu["qr"], dq - uu["dqr"]
        eta = dq + lam * e
        Y = mf.Y(q, dq, lam * ev, lam * e)
        tau_cmd = -ca.mtimes(Y, th) - K * eta
        tau, sat_out = _saturated(pb, tau_cmd, n, self.saturate)
        ddq = ca.solve(M, tau + F - hh)
        Yo, yv, fdot = self._prediction(mf, syms, ddq, tau, F, fpole)
        eo = yv - ca.mtimes(Yo, th)
        P = unpack_sym(pd, p) + s * ca.diag(P0)
        Yte = ca.mtimes(Y.T, eta)
        xi = alpha * (ca.sqrt(ca.sumsqr(Yte) + NORM_EPS**2) - NORM_EPS) / kap
        thdot = Gam * (Yte + (xi + delta) * z)
        Psharp = P if self.variant == "printed" else unpack_sym(pd, p)
        zdot = -mu * z + ca.mtimes(Yo.T, eo) - ca.mtimes(Psharp, thdot)
        YtY = ca.mtimes(Yo.T, Yo)
        pddot = -mu * pd + ca.vertcat(*[YtY[i, j] for (i, j) in tri_indices(p)])
        xdot = ca.vertcat(dq, ddq, thdot, zdot, *fdot, pddot, -mu * s)
        x = ca.vertcat(*[syms[k] for k, _ in parts])
        slices, names = _layout(parts, tag)
        ny = sum(m for _, m in core)
        lay = pb.layout()
        aux = AuxLayout(
            p=p,
            pd_offset=slices["Pd"].start,
            s_index=slices["s"].start,
            par_mu0=lay.index("mu0"),
            par_kappa0=lay.index("kappa0"),
            par_P0=lay.index("P0"),
        )
        outs = ca.vertcat(tau, F, gap, xi, *sat_out)
        onames = (
            *(f"tau{i + 1}" for i in range(n)),
            *(f"F{i + 1}" for i in range(n)),
            "gap",
            "xi",
            *(f"tau_cmd{i + 1}" for i in range(n) if sat_out),
        )
        return BlockStructure(
            key=self.structure(mf),
            x=x,
            u=u,
            p=pb.vector(),
            aux=mu,
            xdot=xdot,
            ny=ny,
            gram=Yo,
            gram_pairs=tuple(tri_indices(p)) + ((-1, -1),),
            aux_layout=aux,
            event=gap,
            outputs=outs,
            output_names=onames,
            state_names=tuple(names),
            slices=slices,
            params=lay,
            u_names=U_NAMES,
            kin=kinematics(mf),
        )

    def parameters(self, g, mf):
        n, p = mf.dof, mf.n_params
        return {
            "K": _diag(g.K, n),
            "lambda": g.lam,
            "Gamma": _diag(g.Gamma, p),
            "delta": g.delta,
            "alpha": g.alpha,
            "mu0": g.mu0,
            "kappa0": g.kappa0,
            "P0": _diag(g.P0, p),
        }

    def _prediction(
        self, mf: ModelFunctions, syms: dict, ddq: ca.SX, tau: ca.SX, F: ca.SX, fpole: ca.SX
    ) -> tuple[ca.SX, ca.SX, list[ca.SX]]:
        """The prediction error's regressor and measurement ``(Y_o, y, filter state derivatives)``: from the
        accelerations (ideal: Y_o(q, q̇, q̈) θ = τ + F), or the Remark's filtered regressor (a first-order filter
        of pole ``fpole`` on τ + F and on the regressor, its states ``yw`` and ``V``)."""
        q, dq = syms["q"], syms["dq"]
        if self.prediction != "filtered":
            return mf.Yo(q, dq, ddq), tau + F, []
        a = fpole
        yw, V = syms["yw"], ca.reshape(syms["V"], mf.dof, mf.n_params)
        Ymdq = mf.Y_Mdq(q, dq)
        Yo = a * Ymdq - V
        return Yo, yw, [a * (tau + F - yw), ca.vec(a * (a * Ymdq + mf.Y_CtG(q, dq) - V))]

    def initial_state(self, meta, q0, theta_hat0):
        x0 = np.zeros(meta["nx"])
        sl = {k: slice(*v) for k, v in meta["slices"].items()}
        x0[sl["q"]] = q0
        x0[sl["th"]] = theta_hat0
        x0[sl["s"]] = 1.0
        return x0


class BaselineController(Controller):
    """The baseline of the paper's comparison, reconstructed (see the module docstring and DESIGN.md)."""

    kind = "baseline"
    label = "baseline: RECONSTRUCTION of Sarras-Nuno-Basanez 2014 (see DESIGN.md), not the original code"

    def __init__(self, *, saturate: bool = False):
        self.saturate = saturate

    def structure(self, mf):
        return ("baseline", model_fingerprint(mf)) + (("saturated",) if self.saturate else ())

    def build_side(self, mf: ModelFunctions, tag: str) -> BlockStructure:
        n, p = mf.dof, mf.n_params
        parts = [("q", n), ("dq", n), ("th", p)]
        syms, u, uu, pb, (theta, F, gap, M, hh) = _side(mf, tag, parts)
        q, dq, th = syms["q"], syms["dq"], syms["th"]
        K = pb.add("K", n)
        lam = pb.add("lambda")
        Gam = pb.add("Gamma", p)
        e = q - uu["qr"]
        edot = dq - (1 - uu["Tdot"]) * uu["dqr"]  # eqs. (dem)/(des)
        eps = dq + lam * e
        Y = mf.Y(q, dq, lam * edot, lam * e)
        tau, sat_out = _saturated(pb, -ca.mtimes(Y, th) - K * eps, n, self.saturate)
        ddq = ca.solve(M, tau + F - hh)
        thdot = Gam * ca.mtimes(Y.T, eps)
        x = ca.vertcat(q, dq, th)
        slices, names = _layout(parts, tag)
        outs = ca.vertcat(tau, F, gap, *sat_out)
        onames = tuple(
            [f"tau{i + 1}" for i in range(n)]
            + [f"F{i + 1}" for i in range(n)]
            + ["gap"]
            + [f"tau_cmd{i + 1}" for i in range(n) if sat_out]
        )
        return BlockStructure(
            key=self.structure(mf),
            x=x,
            u=u,
            p=pb.vector(),
            aux=ca.SX(0, 1),
            xdot=ca.vertcat(dq, ddq, thdot),
            ny=x.numel(),
            event=gap,
            outputs=outs,
            output_names=onames,
            state_names=tuple(names),
            slices=slices,
            params=pb.layout(),
            u_names=U_NAMES,
            kin=kinematics(mf),
        )

    def parameters(self, g, mf):
        return {"K": _diag(g.K, mf.dof), "lambda": g.lam, "Gamma": _diag(g.Gamma, mf.n_params)}

    def initial_state(self, meta, q0, theta_hat0):
        x0 = np.zeros(meta["nx"])
        sl = {k: slice(*v) for k, v in meta["slices"].items()}
        x0[sl["q"]] = q0
        x0[sl["th"]] = theta_hat0
        return x0


def make_controller(kind: str, cac_spec=None, *, saturate: bool = False) -> Controller:
    """The controller of a scenario: ``"cac"`` (with the variant, prediction and norm of ``cac_spec``) or
    ``"baseline"``; ``saturate`` clips the applied torque at the parameter ``tau_max``."""
    if kind == "cac":
        return ProposedController(
            variant=cac_spec.variant, prediction=cac_spec.prediction, norm=cac_spec.norm, saturate=saturate
        )
    if kind == "baseline":
        return BaselineController(saturate=saturate)
    raise ValueError(kind)

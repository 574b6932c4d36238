"""The controller protocol of the validation loop, and the Python reference law that stands in for exported code.

A controller is anything with the deployable controller's call (:class:`StepController`)::

    tau, status = ctl.step(t, q, dq, packet, f_ext=None)

``packet`` is ``None`` or the last packet received, ``(t_send, q_remote, dq_remote)``; ``f_ext`` the
measured external joint torque JᵀF (n; ``None`` = none).  The
exported C controllers (``cac_design.deploy.load``) have this call; so has :class:`ReferenceController`,
which evaluates the simulator's own side block (:meth:`~cac_design.sim.controllers.ProposedController.build_side`:
the same CasADi expressions of eqs. (taum)–(update_lambda) the continuous-time engine integrates) at
the sampled state and integrates its adaptation states (θ̂, z, P_d, s and the filter states) over the
period by ``substeps`` explicit Euler steps with q, q̇, the packet and μ (eq. (update_lambda), from P at
the tick) held.  It is labelled as a stand-in wherever it is used.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Protocol

import numpy as np

from ..errors import InputError


class StepController(Protocol):
    """What the loop calls at every control instant (the deployable controller's API)."""

    label: str

    def step(self, t: float, q, dq, packet, f_ext=None) -> tuple[np.ndarray, int]: ...

    def reset(self) -> None: ...

    def estimates(self) -> np.ndarray: ...

    def diagnostics(self) -> dict: ...


#: explicit Euler sub-steps of the adaptation per control period: stable while the composite term's rate
#: Γ(δ + ξ)λ_max(P) stays below 2·SUBSTEPS/period (8,000 1/s at 1 kHz; the paper pair reaches ~4,000)
SUBSTEPS = 4


def _tick_function(bs, n: int, substeps: int):
    """CasADi Function (q, q̇, x_a, u, p, μ, h) → (τ, x_a after ``substeps`` Euler steps of h/substeps, outputs)."""
    import casadi as ca

    f = ca.Function("side", [bs.x, bs.u, bs.p, bs.aux], [bs.xdot, bs.outputs])
    sym: Any = ca.MX.sym  # MX graphs (CasADi's stubs type Function inputs as SX)
    nx = bs.nx
    q, dq = sym("q", n), sym("dq", n)
    xa0 = sym("xa", nx - 2 * n)
    u, p = sym("u", bs.nu), sym("p", bs.p.numel())
    mu, h = sym("mu", bs.naux), sym("h")
    xa: Any = xa0
    out0: Any = None
    for _ in range(substeps):
        xdot, out = f(ca.vertcat(q, dq, xa), u, p, mu)
        out0 = out if out0 is None else out0
        xa = xa + (h / substeps) * xdot[2 * n :]
    return ca.Function("tick", [q, dq, xa0, u, p, mu, h], [out0[:n], xa, out0]).expand()


class ReferenceController:
    """The proposed controller of one side as a sampled-data law in Python (a stand-in for exported code).

    Parameters
    ----------
    resolved
        A :class:`~cac_design.sim.resolve.ResolvedRun` (its scenario, models, controller, gains, θ).
    side
        ``"master"`` or ``"slave"``.
    rate
        Control rate, Hz.
    substeps
        Euler sub-steps of the adaptation per period.
    """

    def __init__(self, resolved, side: str, rate: float, substeps: int = SUBSTEPS):
        ctl = resolved.controller
        if ctl.kind != "cac":
            raise InputError("controller", ctl.kind, "the validation runs the proposed controller (cac)")
        i = ("master", "slave").index(side)
        sc = resolved.scenario
        self.mf = mf = resolved.models[i]
        self.side, self.period, self.n = side, 1.0 / float(rate), mf.dof
        self.label = f"Python reference law (stand-in for the exported controller), {side}"
        self.bs = bs = ctl.build_side(mf, side[0])
        self._tick = _tick_function(bs, mf.dof, substeps)
        vals = ctl.parameters(getattr(sc.cac, side), mf)
        vals.update(
            theta=resolved.plant_theta[i],
            force_dir=np.zeros(mf.task_dim),
            wall_normal=np.asarray(sc.environment.normal, float),
            wall_position=0.0,
            wall_stiffness=0.0,
        )
        if "filter_pole" in bs.params.names:
            vals["filter_pole"] = sc.cac.filter_pole
        self._par = np.asarray(bs.params.pack(vals), float)
        off = 0
        for name, size in zip(bs.params.names, bs.params.sizes):
            if name == "force_dir":
                self._fslice = slice(off, off + size)
            off += size
        meta = {"nx": bs.nx, "slices": {k: (v.start, v.stop) for k, v in bs.slices.items()}}
        ini = sc.initial
        q0, th0 = (ini.qm, ini.theta_hat_m) if i == 0 else (ini.qs, ini.theta_hat_s)
        self._x0 = ctl.initial_state(meta, np.asarray(q0, float), np.asarray(th0, float))
        self._remote0 = np.asarray(ini.qs if i == 0 else ini.qm, float)  # the rest history before any packet
        self._aux = {**asdict(bs.aux_layout)} if bs.aux_layout is not None else None
        self._norm = ctl.aux_kind
        self._iu = np.triu_indices(mf.n_params)  # the packed order of P_d (row-major upper triangle)
        self.reset()

    def reset(self) -> None:
        self._xa = self._x0[2 * self.n :].copy()
        self._diag: dict = {"mu": 0.0, "T": float("nan"), "lambda_min_P": float("nan")}

    def _mu(self, x: np.ndarray) -> float:
        a = self._aux
        if a is None:
            return 0.0
        p = a["p"]
        P = np.zeros((p, p))
        P[self._iu] = x[a["pd_offset"] : a["pd_offset"] + self._iu[0].size]
        P = P + np.triu(P, 1).T + np.diag(x[a["s_index"]] * self._par[a["par_P0"] : a["par_P0"] + p])
        mu0, kap = self._par[a["par_mu0"]], self._par[a["par_kappa0"]]
        if self._norm == "spectral":  # eq. (update_lambda), as the simulator's engine evaluates it
            return float(mu0 * (1 - kap / np.linalg.eigvalsh(P)[0]))
        return float(mu0 * (1 - kap * np.linalg.norm(np.linalg.inv(P))))

    def step(self, t: float, q, dq, packet, f_ext=None) -> tuple[np.ndarray, int]:
        """τ for the period starting at ``t``; the adaptation advances to t + period (status 0: no guard)."""
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        if packet is None:
            qr, dqr, T = self._remote0, np.zeros(self.n), float("nan")
        else:
            qr, dqr, T = np.asarray(packet[1], float), np.asarray(packet[2], float), t - float(packet[0])
        par = self._par.copy()
        if f_ext is not None:  # the block takes the Cartesian force: F from J^T F (exact where J has full rank)
            J = np.asarray(self.mf.J(q), float)
            par[self._fslice] = np.linalg.lstsq(J.T, np.asarray(f_ext, float), rcond=None)[0]
        u = np.concatenate([qr, dqr, [0.0, 1.0, 0.0]])  # Tdot (unused by the proposed law), force signal, contact
        x = np.concatenate([q, dq, self._xa])
        mu = self._mu(x)
        tau, xa, _ = self._tick(q, dq, self._xa, u, par, mu, self.period)
        self._xa = np.asarray(xa, float).ravel()
        self._diag = {"mu": mu, "T": T}
        return np.asarray(tau, float).ravel(), 0

    def estimates(self) -> np.ndarray:
        sl = self.bs.slices["th"]
        return self._xa[sl.start - 2 * self.n : sl.stop - 2 * self.n].copy()

    def diagnostics(self) -> dict:
        return dict(self._diag)


class ExportedController:
    """An exported side (``cac_design.deploy.load``) in the loop, labelled by its directory."""

    def __init__(self, directory):
        from ..deploy import load

        self.impl = load(directory)
        self.directory = str(directory)
        self.label = f"exported C controller ({self.impl.prefix})"

    def step(self, t: float, q, dq, packet, f_ext=None) -> tuple[np.ndarray, int]:
        return self.impl.step(t, q, dq, packet, f_ext)

    def reset(self) -> None:
        self.impl.reset()

    def estimates(self) -> np.ndarray:
        return np.asarray(self.impl.estimates()["theta_hat"], float)

    def diagnostics(self) -> dict:
        return self.impl.diagnostics()

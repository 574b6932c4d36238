"""The sampled-data closed loop: exported controllers at their rate, the plant and the delays of the simulator.

Between two samples each robot is integrated with its torque held (zero-order hold) by classical RK4 on
sub-steps of at most ``substep`` seconds; the plant is the simulator's (M(q) = ∂(Y_o(q, 0, a) θ)/∂a,
C q̇ + G = Y_o(q, q̇, 0) θ with the true θ, the operator force on the master, the wall on the slave).  Each side
sends a packet ``(t_k, q(t_k), q̇(t_k))`` every period; at t_k the receiver gets the newest packet sent at or
before t_k − T(t_k), T the channel's delay profile: the simulator's x(t − T(t)) up to the sender's sampling.
Like the simulator's rest history, both sides are taken as at rest at their initial states before t = 0 (their
packets stamped before 0 carry x(0)).
"""

from __future__ import annotations

import ctypes as C
import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Union

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..sim.resolve import ResolvedRun
from .export import _resolved

if TYPE_CHECKING:
    from ..codegen import ModelFunctions
    from ..sim.run import SimResult
    from ..spec.scenario import Scenario
    from .binding import Controller

#: the controllers of a sampled loop: (master, slave), {"master": .., "slave": ..} (each a Controller or the
#: directory of one exported side), or the directory of export_controller
_Controllers = Union["tuple[Controller, Controller]", "dict[str, Controller | str | Path]", str, Path]

#: longest RK4 sub-step of the plant between two samples (s): the plant alone (torque held) is not stiff; at
#: 2.5e-4 s its RK4 error is far below the sampling error (checked by halving it in tests/test_deploy.py)
PLANT_SUBSTEP = 2.5e-4


@dataclass(frozen=True, kw_only=True, eq=False)
class SampledResult:
    """The sampled loop on its sample times ``t``: states, torques, status bits and estimates of both sides."""

    t: np.ndarray
    q: tuple[np.ndarray, ...]  # (master, slave), each (K, n)
    dq: tuple[np.ndarray, ...]
    tau: tuple[np.ndarray, ...]
    status: tuple[np.ndarray, ...]  # (K,) ints
    theta_hat: tuple[np.ndarray, ...]
    mu: tuple[np.ndarray, ...]  # (K,) the forgetting factor of eq. (update_lambda)
    lambda_min: tuple[np.ndarray, ...]  # (K,) lambda_min(P) as the controller computed it
    rate: float


def _plant(mf: ModelFunctions) -> tuple[ca.Function, ca.Function]:
    """``acc(x, tau, fsig, par) → (ddq, F)`` and ``rk4(x, tau, f0, f1, f2, par, h) → x⁺`` of one robot."""
    n, w = mf.dof, mf.task_dim
    x, tau = ca.SX.sym("x", 2 * n), ca.SX.sym("tau", n)
    par = ca.SX.sym("par", mf.n_params + 2 * w + 2)
    theta, fdir, normal = (
        par[: mf.n_params],
        par[mf.n_params : mf.n_params + w],
        par[mf.n_params + w : mf.n_params + 2 * w],
    )
    wpos, wk = par[-2], par[-1]

    def rhs(xx: ca.SX, f: ca.SX) -> tuple[ca.SX, ca.SX]:
        q, dq = xx[:n], xx[n:]
        a, zero = ca.SX.sym("a", n), ca.SX.zeros(n)
        M = ca.substitute(ca.jacobian(ca.mtimes(mf.Yo(q, zero, a), theta), a), a, zero)
        h = ca.mtimes(mf.Yo(q, dq, zero), theta)
        gap = ca.dot(normal, mf.fk(q)) - wpos
        fext = fdir * f - ca.if_else(gap > 0, wk * gap, 0) * normal
        F = ca.mtimes(mf.J(q).T, fext)
        return ca.vertcat(dq, ca.solve(M, tau + F - h)), F

    f0, f1, f2, hs = ca.SX.sym("f0"), ca.SX.sym("f1"), ca.SX.sym("f2"), ca.SX.sym("h")
    k1, F = rhs(x, f0)
    acc = ca.Function("acc", [x, tau, f0, par], [k1[n:], F])
    k2, _ = rhs(x + hs / 2 * k1, f1)
    k3, _ = rhs(x + hs / 2 * k2, f1)
    k4, _ = rhs(x + hs * k3, f2)
    rk4 = ca.Function("rk4", [x, tau, f0, f1, f2, par, hs], [x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    return acc, rk4


class _Compiled:
    """A CasADi Function compiled to C and called through ctypes on preallocated buffers (a few µs a call)."""

    def __init__(self, lib: C.CDLL, f: ca.Function):
        self.fn = getattr(lib, f.name())
        self.fn.restype = C.c_int
        self.ins = [np.zeros(f.nnz_in(k)) for k in range(f.n_in())]
        self.outs = [np.zeros(f.nnz_out(k)) for k in range(f.n_out())]
        self._arg = (C.c_void_p * max(1, f.sz_arg()))(*[a.ctypes.data for a in self.ins])
        self._res = (C.c_void_p * max(1, f.sz_res()))(*[a.ctypes.data for a in self.outs])
        self._iw = np.zeros(f.sz_iw() + 1, np.int64)
        self._w = np.zeros(f.sz_w() + 1)
        self._args = (self._arg, self._res, C.c_void_p(self._iw.ctypes.data), C.c_void_p(self._w.ctypes.data), 0)

    def __call__(self, *args: ArrayLike) -> list[np.ndarray]:
        for buf, a in zip(self.ins, args):
            buf[:] = a
        if self.fn(*self._args):
            raise RuntimeError("plant kernel failed")
        return self.outs


_PLANTS: dict[str, tuple] = {}


def _compiled_plant(mf: ModelFunctions) -> tuple[_Compiled, _Compiled]:
    """The plant Functions of ``mf`` compiled once per process and model structure."""
    from ..codegen.compiler import compile_shared
    from ..sim.controllers import model_fingerprint

    key = model_fingerprint(mf)
    if key not in _PLANTS:
        acc, rk4 = _plant(mf)
        where = Path(tempfile.mkdtemp(prefix="cac-design-plant-"))
        cg = ca.CodeGenerator("plant.c", {"with_header": False, "casadi_int": "long long int"})
        cg.add(acc)
        cg.add(rk4)
        cg.generate(str(where) + "/")
        compile_shared([([where / "plant.c"], where / "plant.so", "-O1")])
        lib = C.CDLL(str(where / "plant.so"))
        shutil.rmtree(where, ignore_errors=True)  # the library stays mapped
        _PLANTS[key] = (_Compiled(lib, acc), _Compiled(lib, rk4), lib)
    return _PLANTS[key][:2]


def _plant_params(r: ResolvedRun, i: int) -> np.ndarray:
    sc, mf = r.scenario, r.models[i]
    w = mf.task_dim
    fdir = np.asarray(sc.operator.direction, float) * sc.force_scale if i == 0 else np.zeros(w)
    wk = sc.environment.stiffness if (i == 1 and r.wall) else 0.0
    return np.r_[r.plant_theta[i], fdir, np.asarray(sc.environment.normal, float), sc.environment.position, wk]


def _controllers(controllers: _Controllers) -> tuple[Controller, ...]:
    if isinstance(controllers, (str, Path)):
        from .binding import load

        return load(Path(controllers) / "master"), load(Path(controllers) / "slave")
    if isinstance(controllers, dict):
        from .binding import load

        return tuple(
            c if not isinstance(c, (str, Path)) else load(c) for c in (controllers["master"], controllers["slave"])
        )
    return tuple(controllers)


def _packet(hist: list, k_send: int, dt: float, n: int) -> tuple[float, np.ndarray, np.ndarray]:
    """The packet sent at sample ``k_send`` (before 0: the rest history x(0))."""
    x = hist[max(k_send, 0)]
    return (k_send * dt, x[:n], x[n:])


@dataclass(frozen=True, kw_only=True, eq=False)
class _Schedule:
    """The sample times, the sub-steps, the forces on them and the packets each side receives."""

    tk: np.ndarray
    nsub: int
    hs: float
    fs: np.ndarray  # (K nsub, 3): the operator force at each sub-step's RK4 nodes
    fk: np.ndarray  # (K,): the force at the samples
    ksend: tuple  # per side: index of the newest packet received at each sample (negative: rest history)


def _schedule(r: ResolvedRun, rate: float, K: int, substep: float) -> _Schedule:
    dt = 1.0 / rate
    nsub = max(1, int(math.ceil(dt / substep - 1e-9)))
    hs = dt / nsub
    sig = r.force.signal()
    tk = np.arange(K) * dt
    tsub = (np.arange(K * nsub)[:, None] * hs + np.array([0.0, hs / 2, hs])[None, :]).ravel()
    # forces on each sub-step, each piece chosen at the sub-step's midpoint (the simulator's left limit at jumps)
    fs = sig.value(tsub, ref=np.repeat(np.arange(K * nsub) * hs + hs / 2, 3)).reshape(K * nsub, 3)
    delays = (r.delays[1], r.delays[0])  # the master receives with T_s, the slave with T_m
    ksend = tuple(np.floor((tk - d.value(tk)) * rate + 1e-9).astype(int) for d in delays)
    return _Schedule(tk=tk, nsub=nsub, hs=hs, fs=fs, fk=sig.value(tk), ksend=ksend)


def _check(cm: Controller, cs: Controller, substep: float) -> float:
    rate = float(cm.meta["rate"])
    if float(cs.meta["rate"]) != rate:
        raise InputError("controllers", [rate, cs.meta["rate"]], "the two sides were exported at different rates")
    if not (isinstance(substep, (int, float)) and 0 < substep <= 1.0):
        raise InputError("substep", substep, "must be a number of seconds in (0, 1]")
    return rate


def _hold(
    rk4: _Compiled, x: np.ndarray, tau: np.ndarray, sch: _Schedule, k: int, par: np.ndarray, master: bool
) -> np.ndarray:
    """The plant over one period with the torque held (RK4 sub-steps)."""
    for j in range(sch.nsub):
        f = sch.fs[k * sch.nsub + j] if master else (0.0, 0.0, 0.0)
        x = rk4(x, tau, f[0], f[1], f[2], par, sch.hs)[0]
    return x.copy()


def sampled_loop(
    scenario: Scenario | ResolvedRun | str | os.PathLike,
    controllers: _Controllers,
    *,
    horizon: float | None = None,
    substep: float = PLANT_SUBSTEP,
    reset: bool = True,
) -> SampledResult:
    """Run the exported ``controllers`` (``(master, slave)`` :class:`~.binding.Controller`, or the directory of
    :func:`~.export.export_controller`) in the sampled-data loop of ``scenario`` at their export rate.

    Parameters
    ----------
    scenario
        The scenario the controllers were exported from (a :class:`~cac_design.spec.scenario.Scenario`, a preset
        name or file, or a resolved run): its plant, delays, operator force and wall.
    horizon
        End time (default: the scenario's horizon).
    substep
        Longest RK4 sub-step of the plant (s).
    reset
        Reset both controllers first.

    Returns
    -------
    SampledResult
        Up to the horizon, or up to the sample where a state left ±1e8 or became non-finite (a diverged loop).
    """
    r = _resolved(scenario)
    ctl = _controllers(controllers)
    rate = _check(ctl[0], ctl[1], substep)
    K = int(math.floor((r.scenario.horizon if horizon is None else float(horizon)) * rate + 1e-9)) + 1
    n, dt = r.models[0].dof, 1.0 / rate
    sch = _schedule(r, rate, K, substep)
    plants = [_compiled_plant(mf) for mf in r.models]
    pars = [_plant_params(r, i) for i in (0, 1)]
    ini = r.scenario.initial
    x = [np.r_[ini.qm, ini.dqm].astype(float), np.r_[ini.qs, ini.dqs].astype(float)]
    if reset:
        for c in ctl:
            c.reset()
    hist: list[list[np.ndarray]] = [[], []]
    rec: dict[str, list[np.ndarray]] = {k: [np.zeros((K, m)) for m in (n, n)] for k in ("q", "dq", "tau")}
    rec.update(
        status=[np.zeros(K, int), np.zeros(K, int)],
        th=[np.zeros((K, c.p)) for c in ctl],
        mu=[np.zeros(K), np.zeros(K)],
        lam=[np.zeros(K), np.zeros(K)],
    )
    tau_prev = [np.zeros(n), np.zeros(n)]
    for k in range(K):
        for i in (0, 1):
            hist[i].append(x[i].copy())
        for i in (0, 1):
            ddq, F = plants[i][0](x[i], tau_prev[i], sch.fk[k] if i == 0 else 0.0, pars[i])
            pkt = _packet(hist[1 - i], int(sch.ksend[i][k]), dt, n)
            tau, st = ctl[i].step(sch.tk[k], x[i][:n], x[i][n:], pkt, F, ddq)
            dg = ctl[i].diagnostics()
            for key, v in (
                ("q", x[i][:n]),
                ("dq", x[i][n:]),
                ("tau", tau),
                ("status", st),
                ("mu", dg["mu"]),
                ("th", ctl[i].estimates()["theta_hat"]),
                ("lam", dg["lambda_min_P"]),
            ):
                rec[key][i][k] = v
            tau_prev[i] = tau
        if k == K - 1:
            break
        x = [_hold(plants[i][1], x[i], tau_prev[i], sch, k, pars[i], i == 0) for i in (0, 1)]
        if not all(np.all(np.isfinite(xi)) and np.max(np.abs(xi)) <= 1e8 for xi in x):
            K = k + 1
            break
    return SampledResult(
        t=sch.tk[:K],
        **{
            name: tuple(a[:K] for a in rec[key])
            for name, key in (
                ("q", "q"),
                ("dq", "dq"),
                ("tau", "tau"),
                ("status", "status"),
                ("theta_hat", "th"),
                ("mu", "mu"),
                ("lambda_min", "lam"),
            )
        },
        rate=rate,
    )


def max_deviation(res: SampledResult, sim: SimResult, *, t_max: float | None = None) -> float:
    """max over both sides, all joints and the samples t ≤ ``t_max`` of |q_sampled − q_continuous|, the continuous
    q from a :class:`~cac_design.sim.run.SimResult`'s dense history."""
    if sim.history is None:
        raise InputError("sim", sim.status.name, "holds no dense history to compare with")
    t = res.t if t_max is None else res.t[res.t <= t_max + 1e-12]
    X = sim.history.evaluate(t)
    dev = 0.0
    for i, key in enumerate(("q_m", "q_s")):
        dev = max(dev, float(np.max(np.abs(res.q[i][: t.size] - X[:, sim.slices[key]]))))
    return dev

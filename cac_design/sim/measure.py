"""Stage 4 of a simulation: trajectories on uniform grids from the dense histories, the measures, the summary."""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import casadi as ca
import numpy as np

from ..analysis import metrics
from ..analysis.quadrature import GAUSS_NODES
from ..progress import HELPER_THREAD_PREFIX
from ..spec.scenario import open_choices, to_dict
from .controllers import NORM_EPS, unpack_sym_np
from .inputs import InputAssembler
from .joint_ranges import range_report
from .solver import Solution
from .summary import Convergence, FinalState, SimSummary, Timing, TrackingMeasures


class LoopHistory:
    """The whole loop's dense history (master block, then slave block) with the single-history interface."""

    def __init__(self, histories, offsets):
        self.blocks = histories
        self.offsets = offsets
        self.nx = sum(h.nx for h in histories)

    def query(self, tau, idx=None, *, deriv: bool = False):
        idx = np.arange(self.nx) if idx is None else np.asarray(idx, int)
        tau = np.asarray(tau, float).ravel()
        val = np.empty((tau.size, idx.size))
        der = np.empty((tau.size, idx.size)) if deriv else None
        for h, off in zip(self.blocks, self.offsets):
            m = (idx >= off) & (idx < off + h.nx)
            if m.any():
                v, d = h.query(tau, idx[m] - off, deriv=deriv)
                val[:, m] = v
                if der is not None:
                    der[:, m] = d
        return val, der

    def evaluate(self, tgrid, idx=None):
        return self.query(tgrid, idx)[0]


_CORE: dict = {}


def _on_core(fun, nx: int, ny: int):
    """``fun`` with its state argument cut to the core (the first ``ny`` states), the tail (P_d, s) set to 0.

    The outputs (τ, F, gap, ξ) and the wall's gap never read the tail, whose p(p + 1)/2 entries per sample
    would otherwise dominate the cost of every call (the numpy → CasADi copy of the whole state), so the
    measures cost in proportion to the output grid and the core, not to p² per sample.
    """
    if ny >= nx:
        return fun
    hit = _CORE.get(id(fun))
    if hit is None or hit[0] is not fun:
        xc = ca.MX.sym("xc", ny)
        rest = [ca.MX.sym(fun.name_in(i), fun.sparsity_in(i)) for i in range(1, fun.n_in())]
        x = ca.vertcat(xc, ca.MX.zeros(nx - ny))
        hit = _CORE[id(fun)] = (fun, ca.Function(f"{fun.name()}_core", [xc, *rest], fun.call([x, *rest])))
    return hit[1]


def _outputs(built, b: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """The block's output vector (τ, F, gap, ξ) at each row of X, U (only the core of X is read)."""
    blk = built.system.blocks[b]
    meta = blk.lib.meta
    f = _on_core(blk.lib.functions["out"], int(meta["nx"]), int(meta["ny"]))
    kern = _row_kernel(f, {2: blk.par, 3: np.zeros(int(meta["naux"]))})
    return kern(X[:, : f.size1_in(0)], U)[0][:, 0, :]


def _core(built, sol: Solution, b: int, t: np.ndarray) -> np.ndarray:
    """Block ``b``'s core states (what :func:`_outputs` and :func:`_gap` read) at the times ``t``: the tail's
    p(p + 1)/2 entries per sample are never read, so they are not evaluated (nor held)."""
    return sol.histories[b].evaluate(t, np.arange(int(built.system.blocks[b].lib.meta["ny"])))


def _gap(built, b: int, X: np.ndarray) -> np.ndarray:
    blk = built.system.blocks[b]
    meta = blk.lib.meta
    f = _on_core(blk.lib.functions["event"], int(meta["nx"]), int(meta["ny"]))
    return _row_kernel(f, {1: blk.par})(X[:, : f.size1_in(0)])[0].ravel()


_ROWS: dict = {}


def _row_kernel(fun: ca.Function, consts: dict) -> RowKernel:
    """A :class:`RowKernel` of ``fun`` with the inputs ``consts`` held, kept per Function and held values."""
    key = (id(fun), tuple((i, np.asarray(v, float).tobytes()) for i, v in sorted(consts.items())))
    hit = _ROWS.get(key)
    if hit is None or hit[0] is not fun:
        if len(_ROWS) > 16:
            _ROWS.clear()
        hit = _ROWS[key] = (fun, RowKernel(fun, consts))
    return hit[1]


def _kin(block, mf) -> ca.Function:
    """``kin(q) → (fk, J)`` of a block's robot: its compiled kernel, or one made from the model's Functions."""
    kin = block.lib.functions.get("kin")
    if kin is not None:
        return kin
    from .controllers import kinematics

    return kinematics(mf)


class RowKernel:
    """A Function evaluated at every row of its arrays at once: ``fun.map(size)`` with zero-copy buffers.

    The inputs in ``consts`` are held at the given values (not repeated by the map); each of the others is an
    array with one row per evaluation.  ``size`` is the row count rounded up to a power of two (a few maps per
    run, one per size; each row is evaluated alone, so the padding never changes a value); longer calls go in
    chunks of :data:`MAP_CHUNK` rows.  The arrays are handed to CasADi as buffers: no numpy ↔ DM conversion,
    which cost more than a compiled kernel's evaluation.  Output ``i`` of row ``k`` is ``out[i][k]``, the
    transpose of the Function's matrix (CasADi stores column-major), e.g. Jᵀ (n × w) for J (w × n).
    """

    def __init__(self, fun: ca.Function, consts: dict | None = None):
        self.fun = fun
        self.consts = {int(i): np.ascontiguousarray(v, float).ravel() for i, v in (consts or {}).items()}
        self.rows = [i for i in range(fun.n_in()) if i not in self.consts]
        for i in range(fun.n_in()):
            if fun.nnz_in(i) != fun.numel_in(i):
                raise ValueError(f"{fun.name()}: input {i} is sparse")
        for i in range(fun.n_out()):
            if fun.nnz_out(i) != fun.numel_out(i):
                raise ValueError(f"{fun.name()}: output {i} is sparse (densify it)")
        self.widths = [int(fun.numel_in(i)) for i in self.rows]
        self.shapes = [(int(fun.size2_out(i)), int(fun.size1_out(i))) for i in range(fun.n_out())]
        self._maps: dict = {}

    def _map(self, size: int):
        hit = self._maps.get(size)
        if hit is None:
            m = self.fun.map(f"{self.fun.name()}_rows", "serial", size, sorted(self.consts), [])
            hit = self._maps[size] = m.buffer()
        return hit

    def __call__(self, *X: np.ndarray) -> list[np.ndarray]:
        rows = [np.asarray(x, float).reshape(-1, w) for x, w in zip(X, self.widths, strict=True)]
        n = rows[0].shape[0]
        if n == 0:
            return [np.empty((0, *sh)) for sh in self.shapes]
        if n > MAP_CHUNK:
            parts = [self(*(x[a : a + MAP_CHUNK] for x in rows)) for a in range(0, n, MAP_CHUNK)]
            return [np.concatenate([p[i] for p in parts]) for i in range(len(self.shapes))]
        size = 1 << (n - 1).bit_length()
        buf, run = self._map(size)
        ins = []
        for i, x in zip(self.rows, rows):
            xp = np.empty((size, x.shape[1]))
            xp[:n] = x
            xp[n:] = x[-1]
            ins.append(xp)
            buf.set_arg(i, xp.data)
        for i, v in self.consts.items():
            buf.set_arg(i, v.data)
        outs = [np.empty((size, *sh)) for sh in self.shapes]
        for i, o in enumerate(outs):
            buf.set_res(i, o.data)
        run()
        return [o[:n] for o in outs]


#: a joint torque Jᵀf below this multiple of ‖J‖_max‖f‖ (the row's largest Jacobian entry times the force's norm)
#: is the rounding of an exact zero — a force whose line passes through the joint's axis, as the UR5's and the
#: Kinova's last wrist joint see the operator's and the wall's forces — and is set to 0: the paper's Δ = 0 branch
#: for den = 0 then applies, where the rounding noise (≈ 1e-17 N m, changing sign at every step) would otherwise
#: be read as thousands of zeros of den and its |num|/|den| as a measure.  64 ulps leaves every torque of a
#: genuine lever arm untouched (a 1 mm arm at 1 N is 1e-3 N m; the floor is ≈ 1.4e-14 ‖J‖_max‖f‖).
TORQUE_ROUNDING = 64 * np.finfo(float).eps


def _torque_floor(Jt: np.ndarray, fnorm: np.ndarray) -> np.ndarray:
    """:data:`TORQUE_ROUNDING` ‖Jᵀ_k‖_max ‖f_k‖ per row k of ``Jt`` (N, n, w): the rounding level of Jᵀf."""
    if Jt.shape[0] == 0:
        return np.zeros(0)
    return TORQUE_ROUNDING * np.abs(Jt).max(axis=(1, 2)) * fnorm


def _zero_below(tau: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """``tau`` (N, n) with the entries at or below row k's ``floor[k]`` set to 0."""
    return np.where(np.abs(tau) <= floor[:, None], 0.0, tau)


def _exact_zeros(tau: np.ndarray, Jt: np.ndarray, fnorm: np.ndarray) -> np.ndarray:
    """``tau`` (N, n) with the entries below :data:`TORQUE_ROUNDING` ‖Jᵀ_k‖_max ‖f_k‖ set to 0 (row k's scale)."""
    return tau if tau.size == 0 else _zero_below(tau, _torque_floor(Jt, fnorm))


class LoopSignals:
    """The signals of the paper's measures at any times, read from a run's dense histories (vectorised).

    ``positions(t)`` gives (q_m(t − T_m(t)), q_s(t)) of Δ_p; ``forces(t)`` gives (F_m(t), F_s(t − T_s(t))) of
    Δ_f, the joint torques F_m = J_mᵀF_h and F_s = J_sᵀF_e of the plant (eqs. (master), (slave)):
    F_h = d·f(t) (direction, scale and profile of the operator), F_e = −k (nᵀp_s − c) n while the slave's tip
    p_s is beyond the wall, as in the simulated plant.  ``breaks`` are the jumps of F_h and their arrivals
    through both channels (the system's breakpoints).
    """

    def __init__(self, built, sol: Solution):
        r = built.resolved
        self.models = r.models
        self.n = r.models[0].dof
        self.hist = sol.histories
        self.Tm, self.Ts = r.delays
        sc = r.scenario
        self.force = r.force
        self.direction = np.asarray(sc.operator.direction, float) * sc.force_scale
        self.wall = r.wall
        env = sc.environment
        self.normal = np.asarray(env.normal_vector(r.models[1].task_dim), float)
        self.wall_position, self.stiffness = env.position, env.stiffness
        self.t_end = sol.t_final
        self.breaks = tuple(float(b) for b in built.system.breakpoints)
        self.kin = tuple(RowKernel(_kin(b, mf)) for b, mf in zip(built.system.blocks, r.models))

    def positions(self, t):
        t = np.asarray(t, float)
        idx = np.arange(self.n)
        return (self.hist[0].evaluate(t - self.Tm.value(t), idx), self.hist[1].evaluate(t, idx))

    def master_force(self, t):
        t = np.asarray(t, float)
        q = self.hist[0].evaluate(t, np.arange(self.n))
        f = np.asarray(self.force.scalar(t), float)
        _, Jt = self.kin[0](q)  # (N, n, w): J_mᵀ per row
        tau = (Jt @ self.direction) * f[:, None]
        return _exact_zeros(tau, Jt, np.linalg.norm(self.direction) * np.abs(f))

    def slave_force(self, tau):
        """F_s = J_sᵀF_e at the times ``tau`` (zero before t = 0 and out of contact)."""
        tau = np.asarray(tau, float)
        out = np.zeros((tau.size, self.n))
        if not self.wall or self.stiffness == 0.0:
            return out
        q = self.hist[1].evaluate(np.maximum(tau, 0.0), np.arange(self.n))
        tip, Jt = self.kin[1](q)  # (N, 1, w), (N, n, w)
        gap = tip[:, 0, :] @ self.normal - self.wall_position
        on = (gap > 0) & (tau > 0)
        if on.any():
            fe = -(self.stiffness * gap[on])[:, None] * self.normal[None, :]
            out[on] = _exact_zeros(np.einsum("kiw,kw->ki", Jt[on], fe), Jt[on], self.stiffness * np.abs(gap[on]))
        return out

    def forces(self, t):
        t = np.asarray(t, float)
        return self.master_force(t), self.slave_force(t - self.Ts.value(t))

    def torque_floors(self, t, tau):
        """The rounding levels (:func:`_torque_floor`) of F_m(t) and F_s(τ) per row, for torques computed
        elsewhere (the plant's outputs on the metrics grid); 0 where the force is."""
        t, tau = np.asarray(t, float), np.asarray(tau, float)
        _, Jm = self.kin[0](self.hist[0].evaluate(t, np.arange(self.n)))
        fm = _torque_floor(Jm, np.linalg.norm(self.direction) * np.abs(np.asarray(self.force.scalar(t), float)))
        fs = np.zeros(tau.size)
        if self.wall and self.stiffness != 0.0:
            tip, Js = self.kin[1](self.hist[1].evaluate(np.maximum(tau, 0.0), np.arange(self.n)))
            gap = tip[:, 0, :] @ self.normal - self.wall_position
            fs = _torque_floor(Js, self.stiffness * np.abs(gap)) * ((gap > 0) & (tau > 0))
        return fm, fs


#: grid step of the event location and of the panels of the Δ_J quadrature (s)
MEASURE_STEP = 5e-3
#: the largest Function map of the measures (rows per call; longer calls go in chunks of it)
MAP_CHUNK = 4096
#: trapezoid grids at which the paper's Δ_J is evaluated too, to show its grid dependence (s)
TRAPEZOID_STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5)
#: numerator below which a zero of the denominator counts as removable (the q accuracy of the integrator,
#: DESIGN.md: 1e-6 rad at rtol 1e-4; in N m for the forces, with the wall at 1e4 N/m that is 1e-2 N m of 1 um)
NUM_TOL = {"position": 1e-6, "force": 1e-2}


def tracking_measures(signals: LoopSignals, *, full: bool = True, h: float = MEASURE_STEP, refine: bool = True) -> dict:
    """The paper's Δ_J per joint, analysed by event-located quadrature, and the weighted measures beside it.

    Returns ``{"position": [RatioMeasures per joint], "force": [...] | None, "force_reflection": [...] | None}``:
    Δ_p with num = q_m(t − T_m) − q_s, den = q_m(t − T_m); Δ_f with num = F_m − F_s(t − T_s) (as printed)
    or F_m + F_s(t − T_s) (force reflection), den = F_s(t − T_s).  ``full=False`` computes only the weighted
    measures and the integrability (no truncations, no trapezoid table); ``refine=False`` skips the error
    estimate (panel halving): what a sensitivity study needs.
    """
    t0, t1 = 0.0, signals.t_end
    kw: dict[str, Any] = dict(
        h=h,
        breaks=signals.breaks,
        weighted_only=not full,
        refine=refine,
        trapezoid_steps=TRAPEZOID_STEPS if full else (),
    )

    def pos(t):
        u, qs = signals.positions(t)
        return u - qs, u

    out = {
        "position": metrics.ratio_measures(pos, t0, t1, num_tol=NUM_TOL["position"], **kw),
        "force": None,
        "force_reflection": None,
    }
    if signals.wall:
        n = signals.n

        def frc(t):  # columns: the printed Delta_f's numerator F_m - F_s, then the reflection's F_m + F_s
            fm, fs = signals.forces(t)
            return np.concatenate([fm - fs, fm + fs], axis=1), np.concatenate([fs, fs], axis=1)

        both = metrics.ratio_measures(frc, t0, t1, num_tol=NUM_TOL["force"], **kw)
        out["force"], out["force_reflection"] = both[:n], both[n:]
    return out


#: samples of the excitation diagnostics held at once (each holds a few p×p matrices): memory bounded by the
#: chunk, not by the grid
EXCITATION_CHUNK = 1024


def _plus_diagonal(Pd: np.ndarray, s: np.ndarray, P0: np.ndarray) -> np.ndarray:
    """P = P_d + s P₀ for the diagonal P₀ (rows of P_d, one s each): the same bits as the full sum, without forming
    s P₀'s zeros (with s finite and ≥ 0, s·0 = +0 and x + (+0) is x + 0.0 entry by entry)."""
    d = np.diagonal(P0)
    if not (np.count_nonzero(P0) == np.count_nonzero(d) and np.all(np.isfinite(s)) and np.all(s >= 0)):
        return Pd + s[:, None, None] * P0
    P = Pd + 0.0
    i = np.arange(d.size)
    P[:, i, i] = Pd[:, i, i] + s[:, None] * d
    return P


def _chunked_states(states, t: np.ndarray, kept: np.ndarray, p: int, at_kept):
    """λ(P), μ and s on all of ``t``, and ``at_kept(P_d, P, G, s)`` at the rows ``kept`` (ascending), chunk by chunk.

    The grid is taken in chunks of :data:`EXCITATION_CHUNK`; the cumulative trapezoid of μ P_d
    (:func:`~cac_design.analysis.metrics.gram_matrix`) runs on P_d's packed upper triangle (the same sums, entry
    by entry, as on the full matrices) and carries its running sum into each chunk's first term, so the sums are
    the whole grid's, term by term.  P_d, P and the Gram matrix G exist only for one chunk at a time: what is
    kept of them is what ``at_kept`` returns (a tuple of arrays, one row per kept row; concatenated).
    """
    N = t.size
    ws, mus, ss, kepts = [], [], [], []
    acc = None  # ∫ μ P_d up to the previous chunk's last sample (packed)
    f_prev = None
    for a in range(0, N, EXCITATION_CHUNK):
        b = min(N, a + EXCITATION_CHUNK)
        pd, Pd, P, s, w, mu = states(t[a:b])
        f = mu[:, None] * pd
        inc = np.empty_like(f)  # inc[k]: the trapezoid from t[k-1] to t[k] (0 at t[0]); 0.5 (f_k + f_k-1) Δt in place
        inc[0] = 0.0
        if b - a > 1:
            body = inc[1:]
            np.add(f[1:], f[:-1], out=body)
            body *= 0.5
            body *= np.diff(t[a:b])[:, None]
        if a > 0:
            inc[0] = acc + 0.5 * (f[0] + f_prev) * (t[a] - t[a - 1])
        cum = np.cumsum(inc, axis=0, out=inc)
        acc, f_prev = cum[-1].copy(), f[-1]
        sel = kept[(kept >= a) & (kept < b)] - a
        ws.append(w)
        mus.append(mu)
        ss.append(s)
        if sel.size:
            kepts.append(at_kept(Pd[sel], P[sel], Pd[sel] + unpack_sym_np(cum[sel], p), s[sel]))
    if not kepts:  # no kept row: the reductions' empty shapes
        kepts.append(at_kept(Pd[:0], P[:0], Pd[:0], s[:0]))
    rest = tuple(np.concatenate(parts) for parts in zip(*kepts))
    return (np.concatenate(ws), np.concatenate(mus), np.concatenate(ss)) + rest


def excitation(
    built,
    sol: Solution,
    t: np.ndarray,
    *,
    check_grid: bool = False,
    series: bool = True,
    rows: np.ndarray | None = None,
    sides: tuple[str, ...] = ("m", "s"),
) -> dict:
    """Excitation diagnostics of the composite law on the grid ``t`` (proposed controller only).

    Per side ``"m"``/``"s"``: λ_min(P), λ_max(P) and μ of eqs. (update_P), (update_lambda); λ_min(P_d) of the
    data part P_d = P − exp(−∫μ) P₀ (the matrix of the exact variant's z = P_d θ̃); the decay s = exp(−∫μ);
    the eigenvalues (ascending) of the Gram matrix ∫₀ᵗ Y_oᵀY_o dτ without forgetting
    (:func:`~cac_design.analysis.metrics.gram_matrix`, from P_d and μ); and the printed law's bias
    ‖s P⁻¹P₀θ̃(0)‖/‖θ‖, the θ̃ at which its composite term vanishes (z − Pθ̃ = −s P₀θ̃(0), erratum of
    eq. (updatelaw_z)).  ``gram_rel_error``: change of the final Gram eigenvalues when ``t``'s spacing is halved
    (with ``check_grid``).  ``series=False`` keeps only the last row of λ_min(P_d), the Gram eigenvalues and the
    bias (their eigenvalue problems are the cost); ``rows`` (indices into ``t``) keeps those rows of them instead
    (the output grid inside the finer grid that the Gram integral needs); ``sides`` the sides computed (each
    side's numbers are the same computed alone or with the other).
    """
    r = built.resolved
    sc = r.scenario
    if r.controller.kind != "cac":
        return {}
    sl = built.slices
    offs = built.system.offsets()
    out = {}
    for b, tag in enumerate(("m", "s")):
        if tag not in sides:
            continue
        g = getattr(sc.cac, "master" if tag == "m" else "slave")
        p = r.models[b].n_params
        P0 = np.diag(np.broadcast_to(np.asarray(g.P0, float), (p,)))
        theta = np.asarray(r.plant_theta[b], float)
        th0 = np.asarray(sc.initial.theta_hat_m if tag == "m" else sc.initial.theta_hat_s, float)

        def states(tt, b=b, tag=tag, p=p, P0=P0, g=g):
            pd = sol.histories[b].evaluate(tt, np.arange(sl[f"Pd_{tag}"].start, sl[f"Pd_{tag}"].stop) - offs[b])
            s = sol.histories[b].evaluate(tt, [sl[f"s_{tag}"].start - offs[b]])[:, 0]
            Pd = unpack_sym_np(pd, p)
            P = _plus_diagonal(Pd, s, P0)
            w = np.linalg.eigvalsh(P)
            if sc.cac.norm == "spectral":
                mu = g.mu0 * (1 - g.kappa0 / w[:, 0])
            else:
                mu = g.mu0 * (1 - g.kappa0 * np.linalg.norm(np.linalg.inv(P), axis=(1, 2)))
            return pd, Pd, P, s, w, mu

        keep: slice | np.ndarray = slice(None) if series else slice(-1, None)
        if rows is not None:
            keep = np.asarray(rows)
        kept = np.arange(t.size)[keep]
        rhs = P0 @ (theta - th0)

        def at_kept(Pd, P, G, sk, rhs=rhs, theta=theta):
            """λ_min(P_d), the Gram eigenvalues and the printed law's bias at the kept rows."""
            x = np.linalg.solve(P, np.broadcast_to(rhs[None, :, None], (P.shape[0], rhs.size, 1)))[..., 0]
            return (
                np.linalg.eigvalsh(Pd)[:, 0],
                np.linalg.eigvalsh(G),
                np.linalg.norm(sk[:, None] * x, axis=1) / np.linalg.norm(theta),
            )

        w, mu, s, lmin_pd, gev, bias = _chunked_states(states, t, kept, p, at_kept)
        rel = None
        if check_grid and t.size > 2:
            t2 = np.union1d(t, 0.5 * (t[1:] + t[:-1]))
            g2 = _chunked_states(states, t2, np.array([t2.size - 1]), p, lambda Pd, P, G, sk: (np.linalg.eigvalsh(G),))[
                3
            ][-1]
            rel = float(np.max(np.abs(g2 - gev[-1]) / np.abs(g2)))
        out[tag] = {
            "lambda_min_P": w[:, 0],
            "lambda_max_P": w[:, -1],
            "mu": mu,
            "lambda_min_Pd": lmin_pd,
            "decay": s,
            "gram": gev,
            "bias": bias,
            "gram_rel_error": rel,
        }
    return out


def _lmi_check(built, bounds) -> dict:
    """The LMI of the Theorem or the Proposition at this run's measured h, d and its gains (closed form)."""
    try:
        from ..analysis import check_lmi, resolve_lmi_inputs

        r = built.resolved
        # a simulation asks for no bound: the check runs where rho^M is at hand (shipped, cached, planar)
        missing = [mf.name for mf in r.models if not np.isfinite(mf.bound("rho_max", search=False).value)]
        if missing:
            return {
                "status": "not-checked",
                "error": f"rho^M of {', '.join(missing)} not computed yet (cac-design lmi "
                "--scenario ... computes and caches it)",
            }
        rl = resolve_lmi_inputs(
            r.scenario, models=r.models, controller=r.controller.kind, delay_bounds="horizon", base_dir=r.base_dir
        )
        x = rl.inputs
        res = check_lmi(x, method="closed-form")
        out = {
            "form": x.form.value,
            "matrix": x.form.matrix,
            "status": res.status.value,
            "feasible": res.status.value == "feasible",
            "margin": res.margin,
            "h_m": x.h_m,
            "h_s": x.h_s,
            "d_m": x.d_m,
            "d_s": x.d_s,
            "rho_m": x.rho_m,
            "rho_s": x.rho_s,
            "delay_bounds": "maxima measured on [0, horizon] (this run's delays)",
        }
        if r.controller.kind == "baseline":
            out["note"] = "the LMI was derived for the proposed controller; for the baseline it is informative only"
        if r.scenario.plant.theta_master or r.scenario.plant.theta_slave:
            out["note_plant"] = "rho^M of the nominal models; the simulated plant's parameters differ"
        return out
    except Exception as exc:  # the analysis stage is optional for a simulation; report, never hide
        return {"status": "not-checked", "error": f"{type(exc).__name__}: {exc}"}


def output_times(built, t_final: float) -> np.ndarray:
    """The output grid: step ``output.dt`` from 0, ending at ``t_final``."""
    tg = np.arange(0.0, t_final + 1e-12, built.resolved.scenario.output.dt)
    if tg.size == 0 or tg[-1] < t_final - 1e-9:
        tg = np.append(tg, t_final)
    return tg


def output_grid(built, sol: Solution, inputs: InputAssembler | None = None, tg: np.ndarray | None = None):
    """The output grid (:func:`output_times`, or ``tg``), each block's states and its outputs on it."""
    tg = output_times(built, sol.t_final) if tg is None else tg
    inputs = inputs if inputs is not None else InputAssembler(built.system, list(sol.histories))
    Xb = [h.evaluate(tg) for h in sol.histories]
    contact = (_gap(built, 1, Xb[1]) > 0).astype(float) if built.resolved.wall else np.zeros(tg.size)
    modes = [np.zeros(tg.size), contact]
    Yb = [_outputs(built, b, Xb[b], inputs.at(b, tg, modes=modes)[0]) for b in range(2)]
    return tg, Xb, Yb


def commanded_torques(built, outputs: np.ndarray) -> np.ndarray:
    """The commanded torque τ of a block's outputs (the applied one unless saturated: then appended last)."""
    n = built.resolved.models[0].dof
    return outputs[:, -n:] if built.resolved.scenario.actuators.saturate else outputs[:, 0:n]


def actuator_report(built, t: np.ndarray, tau_cmd: tuple[np.ndarray, np.ndarray]) -> dict:
    """Peak |τ| per joint and the time each joint's command lies beyond its effort limit, on the grid ``t``.

    ``tau_cmd``: the commanded torques (master, slave) on ``t`` (rows).  The time beyond the limit is the
    trapezoid integral of the indicator |τ_ij(t)| > effort_ij on the grid (0 without limits: None).
    """
    r = built.resolved
    sat = r.scenario.actuators.saturate
    out: dict = {
        "saturate": sat,
        "grid_s": float(t[1] - t[0]) if t.size > 1 else 0.0,
        "definition": "peak |tau| of the commanded torque on the output grid; saturated_time: time with "
        "|tau_ij| > effort_ij (trapezoid rule on the same grid)",
        "limits": {},
        "peak_torque": {},
        "saturated_time": {},
        "within_limits": True,
    }
    if sat:
        out["note"] = (
            "the applied torque is the command clipped at the effort limits: the Theorem (and its LMI "
            "certificate) does not cover a saturated loop"
        )
    for side, tau, lim in zip(("master", "slave"), tau_cmd, r.effort):
        peak = np.max(np.abs(tau), axis=0) if tau.size else np.zeros(tau.shape[1])
        out["peak_torque"][side] = [float(v) for v in peak]
        out["limits"][side] = None if lim is None else [float(v) for v in lim]
        if lim is None:
            out["saturated_time"][side] = None
            continue
        over = (np.abs(tau) > lim[None, :]).astype(float)
        out["saturated_time"][side] = [float(v) for v in metrics.trapezoid(t, over)] if t.size > 1 else [0.0] * len(lim)
        out["within_limits"] = bool(out["within_limits"] and np.all(peak <= lim))
    return out


class _Here:
    """``fun(*args, **kw)`` made here, at :meth:`result` (what :class:`Forked` falls back to)."""

    def __init__(self, fun, *args, **kw):
        self._call = (fun, args, kw)

    def result(self):
        fun, args, kw = self._call
        return fun(*args, **kw)


class Forked(_Here):
    """``fun(*args, **kw)`` in a forked child process, when that can run beside this one; else here, at
    :meth:`result`.

    The excitation diagnostics are thousands of small symmetric eigenvalue problems, and NumPy's ``eigvalsh`` holds
    the GIL: a thread gains nothing, a second process halves the stage on two cores.  The child is a ``fork`` of
    this process — the same code and data, so the same numbers — and sends back only the result.  It is used
    only where forking is safe and useful: two cores, the ``fork`` start method, called from the main thread, and
    no other Python thread than the package's own helpers (a thread holding a lock at the fork would leave the
    child deadlocked: a Dask worker's threads, a notebook's).
    A child that fails or dies is not an error: the call is made again here.
    """

    def __init__(self, fun, *args, **kw):
        import multiprocessing as mp

        super().__init__(fun, *args, **kw)
        self._proc = None
        if _cores() >= 2 and _only_helper_threads() and "fork" in mp.get_all_start_methods():
            import sys

            for stream in (sys.stdout, sys.stderr):  # nothing buffered may be written twice
                stream.flush()
            ctx = mp.get_context("fork")
            self._conn, child = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_forked_call, args=(child, fun, args, kw), daemon=True)
            self._proc.start()
            child.close()

    def result(self):
        if self._proc is not None:
            try:
                ok, val = self._conn.recv()
            except (EOFError, OSError):
                ok, val = False, None
            finally:
                self._conn.close()
                self._proc.join()
            if ok:
                return val
        return super().result()


#: the excitation work (grid points × p³) from which a side's diagnostics go to a forked child: the UR5's
#: 20,001 × 36³ ≈ 9e8 take 2 s; the paper pair's 20,001 × 5³ take milliseconds, less than a fork
FORK_WORK = 1e8


def _only_helper_threads() -> bool:
    """Whether every Python thread but this one is one of the package's own helpers (:data:`HELPER_THREAD_PREFIX`)."""
    me = threading.current_thread()
    return me is threading.main_thread() and all(
        t is me or t.name.startswith(HELPER_THREAD_PREFIX) for t in threading.enumerate()
    )


def _forked_call(conn, fun, args, kw) -> None:
    """The child of :class:`Forked`: ``(True, result)`` or ``(False, None)`` on the pipe."""
    try:
        conn.send((True, fun(*args, **kw)))
    except BaseException:  # the parent computes it again and reports any error itself
        conn.send((False, None))
    finally:
        conn.close()


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _trajectory_columns(built, tg: np.ndarray, X: np.ndarray, Yb) -> tuple[list[str], list[np.ndarray]]:
    """The names and blocks of ``trajectory.csv``'s first columns: t, q, q̇ of both robots, τ, F, θ̂ and the delays."""
    r = built.resolved
    mm, ms = r.models
    n, pm, ps = mm.dof, mm.n_params, ms.n_params
    sl = built.slices
    Tm, Ts = r.delays
    cols = (
        ["t"]
        + [f"qm{i + 1}" for i in range(n)]
        + [f"dqm{i + 1}" for i in range(n)]
        + [f"qs{i + 1}" for i in range(n)]
        + [f"dqs{i + 1}" for i in range(n)]
        + [f"taum{i + 1}" for i in range(n)]
        + [f"taus{i + 1}" for i in range(n)]
        + [f"Fm{i + 1}" for i in range(n)]
        + [f"Fs{i + 1}" for i in range(n)]
        + [f"thm{i + 1}" for i in range(pm)]
        + [f"ths{i + 1}" for i in range(ps)]
        + ["Tm", "Ts"]
    )
    blocks = [
        tg[:, None],
        X[:, sl["q_m"]],
        X[:, sl["dq_m"]],
        X[:, sl["q_s"]],
        X[:, sl["dq_s"]],
        Yb[0][:, 0:n],
        Yb[1][:, 0:n],
        Yb[0][:, n : 2 * n],
        Yb[1][:, n : 2 * n],
        X[:, sl["th_m"]],
        X[:, sl["th_s"]],
        Tm.value(tg)[:, None],
        Ts.value(tg)[:, None],
    ]
    return cols, blocks


def _metric_forces(built, sol: Solution, inputs: InputAssembler, signals: LoopSignals, tf: np.ndarray):
    """(F_m(t), F_s(t − T_s(t))) on the metrics grid ``tf``, the plant's outputs (zeros without a wall), with the
    torques at the rounding level of Jᵀf set to exact zeros (:data:`TORQUE_ROUNDING`) as in the quadrature's."""
    n = built.resolved.models[0].dof
    if not built.resolved.wall:  # only the wall makes Delta_f defined
        return np.zeros((tf.size, n)), np.zeros((tf.size, n))
    Xm_f = _core(built, sol, 0, tf)
    Fm_f = _outputs(built, 0, Xm_f, inputs.at(0, tf, modes=[np.zeros(tf.size), None])[0])[:, n : 2 * n]
    tau_s = tf - built.resolved.delays[1].value(tf)
    Xd = _core(built, sol, 1, tau_s)
    cd = (_gap(built, 1, Xd) > 0).astype(float)
    Ud = inputs.at(1, np.maximum(tau_s, 0.0), modes=[None, cd])[0]
    Fs_del = _outputs(built, 1, Xd, Ud)[:, n : 2 * n]
    Fs_del[tau_s <= 0] = 0.0
    floor_m, floor_s = signals.torque_floors(tf, tau_s)
    return _zero_below(Fm_f, floor_m), _zero_below(Fs_del, floor_s)


def _excitation_columns(built, exc: dict, at_g: np.ndarray, Yb) -> tuple[list[str], list[np.ndarray]]:
    """The excitation diagnostics' columns of ``trajectory.csv`` (proposed controller; empty otherwise)."""
    r = built.resolved
    n = r.models[0].dof
    names: list[str] = []
    cols: list[np.ndarray] = []
    for b, (tag, p) in enumerate((("m", r.models[0].n_params), ("s", r.models[1].n_params))):
        if tag not in exc:
            continue
        e = exc[tag]
        names += [f"lminP{tag}", f"lmaxP{tag}", f"mu{tag}", f"xi{tag}", f"lminPd{tag}", f"decay{tag}", f"bias{tag}"]
        names += [f"gram{tag}{k + 1}" for k in range(p)]
        cols += [
            e["lambda_min_P"][at_g, None],
            e["lambda_max_P"][at_g, None],
            e["mu"][at_g, None],
            Yb[b][:, 2 * n + 1][:, None],
            e["lambda_min_Pd"][:, None],
            e["decay"][at_g, None],
            e["bias"][:, None],
            e["gram"],
        ]
    return names, cols


def _tracking_summary(sc, tf: np.ndarray, dp, df, dfr, wall: bool, tm: dict) -> TrackingMeasures:
    """The summary's Δ_J section: the printed measures on the metrics grid and the robust ones beside them."""

    def _w(key):
        return None if tm[key] is None else [m.weighted for m in tm[key]]

    def _we(key):
        return None if tm[key] is None else [m.weighted_error for m in tm[key]]

    return TrackingMeasures(
        Delta_p=list(map(float, metrics.trapezoid(tf, dp))),
        Delta_f=list(map(float, metrics.trapezoid(tf, df))) if wall else None,
        Delta_f_reflection=list(map(float, metrics.trapezoid(tf, dfr))) if wall else None,
        robust_position=_w("position"),
        quadrature=f"composite trapezoid on a uniform {sc.output.metrics_dt:g} s grid of the dense output "
        "(grid-dependent where the measure is not integrable: see 'integrable')",
        forces="joint torques F_m = J_m^T F_h, F_s = J_s^T F_e",
        notes=[
            "Delta_p = 0 where q_m(t - T_m) = 0 (the paper's second branch misprints '!= 0')",
            "Delta_p, Delta_f are not integrable where their denominator has a zero at which the numerator "
            "does not vanish (Delta ~ 1/|t - t0|): 'integrable' and 'singularities' say where",
            "robust_* = int_{den != 0} |num| dt / int |den| dt (the |den|-weighted time average of Delta), "
            "by event-located composite Gauss-Legendre quadrature; robust_errors from halving every panel",
            "Delta_f_reflection uses |F_m + F_s(t-T_s)|: with both forces acting on the robots, "
            "ideal force reflection is F_m = -F_s",
        ],
        robust_force=_w("force"),
        robust_force_reflection=_w("force_reflection"),
        robust_errors={
            "position": _we("position"),
            "force": _we("force"),
            "force_reflection": _we("force_reflection"),
        },
        integrable={k: None if v is None else [m.integrable for m in v] for k, v in tm.items()},
        singularities={
            k: None if v is None else [[x.as_dict() for x in m.singularities] for m in v] for k, v in tm.items()
        },
        robust_quadrature=f"{GAUSS_NODES}-point Gauss-Legendre on panels of {MEASURE_STEP:g} s split at the "
        "located zeros of numerator and denominator and at the force jumps",
    )


def _excitation_summary(exc: dict) -> dict | None:
    """The summary's excitation section: the final and extreme values of the diagnostics per side."""
    if not exc:
        return None
    return {
        tag: {
            "lambda_min_P_final": float(e["lambda_min_P"][-1]),
            "lambda_max_P_final": float(e["lambda_max_P"][-1]),
            "lambda_min_P_min": float(e["lambda_min_P"].min()),
            "lambda_max_P_max": float(e["lambda_max_P"].max()),
            "lambda_min_Pd_final": float(e["lambda_min_Pd"][-1]),
            "decay_final": float(e["decay"][-1]),
            "bias_final": float(e["bias"][-1]),
            "gram_eigenvalues_final": list(map(float, e["gram"][-1])),
            "gram_rel_error": e["gram_rel_error"],
        }
        for tag, e in exc.items()
    }


def _integrator_summary(built, sol: Solution) -> dict:
    """The summary's integrator section: settings, the engine's counts and how the loop was integrated."""
    it = built.resolved.scenario.integrator
    stats = dict(sol.stats)
    stats.update(
        rhs_evaluations=6 * stats["step_calls"],
        jacobian_evaluations=stats["step_calls"],
        lu_factorizations=stats["step_calls"],
        newton_iterations=0,
        note="RODAS4 is linearly implicit: one LU and six solves per step call, no Newton iteration",
    )
    return {
        "method": it.method,
        "rtol": it.rtol,
        "atol": it.atol,
        "hmax": it.hmax,
        **stats,
        **built.info,
        "engine": sol.backend,
        "breakpoints": list(built.system.breakpoints),
        "delay_in_step": "fixed-point iteration on the step's own dense output",
        "history": "each accepted step's RODAS4 continuous extension (order 3)",
        "norm_Y_eta": f"sqrt(|Y^T eta|^2 + eps^2) - eps, eps = {NORM_EPS:g}",
        "lambda_min_P": "in the engine: Householder tridiagonalisation + implicit QL (values), cyclic "
        "Jacobi (vector, p <= 12) or LAPACK dsyevr; derivative v v^T (analytic)",
        "linear_algebra": "per side: Schur complement onto the core (q, dq, theta_hat, z), the P_d/s tail "
        "eliminated exactly, the forgetting factor's rank-one term by Sherman-Morrison",
        "wall": "contact located as an event on the dense output (the step is retaken to end on it)",
    }


def _models_summary(r) -> dict:
    """The summary's models section: name, true θ, θ's names and backend of each robot."""
    return {
        side: {"name": m.name, "theta": list(map(float, th)), "theta_names": list(m.theta_names), "backend": m.backend}
        for side, m, th in zip(("master", "slave"), r.models, r.plant_theta)
    }


def _run_summary(built, sol: Solution, grids, X: np.ndarray, Yb, parts, *, setup_s: float, t_start: float | None):
    """The run's :class:`SimSummary` from its grids (output ``tg``, metrics ``tf``), final states and measures
    (``parts``: the printed Δ_p, Δ_f, Δ_f reflection integrands, the robust measures and the excitation)."""
    from .run import failure_message

    tg, tf = grids
    dp, df, dfr, tm, exc = parts
    r = built.resolved
    sc = r.scenario
    sl = built.slices
    offs = built.system.offsets()
    ctl = r.controller
    wall = r.wall
    t_final = sol.t_final
    thm_true, ths_true = r.plant_theta
    thf_m = sol.histories[0].evaluate(tf, np.arange(sl["th_m"].start, sl["th_m"].stop))
    thf_s = sol.histories[1].evaluate(tf, np.arange(sl["th_s"].start - offs[1], sl["th_s"].stop - offs[1]))
    em = metrics.parameter_error(thf_m, thm_true) / np.linalg.norm(thm_true)
    es = metrics.parameter_error(thf_s, ths_true) / np.linalg.norm(ths_true)
    thr = sc.output.convergence_threshold
    xfin = X[-1]
    status = sol.status
    message = failure_message(built, sol)
    bm, bs = r.bounds
    t_int = sol.wall_time
    return SimSummary(
        lmi=_lmi_check(built, r.bounds),
        status=status.value,
        message=message,
        controller=ctl.kind,
        controller_label=ctl.label,
        scenario=to_dict(sc),
        derived=dict(r.derived),
        open_choices=open_choices(),
        models=_models_summary(r),
        delays={
            "master": bm.as_dict(),
            "slave": bs.as_dict(),
            "interpolation": "recorded traces: monotone cubic (PCHIP)",
            "history_before_t0": "robots at rest at q(0), dq = 0",
        },
        t_final=float(t_final),
        horizon=sc.horizon,
        Delta_J=_tracking_summary(sc, tf, dp, df, dfr, wall, tm),
        final=FinalState(
            q_error=list(map(float, xfin[sl["q_m"]] - xfin[sl["q_s"]])),
            qm=list(map(float, xfin[sl["q_m"]])),
            qs=list(map(float, xfin[sl["q_s"]])),
            theta_hat_m=list(map(float, xfin[sl["th_m"]])),
            theta_hat_s=list(map(float, xfin[sl["th_s"]])),
            theta_rel_error_m=float(em[-1]),
            theta_rel_error_s=float(es[-1]),
        ),
        convergence=Convergence(
            threshold=thr,
            definition="first t after which ||theta~||/||theta|| stays below threshold",
            t_master=metrics.convergence_time(tf, em, thr),
            t_slave=metrics.convergence_time(tf, es, thr),
        ),
        excitation=_excitation_summary(exc),
        contact_events=[[float(t), "contact" if m else "release"] for t, b, m in sol.events],
        integrator=_integrator_summary(built, sol),
        actuators=actuator_report(built, tg, (commanded_torques(built, Yb[0]), commanded_torques(built, Yb[1]))),
        timing=Timing(
            integration_s=t_int,
            setup_s=setup_s,
            total_s=(time.perf_counter() - t_start) if t_start is not None else t_int,
            real_time_factor=(t_final / t_int) if t_int > 0 else None,
        ),
        joint_ranges=range_report(tg, X[:, sl["q_m"]], X[:, sl["q_s"]], r.models),
    )


def measure(built, sol: Solution, *, setup_s: float = 0.0, t_start: float | None = None):
    """Trajectories, measures and summary of an integrated run (a :class:`~.run.SimResult`)."""
    from .run import SimResult

    r = built.resolved
    sc = r.scenario
    n = r.models[0].dof
    ctl = r.controller
    system = built.system
    offs = system.offsets()
    sl = built.slices
    inputs = InputAssembler(system, list(sol.histories))
    Tm = r.delays[0]
    wall = r.wall
    t_final = sol.t_final
    tg = output_times(built, t_final)  # the output grid, and the measures' fine grid
    tf = np.arange(0.0, t_final + 1e-12, sc.output.metrics_dt)
    if tf.size < 2:
        tf = np.array([0.0, max(t_final, 1e-12)])
    tu = np.union1d(tf, tg)
    at_g = np.searchsorted(tu, tg)
    # each side's excitation in a process of its own (see Forked), beside everything else computed here
    exc_jobs: list[Forked | _Here] = []
    if ctl.kind == "cac":  # a small side's diagnostics take less than a fork
        exc_jobs = [
            (Forked if tu.size * mf.n_params**3 >= FORK_WORK else _Here)(
                excitation, built, sol, tu, rows=at_g, sides=(tag,)
            )
            for mf, tag in zip(r.models, "ms")
        ]
    # ---- outputs on the output grid from the dense history
    tg, Xb, Yb = output_grid(built, sol, inputs, tg)
    X = np.hstack(Xb)
    contact = (_gap(built, 1, Xb[1]) > 0).astype(float) if wall else np.zeros(tg.size)
    cols, blocks = _trajectory_columns(built, tg, X, Yb)
    # ---- measures on the fine grid
    qm_idx = np.arange(n)  # q_m are the master block's first n states, q_s the slave's
    dp = metrics.delta_p(sol.histories[0].evaluate(tf - Tm.value(tf), qm_idx), sol.histories[1].evaluate(tf, qm_idx))
    signals = LoopSignals(built, sol)
    Fm_f, Fs_del = _metric_forces(built, sol, inputs, signals, tf)
    df = metrics.delta_f(Fm_f, Fs_del)
    dfr = metrics.ratio(Fm_f + Fs_del, Fs_del)
    tm = tracking_measures(signals, full=False)
    exc = {tag: e for job in exc_jobs for tag, e in job.result().items()}
    extra_names, extra = _excitation_columns(built, exc, at_g, Yb)
    data = np.hstack([*blocks, Yb[1][:, 2 * n][:, None], contact[:, None], *extra])
    columns = (*cols, "wall_gap", "contact", *extra_names)
    summary = _run_summary(built, sol, (tg, tf), X, Yb, (dp, df, dfr, tm, exc), setup_s=setup_s, t_start=t_start)
    return SimResult(
        status=sol.status,
        message=summary.message,
        t=tg,
        columns=columns,
        data=data,
        summary=summary,
        loop_meta={
            "controller": ctl.kind,
            **(
                {"variant": sc.cac.variant, "prediction": sc.cac.prediction, "norm": sc.cac.norm}
                if ctl.kind == "cac"
                else {}
            ),
        },
        states=X,
        state_names=built.state_names,
        history=LoopHistory(sol.histories, offs),
        slices=dict(sl),
    )

"""jitcdde model of the delayed master–slave loop: the independent peer of the simulator benchmark.

The closed loop of :mod:`cac_design.sim.controllers` (proposed controller, ideal prediction error,
spectral norm in μ, variant ``"printed"`` or ``"exact"``; free motion) for any planar n-link
master/slave pair, written in SymEngine — jitcdde's language — from the project's SymPy
derivation (:func:`cac_design.symbolic.model.derive`) and integrated by jitcdde (Bogacki–Shampine
3(2) with cubic Hermite history, Shampine–Thompson).  The model uses none of the project's CasADi
code, engine or history: the two share only the derivation of M, C, G, J, Y_o, Y and the scenario
(the engine appears here only as a reference trajectory, :func:`engine_reference`).

For a benchmark script: ``rows = benchmark(master, slave, rtols=...)`` (one cold build, the median
integration time per rtol, q on the 5 ms grid), then ``max_q_error(row["t"], row["q"], t_ref, q_ref)``.

Per side (state q, q̇, θ̂, z, P_d packed upper triangle, s; remote signals delayed by jitcdde)::

    e = q − q_j(t−T_j), e_v = q̇ − q̇_j(t−T_j), η = q̇ + λe,  τ = −Y(q, q̇, λe_v, λe) θ̂ − Kη
    M q̈ = τ + JᵀF − C q̇ − G                      (LDLᵀ of M, true parameters)
    e_o = τ + JᵀF − Y_o(q, q̇, q̈) θ̂,  P = P_d + s P₀,  μ = μ₀ (1 − κ₀ / λ_min(P))
    θ̂̇ = Γ (Yᵀη + (ξ + δ) z),  ξ = α (sqrt(‖Yᵀη‖² + ε²) − ε) / κ₀
    ż = −μ z + Y_oᵀ e_o − P♯ θ̂̇,  Ṗ_d = −μ P_d + Y_oᵀ Y_o,  ṡ = −μ s

λ_min(P) is the same branch-free cyclic Jacobi as :func:`cac_design.sim.symlinalg.jacobi_eig_min`
(6 sweeps), spelled out as jitcdde helpers: about 6 p³ of them per side, which is what limits the
robot size jitcdde can build (jitcdde sorts its helpers in O(N²)).

The operator's force pulse is a jitcdde control parameter.  jitcdde's ``integrate`` steps past its
target time, so a parameter switched after ``integrate(t_jump)`` returns acts late (by up to one
step).  The drivers here put the switch at the exact jump time, as jitcdde's documentation
describes: "integrate up to the point of the step, change f or a control parameter, and continue;
for DDEs this may introduce a discontinuity that needs to be dealt with like an initial
discontinuity" (JiTC*DE common docs, *Conditionals*), with ``adjust_diff`` for that discontinuity
("change a control parameter at the desired time point (and then adjust_diff)", jitcdde docs).
Two ways to be exactly at the jump time:

``jumps="truncate"`` (default)
    ``integrate(t_jump)``, then ``get_state()`` truncated at ``t_jump`` (its docstring: "you can also
    use this to implement time-dependent equations, however, you need to be careful to truncate the
    result properly") and the integrator re-initiated from that past.
``jumps="step"``
    the last steps before the jump are clipped to end on it, as jitcdde's own
    ``step_on_discontinuities`` does (``try_single_step(min(dt, t_jump − t))``); with
    ``propagated=True`` also on the first propagation t − T(t) = t_jump of each jump.
``jumps="late"``
    the old benchmark driver: switch after ``integrate`` returns (for comparison only).

Run::

    python tests/jitcdde_loop.py --n 2 --rtol 1e-4 1e-5 1e-6 1e-7 1e-8 --repeats 3

prints, per n and rtol: build (cold) s, integration s, whole s, states, max |q − q_ref| on the
5 ms grid against jitcdde at ``--ref-rtol`` and (n = 2, or ``--engine-ref``) against the
project's engine at rtol 1e-10, and the distance between the two references.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

#: ‖Yᵀη‖ as sqrt(‖Yᵀη‖² + ε²) − ε, the same ε as :data:`cac_design.sim.controllers.NORM_EPS`
NORM_EPS = 1e-10
#: cyclic Jacobi sweeps, as :data:`cac_design.sim.symlinalg.JACOBI_SWEEPS`
JACOBI_SWEEPS = 6
#: initial estimates for robots the presets' ``initial.theta_hat_*`` do not fit: this factor × θ_true
THETA_HAT_FACTOR = 0.8


# ----------------------------------------------------------------------------------------------
# robots


def planar_pair(n: int):
    """(master, slave) robot specs with n links: the paper's pair for n = 2, else distributed links.

    For n ≠ 2: link k (from the base) has length 0.3 + 0.05 k m, its centre of mass at mid-length
    and inertia 0.01 kg m² about it; the master's link mass is 1.0 + 0.2 k kg, the slave's 1.6 times
    that (the paper's slave is the heavier arm too).  3 links give 9 base parameters a side,
    4 give 14 and 6 give 27.
    """
    from cac_design.spec import PRESETS, LinkSpec, RobotSpec

    if n == 2:
        return PRESETS["paper-master"], PRESETS["paper-slave"]

    def arm(name, scale):
        return RobotSpec(
            name=name,
            links=tuple(
                LinkSpec(length=0.3 + 0.05 * k, mass=scale * (1.0 + 0.2 * k), com=(0.3 + 0.05 * k) / 2, inertia=0.01)
                for k in range(n)
            ),
        )

    return arm(f"arm{n}-master", 1.0), arm(f"arm{n}-slave", 1.6)


@dataclass(frozen=True, kw_only=True, eq=False)
class RobotExpressions:
    """One robot's derived quantities as SymEngine matrices (lists of rows), numbers substituted."""

    name: str
    n: int
    p: int
    w: int
    theta: np.ndarray
    M: list
    C: list
    G: list
    J: list
    Y: list
    Yo: list
    symbols: dict  # role ("q", "dq", "ddq", "a", "b") -> tuple of SymEngine symbols


def robot_expressions(model) -> RobotExpressions:
    """Translate a :class:`~cac_design.symbolic.model.DerivedModel` to SymEngine, once per robot.

    The physical parameters and g are replaced by the spec's numbers (``model.values``), so
    M, C, G, J, Y_o, Y are functions of q, q̇, q̈, a, b only; θ_true = ``model.theta_values``.
    """
    import symengine as se
    import sympy as sp

    def conv(mat):
        mat = sp.Matrix(mat).subs(model.values)
        return [[se.sympify(mat[i, j]) for j in range(mat.shape[1])] for i in range(mat.shape[0])]

    syms = {role: tuple(se.Symbol(str(s)) for s in getattr(model, role)) for role in ("q", "dq", "ddq", "a", "b")}
    Yo, Y = conv(model.Yo), conv(model.Y)
    return RobotExpressions(
        name=model.spec.name,
        n=model.dof,
        p=len(model.theta),
        w=sp.Matrix(model.J).shape[0],
        theta=np.asarray(model.theta_values, float),
        M=conv(model.M),
        C=conv(model.C),
        G=[r[0] for r in conv(model.G)],
        J=conv(model.J),
        Y=Y,
        Yo=Yo,
        symbols=syms,
    )


# ----------------------------------------------------------------------------------------------
# the loop in SymEngine


class _Helpers:
    """jitcdde helpers in creation (= dependency) order; atoms and numbers are returned as they are."""

    def __init__(self):
        import symengine as se

        self._se = se
        self.items: list[tuple] = []

    def __call__(self, expr):
        se = self._se
        expr = se.sympify(expr)
        if expr.is_Number or expr.is_Symbol:
            return expr
        s = se.Symbol(f"h_{len(self.items)}")
        self.items.append((s, expr))
        return s


def _diag(v, m, name):
    a = np.atleast_1d(np.asarray(v, float))
    if a.size == 1:
        a = np.full(m, float(a[0]))
    if a.size != m:
        raise ValueError(f"{name}: needs 1 or {m} entries, got {a.size}")
    return [float(x) for x in a]


def _tri(p):
    return [(i, j) for i in range(p) for j in range(i, p)]


def _ldl_solve(M, b, H):
    """x with M x = b for symmetric positive-definite M, LDLᵀ without square roots, as helpers."""
    n = len(b)
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = H(M[j][j] - sum((L[j][k] ** 2 * D[k] for k in range(j)), 0))
        for i in range(j + 1, n):
            L[i][j] = H((M[i][j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), 0)) / D[j])
    yv = [None] * n
    for i in range(n):
        yv[i] = H(b[i] - sum((L[i][k] * yv[k] for k in range(i)), 0))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = H(yv[i] / D[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), 0))
    return x


def _jacobi_lambda_min(P, H, sweeps=JACOBI_SWEEPS):
    """Smallest eigenvalue of the symmetric p×p ``P`` by cyclic Jacobi, the rotation of
    :func:`cac_design.sim.symlinalg.jacobi_eig_min` (sgn(0) = +1, 10⁻³⁰⁰ guard), as helpers."""
    import symengine as se

    p = len(P)
    A = [list(row) for row in P]
    for _ in range(sweeps):
        for pi in range(p - 1):
            for qi in range(pi + 1, p):
                apq = A[pi][qi]
                d = H(A[qi][qi] - A[pi][pi])
                sgn = se.Piecewise((1, d >= 0), (-1, True))
                tt = H(2 * apq * sgn / (se.Abs(d) + se.sqrt(d * d + 4 * apq * apq) + 1e-300))
                c = H(1 / se.sqrt(1 + tt * tt))
                s = H(tt * c)
                tau = H(s / (1 + c))
                app, aqq = H(A[pi][pi] - tt * apq), H(A[qi][qi] + tt * apq)
                for r in range(p):
                    if r in (pi, qi):
                        continue
                    arp, arq = A[r][pi], A[r][qi]
                    A[r][pi] = A[pi][r] = H(arp - s * (arq + tau * arp))
                    A[r][qi] = A[qi][r] = H(arq + s * (arp - tau * arq))
                A[pi][pi], A[qi][qi] = app, aqq
                A[pi][qi] = A[qi][pi] = se.Integer(0)
    best = A[0][0]
    for k in range(1, p):
        best = H(se.Min(best, A[k][k]))
    return best


def _side_layout(n, p):
    nt = p * (p + 1) // 2
    parts = (("q", n), ("dq", n), ("th", p), ("z", p), ("Pd", nt), ("s", 1))
    out, off = {}, 0
    for k, m in parts:
        out[k] = (off, m)
        off += m
    return out, off


def _side(rb: RobotExpressions, gains, variant, off, roff, delay, force, H):
    """ẋ of one side (list of expressions) for the state block at ``off``; the remote block at ``roff``."""
    import symengine as se
    from jitcdde import t, y

    n, p = rb.n, rb.p
    lay, _ = _side_layout(n, p)

    def block(k):
        o, m = lay[k]
        return [y(off + o + i) for i in range(m)]

    q, dq, th, z, pd, (s,) = (block(k) for k in ("q", "dq", "th", "z", "Pd", "s"))
    qr = [H(y(roff + lay["q"][0] + i, t - delay)) for i in range(n)]
    dqr = [H(y(roff + lay["dq"][0] + i, t - delay)) for i in range(n)]
    lam = float(gains.lam)
    K = _diag(gains.K, n, "K")
    Gam = _diag(gains.Gamma, p, "Gamma")
    P0 = _diag(gains.P0, p, "P0")
    e = [H(q[i] - qr[i]) for i in range(n)]
    ev = [H(dq[i] - dqr[i]) for i in range(n)]
    eta = [H(dq[i] + lam * e[i]) for i in range(n)]
    sy = rb.symbols
    at_qdq = {**dict(zip(sy["q"], q)), **dict(zip(sy["dq"], dq))}
    sub_Y = {**at_qdq, **dict(zip(sy["a"], [lam * v for v in ev])), **dict(zip(sy["b"], [lam * v for v in e]))}
    Y = [[H(rb.Y[i][k].xreplace(sub_Y)) for k in range(p)] for i in range(n)]
    tau = [H(-sum((Y[i][k] * th[k] for k in range(p)), 0) - K[i] * eta[i]) for i in range(n)]
    F = [H(v) for v in force(rb, q)]
    M = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            M[i][j] = M[j][i] = H(rb.M[i][j].xreplace(at_qdq))
    C = [[H(rb.C[i][j].xreplace(at_qdq)) for j in range(n)] for i in range(n)]
    G = [H(rb.G[i].xreplace(at_qdq)) for i in range(n)]
    rhs = [H(tau[i] + F[i] - sum((C[i][j] * dq[j] for j in range(n)), 0) - G[i]) for i in range(n)]
    ddq = _ldl_solve(M, rhs, H)
    sub_Yo = {**at_qdq, **dict(zip(sy["ddq"], ddq))}
    Yo = [[H(rb.Yo[i][k].xreplace(sub_Yo)) for k in range(p)] for i in range(n)]
    eo = [H(tau[i] + F[i] - sum((Yo[i][k] * th[k] for k in range(p)), 0)) for i in range(n)]
    Pd = [[None] * p for _ in range(p)]
    for k, (i, j) in enumerate(_tri(p)):
        Pd[i][j] = Pd[j][i] = pd[k]
    P = [[H(Pd[i][j] + s * P0[i]) if i == j else Pd[i][j] for j in range(p)] for i in range(p)]
    kap = float(gains.kappa0)
    mu = H(float(gains.mu0) * (1 - kap / _jacobi_lambda_min(P, H)))
    Yte = [H(sum((Y[i][k] * eta[i] for i in range(n)), 0)) for k in range(p)]
    xi = H(float(gains.alpha) * (se.sqrt(sum((v * v for v in Yte), 0) + NORM_EPS**2) - NORM_EPS) / kap)
    thdot = [H(Gam[k] * (Yte[k] + (xi + float(gains.delta)) * z[k])) for k in range(p)]
    Ps = P if variant == "printed" else Pd
    zdot = [
        -mu * z[k] + sum((Yo[i][k] * eo[i] for i in range(n)), 0) - sum((Ps[k][l] * thdot[l] for l in range(p)), 0)
        for k in range(p)
    ]
    pddot = [-mu * pd[k] + sum((Yo[r][i] * Yo[r][j] for r in range(n)), 0) for k, (i, j) in enumerate(_tri(p))]
    return list(dq) + list(ddq) + thdot + zdot + pddot + [-mu * s]


def _delay_expr(spec):
    import symengine as se
    from jitcdde import t

    if spec.kind == "constant":
        return se.sympify(float(spec.value)), float(spec.value)
    if spec.kind != "sinusoids":
        raise NotImplementedError(f"delay kind {spec.kind!r}: only 'sinusoids' and 'constant' are modelled")
    ph = spec.phases or (0.0,) * len(spec.amplitudes)
    expr = se.sympify(float(spec.offset))
    for a, w, f in zip(spec.amplitudes, spec.frequencies, ph):
        expr = expr + float(a) * se.sin(float(w) * t + float(f))
    return expr, float(spec.offset) + float(np.abs(spec.amplitudes).sum())


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopEquations:
    """The loop as jitcdde input: ẋ entries, helpers, the force control parameter, delays, x₀, layout."""

    f: list
    helpers: list
    force_par: object  # SymEngine symbol: the scalar force profile f(t) (F_h = direction · f)
    delays: list
    max_delay: float
    x0: np.ndarray
    n: int
    p_m: int
    p_s: int
    offsets: tuple[int, int]  # master block, slave block
    q_index: np.ndarray  # columns of x holding q_m (n), then q_s (n)
    names: tuple[str, ...]


def loop_equations(
    master: RobotExpressions,
    slave: RobotExpressions,
    scenario,
    *,
    theta_hat_m=None,
    theta_hat_s=None,
    q0_m=None,
    q0_s=None,
) -> LoopEquations:
    """The closed loop of ``scenario`` (its gains, delays, operator, CacSpec) in SymEngine.

    ``theta_hat_*`` default to the scenario's ``initial.theta_hat_*`` when their size fits, else
    :data:`THETA_HAT_FACTOR` · θ_true; ``q0_*`` to ``initial.qm``/``qs`` when they fit, else 0.
    """
    import symengine as se

    sc = scenario
    if sc.controller != "cac":
        raise NotImplementedError("only the proposed controller (controller='cac') is modelled")
    if sc.cac.prediction != "ideal" or sc.cac.norm != "spectral":
        raise NotImplementedError("only prediction='ideal' with norm='spectral' is modelled")
    if sc.environment.kind != "free":
        raise NotImplementedError("only free motion (Scenario A) is modelled: a wall needs event location")
    if master.n != slave.n or master.w != slave.w:
        raise ValueError("master and slave need the same number of joints and task dimension")
    n = master.n
    direction = sc.operator.direction or tuple(1.0 if i == 1 else 0.0 for i in range(master.w))  # as resolve() does
    if len(direction) != master.w:
        raise ValueError(f"operator.direction needs {master.w} entries")

    def pick(given, preset, default):
        if given is not None:
            return np.asarray(given, float)
        return np.asarray(preset, float) if len(preset) == default.size else default

    th_m = pick(theta_hat_m, sc.initial.theta_hat_m, THETA_HAT_FACTOR * master.theta)
    th_s = pick(theta_hat_s, sc.initial.theta_hat_s, THETA_HAT_FACTOR * slave.theta)
    qm0 = pick(q0_m, sc.initial.qm, np.zeros(n))
    qs0 = pick(q0_s, sc.initial.qs, np.zeros(n))
    H = _Helpers()
    Tm, hm = _delay_expr(sc.delay_master)
    Ts, hs = _delay_expr(sc.delay_slave)
    fpar = se.Symbol("force_profile")
    dirv = [float(v) * float(sc.force_scale) for v in direction]

    def operator_torque(rb, q):
        Jq = [[rb.J[r][j].xreplace(dict(zip(rb.symbols["q"], q))) for j in range(rb.n)] for r in range(rb.w)]
        return [sum((Jq[r][j] * dirv[r] * fpar for r in range(rb.w)), 0) for j in range(rb.n)]

    def free(rb, q):
        return [se.Integer(0)] * rb.n

    lay_m, nm = _side_layout(n, master.p)
    lay_s, ns = _side_layout(n, slave.p)
    f = _side(master, sc.cac.master, sc.cac.variant, 0, nm, Ts, operator_torque, H)
    f += _side(slave, sc.cac.slave, sc.cac.variant, nm, 0, Tm, free, H)
    x0 = np.zeros(nm + ns)
    for off, lay, q0, th0 in ((0, lay_m, qm0, th_m), (nm, lay_s, qs0, th_s)):
        x0[off + lay["q"][0] : off + lay["q"][0] + n] = q0
        x0[off + lay["th"][0] : off + lay["th"][0] + th0.size] = th0
        x0[off + lay["s"][0]] = 1.0
    names = []
    for tag, lay in (("m", lay_m), ("s", lay_s)):
        for k, (_o, m) in lay.items():
            names += [f"{k}{tag}{i + 1}" for i in range(m)]
    qi = np.concatenate([np.arange(n) + lay_m["q"][0], nm + np.arange(n) + lay_s["q"][0]])
    return LoopEquations(
        f=f,
        helpers=H.items,
        force_par=fpar,
        delays=[Tm, Ts],
        max_delay=max(hm, hs),
        x0=x0,
        n=n,
        p_m=master.p,
        p_s=slave.p,
        offsets=(0, nm),
        q_index=qi,
        names=tuple(names),
    )


# ----------------------------------------------------------------------------------------------
# build and run


@dataclass(kw_only=True, eq=False)
class JitcddeLoop:
    """A compiled jitcdde loop and what it took to build (s): derive, equations, jitcdde init, compile."""

    dde: object
    eq: LoopEquations
    scenario: object
    timings: dict = field(default_factory=dict)

    @property
    def build_s(self) -> float:
        return sum(self.timings.values())

    @property
    def nx(self) -> int:
        return self.eq.x0.size

    @property
    def n_helpers(self) -> int:
        return len(self.eq.helpers)


def build(
    master=None, slave=None, scenario=None, *, chunk_size: int = 100, models=None, presorted: bool = False, **initial
) -> JitcddeLoop:
    """Derive (SymPy), translate (SymEngine), hand to jitcdde and compile (C, gcc) the loop.

    Parameters
    ----------
    master, slave
        Robot specs or preset names (default: the paper's pair); or ``models`` = two
        :class:`~cac_design.symbolic.model.DerivedModel` already derived.
    scenario
        A :class:`~cac_design.spec.scenario.Scenario` (default ``PRESETS["A"]``).
    chunk_size
        jitcdde's ``compile_C(chunk_size=...)`` (its default, 100).
    presorted
        Skip jitcdde's helper sort (``jitcxde_common.helpers.sort_helpers``, O(N²) in time and, by
        its recursive list slicing, in memory).  The helpers are created in dependency order, for
        which that sort returns them unchanged, so the generated code is the same; only the
        build time differs (not jitcdde as documented: say so when quoting it).
    initial
        ``theta_hat_m``, ``theta_hat_s``, ``q0_m``, ``q0_s`` for :func:`loop_equations`.
    """
    from jitcdde import jitcdde

    from cac_design.spec.scenario import PRESETS
    from cac_design.symbolic.model import derive

    sc = scenario or PRESETS["A"]
    tm = {}
    t0 = time.perf_counter()
    if models is None:
        models = (derive(master or "paper-master"), derive(slave or "paper-slave"))
    tm["derive_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    eq = loop_equations(robot_expressions(models[0]), robot_expressions(models[1]), sc, **initial)
    tm["equations_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # jitcdde orders its helpers recursively (one level per helper)
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(eq.helpers) + 10000))
    import jitcdde._jitcdde as jitcdde_module

    plain_sort = jitcdde_module.sort_helpers
    if presorted:
        jitcdde_module.sort_helpers = list
    try:
        dde = jitcdde(
            eq.f,
            helpers=eq.helpers,
            control_pars=[eq.force_par],
            delays=eq.delays,
            max_delay=eq.max_delay,
            automatic_anchor_helpers=True,
            verbose=False,
        )
    finally:
        jitcdde_module.sort_helpers = plain_sort
    tm["jitcdde_init_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    dde.compile_C(chunk_size=chunk_size)
    tm["compile_s"] = time.perf_counter() - t0
    return JitcddeLoop(dde=dde, eq=eq, scenario=sc, timings=tm)


@dataclass(frozen=True, kw_only=True, eq=False)
class JitcddeRun:
    """One integration: q_m, q_s on the output grid, integration wall time, settings."""

    t: np.ndarray
    q: np.ndarray  # columns qm1..qmn, qs1..qsn
    x_final: np.ndarray
    integrate_s: float
    rtol: float
    atol: float
    jumps: str
    landings: tuple[float, ...]
    switch_times: tuple[float, ...]  # integrator time at each change of the force parameter (= jump time unless "late")
    steps: int | None = None  # accepted steps (counted only on request)
    rejected: int | None = None  # rejected step attempts (error test or delay inside the step)
    warnings: tuple[str, ...] = ()


def _force_pieces(sc):
    """Breakpoints and the scalar profile value on each piece of the operator's force."""
    op = sc.operator
    if op.kind == "none":
        return [], [0.0]
    if op.kind == "step":
        return [op.onset], [0.0, op.amplitude]
    if op.kind == "pulse":
        return [op.onset, op.onset + op.duration], [0.0, op.amplitude, 0.0]
    raise NotImplementedError(f"operator kind {op.kind!r}: only pulse, step and none are modelled")


def propagated_times(sc, jumps, horizon):
    """First propagation of each jump b through the delays: t with t − T(t) = b (T_m and T_s)."""
    from scipy.optimize import brentq

    out = []
    for b in jumps:
        for spec in (sc.delay_master, sc.delay_slave):
            T = spec.profile()
            g = lambda s: s - float(T.value(np.array([s]))[0]) - b  # noqa: E731 - monotone, |Ṫ| < 1
            lo, hi = b, b + 2.0 + 4 * float(T.value(np.array([b]))[0])
            if g(lo) < 0 < g(hi):
                tb = brentq(g, lo, hi, xtol=1e-13)
                if tb < horizon:
                    out.append(tb)
    return out


def _land_step(dde, target):
    """Clip the steps to end on ``target``: the loop of jitcdde's own ``step_on_discontinuities``."""
    while dde.DDE.get_t() < target:
        if dde.try_single_step(min(dde.dt, target - dde.DDE.get_t())):
            dde.DDE.accept_step()
    dde.DDE.forget(dde.max_delay)


def _land_truncate(dde, target):
    """Integrate past ``target``, keep the past truncated at ``target`` and re-initiate from it."""
    dde.integrate(target)
    past = dde.get_state()
    past.truncate(target)
    dde.reset_integrator()


def integrate(
    loop: JitcddeLoop,
    *,
    rtol: float,
    atol: float | None = None,
    jumps: str = "truncate",
    propagated: bool = False,
    first_step: float | None = None,
    max_step: float | None = None,
    dt: float | None = None,
    horizon: float | None = None,
    count_steps: bool = False,
) -> JitcddeRun:
    """Integrate the loop from the rest history and return q_m, q_s on the output grid.

    Parameters
    ----------
    rtol, atol
        jitcdde's tolerances (error ≤ atol + rtol·|y|); ``atol`` defaults to rtol·1e-2, as the project does.
    jumps
        ``"truncate"``, ``"step"`` or ``"late"`` (module docstring).
    propagated
        With ``jumps="step"``: also step onto the first propagations of the force jumps.
    first_step, max_step
        Default the scenario's integrator ``h0`` and ``hmax`` (1e-4 s, 0.05 s).
    dt, horizon
        Output grid step and end (default the scenario's ``output.dt`` = 5 ms and ``horizon``).
    count_steps
        Count accepted and rejected steps (wraps ``try_single_step``; a little slower, so keep it
        out of timed runs).

    Notes
    -----
    Before t = 0 the robots rest (``constant_past`` of x₀); the derivative jump at t = 0 and at
    each force jump is handled by ``adjust_diff`` (the time-varying delays rule out
    ``step_on_discontinuities``, which needs constant delays).
    """
    if jumps not in ("truncate", "step", "late"):
        raise ValueError(f"jumps: {jumps!r}")
    sc = loop.scenario
    dde = loop.dde
    atol = rtol * 1e-2 if atol is None else atol
    first_step = sc.integrator.h0 if first_step is None else first_step
    max_step = sc.integrator.hmax if max_step is None else max_step
    dt = sc.output.dt if dt is None else dt
    horizon = sc.horizon if horizon is None else horizon
    bps, vals = _force_pieces(sc)
    bps = [b for b in bps if 0 < b < horizon]
    vals = vals[: len(bps) + 1]
    stops = [(b, v) for b, v in zip(bps, vals[1:])]
    if propagated and jumps == "step":
        stops += [(b, None) for b in propagated_times(sc, bps, horizon)]
    stops.sort(key=lambda s: s[0])
    grid = np.arange(0.0, horizon + 1e-12, dt)
    out = np.empty((grid.size, loop.eq.q_index.size))
    x0 = loop.eq.x0
    stats = {True: 0, False: 0}
    if count_steps:
        plain = dde.try_single_step

        def counted(length):
            ok = plain(length)
            stats[bool(ok)] += 1
            return ok

        dde.try_single_step = counted
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dde.purge_past()
        dde.constant_past(x0, time=0.0)
        dde.set_integration_parameters(rtol=rtol, atol=atol, first_step=first_step, max_step=max_step)
        t0 = time.perf_counter()
        dde.set_parameters(vals[0])
        dde.adjust_diff()
        out[0] = x0[loop.eq.q_index]
        k = 1
        x_final = x0
        switched = []
        for b, v in stops + [(np.inf, None)]:
            # a grid point on a jump is taken after landing on it (q is continuous), except by the old driver
            while k < grid.size and (grid[k] < b or (jumps == "late" and grid[k] <= b)):
                x_final = dde.integrate(grid[k])
                out[k] = x_final[loop.eq.q_index]
                k += 1
            if b == np.inf:
                break
            if jumps == "step":
                _land_step(dde, b)
            elif jumps == "truncate":
                _land_truncate(dde, b)
            if v is not None:
                switched.append(dde.t)
                dde.set_parameters(v)
                dde.adjust_diff()
        t_int = time.perf_counter() - t0
    if count_steps:
        del dde.try_single_step
    msgs = tuple(sorted({str(w.message).split(".")[0] for w in caught}))
    return JitcddeRun(
        t=grid,
        q=out,
        x_final=np.array(x_final, float),
        integrate_s=t_int,
        rtol=rtol,
        atol=atol,
        jumps=jumps,
        landings=tuple(b for b, _ in stops),
        switch_times=tuple(switched),
        warnings=msgs,
        steps=stats[True] if count_steps else None,
        rejected=stats[False] if count_steps else None,
    )


def benchmark(
    master=None, slave=None, *, rtols=(1e-6,), repeats: int = 3, scenario=None, jumps: str = "truncate"
) -> list[dict]:
    """One cold :func:`build`, then per rtol the median integration time of ``repeats`` runs.

    Returns one dict per rtol: ``rtol``, ``build_s`` (cold: derivation, SymEngine, jitcdde, C and
    gcc), ``integrate_s``, ``whole_s`` (= build + integration), ``states``, ``helpers``, and the
    last run's ``t`` and ``q`` (columns qm1…qmn, qs1…qsn on the output grid).
    """
    loop = build(master, slave, scenario)
    rows = []
    for rtol in rtols:
        runs = [integrate(loop, rtol=rtol, jumps=jumps) for _ in range(max(1, repeats))]
        ti = statistics.median(r.integrate_s for r in runs)
        rows.append(
            {
                "rtol": rtol,
                "build_s": loop.build_s,
                "integrate_s": ti,
                "whole_s": loop.build_s + ti,
                "states": loop.nx,
                "helpers": loop.n_helpers,
                "t": runs[-1].t,
                "q": runs[-1].q,
            }
        )
    return rows


# ----------------------------------------------------------------------------------------------
# references and errors


def max_q_error(t, q, ref_t, ref_q) -> float:
    """max over the reference grid and over the columns of |q(t) − q_ref(t)| (q linearly
    interpolated onto ``ref_t`` where the grids differ; on the same 5 ms grid it is a plain difference)."""
    t, q, ref_t, ref_q = (np.asarray(a, float) for a in (t, q, ref_t, ref_q))
    if q.shape[1] != ref_q.shape[1]:
        raise ValueError(f"q has {q.shape[1]} columns, the reference {ref_q.shape[1]}")
    if t.shape == ref_t.shape and np.allclose(t, ref_t, rtol=0, atol=1e-12):
        return float(np.abs(q - ref_q).max())
    return max(float(np.abs(np.interp(ref_t, t, q[:, i]) - ref_q[:, i]).max()) for i in range(q.shape[1]))


def jacobi_lambda_min_np(P: np.ndarray, sweeps: int = JACOBI_SWEEPS) -> float:
    """NumPy mirror of the Jacobi λ_min in the loop (same rotations, same order)."""
    A = np.array(P, float)
    p = len(A)
    for _ in range(sweeps):
        for i in range(p - 1):
            for j in range(i + 1, p):
                apq, d = A[i, j], A[j, j] - A[i, i]
                tt = 2 * apq * (1.0 if d >= 0 else -1.0) / (abs(d) + np.sqrt(d * d + 4 * apq * apq) + 1e-300)
                c = 1 / np.sqrt(1 + tt * tt)
                sn, tau = tt * c, tt * c / (1 + c)
                rows = [r for r in range(p) if r not in (i, j)]
                arp, arq = A[rows, i].copy(), A[rows, j].copy()
                A[rows, i] = A[i, rows] = arp - sn * (arq + tau * arp)
                A[rows, j] = A[j, rows] = arq + sn * (arp - tau * arq)
                A[i, i], A[j, j] = A[i, i] - tt * apq, A[j, j] + tt * apq
                A[i, j] = A[j, i] = 0.0
    return float(np.diag(A).min())


def final_P(run: JitcddeRun, loop: JitcddeLoop) -> dict:
    """P = P_d + s P₀ of both sides at the end of ``run``."""
    eq, sc = loop.eq, loop.scenario
    out = {}
    for tag, off, p, g in (("m", eq.offsets[0], eq.p_m, sc.cac.master), ("s", eq.offsets[1], eq.p_s, sc.cac.slave)):
        lay, _ = _side_layout(eq.n, p)
        o = off + lay["Pd"][0]
        P = np.zeros((p, p))
        for k, (i, j) in enumerate(_tri(p)):
            P[i, j] = P[j, i] = run.x_final[o + k]
        out[tag] = P + run.x_final[off + lay["s"][0]] * np.diag(_diag(g.P0, p, "P0"))
    return out


def engine_scenario(scenario, master_model, slave_model, *, rtol=1e-10, atol=1e-12):
    """The scenario the project's engine runs for this pair: same initial values as :func:`loop_equations`."""
    from cac_design.spec.scenario import IntegratorSpec

    n = master_model.dof
    sc = scenario
    ini = sc.initial
    repl = {}
    if len(ini.qm) != n:
        repl.update(qm=(0.0,) * n, dqm=(0.0,) * n, qs=(0.0,) * n, dqs=(0.0,) * n)
    for key, mdl in (("theta_hat_m", master_model), ("theta_hat_s", slave_model)):
        if len(getattr(ini, key)) != len(mdl.theta):
            repl[key] = tuple(THETA_HAT_FACTOR * np.asarray(mdl.theta_values, float))
    if repl:
        sc = dataclasses.replace(sc, initial=dataclasses.replace(ini, **repl))
    return dataclasses.replace(
        sc, master=master_model.spec.name, slave=slave_model.spec.name, integrator=IntegratorSpec(rtol=rtol, atol=atol)
    )


def engine_reference(scenario, master_model, slave_model, *, rtol=1e-10, atol=1e-12, cache_dir=None):
    """(t, q, seconds) from the project's engine (``cac_design.sim.simulate``) on its 5 ms grid."""
    from cac_design.codegen import build_model
    from cac_design.sim import simulate

    sc = engine_scenario(scenario, master_model, slave_model, rtol=rtol, atol=atol)
    models = (build_model(master_model.spec, cache_dir=cache_dir), build_model(slave_model.spec, cache_dir=cache_dir))
    t0 = time.perf_counter()
    r = simulate(sc, models=models, cache_dir=cache_dir)
    if r.status.value != "ok":
        raise RuntimeError(f"engine reference failed: {r.message}")
    n = master_model.dof
    cols = [f"qm{i + 1}" for i in range(n)] + [f"qs{i + 1}" for i in range(n)]
    return r.t, np.column_stack([r.column(c) for c in cols]), time.perf_counter() - t0


# ----------------------------------------------------------------------------------------------
# command line


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description="jitcdde peer of the simulator benchmark: Scenario A, proposed "
        "controller, planar n-link pairs (see the module docstring)"
    )
    ap.add_argument("--n", type=int, nargs="+", default=[2], help="numbers of links (2 = the paper's pair)")
    ap.add_argument(
        "--rtol",
        type=float,
        nargs="+",
        default=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
        help="jitcdde relative tolerances (atol = rtol·1e-2)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="integrations per rtol (the median is printed)")
    ap.add_argument("--builds", type=int, default=1, help="cold builds per n (the median is printed)")
    ap.add_argument("--ref-rtol", type=float, default=1e-10, help="rtol of the jitcdde reference (0: none)")
    ap.add_argument(
        "--engine-ref",
        action="store_true",
        help="also the project's engine at rtol 1e-10 as reference for n > 2 (always for n = 2)",
    )
    ap.add_argument(
        "--jumps",
        choices=("truncate", "step", "late"),
        default="truncate",
        help="how the force jumps are put at their exact times (module docstring)",
    )
    ap.add_argument("--propagated", action="store_true", help="with --jumps step: also land on propagated jumps")
    ap.add_argument("--chunk-size", type=int, default=100, help="jitcdde compile_C chunk_size")
    ap.add_argument(
        "--count-steps",
        action="store_true",
        help="one extra, untimed run per rtol that counts accepted and rejected steps",
    )
    ap.add_argument(
        "--presorted-helpers",
        action="store_true",
        help="skip jitcdde's O(N^2) helper sort (same generated code; build time then excludes it)",
    )
    ap.add_argument("--cache-dir", default=None, help="project code cache for the engine reference")
    a = ap.parse_args(argv)
    from cac_design.spec.scenario import PRESETS
    from cac_design.symbolic.model import derive

    sc = PRESETS["A"]
    print(
        f"Scenario A, {sc.horizon:g} s, proposed controller ({sc.cac.variant}, ideal prediction, spectral norm); "
        f"jitcdde, force jumps: {a.jumps}{' + propagated' if a.propagated else ''}; atol = rtol·1e-2"
    )
    for n in a.n:
        ms, ss = planar_pair(n)
        t0 = time.perf_counter()
        models = (derive(ms), derive(ss))
        t_derive = time.perf_counter() - t0
        builds = []
        for _ in range(max(1, a.builds)):
            lp = build(models=models, scenario=sc, chunk_size=a.chunk_size, presorted=a.presorted_helpers)
            lp.timings["derive_s"] = t_derive
            builds.append(lp)
        loop = builds[-1]
        tb = {k: statistics.median(b.timings[k] for b in builds) for k in loop.timings}
        b_s = sum(tb.values())
        print(
            f"\nn = {n}: {models[0].spec.name} / {models[1].spec.name}, p = {loop.eq.p_m}/{loop.eq.p_s}, "
            f"states {loop.nx}, helpers {loop.n_helpers}, theta_hat: "
            f"{'presets' if n == 2 else f'{THETA_HAT_FACTOR:g}·theta_true'}"
        )
        skipped = ", jitcdde's helper sort skipped" if a.presorted_helpers else ""
        print(
            f"  build (cold, median of {len(builds)}{skipped}): "
            + ", ".join(f"{k[:-2]} {v:.2f} s" for k, v in tb.items())
            + f"; total {b_s:.2f} s; peak RSS of this process so far {_peak_mb():.0f} MB (the compiler apart)"
        )
        refs = {}
        if a.ref_rtol > 0:
            exact = "truncate" if a.jumps == "late" else a.jumps  # the reference always switches on time
            r = integrate(loop, rtol=a.ref_rtol, jumps=exact, propagated=a.propagated)
            refs[f"jitcdde {a.ref_rtol:g}"] = (r.t, r.q)
            print(f"  reference jitcdde rtol {a.ref_rtol:g}: {r.integrate_s:.1f} s")
            for tag, P in final_P(r, loop).items():
                lm = np.linalg.eigvalsh(P)
                print(
                    f"  P_{tag}(end): eigenvalues {lm[0]:.3g} … {lm[-1]:.3g}; λ_min by {JACOBI_SWEEPS} "
                    "Jacobi sweeps "
                    f"off LAPACK by {abs(jacobi_lambda_min_np(P) - lm[0]) / lm[0]:.1e} (relative)"
                )
        if n == 2 or a.engine_ref:
            et, eq_, es = engine_reference(sc, *models, cache_dir=a.cache_dir)
            refs["engine 1e-10"] = (et, eq_)
            print(f"  reference engine (RODAS4) rtol 1e-10: {es:.1f} s (build included when not cached)")
        if len(refs) == 2:
            (ka, ra), (kb, rb) = refs.items()
            print(f"  references agree: max|q_{ka} − q_{kb}| = {max_q_error(*ra, *rb):.2e}")
        head = f"  {'rtol':>6s} {'build s':>8s} {'integr. s':>10s} {'whole s':>8s} {'x real':>7s} {'states':>6s}"
        head += f" {'steps':>8s} {'rejected':>8s}" if a.count_steps else ""
        head += "".join(f" {'err ' + k:>18s}" for k in refs)
        print(head)
        for rtol in a.rtol:
            runs = [
                integrate(loop, rtol=rtol, jumps=a.jumps, propagated=a.propagated) for _ in range(max(1, a.repeats))
            ]
            ti = statistics.median(r.integrate_s for r in runs)
            errs = [max_q_error(runs[-1].t, runs[-1].q, *ref) for ref in refs.values()]
            line = f"  {rtol:6.0e} {b_s:8.2f} {ti:10.3f} {b_s + ti:8.2f} {sc.horizon / ti:7.1f} {loop.nx:6d}"
            if a.count_steps:
                c = integrate(loop, rtol=rtol, jumps=a.jumps, propagated=a.propagated, count_steps=True)
                line += f" {c.steps:8d} {c.rejected:8d}"
            line += "".join(f" {e:18.2e}" for e in errs)
            print(line, flush=True)
            r = runs[-1]
            jumps = [b for b in r.landings if b in _force_pieces(sc)[0]]
            late = [s - b for s, b in zip(r.switch_times, jumps)]
            if any(abs(d) > 1e-12 for d in late):
                print("    force switched late by " + ", ".join(f"{1e3 * d:.2f} ms" for d in late))
            for w in r.warnings:
                print(f"    jitcdde warning: {w}")
    print(
        "\nintegration: median of --repeats runs on the compiled loop (past reset, x0, adjust_diff, "
        "integrate to the horizon on the output grid); whole = build + integration"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

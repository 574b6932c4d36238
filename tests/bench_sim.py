"""Benchmark: Scenario A, 20 s, proposed controller — RODAS4 (compiled C) vs SciPy BDF vs jitcdde.

Run:  python tests/bench_sim.py [--repeats 5] [--cache-dir DIR] [--skip-scipy] [--skip-jitcdde]

Prints medians over ``--repeats`` runs.  "integrate" is the integration loop only (code generation
and compilation are done once before timing and cached on disk by a configuration hash);
"simulate" is the whole library call (loop, integration, outputs on the grids, Delta_J; no file
writing); "x real time" = 20 s / integrate.  The q error is max |q(t) − q_ref(t)| on the 5 ms output
grid against RODAS4 at rtol 1e-10.  jitcdde (optional, ``pip install jitcdde``) integrates the
same loop written in SymEngine (see ``_jitcdde_loop``); it is skipped if not installed.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from cac_design.codegen import build_model
from cac_design.sim import simulate
from cac_design.spec.scenario import PRESETS, IntegratorSpec

QCOLS = ("qm1", "qm2", "qs1", "qs2")


def qerr_grid(t, q, ref):
    return max(float(np.abs(np.interp(ref.t, t, q[:, i]) - ref.column(c)).max()) for i, c in enumerate(QCOLS))


def bench_cac(A, models, rtol, repeats, cache_dir, method="rodas4"):
    sc = dataclasses.replace(A, integrator=IntegratorSpec(method=method, rtol=rtol, atol=rtol * 1e-2))
    simulate(sc, models=models, cache_dir=cache_dir)  # warm-up: compile (cached) and loop construction
    ti, tt, r = [], [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = simulate(sc, models=models, cache_dir=cache_dir)
        tt.append(time.perf_counter() - t0)
        ti.append(r.summary["timing"]["integration_s"])
    return r, statistics.median(ti), statistics.median(tt)


# ----------------------------------------------------------------------------------------------
# jitcdde version of the same loop (paper robots; printed variant, ideal prediction, spectral norm)

def _jitcdde_loop(A):
    import symengine as se
    from jitcdde import t, y

    G0 = 9.81
    helpers = []
    cnt = [0]

    def H(expr):
        cnt[0] += 1
        s = se.Symbol(f"h{cnt[0]}")
        helpers.append((s, expr))
        return s

    ths = se.symbols("T1:6")

    def dyn(th, q, dq):
        c2, s2 = se.cos(q[1]), se.sin(q[1])
        M = se.Matrix([[th[0] + 2 * th[1] * c2, th[2] + th[1] * c2], [th[2] + th[1] * c2, th[2]]])
        C = th[1] * s2 * se.Matrix([[-dq[1], -(dq[0] + dq[1])], [dq[0], 0]])
        G = G0 * se.Matrix([th[3] * se.cos(q[0] + q[1]) + th[4] * se.cos(q[0]), th[3] * se.cos(q[0] + q[1])])
        return M, C, G

    def regressor(q, dq, a, b, sign_g):
        M, C, G = dyn(ths, q, dq)
        e = M * se.Matrix(a) + C * se.Matrix(b) + sign_g * G
        return se.Matrix([[se.diff(e[i], ths[j]) for j in range(5)] for i in range(2)])

    def jac(q):
        l1, l2 = 0.5, 0.3
        return se.Matrix([[-l1 * se.sin(q[0]) - l2 * se.sin(q[0] + q[1]), -l2 * se.sin(q[0] + q[1])],
                          [l1 * se.cos(q[0]) + l2 * se.cos(q[0] + q[1]), l2 * se.cos(q[0] + q[1])]])

    def lam_min(P):
        a = [[P[i, j] for j in range(5)] for i in range(5)]
        for _ in range(6):
            for p_ in range(4):
                for q_ in range(p_ + 1, 5):
                    apq, d = a[p_][q_], H(a[q_][q_] - a[p_][p_])
                    tt = H(2 * apq * d / (se.Abs(d) * (se.Abs(d) + se.sqrt(d * d + 4 * apq * apq)) + 1e-300))
                    c = H(1 / se.sqrt(1 + tt * tt))
                    sn = H(tt * c)
                    tau = H(sn / (1 + c))
                    app, aqq = H(a[p_][p_] - tt * apq), H(a[q_][q_] + tt * apq)
                    for r in range(5):
                        if r in (p_, q_):
                            continue
                        arp, arq = a[r][p_], a[r][q_]
                        a[r][p_] = a[p_][r] = H(arp - sn * (arq + tau * arp))
                        a[r][q_] = a[q_][r] = H(arq + sn * (arp - tau * arq))
                    a[p_][p_], a[q_][q_] = app, aqq
                    a[p_][q_] = a[q_][p_] = 0
        m = a[0][0]
        for k in range(1, 5):
            m = H((m + a[k][k] - se.Abs(m - a[k][k])) / 2)
        return m

    Tm = 0.3 + 0.2 * se.sin(2 * t) + 0.1 * se.sin(5 * t)
    Ts = 0.8 + 0.3 * se.sin(1.5 * t) + 0.1 * se.sin(5 * t)
    Fh = se.Symbol("Fh")
    th_true = {"m": [0.63, 0.1125, 0.0675, 0.225, 1.125], "s": [1.135, 0.225, 0.135, 0.45, 2.0]}
    nside = 30
    tri = [(i, j) for i in range(5) for j in range(i, 5)]
    f = []
    for side, off, roff, T in (("m", 0, nside, Ts), ("s", nside, 0, Tm)):
        q = [y(off + i) for i in range(2)]
        dq = [y(off + 2 + i) for i in range(2)]
        th = se.Matrix([y(off + 4 + i) for i in range(5)])
        z = se.Matrix([y(off + 9 + i) for i in range(5)])
        pd = [y(off + 14 + k) for k in range(15)]
        s_ = y(off + 29)
        qr = [y(roff + i, t - T) for i in range(2)]
        dqr = [y(roff + 2 + i, t - T) for i in range(2)]
        lam, K = 0.5, 100.0
        e = [q[i] - qr[i] for i in range(2)]
        ev = [dq[i] - dqr[i] for i in range(2)]
        eta = se.Matrix([H(dq[i] + lam * e[i]) for i in range(2)])
        Y = regressor(q, dq, [lam * v for v in ev], [lam * v for v in e], -1)
        Y = se.Matrix([[H(Y[i, j]) for j in range(5)] for i in range(2)])
        tau = -(Y * th) - K * eta
        tau = se.Matrix([H(tau[i]) for i in range(2)])
        F = jac(q).T * se.Matrix([0, Fh]) if side == "m" else se.Matrix([0, 0])
        M, C, G = dyn([se.Float(v) for v in th_true[side]], q, dq)
        rhs = tau + F - C * se.Matrix(dq) - G
        det = H(M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0])
        ddq = [H((M[1, 1] * rhs[0] - M[0, 1] * rhs[1]) / det), H((M[0, 0] * rhs[1] - M[1, 0] * rhs[0]) / det)]
        Yo = regressor(q, dq, ddq, dq, 1)
        Yo = se.Matrix([[H(Yo[i, j]) for j in range(5)] for i in range(2)])
        eo = (tau + F) - Yo * th
        P = se.zeros(5, 5)
        for k, (i, j) in enumerate(tri):
            P[i, j] = P[j, i] = pd[k] + (s_ if i == j else 0)
        mu = H(1.0 * (1 - 0.1 / lam_min(P)))
        Yte = Y.T * eta
        nrm = se.sqrt(sum(Yte[i] ** 2 for i in range(5)) + 1e-20) - 1e-10
        xi = H(1.0 * nrm / 0.1)
        thdot = Yte + (xi + 1.0) * z
        thdot = se.Matrix([H(thdot[i]) for i in range(5)])
        zdot = -mu * z + Yo.T * eo - P * thdot
        Pdd = -mu * se.Matrix(5, 5, [0] * 25) + Yo.T * Yo
        f += list(dq) + list(ddq) + list(thdot) + list(zdot)
        f += [-mu * pd[k] + Pdd[i, j] for k, (i, j) in enumerate(tri)] + [-mu * s_]
    return f, helpers, Fh


def run_jitcdde(A, *, rtol=1e-6, repeats=1):
    """Integrate the loop with jitcdde; returns the median integration time, setup + integration time of the
    first run (SymEngine → C → gcc), the q trajectory on a 5 ms grid; jitcdde reports no step count (-1)."""
    from jitcdde import jitcdde

    import sys

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 200000))  # jitcdde sorts thousands of helpers recursively
    t0 = time.perf_counter()
    f, helpers, Fh = _jitcdde_loop(A)
    dde = jitcdde(f, helpers=helpers, control_pars=[Fh], max_delay=1.3, verbose=False)
    dde.compile_C(do_cse=False, chunk_size=200)
    x0 = np.zeros(60)
    x0[4:9] = A.initial.theta_hat_m
    x0[34:39] = A.initial.theta_hat_s
    x0[29] = x0[59] = 1.0
    t_setup = time.perf_counter() - t0
    grid = np.arange(0.0, 20.0 + 1e-12, 0.005)
    out = np.zeros((grid.size, 4))
    on, off = A.operator.onset, A.operator.onset + A.operator.duration
    pieces = ((0.0, on, 0.0), (on, off, A.operator.amplitude), (off, 20.0, 0.0))
    times = []
    for rep in range(repeats):
        if rep:
            dde.purge_past()
        dde.constant_past(x0, time=0.0)
        dde.set_integration_parameters(rtol=rtol, atol=rtol * 1e-2, first_step=1e-4, max_step=0.05, min_step=1e-12)
        t1 = time.perf_counter()
        out[0] = x0[[0, 1, 30, 31]]
        for a, b, amp in pieces:  # the force jumps: new parameter, then jitcdde's discontinuity treatment
            dde.set_parameters(amp)
            dde.adjust_diff()
            for k in np.where((grid > a) & (grid <= b + 1e-12))[0]:
                out[k] = dde.integrate(grid[k])[[0, 1, 30, 31]]
        times.append(time.perf_counter() - t1)
    return {"integrate_s": statistics.median(times), "total_s": t_setup + times[0], "t": grid, "q": out, "steps": -1}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--skip-scipy", action="store_true")
    ap.add_argument("--skip-jitcdde", action="store_true")
    a = ap.parse_args()
    A = PRESETS["A"]
    models = (build_model("paper-master"), build_model("paper-slave"))
    ref = simulate(dataclasses.replace(A, integrator=IntegratorSpec(rtol=1e-10, atol=1e-12)), models=models,
                   cache_dir=a.cache_dir)
    rows = []
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6):
        r, ti, tt = bench_cac(A, models, rtol, a.repeats, a.cache_dir)
        q = np.column_stack([r.column(c) for c in QCOLS])
        rows.append((f"RODAS4, compiled C", rtol, ti, tt, r.summary["integrator"]["steps"], qerr_grid(r.t, q, ref)))
    if not a.skip_scipy:
        for rtol in (1e-5, 1e-6, 1e-7):
            r, ti, tt = bench_cac(A, models, rtol, 1, a.cache_dir, method="scipy-bdf")
            q = np.column_stack([r.column(c) for c in QCOLS])
            rows.append(("SciPy BDF + dense history", rtol, ti, tt, r.summary["integrator"]["steps"],
                         qerr_grid(r.t, q, ref)))
    if not a.skip_jitcdde:
        try:
            import jitcdde  # noqa: F401  (optional; never a dependency of cac-design)
        except ImportError:
            print("jitcdde not installed: skipped")
        else:
            for rtol in (1e-4, 1e-6):
                res = run_jitcdde(A, rtol=rtol, repeats=max(1, a.repeats // 2))
                rows.append(("jitcdde (explicit RK 3(2))", rtol, res["integrate_s"], res["total_s"], res["steps"],
                             qerr_grid(res["t"], res["q"], ref)))
    print("Scenario A, 20 s simulated, proposed controller (printed variant, ideal prediction, spectral norm)")
    print(f"q error: max over the 5 ms grid against RODAS4 at rtol 1e-10 ({ref.summary['integrator']['steps']} steps)")
    print(f"{'method':30s} {'rtol':>6s} {'integrate s':>12s} {'simulate s':>11s} {'x real time':>12s} "
          f"{'steps':>7s} {'max|q err|':>11s}")
    for name, rtol, ti, tt, steps, e in rows:
        print(f"{name:30s} {rtol:6.0e} {ti:12.3f} {tt:11.3f} {20.0 / ti:12.1f} {steps:7d} {e:11.2e}")


if __name__ == "__main__":
    main()

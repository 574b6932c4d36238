"""Units of the simulator: λ_min iteration vs LAPACK, RODAS4 order, dense history with T shorter than a step, delays."""

import casadi as ca
import numpy as np
import pytest

from cac_design.errors import InputError
from cac_design.sim import delays, rodas
from cac_design.sim.history import DenseHistory
from cac_design.sim.symlinalg import (inv_norm, jacobi_eig_min, lambda_min_grad_packed, pack_sym_np,
                                      unpack_sym)


@pytest.fixture(scope="module")
def lmin_fun():
    v = ca.SX.sym("v", 15)
    A = unpack_sym(v, 5)
    lm, vec = jacobi_eig_min(A, 5)
    lm_only, _ = jacobi_eig_min(A, 5, vectors=False)
    return ca.Function("f", [v], [lm, vec, lambda_min_grad_packed(vec, 5), lm_only, inv_norm(A, 5, "frobenius")])


@pytest.mark.parametrize("kind", ["equal", "diagonal", "spread", "triple", "near-double"])
def test_lambda_min_against_lapack(lmin_fun, kind):
    rng = np.random.default_rng(1)
    for _ in range(60):
        b = rng.uniform(0.1, 2)
        ev = {"equal": np.full(5, b), "diagonal": rng.uniform(0.1, 3, 5), "spread": 10 ** rng.uniform(-1, 4, 5),
              "triple": np.r_[b, b, b, 10 ** rng.uniform(0, 4, 2)],
              "near-double": np.r_[b, b * (1 + 1e-6), 10 ** rng.uniform(0, 4, 3)]}[kind]
        Q = np.eye(5) if kind == "diagonal" else np.linalg.qr(rng.normal(size=(5, 5)))[0]
        M = (Q * ev) @ Q.T
        M = (M + M.T) / 2
        val, vec, grad, val2, fro = (np.array(r).ravel() for r in lmin_fun(pack_sym_np(M)))
        w = np.linalg.eigvalsh(M)
        # backward-stable accuracy: |error| <= few eps * ||M||
        assert abs(val[0] - w[0]) <= 50 * np.finfo(float).eps * w[-1]
        assert val2[0] == val[0]
        assert np.linalg.norm(M @ vec - val[0] * vec) <= 50 * np.finfo(float).eps * w[-1]
        assert np.linalg.norm(vec) == pytest.approx(1.0, abs=1e-12)
        assert fro[0] == pytest.approx(np.linalg.norm(np.linalg.inv(M)), rel=1e-10)
        if w[1] - w[0] > 1e-3 * w[0]:  # simple eigenvalue: the analytic gradient equals a finite difference
            k = 3
            e = np.zeros(15)
            e[k] = 1e-4 * min(w[0], w[1] - w[0])
            fd = (np.linalg.eigvalsh(unpack_sym_np_(pack_sym_np(M) + e))[0]
                  - np.linalg.eigvalsh(unpack_sym_np_(pack_sym_np(M) - e))[0]) / (2 * e[k])
            assert grad[k] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def unpack_sym_np_(v):
    from cac_design.sim.symlinalg import unpack_sym_np

    return unpack_sym_np(v, 5)


def test_rodas4_is_fourth_order():
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    st = rodas.build_step(x, u, ca.vertcat(x[1], -ca.sin(x[0]) + 0.3 * ca.cos(u[0])))

    def run(N, T=2.0):
        h, xx, t = T / N, np.array([1.0, 0.0]), 0.0
        for _ in range(N):
            xx = np.array(st(xx, h, (t + rodas.C * h)[None, :], np.array([1.0]), 1e-6, 1e-9)[0]).ravel()
            t += h
        return xx

    ref = run(4000)
    e = [np.abs(run(N) - ref).max() for N in (20, 40, 80)]
    rates = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all(rates > 3.8)


def test_history_uses_current_step_when_delay_shorter_than_step():
    hist = DenseHistory(np.array([0.0]))
    # accepted step [0, 0.1] of x = t exactly: x0 = 0, x1 = 0.1, c3 = c4 = 0
    hist.append(0.0, 0.1, np.array([0.0]), np.array([0.1]), np.array([0.0]), np.array([0.0]))
    # provisional step [0.1, 0.3] of x = t^2-like polynomial
    x0, x1, c3, c4 = np.array([0.1]), np.array([0.5]), np.array([0.2]), np.array([0.05])
    hist.set_provisional((0.1, 0.2, x0, x1, c3, c4))
    tau = np.array([-0.5, 0.05, 0.1 + 0.2 * 0.3])  # before 0, in the accepted step, inside the current step
    v, d = hist.query(tau, np.array([0]))
    assert v[0, 0] == 0.0 and d[0, 0] == 0.0
    assert v[1, 0] == pytest.approx(0.05)
    assert d[1, 0] == pytest.approx(1.0)
    assert v[2, 0] == pytest.approx(rodas.dense_eval(x0, x1, c3, c4, 0.3)[0])
    hist.set_provisional(None)  # without it: extrapolation of the last accepted step
    v, _ = hist.query(np.array([0.16]), np.array([0]))
    assert v[0, 0] == pytest.approx(0.16)


def test_paper_delay_bounds():
    bm = delays.paper_master().check(20.0, "delay_master")
    bs = delays.paper_slave().check(20.0, "delay_slave")
    assert bm.d == pytest.approx(0.9, abs=1e-9) and bs.d == pytest.approx(0.95, abs=1e-9)
    assert bm.h < 0.6 and bm.h == pytest.approx(0.5925551994, abs=1e-8)
    assert bm.t_min == pytest.approx(0.0074448, abs=1e-6)  # the ~7 ms dip near t = 8.5 s
    t = np.linspace(0, 20, 400001)
    assert bs.h == pytest.approx(delays.paper_slave().value(t).max(), abs=1e-9)


def test_recorded_delay_and_assumption_1(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("t,T\n0,0.1\n1,0.3\n2,0.2\n3,0.25\n")
    d = delays.load_delay_csv(f)
    b = d.check(3.0, "delay_master")
    tt = np.linspace(0, 3, 300001)
    assert b.d == pytest.approx(np.abs(d.rate(tt)).max(), rel=1e-6)
    assert b.h == pytest.approx(0.3)
    g = tmp_path / "g.csv"
    g.write_text("0,0.1\n0.1,0.3\n")  # slope 2 > 1
    with pytest.raises(InputError, match="d < 1"):
        delays.load_delay_csv(g).check(1.0, "delay_master")


def test_fast_history_path_matches_generic():
    rng = np.random.default_rng(5)
    nx = 6
    tx = np.array([4, 1, 2])
    hist = DenseHistory(rng.normal(size=nx), tx=tx)
    t = 0.0
    for _ in range(30):
        h = rng.uniform(0.01, 0.1)
        hist.append(t, h, rng.normal(size=nx), rng.normal(size=nx), rng.normal(size=nx), rng.normal(size=nx))
        t += h
    tau = np.concatenate([rng.uniform(-0.5, t + 0.05, 40), [0.0, t, t + 0.01]])
    for prov in (None, (t, 0.05, *[rng.normal(size=nx) for _ in range(4)])):
        hist.set_provisional(prov)
        v1, d1 = hist.query_tx(tau)
        v2, d2 = hist.query(tau, tx)
        np.testing.assert_allclose(v1, v2, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(d1, d2, rtol=1e-13, atol=1e-13)

"""Units of the simulator: the engine's forgetting factor against LAPACK, the block structure the engine relies on,
signals against the profiles they encode, the dense history with T shorter than a step, delay bounds."""

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from cac_design.codegen import build_model
from cac_design.codegen.compiler import have_compiler
from cac_design.errors import InputError
from cac_design.sim.blocks import AuxLayout, BlockStructure, ParamBuilder, build_libraries, kernels
from cac_design.sim.controllers import ProposedController, pack_sym_np, tri_indices, unpack_sym_np
from cac_design.sim.engine_py import forgetting_factor
from cac_design.sim.history import DenseHistory, dense_eval
from cac_design.sim.system import BlockInstance, DelaySystem
from cac_design.spec import delays, forces

needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler")


def _aux_block(p: int, compiled: bool):
    """A block whose tail is (P_d, s) and whose core is a dummy state: exposes the engine's mu(x)."""
    nt = p * (p + 1) // 2
    y = ca.SX.sym("y", 1)
    w = ca.SX.sym("w", nt + 1)
    pb = ParamBuilder("t")
    mu0, kap, P0 = pb.add("mu0"), pb.add("kappa0"), pb.add("P0", p)
    mu = ca.SX.sym("mu")
    x = ca.vertcat(y, w)
    lay = pb.layout()
    bs = BlockStructure(
        key=("aux-test", p),
        x=x,
        u=ca.SX(0, 1),
        p=pb.vector(),
        aux=mu,
        xdot=ca.vertcat(-y + 0 * (mu0 + kap + ca.sum1(P0)), -mu * w),
        ny=1,
        aux_layout=AuxLayout(
            p=p,
            pd_offset=1,
            s_index=1 + nt,
            par_mu0=lay.index("mu0"),
            par_kappa0=lay.index("kappa0"),
            par_P0=lay.index("P0"),
        ),
        params=lay,
        state_names=tuple(f"x{i}" for i in range(x.numel())),
    )
    (lib,) = build_libraries([(bs.key, lambda: bs, "aux test")], compiled=compiled)
    return lib, lay


def _spd(rng, p, kind):
    b = rng.uniform(0.1, 2)
    ev = {
        "equal": np.full(p, b),
        "diagonal": rng.uniform(0.1, 3, p),
        "spread": 10 ** rng.uniform(-1, 4, p),
        "triple": np.r_[b, b, b, 10 ** rng.uniform(0, 4, p - 3)],
        "near-double": np.r_[b, b * (1 + 1e-6), 10 ** rng.uniform(0, 4, p - 2)],
    }[kind]
    Q = np.eye(p) if kind == "diagonal" else np.linalg.qr(rng.normal(size=(p, p)))[0]
    M = (Q * ev) @ Q.T
    return (M + M.T) / 2


@needs_cc
@pytest.mark.parametrize("p", [5, 27])
@pytest.mark.parametrize("kind", ["equal", "diagonal", "spread", "triple", "near-double"])
@pytest.mark.parametrize("norm", ["spectral", "frobenius"])
def test_engine_forgetting_factor_against_lapack(p, kind, norm):
    from cac_design.sim.engine_c import CEngine
    from cac_design.sim.tableau import RODAS4, StepControl

    lib, lay = _aux_block(p, compiled=True)
    rng = np.random.default_rng(p)
    P0 = rng.uniform(0.2, 1.0, p)
    par = lay.pack({"mu0": 1.3, "kappa0": 0.1, "P0": P0})
    nx = 1 + p * (p + 1) // 2 + 1
    blk = BlockInstance(name="t", lib=lib, par=par, x0=np.zeros(nx), slots=(), aux_kind=norm)
    eng = CEngine(
        DelaySystem(blocks=(blk,)),
        RODAS4,
        StepControl(),
        rtol=1e-6,
        atol=1e-8,
        h0=1e-3,
        hmax=1.0,
        t_end=1.0,
        max_steps=10,
    )
    layout = {
        "p": p,
        "pd_offset": 1,
        "s_index": nx - 1,
        "par_mu0": lay.index("mu0"),
        "par_kappa0": lay.index("kappa0"),
        "par_P0": lay.index("P0"),
    }
    eps = np.finfo(float).eps
    for _ in range(8):
        M = _spd(rng, p, kind)
        s = rng.uniform(0.0, 0.5)
        x = np.r_[0.3, pack_sym_np(M - s * np.diag(P0)), s]  # P = unpack(P_d) + s diag(P0) = M
        mu, g = eng.aux(0, x)
        mu_np, g_np = forgetting_factor(x, par, layout, norm, grad=True)
        w = np.linalg.eigvalsh(M)
        nrm = 1 / w[0] if norm == "spectral" else np.linalg.norm(np.linalg.inv(M))
        assert mu == pytest.approx(1.3 * (1 - 0.1 * nrm), rel=1e-12, abs=200 * eps * nrm * (w[-1] / w[0]))
        assert mu == pytest.approx(mu_np, rel=1e-10, abs=1e-10 * abs(nrm))
        if norm == "frobenius" or w[1] - w[0] > 1e-3 * w[0]:  # the gradient exists (simple eigenvalue)
            np.testing.assert_allclose(g, g_np, rtol=1e-7, atol=1e-9 * np.abs(g_np).max())
            k = 1 + 3  # a finite difference in one packed entry of P_d
            h = 1e-4 * min(w[0], w[1] - w[0] if norm == "spectral" else w[0])  # above the rounding noise of λ (ε‖P‖)
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            fd = (eng.aux(0, xp)[0] - eng.aux(0, xm)[0]) / (2 * h)
            # the difference quotient's own error: rounding of mu (relative ~ eps cond(P) of its kappa-term) / h
            noise = 100 * eps * (w[-1] / w[0]) * 1.3 * 0.1 * nrm / h
            assert g[k] == pytest.approx(fd, rel=1e-5, abs=noise + 1e-8 * abs(g).max())
        else:  # degenerate λ_min: any unit vector of its eigenspace; the gradient is then v vᵀ-shaped
            G = unpack_sym_np(g[1:-1], p)
            G[np.triu_indices(p, 1)] /= 2
            G = np.triu(G) + np.triu(G, 1).T
            c = 1.3 * 0.1 / w[0] ** 2
            assert np.trace(G) == pytest.approx(c, rel=1e-6)  # ∂λ/∂P = v vᵀ has trace 1
    eng.close()


def test_gram_tail_is_what_the_engine_assumes():
    # the compiled engine forms ∂ẇ/∂y from G and dG/dy (pack(GᵀdG + dGᵀG)); check it against AD of the
    # whole right-hand side at random states of the paper robot's proposed-controller block
    mf = build_model("paper-master")
    for variant, prediction in (("printed", "ideal"), ("exact", "filtered")):
        bs = ProposedController(variant=variant, prediction=prediction).build_side(mf, "m")
        funs, meta = kernels(bs)
        jfull = ca.Function("jf", [bs.x, bs.u, bs.p, bs.aux], [ca.jacobian(bs.xdot, bs.x)])
        rng = np.random.default_rng(2)
        ny, nx, p = meta["ny"], meta["nx"], mf.n_params
        for _ in range(3):
            x, u, par = rng.normal(size=nx), rng.normal(size=meta["nu"]), rng.uniform(0.2, 2, meta["np"])
            J = np.array(jfull(x, u, par, 0.4))
            out = funs["jac"](x, u, par, 0.4, np.zeros(meta["nu"]))
            G = np.array(out[6]).reshape(meta["pg"], meta["ng"]).T
            col, row = meta["dg"]
            dGv = np.array(out[7]).ravel()
            Jwy = np.zeros((nx - ny, ny))
            for c in range(ny):
                dGc = np.zeros(meta["ng"] * meta["pg"])
                dGc[row[col[c] : col[c + 1]]] = dGv[col[c] : col[c + 1]]
                H = G.T @ dGc.reshape(meta["pg"], meta["ng"]).T
                Jwy[:-1, c] = [H[a, b] + H[b, a] for a, b in tri_indices(p)]
            np.testing.assert_allclose(Jwy, J[ny:, :ny], rtol=1e-12, atol=1e-12 * np.abs(J).max())
            dww = J[ny:, ny:]
            assert np.allclose(dww, np.diag(np.diag(dww)))  # diagonal tail, as the engine requires


def test_sinusoid_signal_is_the_closed_form():
    d = delays.paper_master()
    t = np.linspace(-1, 25, 1001)
    np.testing.assert_allclose(d.value(t), 0.3 + 0.2 * np.sin(2 * t) + 0.1 * np.sin(5 * t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(d.rate(t), 0.4 * np.cos(2 * t) + 0.5 * np.cos(5 * t), rtol=0, atol=1e-14)
    np.testing.assert_allclose(d.rate2(t), -0.8 * np.sin(2 * t) - 2.5 * np.sin(5 * t), rtol=0, atol=1e-14)
    # the value alone is the same arithmetic as the value of (s, ṡ, s̈), on several pieces with sinusoids too
    sig = forces.SineForce(amplitude=3.0, frequency=0.5, phase=0.2, onset=1.0).signal()
    for sg in (d.signal(), sig):
        assert np.array_equal(sg.value(t), sg.eval(t)[0]) and np.array_equal(sg.value(t, ref=t), sg.eval(t, t)[0])


def test_force_pieces_follow_the_step_midpoint():
    f = forces.PulseForce(amplitude=100.0, onset=2.0, duration=4.0)
    # a step ending exactly on the onset uses the left limit; grids are right-continuous
    assert f.scalar(np.array([2.0]), ref=1.9)[0] == 0.0
    assert f.scalar(np.array([2.0]))[0] == 100.0
    assert f.scalar(np.array([6.0]), ref=5.99)[0] == 100.0 and f.scalar(np.array([6.0]))[0] == 0.0
    s = forces.SineForce(amplitude=3.0, frequency=0.5, phase=0.2, onset=1.0)
    t = np.linspace(0, 5, 101)
    np.testing.assert_allclose(s.scalar(t), np.where(t >= 1, 3 * np.sin(np.pi * (t - 1) + 0.2), 0.0), atol=1e-15)
    r = forces.RampForce(amplitude=10.0, onset=1.0, rise_time=2.0)
    np.testing.assert_allclose(r.scalar(t), np.clip((t - 1) * 5.0, 0, 10), atol=1e-14)


def test_recorded_traces_are_pchip(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("t,T\n0,0.1\n1,0.3\n2,0.2\n3,0.25\n")
    d = delays.load_delay_csv(f)
    pp = PchipInterpolator([0, 1, 2, 3], [0.1, 0.3, 0.2, 0.25])
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(d.value(t), pp(t), atol=1e-15)
    np.testing.assert_allclose(d.rate(t[1:-1]), pp.derivative()(t[1:-1]), atol=1e-13)
    assert d.value(np.array([-1.0, 5.0])).tolist() == [0.1, 0.25] and d.rate(np.array([5.0]))[0] == 0.0
    b = d.check(3.0, "delay_master")
    tt = np.linspace(0, 3, 300001)
    assert b.d == pytest.approx(np.abs(d.rate(tt)).max(), rel=1e-6)
    assert b.h == pytest.approx(0.3)
    g = tmp_path / "g.csv"
    g.write_text("0,0.1\n0.1,0.3\n")  # slope 2 > 1
    with pytest.raises(InputError, match="d < 1"):
        delays.load_delay_csv(g).check(1.0, "delay_master")
    ff = tmp_path / "f.csv"
    ff.write_text("t,F\n1,0\n2,5\n3,0\n")
    fr = forces.load_force_csv(ff)
    assert fr.scalar(np.array([0.5, 3.5]), ref=None).tolist() == [0.0, 0.0]
    assert fr.scalar(np.array([2.0]))[0] == pytest.approx(5.0)


def test_history_uses_current_step_when_delay_shorter_than_step():
    hist = DenseHistory(np.array([0.0]))
    # accepted step [0, 0.1] of x = t exactly: x0 = 0, x1 = 0.1, c3 = c4 = 0
    hist.append(0.0, 0.1, np.array([[0.0], [0.1], [0.0], [0.0]]))
    # provisional step [0.1, 0.3]
    c = np.array([[0.1], [0.5], [0.2], [0.05]])
    hist.prov = (0.1, 0.2, c)
    tau = np.array([-0.5, 0.05, 0.1 + 0.2 * 0.3])  # before 0, in the accepted step, inside the current step
    v, d = hist.query(tau, np.array([0]))
    assert v[0, 0] == 0.0 and d[0, 0] == 0.0
    assert v[1, 0] == pytest.approx(0.05)
    assert d[1, 0] == pytest.approx(1.0)
    assert v[2, 0] == pytest.approx(dense_eval(c[0], c[1], c[2], c[3], 0.3)[0])
    hist.prov = None  # without it: extrapolation of the last accepted step
    v, _ = hist.query(np.array([0.16]), np.array([0]))
    assert v[0, 0] == pytest.approx(0.16)


@pytest.mark.parametrize("idx", [None, [2], [0, 1, 2, 3], list(range(3, 17)), [5, 1, 9], list(range(20))])
def test_history_gathers_every_component_set_alike(idx):
    """Every way of gathering coefficients (all, a few copied once, a contiguous range, any set) gives each
    component the value and rate of its own step's polynomial, bit for bit, and the rest state before t = 0."""
    rng = np.random.default_rng(3)
    nx, n = 20, 50
    rest = rng.standard_normal(nx)
    hist = DenseHistory(rest, capacity=4)
    t0 = np.r_[0.0, np.cumsum(rng.uniform(0.01, 0.05, n - 1))]
    h = np.r_[np.diff(t0), 0.03]
    coef = rng.standard_normal((n, 4, nx))
    for k in range(n):
        hist.append(t0[k], h[k], coef[k])
    tau = np.r_[rng.uniform(0.0, t0[-1] + h[-1], 400), t0[7], t0[-1] + 2 * h[-1]]
    cols = np.arange(nx) if idx is None else np.asarray(idx)
    k = np.clip(np.searchsorted(t0, tau, side="right") - 1, 0, n - 1)
    s = ((tau - t0[k]) / h[k])[:, None]
    c = coef[k][:, :, cols]
    want = dense_eval(c[:, 0], c[:, 1], c[:, 2], c[:, 3], s)
    for _ in range(2):  # the second query reads the copied coefficients
        v, d = hist.query(tau, idx)
        assert np.array_equal(v, want)
        assert np.array_equal(
            d, (-c[:, 0] + c[:, 1] + (1 - 2 * s) * c[:, 2] + (2 * s - 3 * s * s) * c[:, 3]) / h[k][:, None]
        )
    v = hist.evaluate(np.r_[-0.2, 0.0, tau[:3]], idx)
    assert np.array_equal(v[:2], np.tile(rest[cols], (2, 1))) and np.array_equal(v[2:], want[:3])


def test_paper_delay_bounds():
    bm = delays.paper_master().check(20.0, "delay_master")
    bs = delays.paper_slave().check(20.0, "delay_slave")
    assert bm.d == pytest.approx(0.9, abs=1e-9) and bs.d == pytest.approx(0.95, abs=1e-9)
    assert bm.h < 0.6 and bm.h == pytest.approx(0.5925551994, abs=1e-8)
    assert bm.t_min == pytest.approx(0.0074448, abs=1e-6)  # the ~7 ms dip near t = 8.5 s
    t = np.linspace(0, 20, 400001)
    assert bs.h == pytest.approx(delays.paper_slave().value(t).max(), abs=1e-9)
    assert bs.h >= delays.paper_slave().value(t).max() - 1e-15  # refined, never below the dense sample


def test_torque_of_a_force_through_the_joint_axis_is_an_exact_zero():
    # τ = Jᵀf, J's column i = a_i × (p_tip − p_i) for a revolute joint: with the tip on joint 0's axis the column is
    # zero exactly, but rounding leaves ±1e-17 that changes sign at random; the measures must read it as 0 (the
    # Δ = 0 branch), while a 1 mm lever arm at 1 N (1e-3 N m) and a generic column are kept bit for bit.
    from cac_design.sim.measure import TORQUE_ROUNDING, _exact_zeros

    rng = np.random.default_rng(3)
    Js, fs = [], []
    for _ in range(200):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        p, d = rng.normal(size=3), 0.3 + rng.random()
        lever = np.cross(rng.normal(size=3), a)
        lever *= 1e-3 / np.linalg.norm(lever)
        Js.append(np.stack([np.cross(a, (p + d * a) - p), np.cross(a, d * a + lever), rng.normal(size=3)], axis=1))
        arm = np.cross(a, lever)
        fs.append(arm / np.linalg.norm(arm) + 0.1 * rng.normal(size=3))  # ≈ 1 N, with a torque on the lever
    Jt, f = np.transpose(np.array(Js), (0, 2, 1)), np.array(fs)  # (N, n, w), (N, w)
    tau = np.einsum("kiw,kw->ki", Jt, f)
    assert (tau[:, 0] != 0).mean() > 0.5 and np.abs(tau[:, 0]).max() < 1e-15  # the noise the floor is for
    out = _exact_zeros(tau, Jt, np.linalg.norm(f, axis=1))
    assert (out[:, 0] == 0.0).all()
    assert np.array_equal(out[:, 1:], tau[:, 1:]) and (np.abs(out[:, 1]) > 5e-4).all()
    assert _exact_zeros(tau[:0], Jt[:0], np.ones(0)).shape == (0, 3)
    assert TORQUE_ROUNDING < 1e-13


def test_forked_excitation_helper_gives_the_same_numbers_and_falls_back():
    # the excitation diagnostics run in forked children (NumPy's eigvalsh holds the GIL); a child computes exactly
    # what this process would, a failed child is recomputed here, and another Python thread disables the fork
    import os
    import threading

    from cac_design.sim.measure import Forked

    rng = np.random.default_rng(5)
    A = rng.normal(size=(500, 12, 12))
    A = A + np.transpose(A, (0, 2, 1))
    job = Forked(np.linalg.eigvalsh, A)
    forked = job._proc is not None
    assert np.array_equal(job.result(), np.linalg.eigvalsh(A))
    if (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1) >= 2:
        assert forked  # two cores and only the test's thread: the work left the process

    parent = os.getpid()

    def fails_in_child(x):
        if os.getpid() != parent:
            raise RuntimeError("child")
        return 2 * x

    assert Forked(fails_in_child, 21).result() == 42
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, name="someone-else")
    other.start()
    try:
        job = Forked(np.linalg.eigvalsh, A)
        assert job._proc is None and np.array_equal(job.result(), np.linalg.eigvalsh(A))
    finally:
        stop.set()
        other.join()


def test_dense_eval_in_place_gives_the_formula_bit_for_bit():
    from cac_design.sim.history import dense_eval

    rng = np.random.default_rng(7)
    for shape, s_shape in [((5,), ()), ((40, 7), (40, 1)), ((3, 4, 6), (3, 4, 1)), ((6,), (9, 1))]:
        x0, x1, c3, c4 = (rng.normal(size=shape) for _ in range(4))
        s = rng.uniform(size=s_shape)
        s1 = 1.0 - s
        want = x0 * s1 + s * (x1 + s1 * (c3 + s * c4))
        got = dense_eval(x0, x1, c3, c4, s)
        assert got.shape == want.shape and np.array_equal(got.view(np.int64), want.view(np.int64))


def test_the_excitation_adds_a_diagonal_P0_with_the_full_sums_bits():
    from cac_design.sim.measure import _plus_diagonal

    rng = np.random.default_rng(3)
    Pd = rng.normal(size=(50, 6, 6))
    Pd[:, 1, 4] = -0.0  # a signed zero off the diagonal and on it
    Pd[:, 2, 2] = -0.0
    s = rng.uniform(size=50)
    s[0] = 0.0
    P0 = np.diag(rng.uniform(1.0, 2.0, 6))
    for s_, P0_ in [(s, P0), (np.where(np.arange(50) == 3, np.nan, s), P0), (s, P0 + 0.1)]:  # fast path, fallbacks
        want = Pd + s_[:, None, None] * P0_
        got = _plus_diagonal(Pd, s_, P0_)
        assert np.array_equal(got.view(np.int64), want.view(np.int64))

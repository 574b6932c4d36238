"""Tracking measures against hand-computed values."""

import numpy as np
import pytest

from cac_design.analysis import metrics


def test_delta_p_hand_values_and_zero_branch():
    qm_d = np.array([[1.0, 0.0], [2.0, -0.5], [0.0, 0.25]])
    qs = np.array([[0.5, 0.3], [1.0, -1.0], [0.1, 0.0]])
    dp = metrics.delta_p(qm_d, qs)
    # |1-0.5|/1, den 0 -> 0 ; |2-1|/2, |-0.5+1|/0.5 ; den 0 -> 0, |0.25|/0.25
    np.testing.assert_allclose(dp, [[0.5, 0.0], [0.5, 1.0], [0.0, 1.0]])


def test_delta_f_zero_when_no_contact():
    Fm = np.array([[1.0, 2.0], [3.0, 4.0]])
    Fs = np.zeros((2, 2))
    assert np.all(metrics.delta_f(Fm, Fs) == 0.0)
    np.testing.assert_allclose(metrics.delta_f(np.array([[3.0]]), np.array([[-2.0]])), [[2.5]])


def test_delta_j_on_synthetic_trajectory():
    # q_m(t - T) = 1 + t, q_s = 1 + t/2: Delta_p = (t/2)/(1+t); integral over [0,1] = 1/2 (1 - ln 2)
    t = np.linspace(0.0, 1.0, 20001)
    dp = metrics.delta_p((1 + t)[:, None], (1 + t / 2)[:, None])
    assert metrics.trapezoid(t, dp)[0] == pytest.approx(0.5 * (1 - np.log(2)), rel=1e-8)
    r = metrics.robust_tracking(t, (1 + t)[:, None], (1 + t / 2)[:, None])
    assert r[0] == pytest.approx(0.25 / 1.5, rel=1e-8)


def test_robust_measure_finite_where_delta_p_blows_up():
    t = np.linspace(-1, 1, 2001)
    qm, qs = t[:, None], (t + 0.01)[:, None]  # sign change at t = 0 with a constant offset
    assert np.isfinite(metrics.robust_tracking(t, qm, qs)).all()
    coarse = metrics.trapezoid(t[::10], metrics.delta_p(qm[::10], qs[::10]))[0]
    fine = metrics.trapezoid(t, metrics.delta_p(qm, qs))[0]
    assert fine > coarse  # the paper's integral grows with grid refinement (log divergence)


def test_convergence_time():
    t = np.linspace(0, 10, 11)
    e = np.array([1, 0.5, 0.04, 0.06, 0.04, 0.03, 0.02, 0.01, 0.01, 0.01, 0.01])
    assert metrics.convergence_time(t, e, 0.05) == 4.0
    assert metrics.convergence_time(t, np.ones(11), 0.05) is None


def test_eig_extremes():
    P = np.array([np.diag([3.0, 1.0, 2.0]), np.eye(3) * 5])
    lo, hi = metrics.eig_extremes(P)
    np.testing.assert_allclose(lo, [1, 5])
    np.testing.assert_allclose(hi, [3, 5])


# ------------------------------------------------------------------------------------------------
# event-located quadrature: integrable, log-divergent and (t - t0)^2 onsets, with exact values

from cac_design.analysis import quadrature  # noqa: E402


def _pairs(t):
    t = np.asarray(t)
    den = np.stack([t - 0.5, t - 0.5, np.where(t < 0.3, 0.0, (t - 0.3) ** 2)], axis=1)
    num = np.stack([0.1 + 0 * t, (t - 0.5) * (1 + t), 0.1 + 0 * t], axis=1)
    return num, den


@pytest.fixture(scope="module")
def synthetic():
    return metrics.ratio_measures(_pairs, 0.0, 1.0, h=1e-3, trapezoid_steps=(1e-3, 5e-4, 2.5e-4))


def test_log_divergence_is_declared_and_its_truncations_are_exact(synthetic):
    m = synthetic[0]  # 0.1/|t - 0.5|: int over |t - 0.5| >= eps = 0.2 ln(0.5/eps)
    assert not m.integrable and m.value is None
    (s,) = m.singularities
    assert s.kind == "crossing" and s.t == pytest.approx(0.5, abs=1e-12) and s.order == pytest.approx(1.0, abs=1e-6)
    for eps, val, err in m.truncated:
        assert val == pytest.approx(0.2 * np.log(0.5 / eps), rel=1e-9) and err < 1e-8
    traps = [v[0] for _, v in [(h, np.atleast_1d(x)) for h, x in m.trapezoid]]
    assert np.all(np.diff(traps) > 0.1)  # the grid value grows by ~0.2 ln 2 per halving: no convergence
    assert m.weighted == pytest.approx(0.1 / 0.25, rel=1e-12)  # int 0.1 dt / int |t - 0.5| dt


def test_removable_zero_is_integrable_and_converged(synthetic):
    m = synthetic[1]  # (t - 0.5)(1 + t)/(t - 0.5) = 1 + t
    assert m.integrable and m.value == pytest.approx(1.5, rel=1e-12) and m.error < 1e-12
    assert [s.divergent for s in m.singularities] == [False]
    # R = int |t - 0.5| (1 + t) dt / int |t - 0.5| dt = (1/4 + 1/8) / (1/4)
    assert m.weighted == pytest.approx(1.5, rel=1e-12)


def test_onset_from_an_identically_zero_stretch_diverges_like_eps_to_the_minus_half(synthetic):
    m = synthetic[2]  # 0.1/(t - 0.3)^2 after t = 0.3, 0 before (the paper's second branch)
    (s,) = m.singularities
    assert s.kind == "onset" and s.t == pytest.approx(0.3, abs=1e-12) and s.order == pytest.approx(2.0, abs=1e-6)
    for eps, val, _ in m.truncated:
        assert val == pytest.approx(0.1 * (1 / np.sqrt(eps) - 1 / 0.7), rel=1e-8)


def test_locate_finds_crossings_onsets_offsets_and_touches():
    def g(t):
        t = np.asarray(t)
        return np.stack(
            [np.sin(2 * np.pi * t), np.where((t > 0.25) & (t < 0.75), t - 0.25, 0.0), (t - 0.5) ** 2], axis=1
        )

    roots = quadrature.locate(g, np.linspace(0.0, 1.0, 101))
    kinds = {(r.column, r.kind): r.t for r in roots}
    assert kinds[(0, "crossing")] == pytest.approx(0.5, abs=1e-14)
    assert kinds[(1, "onset")] == pytest.approx(0.25, abs=1e-14)
    assert kinds[(1, "offset")] == pytest.approx(0.75, abs=1e-14)
    assert kinds[(2, "touch")] == pytest.approx(0.5, abs=1e-14)


def test_gram_matrix_from_the_forgetting_data_part():
    # P_d' = -mu P_d + A with mu = 1, P_d(0) = 0: P_d = A (1 - e^-t), and int_0^t A = A t
    t = np.linspace(0.0, 5.0, 5001)
    A = np.array([[2.0, 0.5], [0.5, 1.0]])
    Pd = (1 - np.exp(-t))[:, None, None] * A
    G = metrics.gram_matrix(t, Pd, np.ones_like(t))
    np.testing.assert_allclose(G[-1], A * 5.0, rtol=1e-6)
    np.testing.assert_allclose(G[2500], A * 2.5, rtol=1e-6)


@pytest.mark.needs_compiler
def test_gram_matrix_of_a_run_equals_a_direct_quadrature_of_Yo_T_Yo():
    """The identity int Y_o^T Y_o = P_d + int mu P_d on a simulated run (trapezoid on a 1 ms grid), against
    Y_o(q, dq, ddq) read from the dense history (ddq = d/dt of its dq) and integrated step by step by Gauss-Legendre
    (the history is one polynomial per step)."""
    import dataclasses

    import cac_design as cd
    from cac_design.sim.measure import excitation
    from cac_design.sim.run import build, integrate, resolve

    sc = cd.scenario("A", horizon=3.0)  # through the force onset at 2 s, a burst of excitation
    sc = dataclasses.replace(sc, integrator=dataclasses.replace(sc.integrator, rtol=1e-7, atol=1e-9))
    b = build(resolve(sc))
    sol = integrate(b)
    exc = excitation(b, sol, np.linspace(0.0, 3.0, 3001), check_grid=True)["m"]
    mf, h = b.resolved.models[0], sol.histories[0]

    def yty(tt):
        x, dx = h.query(tt, np.arange(2 * mf.dof), deriv=True)
        Yo = np.asarray(mf.Yo.map(tt.size)(x[:, :2].T, x[:, 2:].T, dx[:, 2:].T), float)
        Yo = Yo.reshape(mf.dof, tt.size, -1).transpose(1, 0, 2)
        return np.einsum("kip,kiq->kpq", Yo, Yo).reshape(tt.size, -1)

    direct = quadrature.integrate(yty, np.append(h.t[: h.n], h.t_end)).reshape(mf.n_params, mf.n_params)
    np.testing.assert_allclose(exc["gram"][-1], np.linalg.eigvalsh(direct), rtol=5e-4)
    assert exc["gram_rel_error"] < 5e-4  # halving the 1 ms grid


def test_quadrature_in_chunks_is_one_call(monkeypatch):
    """The integrand evaluated in chunks of nodes gives the very sums of one call (and a 1/sqrt integral)."""
    from cac_design.analysis import quadrature as qd

    def f(t):
        return np.stack([np.sqrt(np.abs(t - 0.3)), np.sin(7 * t), np.where(t > 0.5, 1.0, 0.0)], axis=1)

    edges = qd.panels(0.0, 1.0, 1e-2, [0.3, 0.5, *qd.graded([0.3], 1e-2, 0.0, 1.0)])
    whole = qd.integrate(f, edges)
    monkeypatch.setattr(qd, "NODE_CHUNK", 7)
    chunked = qd.integrate(f, edges)
    assert np.array_equal(whole, chunked)
    exact = [(0.3**1.5 + 0.7**1.5) * 2 / 3, (1 - np.cos(7.0)) / 7, 0.5]
    np.testing.assert_allclose(whole, exact, rtol=1e-9)

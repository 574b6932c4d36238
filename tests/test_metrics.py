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
    e = np.array([1, .5, .04, .06, .04, .03, .02, .01, .01, .01, .01])
    assert metrics.convergence_time(t, e, 0.05) == 4.0
    assert metrics.convergence_time(t, np.ones(11), 0.05) is None


def test_eig_extremes():
    P = np.array([np.diag([3.0, 1.0, 2.0]), np.eye(3) * 5])
    lo, hi = metrics.eig_extremes(P)
    np.testing.assert_allclose(lo, [1, 5])
    np.testing.assert_allclose(hi, [3, 5])

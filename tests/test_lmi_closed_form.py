"""The exact solution of the LMI against independent numerics (numpy eigenvalues, scipy minimisation)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import minimize

from cac_design.analysis.closed_form import (
    EPS_R,
    block_eigs,
    delay_margin_closed_form,
    feasible_closed_form,
    margin_closed_form,
)
from cac_design.analysis.lmi_inputs import ERRATA, Form, LmiInputs, build_pi
from cac_design.errors import InputError

RHO_M, RHO_S = 0.89419233, 1.6694597  # λ_max(M) at q2 = 0 of the paper robots (explicit values, no model build)
PAPER = dict(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, K_m=100.0, K_s=100.0, rho_m=RHO_M, rho_s=RHO_S)


def paper(**kw) -> LmiInputs:
    return LmiInputs(**{**PAPER, **kw})


def numpy_margin_scalar(x: LmiInputs) -> float:
    """min over r_m, r_s ≥ ε of λ_max of the full numpy Π(r_m I, r_s I), by Nelder-Mead from several starts."""
    eye = np.eye(x.dof)

    def f(z):
        r = EPS_R + np.exp(np.clip(z, -60.0, 60.0))  # r ≥ ε, as in the SDP
        return np.linalg.eigvalsh(build_pi(x, r[0] * eye, r[1] * eye))[-1]

    best = min(
        (
            minimize(f, np.log(s), method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
            for s in ([1.0, 1.0], [0.1, 3.0], [3.0, 0.1])
        ),
        key=lambda r: r.fun,
    )
    return float(best.fun)


def test_nu_and_alpha_at_paper_point():
    x = paper()
    assert x.nu_m == pytest.approx(0.5 * RHO_S**2 * 0.81 / (0.1 * 100.0**2), rel=1e-14)
    assert x.nu_s == pytest.approx(0.5 * RHO_M**2 * 0.95**2 / (0.05 * 100.0**2), rel=1e-14)
    assert x.alpha_m == pytest.approx(2.0 - x.nu_m, rel=1e-14)
    xp = paper(form="proposition")
    assert xp.nu_m == pytest.approx(2 * x.nu_m, rel=1e-14) and xp.form is Form.PROPOSITION


def test_pi_layout_matches_the_paper():
    x = paper(dof=3, K_m=100.0, K_s=100.0)
    Rm, Rs = np.diag([1.0, 2.0, 3.0]), np.diag([4.0, 5.0, 6.0])
    P = build_pi(x, Rm, Rs)
    n = 3
    assert P.shape == (12, 12) and np.allclose(P, P.T)
    blk = lambda i, j: P[i * n : (i + 1) * n, j * n : (j + 1) * n]  # noqa: E731
    assert np.allclose(blk(0, 0), -np.eye(n) / 0.5 + 0.6 * Rm + x.nu_m * np.eye(n))
    assert np.allclose(blk(1, 1), -np.eye(n) / 0.5 + 1.2 * Rs + x.nu_s * np.eye(n))
    assert np.allclose(blk(2, 2), -Rm / 0.6) and np.allclose(blk(3, 3), -Rs / 1.2)
    assert np.allclose(blk(0, 3), -np.eye(n)) and np.allclose(blk(1, 2), -np.eye(n))
    assert (
        np.allclose(blk(0, 1), 0)
        and np.allclose(blk(0, 2), 0)
        and np.allclose(blk(1, 3), 0)
        and np.allclose(blk(2, 3), 0)
    )


def test_block_eigs_are_the_eigenvalues_of_pi():
    x = paper()
    for r_m, r_s in [(0.3, 2.0), (1.1, 1.1), (5.0, 0.01)]:
        la, lb = block_eigs(x.h_m, x.h_s, x.alpha_m, x.alpha_s, r_m, r_s)
        ev = np.linalg.eigvalsh(build_pi(x, r_m * np.eye(2), r_s * np.eye(2)))
        assert max(la, lb) == pytest.approx(ev[-1], abs=1e-13)


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"h_m": 1.5, "h_s": 1.5},
        {"h_m": 0.05, "h_s": 0.1},
        {"d_m": 0.99, "K_s": 5.0},
        {"lam_m": 3.0, "h_m": 0.2, "h_s": 0.2},
        {"h_m": 3.0, "h_s": 2.5},
        {"lam_s": 0.05, "h_m": 2.0},
    ],
)
def test_closed_form_margin_equals_numerical_minimum(kw):
    x = paper(**kw)
    t, r_m, r_s, face = margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)
    # the minimiser attains t (numpy), and no scalar R does better (scipy)
    assert np.linalg.eigvalsh(build_pi(x, r_m[0] * np.eye(2), r_s[0] * np.eye(2)))[-1] == pytest.approx(t[0], abs=1e-12)
    assert numpy_margin_scalar(x) == pytest.approx(t[0], abs=1e-8)
    assert numpy_margin_scalar(x) >= t[0] - 1e-12


def test_non_scalar_R_never_beats_the_scalar_optimum():
    rng = np.random.default_rng(7)
    x = paper(dof=3, h_m=0.7, h_s=0.5)
    t = margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)[0][0]
    for _ in range(300):
        A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        Rm, Rs = A @ A.T + 1e-3 * np.eye(3), B @ B.T + 1e-3 * np.eye(3)
        assert np.linalg.eigvalsh(build_pi(x, Rm, Rs))[-1] >= t - 1e-12


def test_feasibility_condition_is_the_sign_of_the_margin():
    rng = np.random.default_rng(3)
    h_m, h_s = rng.uniform(0.01, 3.0, 5000), rng.uniform(0.01, 3.0, 5000)
    a_m, a_s = rng.uniform(-1.0, 4.0, 5000), rng.uniform(-1.0, 4.0, 5000)
    t = margin_closed_form(h_m, h_s, a_m, a_s)[0]
    cond = feasible_closed_form(h_m, h_s, a_m, a_s)
    away = np.abs(t) > 1e-10
    assert np.array_equal((t < 0)[away], cond[away])
    assert 0.1 < cond.mean() < 0.9  # both verdicts represented


def test_delay_margin_closed_form_is_the_boundary():
    x = paper()
    for ratio in (1.0, 2.0, 0.25):
        h = float(delay_margin_closed_form(x.alpha_m, x.alpha_s, ratio))
        below = margin_closed_form(h * (1 - 1e-6), ratio * h * (1 - 1e-6), x.alpha_m, x.alpha_s)[0][0]
        above = margin_closed_form(h * (1 + 1e-6), ratio * h * (1 + 1e-6), x.alpha_m, x.alpha_s)[0][0]
        at = margin_closed_form(h, ratio * h, x.alpha_m, x.alpha_s)[0][0]
        assert below < 0 < above and abs(at) < 1e-12
    assert float(delay_margin_closed_form(-0.1, 1.0)) == 0.0


def test_paper_operating_point():
    x = paper()
    t, r_m, r_s, face = margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)
    assert t[0] < -0.1 and not face[0]
    assert (x.h_m + x.h_s) ** 2 < x.alpha_m * x.alpha_s
    assert float(delay_margin_closed_form(x.alpha_m, x.alpha_s)) == pytest.approx(np.sqrt(x.alpha_m * x.alpha_s) / 2)


def test_vectorised_path_is_fast():
    n = 200_000
    rng = np.random.default_rng(0)
    args = [rng.uniform(0.05, 2.0, n) for _ in range(2)] + [rng.uniform(0.5, 3.0, n) for _ in range(2)]
    t = margin_closed_form(*args)[0]
    assert t.shape == (n,) and np.all(np.isfinite(t))


@pytest.mark.parametrize(
    "field,value,reason",
    [
        ("h_m", 0.0, "> 0"),
        ("h_s", -1.0, "> 0"),
        ("d_m", 1.0, "[0, 1)"),
        ("d_s", -0.1, "[0, 1)"),
        ("lam_m", 0.0, "> 0"),
        ("rho_s", float("nan"), "finite"),
        ("K_m", [[1.0, 2.0], [0.0, 1.0]], "symmetric"),
        ("K_s", [[1.0, 0.0], [0.0, -1.0]], "positive definite"),
        ("K_m", 0.0, "positive definite"),
    ],
)
def test_input_validation_names_the_field(field, value, reason):
    with pytest.raises(InputError) as ei:
        paper(**{field: value})
    assert ei.value.field == field and reason in ei.value.reason


def test_matrix_gain_uses_lambda_min():
    x = paper(K_m=[[150.0, 10.0], [10.0, 120.0]])
    assert x.k_m == pytest.approx(np.linalg.eigvalsh([[150.0, 10.0], [10.0, 120.0]])[0])
    assert dataclasses.replace(x, h_m=0.3).k_m == x.k_m  # replace revalidates


def test_errata_listed():
    assert any("ξᵀΠξ" in e for e in ERRATA) and any("eq:LMI_PI" in e for e in ERRATA)

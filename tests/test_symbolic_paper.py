"""Literature checks: the derivation of the paper's robots against what the paper prints (Section 5)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from cac_design.symbolic.certify import certify
from cac_design.symbolic.paper import paper_errata, printed_model

# DESIGN.md: true values verified by derivation (θ₂ = l₁l₂m₂, G₁ with g)
TRUE_THETA = {"paper-master": [0.63, 0.1125, 0.0675, 0.225, 1.125], "paper-slave": [1.135, 0.225, 0.135, 0.45, 2.0]}


def _zero(e):
    return sp.simplify(sp.expand(e)) == 0


@pytest.mark.parametrize("robot", ["paper-master", "paper-slave"])
def test_regressor_is_the_papers_printed_one_in_its_order(paper_models, robot):
    model = paper_models[robot]
    printed = printed_model(model)
    assert model.Yo.shape == (2, 5)
    assert all(_zero(a - b) for a, b in zip(model.Yo, printed["Yo"]))


@pytest.mark.parametrize("robot", ["paper-master", "paper-slave"])
def test_printed_M_C_J_agree_and_theta_values(paper_models, robot):
    model = paper_models[robot]
    printed = printed_model(model)
    for key in ("M", "C", "J"):
        assert all(_zero(a - b) for a, b in zip(getattr(model, key), printed[key])), key
    np.testing.assert_allclose(model.theta_values, TRUE_THETA[robot], rtol=0, atol=1e-15)
    assert _zero(
        model.theta[1]
        - sp.Symbol("l1", positive=True) * sp.Symbol("l2", positive=True) * sp.Symbol("m2", positive=True)
    )


def test_errata_list_the_papers_mistakes(paper_models):
    errata = {e.item: e for e in paper_errata(paper_models["paper-master"])}
    assert "theta_2" in errata and "l1*l2*m2" in errata["theta_2"].corrected
    assert "G_1" in errata and "lacks the factor g" in errata["G_1"].note
    assert "G_2" not in errata and "M_11" not in errata and "C_12" not in errata
    assert "Yo*theta (printed)" in errata  # the printed θ breaks P4
    assert "Y (eq. linearparametrization)" in errata  # never printed


@pytest.mark.parametrize("robot", ["paper-master", "paper-slave"])
def test_certificates_and_exact_bounds(paper_models, robot):
    model = paper_models[robot]
    cert = certify(model)
    assert all(c.holds for c in cert.certificates), [c.name for c in cert.certificates if not c.holds]
    assert cert.rho_min.exact and cert.rho_max.exact
    # independent check: eigenvalues of the printed M on a dense grid of q2 (M depends on q2 only)
    pr = printed_model(model)["M"].subs(model.values)
    f = sp.lambdify(model.q[1], pr, "numpy")
    ev = np.array([np.linalg.eigvalsh(np.array(f(t), dtype=float)) for t in np.linspace(-np.pi, np.pi, 20001)])
    assert cert.rho_max.value == pytest.approx(ev[:, 1].max(), rel=1e-9)
    assert cert.rho_min.value == pytest.approx(ev[:, 0].min(), rel=1e-9)
    assert ev[:, 1].max() <= cert.rho_max.value * (1 + 1e-12) and ev[:, 0].min() >= cert.rho_min.value * (1 - 1e-12)


@pytest.mark.parametrize("robot", ["paper-master", "paper-slave"])
def test_coriolis_bound_holds_at_random_states(paper_models, robot):
    model = paper_models[robot]
    c = certify(model).c.value
    Cn = sp.lambdify((model.q, model.dq), model.numeric(model.C), "numpy")
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(2000):
        q, x, y = rng.normal(size=2) * 3, rng.normal(size=2), rng.normal(size=2)
        val = np.linalg.norm(np.array(Cn(q, x), dtype=float) @ y) / (np.linalg.norm(x) * np.linalg.norm(y))
        worst = max(worst, val)
    assert worst <= c
    assert worst > 0.5 * c  # the bound is not vacuous

"""Linear parameterization: automatic base sets and user-given θ (and why one can fail)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from cac_design.errors import InputError
from cac_design.spec import PRESETS, LinkSpec, RobotSpec
from cac_design.symbolic.model import derive


def _numeric_rank(Y, model, samples=40, seed=3):
    f = sp.lambdify(model.q + model.dq + model.ddq, model.numeric(Y), "numpy")
    rng = np.random.default_rng(seed)
    rows = [np.array(f(*rng.uniform(-3, 3, 3 * model.dof)), dtype=float) for _ in range(samples)]
    return np.linalg.matrix_rank(np.vstack(rows), tol=1e-9)


def test_automatic_base_of_the_paper_arm_has_five_parameters():
    spec = dataclasses.replace(PRESETS["paper-master"], parameterization=None)
    model = derive(spec)
    assert model.parameterization == "automatic"
    assert len(model.theta) == 5
    assert _numeric_rank(model.Yo, model) == 5  # no zero or dependent column
    # same span as the paper's θ: β = A θ with A invertible
    paper = derive("paper-master")
    assert paper.A.shape == (5, 5) and paper.A.det() != 0


def test_distributed_links_base_set_is_minimal_and_certified():
    spec = RobotSpec(
        name="arm3",
        links=(
            LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01),
            LinkSpec(length=0.3, mass=0.8, com=0.1, inertia=0.004),
            LinkSpec(length=0.2, mass=0.3, com=0.1, inertia=0.001),
        ),
    )
    model = derive(spec)
    p = len(model.theta)
    assert p == 9  # 2 + 3 + 4: each link adds I + m c², m c and one coupling per link below it
    assert _numeric_rank(model.Yo, model) == p
    residual = (model.Yo * sp.Matrix(model.theta) - model.tau).applyfunc(sp.expand)
    assert all(e == 0 for e in residual)


def _with_theta(pairs):
    return dataclasses.replace(PRESETS["paper-master"], parameterization=tuple(pairs))


def test_user_theta_not_spanning_is_explained():
    pairs = list(PRESETS["paper-master"].parameterization)[:4]
    with pytest.raises(InputError, match="does not span the dynamics.*l1\\*\\(m1 \\+ m2\\)"):
        derive(_with_theta(pairs))


def test_user_theta_with_dependent_entries_is_not_a_base():
    pairs = list(PRESETS["paper-master"].parameterization) + [("theta6", "2*l1*l2*m2")]
    with pytest.raises(InputError, match="not a base"):
        derive(_with_theta(pairs))


def test_user_theta_with_a_parameter_that_does_not_act_is_not_a_base():
    pairs = list(PRESETS["paper-master"].parameterization) + [("theta6", "m1")]
    with pytest.raises(InputError, match="not a base.*theta6"):
        derive(_with_theta(pairs))


def test_user_theta_may_be_any_invertible_recombination():
    pairs = [
        ("a", "l1^2*(m1+m2) + l2^2*m2 + l1*l2*m2"),
        ("b", "l1*l2*m2"),
        ("c", "l2^2*m2"),
        ("d", "l2*m2 - l1*(m1+m2)"),
        ("e", "l1*(m1+m2)"),
    ]
    model = derive(_with_theta(pairs))
    residual = (model.Yo * sp.Matrix(model.theta) - model.tau).applyfunc(sp.expand)
    assert all(e == 0 for e in residual)


def test_user_theta_with_unknown_symbol_names_the_field():
    with pytest.raises(InputError) as exc:
        derive(_with_theta([("theta1", "l1*m9")]))
    assert exc.value.field == "parameterization.theta1"

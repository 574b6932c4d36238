"""Spatial derivation: identities that can fail, base parameters, user θ, zero gravity, planar cross-check."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from cac_design.errors import InputError
from cac_design.spec import LinkSpec, RobotSpec, load_robot
from cac_design.spec.spatial import planar_as_spatial
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_certify import structural_certificates

sys.path.insert(0, str(Path(__file__).resolve().parent))
from golden_robots import ROBOTS  # noqa: E402


@pytest.fixture(scope="module")
def scara():
    return derive("scara")


def test_identities_hold_and_a_wrong_theta_breaks_them(scara):
    certs = structural_certificates(scara)
    assert all(c.holds for c in certs), [(c.name, c.detail) for c in certs if not c.holds]
    wrong = dataclasses.replace(scara)
    object.__setattr__(wrong, "theta_vector", scara.theta_vector * (1 + 1e-6))
    broken = {c.name: c.holds for c in structural_certificates(wrong)}
    assert not broken["Yo theta = M ddq + C dq + G + D (P4)"]


def test_base_parameters_reproduce_the_full_regressor(scara):
    base = scara.base
    rng = np.random.default_rng(3)
    R = scara.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (50, scara.dof))
    Yf = scara.batch(Q, rng.normal(size=Q.shape), rng.normal(size=Q.shape))["Yfull"]
    assert np.abs(Yf @ base.null).max() < 1e-12 * np.abs(Yf).max()  # the dropped directions act on nothing
    kept = Yf[:, :, list(base.kept)]
    np.testing.assert_allclose(kept @ base.T, Yf, atol=1e-12 * np.abs(Yf).max())
    # β as expressions in the physical parameters evaluate to θ
    vals = dict(zip(scara.params, scara.param_values))
    beta = [float(e.subs(vals)) for e in base.beta_expressions(scara.params)]
    np.testing.assert_allclose(beta, scara.theta_values, rtol=1e-13)


def test_grouping_coefficients_are_exact_decimals_for_decimal_data():
    ur5 = derive("ur5")
    first = sp.expand(ur5.theta[0])
    coeffs = {str(k): v for k, v in first.as_coefficients_dict().items()}
    assert coeffs["m3"] == sp.Float(0.0002608225) or float(coeffs["m3"]) == 0.0002608225  # 0.01615², not a rounding


def test_user_theta_as_a_recombination_of_the_base(scara, tmp_path):
    e = [str(x) for x in scara.theta]
    par = {f"t{k + 1}": e[k] for k in range(len(e))}
    par["t1"] = f"{e[0]} + 2*({e[3]})"
    spec = dataclasses.replace(load_robot("scara"), parameterization=tuple(par.items()))
    model = derive(spec)
    assert model.parameterization == "user"
    certs = structural_certificates(model)
    assert all(c.holds for c in certs)
    short = dataclasses.replace(spec, parameterization=tuple(list(par.items())[:-1]))
    with pytest.raises(InputError, match="does not span"):
        derive(short)
    nonlinear = dataclasses.replace(spec, parameterization=(("t1", "m1*m2"),) + tuple(list(par.items())[1:]))
    with pytest.raises(InputError) as exc:
        derive(nonlinear)
    assert exc.value.field == "parameterization.t1"


def test_zero_gravity_arm_derives_without_gravity_parameters():
    spec = dataclasses.replace(load_robot("scara"), gravity=(0.0, 0.0, 0.0))
    model = derive(spec)
    assert all(c.holds for c in structural_certificates(model))
    assert np.abs(model.batch(np.zeros((1, 4)))["G"]).max() == 0
    assert model.n_params <= derive("scara").n_params


def test_planar_chain_through_the_spatial_recursion_equals_the_lagrangian():
    spec = ROBOTS["arm3-distributed"]
    planar, spatial = derive(spec), derive(planar_as_spatial(spec))
    rng = np.random.default_rng(4)
    Q, DQ, DDQ = (rng.uniform(-3, 3, (40, 3)) for _ in range(3))
    f = {
        k: sp.lambdify(planar.q + planar.dq + planar.ddq, planar.numeric(getattr(planar, k)), "numpy")
        for k in ("M", "C", "G")
    }
    bt = spatial.batch(Q, DQ, DDQ)
    C = spatial.coriolis_batch(Q, DQ)
    for s in range(40):
        args = (*Q[s], *DQ[s], *DDQ[s])
        np.testing.assert_allclose(bt["M"][s], np.array(f["M"](*args), dtype=float), atol=1e-13)
        np.testing.assert_allclose(C[s], np.array(f["C"](*args), dtype=float), atol=1e-13)
        np.testing.assert_allclose(bt["G"][s], np.array(f["G"](*args), dtype=float).ravel(), atol=1e-12)


def test_horizontal_planar_arm_with_zero_gravity():
    spec = RobotSpec(name="flat", links=(LinkSpec(length=0.5, mass=1.0), LinkSpec(length=0.3, mass=0.5)), gravity=0.0)
    model = derive(spec)
    assert sp.zeros(2, 1) == model.G and len(model.theta) == 3

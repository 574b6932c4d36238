"""Spatial arms against Pinocchio (independent URDF parser and algorithms) at 1000 random states each.

M vs ``crba``; C q̇ vs ``nonLinearEffects − computeGeneralizedGravity``; the Christoffel C vs
``computeCoriolisMatrix``; G vs ``computeGeneralizedGravity``; the tip's position and
geometric Jacobians vs ``computeFrameJacobian(LOCAL_WORLD_ALIGNED)``; fk vs ``oMf``;
Yo θ and ID vs ``rnea`` plus the joint friction Pinocchio's model reads from the URDF; the
base-parameter count vs the rank of Pinocchio's ``computeJointTorqueRegressor``.  Our side
is evaluated in one batched call per Function (CasADi ``map``).
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytestmark = pytest.mark.slow

from cac_design.codegen.generate import casadi_functions  # noqa: E402
from cac_design.spec import load_robot  # noqa: E402
from cac_design.spec.robot import builtin_urdf_path  # noqa: E402
from cac_design.symbolic.model import derive  # noqa: E402

STATES = 1000
RTOL = 1e-9
CASES = {  # name: (robot, tip override)
    "ur5": ("ur5", None),
    "panda": ("panda", None),
    "so101": ("so101", None),
    "scara": ("scara", None),  # prismatic quill, continuous roll
    "panda-finger": ("panda", "panda_leftfinger"),  # a prismatic last joint from a real URDF
}


def _pinocchio(spec, urdf):
    model = pin.buildModelFromUrdf(str(urdf))
    keep = set(spec.joint_names)
    lock = [model.getJointId(n) for n in model.names[1:] if n not in keep]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    assert list(model.names[1:]) == list(spec.joint_names)
    return model, model.createData()


def _rel(ours, ref):
    """max over states of ‖Δ‖ / ‖ref‖ (with a floor at 1e-3 of the median size against cancellation)."""
    axes = tuple(range(1, ours.ndim))
    d = np.sqrt(((ours - ref) ** 2).sum(axis=axes))
    r = np.sqrt((ref**2).sum(axis=axes))
    return float((d / np.maximum(r, 1e-3 * np.median(r) + 1e-300)).max())


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    robot, tip = CASES[request.param]
    spec = load_robot(robot, tip=tip)
    model = derive(spec)
    funcs = casadi_functions(model)
    pm, pd = _pinocchio(spec, builtin_urdf_path(robot))
    rng = np.random.default_rng(2026)
    n = spec.dof
    R = model.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (STATES, n))
    DQ, DDQ = rng.normal(size=(STATES, n)), rng.normal(size=(STATES, n))
    ref = {k: [] for k in ("M", "Cdq", "C", "G", "tau", "fk", "J6")}
    fid = pm.getFrameId(spec.tip_link)
    eps = spec.friction_width
    for q, dq, ddq in zip(Q, DQ, DDQ):
        qp = pin.integrate(pm, pin.neutral(pm), q)  # continuous joints are (cos, sin) in Pinocchio
        M = pin.crba(pm, pd, qp)
        ref["M"].append(np.triu(M) + np.triu(M, 1).T)
        g = pin.computeGeneralizedGravity(pm, pd, qp).copy()
        ref["G"].append(g)
        ref["Cdq"].append(pin.nonLinearEffects(pm, pd, qp, dq) - g)
        ref["C"].append(pin.computeCoriolisMatrix(pm, pd, qp, dq).copy())
        friction = pm.damping * dq + pm.friction * np.tanh(dq / eps)
        ref["tau"].append(pin.rnea(pm, pd, qp, dq, ddq) + friction)
        pin.framesForwardKinematics(pm, pd, qp)
        ref["fk"].append(pd.oMf[fid].translation.copy())
        pin.computeJointJacobians(pm, pd, qp)
        ref["J6"].append(pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED).copy())
    ref = {k: np.array(v) for k, v in ref.items()}

    def batch(name, *args):
        f = funcs[name].map(STATES)
        out = np.array(f(*[a.T for a in args]))
        rows, cols = funcs[name].size_out(0)
        return out.reshape(rows, STATES, cols).transpose(1, 0, 2)  # map concatenates outputs horizontally

    ours = {
        "M": batch("M", Q),
        "C": batch("C", Q, DQ),
        "G": batch("G", Q)[:, :, 0],
        "fk": batch("fk", Q)[:, :, 0],
        "J6": batch("J6", Q),
        "J": batch("J", Q),
        "tau": batch("ID", Q, DQ, DDQ)[:, :, 0],
        "Yo": batch("Yo", Q, DQ, DDQ),
    }
    return request.param, spec, model, ours, ref, pm, pd, (Q, DQ, DDQ)


def test_mass_matrix(case):
    _, spec, model, ours, ref, *_ = case
    assert _rel(ours["M"], ref["M"]) < RTOL


def test_christoffel_coriolis_matrix_and_velocity_products(case):
    _, spec, model, ours, ref, _pm, _pd, (Q, DQ, DDQ) = case
    assert _rel(ours["C"], ref["C"]) < RTOL
    assert _rel(np.einsum("sij,sj->si", ours["C"], DQ), ref["Cdq"]) < RTOL


def test_gravity(case):
    _, spec, model, ours, ref, *_ = case
    if np.abs(ref["G"]).max() == 0:
        assert np.abs(ours["G"]).max() == 0
    else:
        assert _rel(ours["G"], ref["G"]) < RTOL


def test_tip_position_and_jacobians(case):
    _, spec, model, ours, ref, *_ = case
    assert _rel(ours["fk"], ref["fk"]) < RTOL
    assert _rel(ours["J6"], ref["J6"]) < RTOL
    assert _rel(ours["J"], ref["J6"][:, :3, :]) < RTOL


def test_regressor_times_theta_and_inverse_dynamics(case):
    _, spec, model, ours, ref, *_ = case
    theta = np.array(model.theta_values)
    assert _rel(ours["Yo"] @ theta, ref["tau"]) < RTOL
    assert _rel(ours["tau"], ref["tau"]) < RTOL


def test_base_parameter_count_is_the_rank_of_pinocchios_regressor(case):
    _, spec, model, _ours, _ref, pm, pd, (Q, DQ, DDQ) = case
    rows = [
        pin.computeJointTorqueRegressor(pm, pd, pin.integrate(pm, pin.neutral(pm), q), dq, ddq).copy()
        for q, dq, ddq in zip(Q[:150], DQ[:150], DDQ[:150])
    ]
    W = np.vstack(rows)
    norms = np.linalg.norm(W, axis=0)
    W = W[:, norms > 1e-12 * norms.max()] / norms[norms > 1e-12 * norms.max()]
    sv = np.linalg.svd(W, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    friction_terms = sum(int(b.joint.viscous > 0) + int(b.joint.coulomb > 0) for b in spec.bodies)
    armature_terms = [b.joint.armature > 0 for b in spec.bodies]
    assert not any(armature_terms)
    assert model.n_params - friction_terms == rank

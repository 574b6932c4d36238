"""Property tests over random planar robots (2–4 links): P1, P2, P4 and CasADi == SymPy."""

from __future__ import annotations

import numpy as np
import sympy as sp
from hypothesis import HealthCheck, given, settings, strategies as st

from cac_design.codegen.generate import casadi_functions
from cac_design.spec import LinkSpec, RobotSpec
from cac_design.symbolic.certify import structural_certificates
from cac_design.symbolic.model import derive

length = st.floats(0.1, 1.0)
mass = st.floats(0.1, 5.0)


@st.composite
def links(draw):
    l = draw(length)
    if draw(st.booleans()):
        return LinkSpec(length=l, mass=draw(mass))
    return LinkSpec(length=l, mass=draw(mass), com=draw(st.floats(0.05, 1.0)) * l, inertia=draw(st.floats(0.0, 0.05)))


robots = st.builds(lambda ls: RobotSpec(name="random", links=tuple(ls)), st.lists(links(), min_size=2, max_size=4))

SETTINGS = settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(robots, st.integers(0, 2**31 - 1))
def test_structure_and_codegen_agree(spec, seed):
    model = derive(spec)
    certs = {c.name: c.holds for c in structural_certificates(model)}
    assert all(certs.values()), certs
    rng = np.random.default_rng(seed)
    n = spec.dof
    funcs = casadi_functions(model)
    M_sym = sp.lambdify(model.q, model.numeric(model.M), "numpy")
    tau_sym = sp.lambdify(model.q + model.dq + model.ddq, model.numeric(model.tau), "numpy")
    theta = np.array(model.theta_values)
    for _ in range(5):
        q, dq, ddq = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)
        M = np.array(M_sym(*q), dtype=float)
        assert np.allclose(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0  # P1 at this state
        tau = np.array(tau_sym(*q, *dq, *ddq), dtype=float).ravel()
        Yo = np.array(funcs["Yo"](q, dq, ddq))
        np.testing.assert_allclose(Yo @ theta, tau, rtol=1e-12, atol=1e-12 * max(1, np.abs(tau).max()))
        np.testing.assert_allclose(np.array(funcs["M"](q)), M, rtol=1e-12, atol=1e-14)
        # P2 numerically: xᵀ(Ṁ − 2C)x = 0 with Ṁ by central differences of the CasADi M along dq
        h = 1e-6
        Mdot = (np.array(funcs["M"](q + h * dq)) - np.array(funcs["M"](q - h * dq))) / (2 * h)
        N = Mdot - 2 * np.array(funcs["C"](q, dq))
        x = rng.normal(size=n)
        assert abs(x @ N @ x) < 1e-6 * (1 + np.abs(Mdot).max())


@SETTINGS
@given(robots, st.integers(0, 2**31 - 1))
def test_inertia_bounds_hold_at_random_states(spec, seed):
    from cac_design.symbolic.certify import chain_inertia_floor, inertia_bounds

    model = derive(spec)
    lo, hi = inertia_bounds(model)
    floor, _ = chain_inertia_floor(model)
    assert lo.guaranteed and lo.value > 0 and floor > 0
    M = sp.lambdify(model.q, model.numeric(model.M), "numpy")
    rng = np.random.default_rng(seed)
    ev = np.array(
        [np.linalg.eigvalsh(np.array(M(*rng.uniform(-np.pi, np.pi, spec.dof)), dtype=float)) for _ in range(300)]
    )
    assert floor <= ev[:, 0].min() * (1 + 1e-12)
    assert lo.value <= ev[:, 0].min() * (1 + 1e-12)
    assert ev[:, -1].max() <= hi.value * (1 + 1e-12)
    # ρ^M is attained (exact): at one of the stretched/folded poses
    folds = [
        np.linalg.eigvalsh(np.array(M(0.0, *np.array(bits) * np.pi), dtype=float))[-1]
        for bits in np.ndindex(*(2,) * (spec.dof - 1))
    ]
    assert max(folds) == __import__("pytest").approx(hi.value, rel=1e-12)


# ----------------------------------------------------------------------------- spatial chains


@st.composite
def dh_chains(draw):
    """Random DH arms of 2-4 joints (revolute and prismatic), with random full inertials."""
    from cac_design.spec.dh import spec_from_dh_dict

    n = draw(st.integers(2, 4))
    links = []
    for k in range(n):
        prismatic = draw(st.booleans()) and k > 0
        lo, hi = (-0.3, 0.3) if prismatic else (-3.0, 3.0)
        mass = draw(st.floats(0.2, 3.0))
        a, b, c = (draw(st.floats(0.005, 0.05)) for _ in range(3))
        links.append(
            {
                "joint": "prismatic" if prismatic else "revolute",
                "a": draw(st.floats(-0.4, 0.4)),
                "alpha": draw(st.sampled_from([0.0, 1.5707963267948966, -1.5707963267948966, 0.4])),
                "d": draw(st.floats(-0.3, 0.3)),
                "theta": draw(st.floats(-1, 1)),
                "limits": [lo, hi],
                "mass": mass,
                "com": [draw(st.floats(-0.1, 0.1)) for _ in range(3)],
                "inertia": {"xx": b + c, "yy": a + c, "zz": a + b, "xy": 0.1 * a, "xz": 0.0, "yz": -0.1 * b},
                "viscous": draw(st.sampled_from([0.0, 0.3])),
                "coulomb": draw(st.sampled_from([0.0, 0.2])),
            }
        )
    g = draw(st.sampled_from([[0.0, 0.0, -9.81], [0.0, 0.0, 0.0], [1.0, -2.0, -9.0]]))
    return spec_from_dh_dict(
        {"name": "random-dh", "kind": draw(st.sampled_from(["dh", "dh-modified"])), "links": links, "gravity": g}
    )


@SETTINGS
@given(dh_chains(), st.integers(0, 2**31 - 1))
def test_spatial_identities_and_codegen_agree(spec, seed):
    from cac_design.symbolic.spatial_certify import structural_certificates as spatial_certificates

    model = derive(spec)
    certs = {c.name: c.holds for c in spatial_certificates(model, states=50)}
    assert all(certs.values()), certs
    funcs = casadi_functions(model)
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (5, spec.dof))
    DQ, DDQ = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    bt = model.batch(Q, DQ, DDQ)
    C = model.coriolis_batch(Q, DQ)
    for s in range(5):
        np.testing.assert_allclose(np.array(funcs["M"](Q[s])), bt["M"][s], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.array(funcs["C"](Q[s], DQ[s])), C[s], rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(np.array(funcs["Yo"](Q[s], DQ[s], DDQ[s])), bt["Yo"][s], rtol=1e-12, atol=1e-13)
        tau = np.array(funcs["ID"](Q[s], DQ[s], DDQ[s])).ravel()
        np.testing.assert_allclose(
            np.array(funcs["Yo"](Q[s], DQ[s], DDQ[s])) @ model.theta_vector,
            tau,
            rtol=1e-10,
            atol=1e-11 * max(1, np.abs(tau).max()),
        )

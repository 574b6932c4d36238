"""The exact trigonometric expansion of M behind the guaranteed bounds, against the recursions it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from cac_design.spec import LinkSpec, RobotSpec
from cac_design.spec.spatial import planar_as_spatial
from cac_design.symbolic.intervals import positive_definite as _positive_definite
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds.layout import Layout
from cac_design.symbolic.spatial_bounds.search import Evaluator
from cac_design.symbolic.spatial_model import derive_spatial
from cac_design.symbolic.trig_poly import TrigPolyM

ARM4 = RobotSpec(
    name="arm4",
    links=tuple(LinkSpec(length=0.4 - 0.05 * k, mass=1.2 - 0.15 * k, com=0.15, inertia=0.01) for k in range(4)),
)


@pytest.fixture(scope="module", params=["so101", "ur5", "scara", "arm4"])
def poly(request):
    model = derive_spatial(planar_as_spatial(ARM4)) if request.param == "arm4" else derive(request.param)
    return model, TrigPolyM(model)


def _states(model, N, seed):
    R = model.joint_ranges()
    return np.random.default_rng(seed).uniform(R[:, 0], R[:, 1], (N, model.dof))


def _local(tp, C, D):
    """The local basis g(δ) = (1, s, v, sv, v²) (prismatic (1, δ, δ²)) at the offsets D, as (N, 1, p) per axis."""
    out = []
    for i, pri in zip(tp.dims, tp.prismatic):
        d = D[:, i]
        if pri:
            g = np.stack([np.ones_like(d), d, d * d], axis=-1)
        else:
            s, v = np.sin(d), 1 - np.cos(d)
            g = np.stack([np.ones_like(d), s, v, s * v, v * v], axis=-1)
        out.append(g[:, None, :])
    return out


def test_the_expansion_is_M_everywhere_within_its_stated_error(poly):
    model, tp = poly
    Q = _states(model, 400, 1)
    M = Evaluator(model).point(Q)
    dev = np.abs(tp.evaluate(Q) - M)
    assert np.all(dev <= tp.error + 1e-13 * np.abs(M).max())
    assert tp.error.max() <= 1e-8 * np.abs(M).max()  # and the error bound is small, not vacuous


def test_local_expansion_about_box_centres_reproduces_M(poly):
    model, tp = poly
    C = _states(model, 64, 2)
    D = np.random.default_rng(3).uniform(-0.4, 0.4, C.shape)
    D[:, 0] = 0.0
    P = np.einsum("nvs,sab->nvab", tp.weights(tp.maps(C), _local(tp, C, D)), tp.Bs)[:, 0]
    M = Evaluator(model).point(C + D)
    assert np.abs(P - M).max() <= 1e-12 * np.abs(M).max() + tp.error.max()


def test_derivatives_and_christoffel_symbols_match_dual_numbers(poly):
    model, tp = poly
    Q = _states(model, 50, 4)
    Dm, _ = Evaluator(model).derivatives(Q, Q)
    scale = np.abs(Dm).max()
    for j in tp.dims:
        assert np.abs(tp.derivative(j).evaluate(Q) - Dm[j]).max() <= 1e-12 * scale
    G = tp.christoffel().evaluate(Q)
    n = model.dof
    for k, i, j in [(0, 1, 2), (n - 1, n - 1, 1), (1, 1, 1)]:
        ref = 0.5 * (Dm[i][:, k, j] + Dm[j][:, k, i] - Dm[k][:, i, j])
        assert np.abs(G[:, k, i, j] - ref).max() <= 1e-12 * scale


def test_joint_vertex_values_are_the_multi_affine_part_at_the_triangle_vertices():
    model = derive("so101")
    tp = TrigPolyM(model)
    lay = Layout(tp)
    assert lay.joint
    C = _states(model, 5, 5)
    W = np.full_like(C, 0.3)
    mp = tp.maps(C)
    tri = lay.triangle(tp, W)
    F = lay.joint_vertices(tp, mp, tri, np.broadcast_to(tp.Bs.reshape(len(tp.Bs), -1), (5, len(tp.Bs), 25)))
    for vertex in (0, 7, -1):  # C order over the axes, three choices each
        choice = np.unravel_index(vertex % F.shape[1], (3,) * len(tp.dims))
        vecs = []
        for V, q, p in zip(tri, choice, tp.sizes):
            e = np.zeros((5, 1, p))
            e[:, 0, 0], e[:, 0, 1], e[:, 0, 2] = 1.0, V[:, q, 0], V[:, q, 1]
            vecs.append(e)
        direct = tp.weights(mp, vecs)[:, 0] @ tp.Bs.reshape(len(tp.Bs), -1)
        assert np.allclose(F[:, vertex], direct, rtol=1e-12, atol=1e-16)


def test_the_triangles_contain_the_arcs_they_stand_for():
    model = derive("scara")  # revolute and prismatic axes
    tp = TrigPolyM(model)
    lay = Layout(tp)
    for w in (0.01, 0.3, 1.0, 1.2, 3.0):
        tri = lay.triangle(tp, np.full((1, model.dof), w))
        for V, pri in zip(tri, tp.prismatic):
            d = np.linspace(-w, w, 2001)
            pts = np.stack([d, d * d] if pri else [np.sin(d), 1 - np.cos(d)], axis=1)
            a, b, c = V[0]
            # barycentric coordinates of every arc point must be ≥ 0
            T = np.array([b - a, c - a]).T
            lam = np.linalg.solve(T, (pts - a).T)
            assert np.all(lam >= -1e-12) and np.all(lam.sum(axis=0) <= 1 + 1e-12), (w, pri)


def test_a_polynomial_that_is_not_M_is_refused():
    model = derive("scara")
    tp = TrigPolyM(model)
    tp.B = tp.B.copy()
    tp.B.reshape(-1, model.dof, model.dof)[3, 1, 1] += 1e-3  # as if M had a term the fit missed
    with pytest.raises(ArithmeticError, match="trigonometric polynomial"):
        tp._check()


def test_cholesky_proof_of_definiteness_agrees_with_eigenvalues_and_never_errs_on_the_unsafe_side():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(4000, 6, 6))
    A = A @ np.swapaxes(A, 1, 2) / 6 + rng.uniform(-1.0, 0.5, (4000, 1, 1)) * np.eye(6)
    lam = np.linalg.eigvalsh(A)[:, 0]
    shift = rng.uniform(0, 0.2, 4000)
    ok = _positive_definite(A, shift)
    assert not np.any(ok & (lam <= shift))  # never a false proof
    clear = np.abs(lam - shift) > 1e-9
    assert np.array_equal(ok[clear], (lam > shift)[clear])

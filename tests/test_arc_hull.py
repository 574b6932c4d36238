"""The arc hull: control points enclose the harmonics, their rounding is bounded, the vertex tensors enclose
the expansion over a box, and the power-trace norm bounds the spectral norm from above."""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest
from scipy.optimize import linprog

from cac_design.symbolic.arc_hull import BERNSTEIN4, HARMONIC_NUMERATORS, ArcHull, axis_points, bernstein_of_powers
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds.hull import christoffel_hull, power_norm, power_norm_max
from cac_design.symbolic.trig_poly import TrigPolyM, _harmonics


def _bernstein(j: int, deg: int, u):
    return math.comb(deg, j) * u**j * (1 - u) ** (deg - j)


def test_bernstein_coefficients_reproduce_the_powers():
    u = np.linspace(0, 1, 11)
    for deg in (2, 4):
        E = bernstein_of_powers(deg)
        for k in range(deg + 1):
            val = sum(E[k, j] * _bernstein(j, deg, u) for j in range(deg + 1))
            assert np.allclose(val, (2 * u - 1) ** k, atol=1e-14)


def test_numerators_are_the_harmonics_times_the_rational_weight():
    d = np.linspace(-1.4, 1.4, 29)
    t = np.tan(d / 2)
    num = HARMONIC_NUMERATORS @ np.stack([t**k for k in range(5)])
    h = _harmonics(d, False).T
    assert np.allclose(num / (1 + t * t) ** 2, h, atol=1e-14)


def _barycentric(V: np.ndarray, x: np.ndarray) -> np.ndarray | None:
    """Nonnegative weights λ (Σ = 1) with λ V = x, or None (an LP)."""
    r = V.shape[0]
    A = np.vstack([V.T, np.ones((1, r))])
    b = np.concatenate([x, [1.0]])
    res = linprog(np.zeros(r), A_eq=A, b_eq=b, bounds=[(0, None)] * r, method="highs")
    return res.x if res.status == 0 else None


@pytest.mark.parametrize("kind", ["bezier", "arc", "arc2", "prismatic"])
def test_axis_points_hold_the_harmonics_of_every_angle_in_the_box(kind):
    rng = np.random.default_rng(5)
    for w in (0.05, 0.3, 0.6, 1.1 if kind != "arc2" else 0.69):
        c = rng.uniform(-3, 3, 4)
        V, phi = axis_points(kind, c, np.full(4, w))
        for b in range(4):
            for x in np.linspace(-w, w, 9):
                q = c[b] + x
                h = _harmonics(np.array([q]), kind == "prismatic")[0]
                used = {"bezier": [0, 1, 2, 3, 4], "arc": [0, 1, 2], "arc2": [0, 3, 4], "prismatic": [0, 1, 2]}[kind]
                lam = _barycentric(V[b][:, used], h[used])
                assert lam is not None, (kind, w, x)
        # and not much larger than needed: an angle a little beyond the box falls outside (Bézier: the tangent
        # triangle's apex is further; checked where the hull is tight)
        if kind == "arc" and w <= 0.6:
            h = _harmonics(np.array([c[0] + 1.3 * w]), False)[0]
            assert _barycentric(V[0][:, [0, 1, 2]], h[[0, 1, 2]]) is None


def _in_hull_up_to(V: np.ndarray, x: np.ndarray, radius: np.ndarray) -> bool:
    """Whether some convex combination of the rows of V lies within ``radius`` of x entrywise (an LP)."""
    r = V.shape[0]
    A = np.vstack([V.T, -V.T])
    b = np.concatenate([x + radius, radius - x])
    res = linprog(np.zeros(r), A_ub=A, b_ub=b, A_eq=np.ones((1, r)), b_eq=[1.0], bounds=[(0, None)] * r, method="highs")
    return res.status == 0


def test_arc_affine_points_hold_the_harmonics_up_to_their_box_and_need_it():
    """Three points and a box for a Bézier axis: every angle of the box within them, and half the box too little."""
    rng = np.random.default_rng(12)
    for w in (0.05, 0.3, 0.6, 1.1, 1.2):
        c = rng.uniform(-3, 3, 4)
        V, phi = axis_points("arc_affine", c, np.full(4, w))
        assert V.shape == (4, 3, 5)
        for b in range(4):
            X = c[b] + np.linspace(-w, w, 41)
            H = _harmonics(X, False)
            assert all(_in_hull_up_to(V[b], h, phi[b] + 1e-12) for h in H), (w, b)
            if w >= 0.3:  # the double angle's box is attained (cos δ halfway between cos w and 1)
                assert not all(_in_hull_up_to(V[b], h, 0.5 * phi[b]) for h in H), (w, b)


def test_arc_affine_points_are_within_their_rounding_bound_of_the_exact_ones():
    """The points against 50-digit ones for the same (float) centre and width; the rest of φ is the box."""
    rng = np.random.default_rng(13)
    c, w = rng.uniform(-3, 3, 8), rng.uniform(1e-6, 1.2, 8)
    V, phi = axis_points("arc_affine", c, w)
    with mpmath.workdps(50):
        for b in range(8):
            cb, wb = mpmath.mpf(float(c[b])), mpmath.mpf(float(w[b]))
            cw, sw = mpmath.cos(wb), mpmath.sin(wb)
            rho1 = (1 - cw) ** 2 / 4
            box = [0, 0, 0, rho1, sw * (1 - cw)]
            R = mpmath.zeros(5, 5)
            R[0, 0] = 1
            R[1, 1], R[1, 2], R[2, 1], R[2, 2] = mpmath.cos(cb), -mpmath.sin(cb), mpmath.sin(cb), mpmath.cos(cb)
            R[3, 3], R[3, 4] = mpmath.cos(2 * cb), -mpmath.sin(2 * cb)
            R[4, 3], R[4, 4] = mpmath.sin(2 * cb), mpmath.cos(2 * cb)
            for j, (x, y) in enumerate([(1 / cw, 0), (cw, sw), (cw, -sw)]):
                H = mpmath.matrix([1, x, y, -1 - 2 * cw + 2 * (1 + cw) * x - rho1, (1 + cw) * y])
                exact = R * H
                for a in range(5):
                    reach = sum(abs(R[a, e]) * box[e] for e in range(5))  # the box, rotated
                    assert abs(exact[a] - mpmath.mpf(float(V[b, j, a]))) + reach <= mpmath.mpf(float(phi[b, a]))


def test_bezier_control_points_are_within_their_rounding_bound_of_the_exact_ones():
    rng = np.random.default_rng(8)
    c, w = rng.uniform(-3, 3, 6), rng.uniform(0.01, 1.15, 6)
    V, phi = axis_points("bezier", c, w)
    E = [[Fraction(0)] * 5 for _ in range(5)]
    for k in range(5):  # exact Bernstein coefficients of (2u − 1)^k
        a = [Fraction(math.comb(k, m) * 2**m * (-1) ** (k - m)) for m in range(k + 1)] + [Fraction(0)] * (4 - k)
        for j in range(5):
            E[k][j] = sum(Fraction(math.comb(j, m), math.comb(4, m)) * a[m] for m in range(j + 1))
    assert np.allclose(BERNSTEIN4, np.array([[float(x) for x in r] for r in E]), rtol=0, atol=1e-16)
    with mpmath.workdps(50):
        for b in range(6):
            tau = mpmath.mpf(float(np.nextafter(np.tan(0.5 * w[b]) * (1 + 4 * np.finfo(float).eps), np.inf)))
            assert tau >= mpmath.tan(mpmath.mpf(float(w[b])) / 2)
            cb = mpmath.mpf(float(c[b]))
            R = mpmath.zeros(5, 5)
            R[0, 0] = 1
            R[1, 1], R[1, 2], R[2, 1], R[2, 2] = mpmath.cos(cb), -mpmath.sin(cb), mpmath.sin(cb), mpmath.cos(cb)
            R[3, 3], R[3, 4] = mpmath.cos(2 * cb), -mpmath.sin(2 * cb)
            R[4, 3], R[4, 4] = mpmath.sin(2 * cb), mpmath.cos(2 * cb)
            for j in range(5):
                bj = [
                    sum(
                        int(HARMONIC_NUMERATORS[h, k]) * tau**k * mpmath.mpf(E[k][j].numerator) / E[k][j].denominator
                        for k in range(5)
                    )
                    for h in range(5)
                ]
                P = mpmath.matrix([x / bj[0] for x in bj])
                exact = R * P
                for a in range(5):
                    assert abs(exact[a] - mpmath.mpf(float(V[b, j, a]))) <= mpmath.mpf(float(phi[b, a]))


def test_vertex_tensors_enclose_the_expansion_over_the_box():
    """Exact membership (an LP per state) for the SCARA's Christoffel symbols: 27 vertex tensors per box."""
    model = derive("scara")
    gp = TrigPolyM(model).christoffel()
    hull = ArcHull(gp)
    assert hull.kinds == ["arc", "prismatic", "arc"] and hull.nvert == 27
    rng = np.random.default_rng(2)
    R = model.joint_ranges()
    C = rng.uniform(R[:, 0], R[:, 1], (6, model.dof))
    W = np.minimum(0.5, 0.5 * (R[:, 1] - R[:, 0]))[None, :] * rng.uniform(0.2, 1.0, (6, 1))
    F, err = hull.vertices(C, W)
    assert F.shape == (6, 27, model.dof**3) and np.all(err >= gp.error.reshape(-1))
    for b in range(6):
        Q = C[b] + rng.uniform(-1, 1, (8, model.dof)) * W[b]
        for Fq in gp.evaluate(Q).reshape(8, -1):
            # Σ μ_v F_v − F(q) within err: variables μ (27) and slack-free bounds as inequalities
            A = np.vstack([F[b].T, -F[b].T])
            ub = np.concatenate([Fq + err[b] + 1e-15, -(Fq - err[b] - 1e-15)])
            res = linprog(
                np.zeros(27),
                A_ub=A,
                b_ub=ub,
                A_eq=np.ones((1, 27)),
                b_eq=[1.0],
                bounds=[(0, None)] * 27,
                method="highs",
            )
            assert res.status == 0
        # and the hull is not trivially large: far states are outside it
        far = gp.evaluate(np.where(np.arange(model.dof) == 1, R[:, 1], C[b] + 2.5 * W[b])[None])[0].reshape(-1)
        assert np.abs(F[b] - far).max() > 0


def test_ur5_hull_is_sparse_contraction_of_the_dense_one():
    model = derive("ur5")
    gp = TrigPolyM(model).christoffel()
    hull = christoffel_hull(gp)
    assert hull is not None and hull.kinds == ["bezier"] * 4 + ["arc2"] and hull.nvert == 1875
    rng = np.random.default_rng(4)
    C, W = rng.uniform(-3, 3, (2, 6)), np.full((2, 6), 0.4)
    Vs = [hull.axis_vertices(k, C[:, i], W[:, i])[0] for k, i in enumerate(gp.dims)]
    F = hull.contract(Vs)
    # the same sum term by term over the support
    ref = np.zeros_like(F)
    grid = np.array(np.unravel_index(np.arange(hull.nvert), hull.counts)).T
    for alpha, B in zip(gp.alpha, hull.Bs):
        w = np.ones((2, hull.nvert))
        for k in range(len(gp.dims)):
            w = w * Vs[k][:, grid[:, k], alpha[k]]
        ref += w[:, :, None] * B[None, None, :]
    assert np.allclose(F, ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())


def test_scratch_arrays_grow_to_the_largest_shape_and_keep_their_entries():
    from cac_design.symbolic.scratch import Scratch

    sc = Scratch(limit=2)
    a = sc.get(("a",), (2, 3), zero=True)
    assert a.shape == (2, 3) and a.flags.c_contiguous and not a.any()
    a[:, 1] = 7.0
    b = sc.get(("a",), (1, 3), zero=True)  # smaller: the same memory, what the last caller left
    assert np.shares_memory(a, b) and b[0, 1] == 7.0 and b[0, 0] == 0.0
    c = sc.get(("a",), (4, 3), zero=True)  # larger: grown, zeros
    assert c.shape == (4, 3) and not c.any() and not np.shares_memory(a, c)
    sc.get(("b",), (5,))
    sc.get(("c",), (5,))  # beyond the limit: the oldest key dropped
    assert len(sc) == 2 and sc.nbytes() == 80


def test_the_contraction_gives_the_same_tensors_whatever_was_contracted_before():
    """The kept work arrays (their empty slots zero) leave no trace: contractions of different sizes, coefficients
    and widths, in turn, equal those of a fresh hull bit for bit, and a pickled hull starts with none."""
    import pickle

    model = derive("so101")
    gp = TrigPolyM(model).christoffel()
    hull = christoffel_hull(gp)
    rng = np.random.default_rng(11)
    R = model.joint_ranges()
    for N, width in [(3, 0.3), (5, 0.05), (3, 0.6), (1, 0.2), (5, 0.3)]:
        C = rng.uniform(R[:, 0], R[:, 1], (N, model.dof))
        W = np.full((N, model.dof), width)
        F, err = hull.vertices(C, W)
        fresh = pickle.loads(pickle.dumps(hull))
        assert len(fresh._scratch) == 0
        F0, err0 = fresh.vertices(C, W)
        assert np.array_equal(F, F0) and np.array_equal(err, err0)
    assert len(hull._scratch) > 0


def test_power_norm_bounds_the_spectral_norm_from_above_and_closely():
    rng = np.random.default_rng(6)
    U = rng.normal(size=(500, 6, 21)) * rng.uniform(1e-3, 1e3, (500, 1, 1))
    U[:100] = rng.normal(size=(100, 6, 1)) * rng.normal(size=(100, 1, 21))  # rank one
    exact = np.linalg.norm(U, ord=2, axis=(1, 2))
    bound = power_norm(U)
    assert np.all(bound >= exact)
    assert np.all(bound <= exact * 6 ** (1 / 32) * (1 + 1e-9))
    assert np.all(bound[:100] <= exact[:100] * (1 + 1e-9))  # exact up to rounding for rank one


def test_the_largest_power_norm_is_found_bit_for_bit_without_the_power_trace_everywhere():
    """power_norm_max skips the matrices whose cap is below a value found: its maxima are power_norm's, exactly
    (vertices of very different sizes, rank one, all zero, a NaN, traces too small to skip)."""
    rng = np.random.default_rng(7)
    U = rng.normal(size=(30, 150, 6, 21)) * rng.uniform(1e-2, 1.0, (30, 150, 1, 1)) ** 3
    U[:5] = rng.normal(size=(5, 150, 6, 1)) * rng.normal(size=(5, 150, 1, 21))  # rank one
    U[5] = 0.0
    U[6, 3, 2, 7] = np.nan
    U[7] *= 1e-160  # traces below 1e-290: every matrix taken
    U[8, :, :, :] = U[8, :1]  # all equal: ties
    want = power_norm(U).max(axis=1)
    got = power_norm_max(U)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(got[6]) and got[5] == 1e-300


@pytest.mark.slow
def test_the_panda_hull_takes_its_weak_last_axis_on_three_points_and_still_encloses_the_expansion():
    """Five Bézier axes and q7 (4 % of the coefficients) as ``arc_affine``: 9,375 vertex tensors instead of 15,625,
    and Γ(q) at states in a box is a convex combination of them up to the error bound (an LP per state)."""
    model = derive("panda")
    gp = TrigPolyM(model).christoffel()
    hull = christoffel_hull(gp)
    assert hull is not None and hull.kinds == ["bezier"] * 5 + ["arc_affine"] and hull.nvert == 9375
    rng = np.random.default_rng(14)
    R = model.joint_ranges()
    C = rng.uniform(R[:, 0], R[:, 1], (1, model.dof))
    W = np.full((1, model.dof), 0.6)
    F, err = hull.vertices(C, W)
    Q = C[0] + rng.uniform(-1, 1, (2, model.dof)) * W[0]
    Q[0, gp.dims[-1]] = C[0, gp.dims[-1]] + W[0, gp.dims[-1]]  # q7 at the edge, where its box is attained
    for Fq in gp.evaluate(Q).reshape(2, -1)[:, hull.cols] * hull.scale:
        assert _in_hull_up_to(F[0], Fq, err[0] + 1e-12)

"""Guaranteed bounds: interval arithmetic is sound, bounds hold at random states, singular M is never certified."""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cac_design.spec import LinkSpec, RobotSpec, load_robot
from cac_design.spec.urdf import spec_from_urdf_text
from cac_design.symbolic.certify import certify, inertia_bounds
from cac_design.symbolic.intervals import INTERVAL_OPS, Interval, positive_definite, positive_definite_packed
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import SETTINGS, coriolis_bound, eigenvalue_bound, kinetic_energy_ceiling
from cac_design.symbolic.spatial_bounds.coriolis import c_boxes, christoffel_from, tight_at, unfold_max, unfold_norms
from cac_design.symbolic.spatial_bounds.eigen import box_test
from cac_design.symbolic.spatial_bounds.hull import (
    c_hull_bound,
    christoffel_hull,
    hull_box_test,
    hull_scores,
    mass_hull,
    v_unfolding,
)
from cac_design.symbolic.spatial_bounds.layout import Layout
from cac_design.symbolic.spatial_bounds.search import Evaluator
from cac_design.symbolic.spatial_certify import certify_spatial
from cac_design.symbolic.tensor_norm import QuarticNorm
from cac_design.symbolic.trig_poly import TrigPolyM, product_grid

sys.path.insert(0, str(Path(__file__).resolve().parent))
from golden_robots import ROBOTS  # noqa: E402

finite = st.floats(-20, 20, allow_nan=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(finite, finite, finite, finite, st.floats(0, 1), st.floats(0, 1))
def test_interval_operations_contain_every_point_result(a, b, c, d, s, t):
    x = Interval(min(a, b), max(a, b))
    y = Interval(min(c, d), max(c, d))
    # points of the intervals (the interpolation's own rounding can step past an end: clipped back)
    px = min(max(x.lo + s * (x.hi - x.lo), x.lo), x.hi)
    py = min(max(y.lo + t * (y.hi - y.lo), y.lo), y.hi)
    for iv, val in (
        (x + y, px + py),
        (x - y, px - py),
        (x * y, px * py),
        (x * 0.37, px * 0.37),
        (-x, -px),
        (INTERVAL_OPS.sin(x), math.sin(px)),
        (INTERVAL_OPS.cos(x), math.cos(px)),
    ):
        assert iv.lo <= val <= iv.hi


def test_trigonometric_ranges_find_interior_extrema():
    iv = INTERVAL_OPS.cos(Interval(np.array([-0.1, 3.0, 1.0]), np.array([0.1, 3.3, 1.2])))
    assert iv.hi[0] == 1.0 and iv.lo[1] == -1.0 and iv.hi[2] < math.cos(1.0) + 1e-14


def _sampled(model, n=3000, seed=9):
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (n, model.dof))
    return np.linalg.eigvalsh(model.batch(Q)["M"])


@pytest.fixture(scope="module")
def scara():
    return derive("scara")


def test_scara_eigenvalue_bounds_are_guaranteed_and_tight(scara):
    lo = eigenvalue_bound(scara, "min")
    hi = eigenvalue_bound(scara, "max")
    ev = _sampled(scara)
    assert lo.guaranteed and hi.guaranteed
    assert lo.value <= ev[:, 0].min() and ev[:, -1].max() <= hi.value
    assert lo.value >= 0.8 * lo.attained and hi.value <= hi.attained / 0.8


def test_scara_coriolis_bound_holds_at_random_states(scara):
    c = coriolis_bound(
        scara, time_limit=120.0
    )  # a cap for safety only: the initial grid must not be cut on a loaded machine
    rng = np.random.default_rng(2)
    R = scara.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (2000, 4))
    X, Y = rng.normal(size=(2000, 4)), rng.normal(size=(2000, 4))
    C = scara.coriolis_batch(Q, X)
    ratio = np.linalg.norm(np.einsum("nij,nj->ni", C, Y), axis=1) / (
        np.linalg.norm(X, axis=1) * np.linalg.norm(Y, axis=1)
    )
    assert c.guaranteed and ratio.max() <= c.value and c.attained <= c.value


@pytest.mark.parametrize("robot", ["ur5", "panda", "so101", "scara"])
def test_kinetic_energy_ceiling_bounds_the_sampled_maximum(robot):
    model = derive(robot)
    ceiling, _ = kinetic_energy_ceiling(model)
    assert _sampled(model, 2000)[:, -1].max() <= ceiling


SINGULAR = """<?xml version="1.0"?><robot name="singular">
<link name="a"/>
<link name="b"><inertial><mass value="2"/><origin xyz="0.3 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="c"><inertial><mass value="0.5"/><origin xyz="0 0 0.1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"""


def test_a_link_with_neither_mass_offset_nor_inertia_is_not_certified():
    # the last body's mass sits on its own joint axis and it has no inertia: M is singular everywhere
    model = derive(spec_from_urdf_text(SINGULAR))
    cert = certify_spatial(model, time_limit=2.0)
    assert not cert.all_hold and not cert.rho_min.guaranteed
    planar = RobotSpec(
        name="p", links=(LinkSpec(length=0.5, mass=1.0), LinkSpec(length=0.3, mass=0.5, com=0.0, inertia=0.0))
    )
    assert not certify(derive(planar)).all_hold


def test_planar_three_link_rho_min_is_now_tight():
    model = derive(ROBOTS["arm3-distributed"])
    lo, _ = inertia_bounds(model)
    assert lo.guaranteed and lo.value >= 0.9 * lo.attained
    ev = np.array(
        [
            np.linalg.eigvalsh(np.array(model.numeric(model.M).subs(dict(zip(model.q, q))), dtype=float))[0]
            for q in np.random.default_rng(3).uniform(-np.pi, np.pi, (200, 3))
        ]
    )
    assert lo.value <= ev.min()


def test_builtin_certification_reports_what_it_proves():
    cert = certify(derive("scara"))
    assert cert.all_hold and cert.rho_min.guaranteed and cert.rho_max.guaranteed
    assert load_robot("scara").dof == 4


def _one_wide_axis(model, dims: np.ndarray, hull, N: int, narrow: float, seed: int):
    """N boxes of half-width ``narrow`` on every joint but one random angle of ``dims``, wide within the hull's
    limit there: (lo, hi, the wide joint per box)."""
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    axis = rng.choice(len(dims), N)
    wide = dims[axis]
    W = np.full((N, model.dof), narrow)
    W[np.arange(N), wide] = np.minimum(0.95 * hull.max_width()[axis], 0.45 * (R[wide, 1] - R[wide, 0]))
    C = rng.uniform(R[:, 0] + W, R[:, 1] - W)
    return C - W, C + W, wide


def _box_samples(model, lo, hi, per, seed):
    rng = np.random.default_rng(seed)
    out = []
    for a, b in zip(lo, hi):
        pts = rng.uniform(a, b, (per, len(a)))
        corners = np.array(
            [[(b if bit else a)[i] for i, bit in enumerate(bits)] for bits in itertools.product((0, 1), repeat=len(a))]
        )[: per // 2]
        out.append(np.concatenate([pts, corners]))
    return np.array(out)


@pytest.mark.parametrize("method", ["local", "hull"])
@pytest.mark.parametrize("robot", ["so101", "scara"])
@pytest.mark.parametrize("side", ["min", "max"])
def test_a_box_certificate_is_never_contradicted_by_a_state_in_the_box(robot, side, method):
    # the independent check of the proof: boxes of many widths, targets on both sides of the
    # sampled extreme; a pass claims lambda(M(q)) beyond t for every q in the box
    model = derive(robot)
    tp = TrigPolyM(model)
    lay = Layout(tp)
    hull = mass_hull(tp)
    assert hull is not None
    ev = Evaluator(model)
    rng = np.random.default_rng(21)
    R = model.joint_ranges()
    C = rng.uniform(R[:, 0], R[:, 1], (120, model.dof))
    W = rng.choice([0.02, 0.1, 0.3, 0.6], (120, 1)) * np.ones((1, model.dof))
    lo, hi = np.maximum(C - W, R[:, 0]), np.minimum(C + W, R[:, 1])
    S = _box_samples(model, lo, hi, 48, 22)
    lam = np.linalg.eigvalsh(ev.point(S.reshape(-1, model.dof))).reshape(S.shape[0], S.shape[1], -1)
    ext = lam[:, :, 0].min(axis=1) if side == "min" else lam[:, :, -1].max(axis=1)
    passed_below = 0
    passed = {}
    for f in (0.9, 0.99, 1.0005, 1.05):
        t = ext * f if side == "min" else ext / f
        ok, _ = (
            box_test(tp, lay, lo, hi, t, side) if method == "local" else hull_box_test(tp, lay, hull, lo, hi, t, side)
        )
        passed[f] = ok
        if f > 1:
            assert not ok.any(), f"a box passed at a target beyond a value attained in it ({f})"
        else:
            passed_below += int(ok.sum())
    assert passed_below > 20  # and the test is not vacuous: most narrow boxes pass
    if method == "hull":  # no remainder: on the widest boxes it passes where the local expansion does not
        wide = W[:, 0] == 0.6
        local, _ = box_test(tp, lay, lo, hi, ext * 0.9 if side == "min" else ext / 0.9, side)
        assert passed[0.9][wide].sum() >= local[wide].sum()
        if robot == "so101":  # (the SCARA's boxes all pass both)
            assert passed[0.9][wide].sum() >= 0.4 * wide.sum() > 4 * local[wide].sum()


@pytest.mark.parametrize(
    "robot", ["so101", "ur5", "scara"]
)  # Bézier axes; the UR5's and the SCARA's arcs, a prismatic axis
@pytest.mark.parametrize("side", ["min", "max"])
def test_a_hull_box_is_split_along_the_axis_whose_relaxation_fails(robot, side):
    # boxes narrow on every axis but one: where the vertex matrices fail while M itself clears the target in
    # the box, only the wide axis' control points are off the curve, so the split must be along it
    model = derive(robot)
    tp = TrigPolyM(model)
    hull = mass_hull(tp)
    ev = Evaluator(model)
    dims = np.array(tp.dims)
    lo, hi, wide = _one_wide_axis(model, dims, hull, 60, 0.02, 41)
    S = _box_samples(model, lo, hi, 48, 43)
    lam = np.linalg.eigvalsh(ev.point(S.reshape(-1, model.dof))).reshape(S.shape[0], S.shape[1], -1)
    ext = lam[:, :, 0].min(axis=1) if side == "min" else lam[:, :, -1].max(axis=1)
    t = 0.995 * ext if side == "min" else ext / 0.995
    ok, scores = hull_box_test(tp, Layout(tp), hull, lo, hi, t, side)
    relaxed = ~ok & (scores.max(axis=1) > 0)
    assert relaxed.sum() >= 10  # the case arises
    assert np.array_equal(dims[np.argmax(scores[relaxed], axis=1)], wide[relaxed])


def test_the_v_unfolding_is_gathered_from_the_hulls_packed_entries():
    n = 5
    rng = np.random.default_rng(3)
    G = rng.normal(size=(n, n, n))
    G = G + G.transpose(0, 2, 1)  # Γ_kij = Γ_kji
    iu, ju = np.triu_indices(n)
    scale = np.tile(np.where(iu == ju, 1.0, np.nextafter(np.sqrt(2.0), np.inf)), n)
    packed = G[:, iu, ju].reshape(-1) * scale
    vidx, voff = v_unfolding(n)
    div = np.where(voff, scale[vidx], 1.0)
    V = G.transpose(1, 0, 2).reshape(n, n * n)  # rows i, columns (k, j)
    assert np.allclose(packed[vidx] / div, V, rtol=4e-16, atol=0)
    # and its norm is max_x ‖C(x)‖_F, C(x)_kj = Σ_i Γ_kij x_i
    x = np.linalg.svd(V)[0][:, 0]
    assert np.isclose(np.linalg.norm(np.einsum("kij,i->kj", G, x)), np.linalg.norm(V, 2))


@pytest.mark.parametrize("robot", ["so101", "ur5"])
def test_a_coriolis_hull_box_is_split_along_its_one_wide_axis(robot):
    """Boxes narrow on every axis but one: the hull's head drops most when that axis keeps its faces only."""
    model = derive(robot)
    gp = TrigPolyM(model).christoffel()
    hull = christoffel_hull(gp)
    dims = np.array(gp.dims)
    lo, hi, wide = _one_wide_axis(model, dims, hull, 40, 0.01, 42)
    bound, scores = c_hull_bound(gp, hull, lo, hi)
    signal = scores.max(axis=1) > 1e-9 * bound
    assert signal.sum() >= len(lo) // 2  # the head sits off the box's faces on most of them
    assert np.array_equal(dims[np.argmax(scores[signal], axis=1)], wide[signal])
    U_only = c_hull_bound(gp, hull, lo, hi, thr=np.inf)[0]  # the second unfolding never computed
    assert np.all(bound <= U_only) and np.any(bound < 0.99 * U_only)


def test_hull_split_scores_fall_back_to_the_local_ones_without_a_signal():
    hull = mass_hull(TrigPolyM(derive("so101")))
    counts = tuple(hull.counts)
    local = np.arange(2 * len(counts), dtype=float).reshape(2, -1)
    fail = np.zeros((2,) + counts, dtype=bool)
    fail[0] = True  # every vertex fails: no axis stands out
    fail[1][(slice(None),) * 2 + (0,)] = True  # failures at an end point of the third axis only (M fails at a face)
    assert np.array_equal(hull_scores(hull, ~fail.reshape(2, -1), local), local)
    fail[1] = False
    fail[1][(slice(None),) + (2,)] = True  # the second axis' middle control point
    out = hull_scores(hull, ~fail.reshape(2, -1), local)
    assert np.argmax(out[1]) == 1 and np.array_equal(out[0], local[0])


@pytest.mark.parametrize("n", [1, 3, 7])
def test_the_packed_cholesky_proves_what_the_generic_one_does(n):
    # a second implementation of the same proof (Rump's margin), entry by entry instead of matrix by matrix:
    # the same verdicts on matrices whose smallest eigenvalue sits just above or below the shift
    rng = np.random.default_rng(n)
    K = 4000
    Q = np.linalg.qr(rng.normal(size=(K, n, n)))[0]
    lam = rng.uniform(0.01, 3.0, (K, n))
    shift = rng.uniform(0.0, 0.5, K)
    lam[:, 0] = shift + rng.choice([-1e-9, 1e-9, -1e-3, 1e-3, 0.2], K)
    A = np.einsum("kij,kj,klj->kil", Q, lam, Q)
    A = 0.5 * (A + np.swapaxes(A, 1, 2))
    iu, ju = np.triu_indices(n)
    packed = positive_definite_packed(A[:, iu, ju], n, shift, chunk=777)
    generic = positive_definite(A, shift)
    assert np.array_equal(packed, generic)
    truth = np.linalg.eigvalsh(A)[:, 0] > shift
    assert not np.any(packed & ~truth)  # never a pass below the shift
    clear = np.abs(lam[:, 0] - shift) > 1e-4
    assert np.array_equal(packed[clear], truth[clear])


@pytest.mark.parametrize("mode", ["joint", "split", "sos", "hull", "reduced"])
def test_coriolis_box_bounds_hold_at_states_in_the_box(mode):
    model = derive("so101")
    gp = TrigPolyM(model).christoffel()
    lay = Layout(gp, "joint" if mode in ("sos", "hull") else "split" if mode == "reduced" else mode)
    rng = np.random.default_rng(31)
    R = model.joint_ranges()
    C = rng.uniform(R[:, 0], R[:, 1], (40, model.dof))
    W = rng.choice([0.05, 0.2, 0.5], (40, 1)) * np.ones((1, model.dof))
    lo, hi = np.maximum(C - W, R[:, 0]), np.minimum(C + W, R[:, 1])
    bound, centre, _, Fc, _, _ = c_boxes(gp, lay, lo, hi)
    bound_local = bound
    if mode == "sos":  # the sum-of-squares head, a multiplier per box solved at its centre
        qn = QuarticNorm(model.dof)
        L = np.array([qn.multiplier(qn.gram(F)[0]) for F in Fc])
        rho = np.array([qn.residual(x) for x in L])
        unfolding = bound
        bound, centre = c_boxes(gp, lay, lo, hi, (qn, L, rho, np.ones(len(lo), dtype=bool), 0.0))[:2]
        assert np.all(bound <= unfolding) and np.any(bound < 0.95 * unfolding)
    if mode == "hull":  # the wide boxes' head from the arc hull, far below the local expansion's there
        local = bound
        bound, centre = c_boxes(gp, lay, lo, hi, hull=christoffel_hull(gp))[:2]
        wide = W[:, 0] == 0.5
        narrow = W[:, 0] == 0.05
        assert np.all(bound[narrow] == local[narrow]) and np.median(bound[wide] / local[wide]) < 0.7
    if mode == "reduced":  # split vertices: the hull takes every box, its weak wrist roll on three points
        full = c_boxes(gp, lay, lo, hi, hull=christoffel_hull(gp))[0]
        hull = christoffel_hull(gp, reduce=(3,))
        assert hull.kinds == ["bezier"] * 3 + ["arc_affine"] and hull.nvert == 375
        bound, centre = c_boxes(gp, lay, lo, hi, hull=hull)[:2]
        assert np.median(bound / bound_local) < 0.9 and np.median(bound / full) < 1.02
    S = _box_samples(model, lo, hi, 24, 32)
    Dm, Dr = Evaluator(model).derivatives(S.reshape(-1, model.dof), S.reshape(-1, model.dof))
    tight = tight_at(christoffel_from(Dm, Dr)[0], rng).reshape(S.shape[0], -1).max(axis=1)
    assert np.all(tight <= bound) and np.all(centre <= bound)
    assert np.median(tight / bound) > {"sos": 0.8, "hull": 0.7, "reduced": 0.7}.get(mode, 0.5)  # not vacuous
    if mode == "sos":  # narrow boxes: the bound is close to the value attained in them
        narrow = W[:, 0] == 0.05
        assert np.median(tight[narrow] / bound[narrow]) > 0.93


@pytest.mark.slow
def test_so101_bounds_are_guaranteed_tight_and_hold():
    model = derive("so101")
    lo, hi, c = eigenvalue_bound(model, "min"), eigenvalue_bound(model, "max"), coriolis_bound(model)
    assert lo.guaranteed and hi.guaranteed and c.guaranteed
    assert min(lo.tightness, hi.tightness, c.tightness) >= 0.8
    ev = _sampled(model, 3000)
    assert lo.value <= ev[:, 0].min() and ev[:, -1].max() <= hi.value


@pytest.mark.slow
def test_with_split_vertices_the_coriolis_hull_takes_every_box_and_the_bound_holds():
    """The Panda's path (more angles than the joint vertices take) on the SO-101: its four angles as if they were too
    many, so the hull takes every box, its weak wrist roll on three points (the vertex cap lowered to force it)."""
    forced = SETTINGS.replace(joint_c_max_dims=3, hull_max_vertices=400)
    model = derive("so101")
    c = coriolis_bound(model, budget=1200, settings=forced)
    assert c.guaranteed and c.boxes <= 1200 + 2
    assert "the 375 vertex tensors of their arc hull" in c.method and "1 weak angle on three points" in c.method
    assert "sums-of-squares" not in c.method
    local = coriolis_bound(
        model, budget=1200, use_hull=False, settings=forced
    )  # the local expansion alone (split vertices)
    assert c.value < 0.85 * local.value  # the hull's bound is the better one here (0.0234 against 0.0296)
    rng = np.random.default_rng(77)
    R = model.joint_ranges()
    Q = rng.uniform(R[:, 0], R[:, 1], (3000, model.dof))
    Dm, Dr = Evaluator(model).derivatives(Q, Q)
    sampled = float(tight_at(christoffel_from(Dm, Dr)[0], rng).max())
    assert sampled <= c.value and c.tightness >= 0.8


@pytest.mark.slow
def test_a_budget_short_of_the_goal_still_gives_a_guaranteed_bound_at_the_floor_or_above():
    # the SO-101's rho_m needs about 1,300 boxes at 0.97 of its sampled minimum: with less, the goal's third of the
    # budget is spent, the open boxes are closed at 0.8 and the floor's part raised while a whole raise closes
    # (with 2,500 up to the goal itself)
    model = derive("so101")
    ev = _sampled(model, 3000)[:, 0].min()
    results = {b: eigenvalue_bound(model, "min", budget=b) for b in (900, 1500, 2500)}
    for b, r in results.items():
        assert r.guaranteed, (b, r.method)
        assert r.value <= ev and r.value <= r.attained
        assert r.tightness >= 0.8 - 1e-12
    vals = [results[b].value for b in (900, 1500, 2500)]
    assert vals == sorted(vals) and vals[0] < vals[-1]  # more budget, a higher floor
    assert "target 0.8 of" in results[900].method and results[900].tightness < 0.85
    assert "target 0.97 of" in results[2500].method  # raised from the floor up to the goal


@pytest.mark.slow
def test_planar_four_link_rho_min_uses_the_spatial_bound():
    model = derive(
        RobotSpec(
            name="arm4",
            links=tuple(LinkSpec(length=0.4 - 0.05 * k, mass=1.2 - 0.15 * k, com=0.15, inertia=0.01) for k in range(4)),
        )
    )
    lo, _ = inertia_bounds(model)
    assert lo.guaranteed and lo.value >= 0.9 * lo.attained
    assert lo.value <= _sampled_planar(model).min()


def _sampled_planar(model, N=300):
    Q = np.random.default_rng(3).uniform(-np.pi, np.pi, (N, model.dof))
    return np.array(
        [np.linalg.eigvalsh(np.array(model.numeric(model.M).subs(dict(zip(model.q, q))), dtype=float))[0] for q in Q]
    )


def test_a_one_joint_arm_has_exact_bounds():
    one = SINGULAR.replace(
        '<link name="c"><inertial><mass value="0.5"/><origin xyz="0 0 0.1"/><inertia ixx="0" iyy="0" '
        'izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>',
        "",
    )
    one = one.replace(
        '<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.5 0 0"/>'
        '<axis xyz="0 0 1"/></joint>',
        "",
    )
    model = derive(spec_from_urdf_text(one))
    assert model.dof == 1
    cert = certify_spatial(model)
    # M = m r² + I_zz = 2 · 0.3² + 0.01
    assert cert.all_hold and cert.c.value == 0.0
    assert cert.rho_min.value <= 0.19 <= cert.rho_max.value and cert.rho_max.value - cert.rho_min.value < 1e-11


def test_a_prismatic_joint_locked_by_equal_limits_is_bounded():
    import dataclasses

    spec = load_robot("scara")
    bodies = list(spec.bodies)
    i = next(k for k, b in enumerate(bodies) if b.joint.type == "prismatic")
    bodies[i] = dataclasses.replace(bodies[i], joint=dataclasses.replace(bodies[i].joint, lower=0.1, upper=0.1))
    model = derive(dataclasses.replace(spec, bodies=tuple(bodies)))
    cert = certify_spatial(model)
    assert cert.all_hold and cert.rho_min.value <= _sampled(model, 500)[:, 0].min()


def test_the_largest_unfolding_norms_are_found_bit_for_bit_with_fewer_eigenvalues():
    """unfold_max skips the tensors whose Frobenius cap is below an eigenvalue found: its maxima are those of
    unfold_norms, exactly (sizes over six decades, rank one, all zero, ties)."""
    rng = np.random.default_rng(8)
    F = rng.normal(size=(20, 81, 5, 5, 5)) * rng.uniform(1e-2, 1.0, (20, 81, 1, 1, 1)) ** 3
    F[:4] = np.einsum("nvk,nvi,nvj->nvkij", *(rng.normal(size=(3, 4, 81, 5))))  # rank one
    F[4] = 0.0
    F[6] = F[6, :1]
    u, v = unfold_norms(F)
    um, vm = unfold_max(F)
    assert np.array_equal(um, u.max(axis=1))
    assert np.array_equal(vm, v.max(axis=1))


@pytest.mark.parametrize("shared", [True, False])
def test_the_triangle_vertex_tensors_are_the_weighted_sums_of_the_coefficients(shared):
    """joint_vertices against the definition: the weights of 1, s, v on every axis (TrigPolyM.weights of one-hot
    vectors), their sums with the coefficients (shared, or one set per box), mapped to each triangle vertex by
    (1, s_q, v_q) axis by axis."""
    model = derive("so101")
    gp = TrigPolyM(model)
    lay = Layout(gp, "joint")
    rng = np.random.default_rng(9)
    R = model.joint_ranges()
    N, d, n = 7, lay.d, gp.n
    C = rng.uniform(R[:, 0], R[:, 1], (N, n))
    W = rng.uniform(0.01, 0.5, (N, n))
    mp, tri = gp.maps(C), lay.triangle(gp, W)
    Kf = gp.Bs.reshape(len(gp.Bs), -1)
    if not shared:
        Kf = Kf[None] * rng.uniform(0.5, 2.0, (N, 1, Kf.shape[1]))
    trits = product_grid([3] * d)
    vecs = [np.broadcast_to(np.eye(p)[trits[:, k]][:, :p], (N, len(trits), p)) for k, p in enumerate(lay.sizes)]
    Wt = gp.weights(mp, vecs)
    T = (Wt @ Kf).reshape((N,) + (3,) * d + (-1,))
    for k, V in enumerate(tri):
        Vmap = np.concatenate([np.ones((N, 3, 1)), V], axis=2)
        T = np.einsum("nqc,nc...->nq...", Vmap, np.moveaxis(T, 1 + k, 1))
        T = np.moveaxis(T, 1, 1 + k)
    want = T.reshape(N, 3**d, -1)
    other = (gp.maps(C[::-1]), lay.triangle(gp, W[::-1] * 0.5))  # before: another chunk of the same size
    lay.joint_vertices(gp, *other, Kf if shared else Kf[::-1])
    got = lay.joint_vertices(gp, mp, tri, Kf)
    assert got.shape == want.shape
    scale = np.abs(want).max()
    assert np.allclose(got, want, rtol=1e-13, atol=1e-14 * scale)

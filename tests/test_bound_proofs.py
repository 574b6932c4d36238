"""A bound's partition as its proof: dyadic leaves that tile the ranges, tested again without a search."""

from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cac_design.codegen import bounds as bd, build_model
from cac_design.symbolic import partition as pt
from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import coriolis_bound, eigenvalue_bound
from cac_design.symbolic.spatial_bounds.search import split
from cac_design.symbolic.spatial_recheck import recheck


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(st.integers(1, 3), min_size=1, max_size=3),
    st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 2)), max_size=40),
)
def test_codes_give_the_searchs_boxes_bit_for_bit_and_tile_the_grid(pers, splits):
    """Random bisections, as the search makes them (:func:`cac_design.symbolic.spatial_bounds.search.split`): the codes rebuild the very same floats, the
    leaves tile the grid, and a leaf left out or given twice is refused."""
    d = len(pers)
    dims = list(range(1, d + 1))
    ranges = np.array([[-np.pi, np.pi], [-2.9, 2.9], [-0.3, 2.1], [-1.7, 0.4]])[: d + 1]
    codes = pt.grid_codes(pers)
    lo, hi = pt.boxes(codes, ranges, dims, pers)
    for pick, axis in splits:
        i = pick % len(lo)
        k = np.array([dims[axis % d]])
        clo, chi, ccd = split(lo[i : i + 1], hi[i : i + 1], k, codes[i : i + 1], dims)
        keep = np.arange(len(lo)) != i
        lo, hi, codes = (np.concatenate([a[keep], b]) for a, b in ((lo, clo), (hi, chi), (codes, ccd)))
    rlo, rhi = pt.boxes(codes, ranges, dims, pers)
    assert np.array_equal(rlo, lo) and np.array_equal(rhi, hi)
    assert pt.check_cover(codes, pers) is None
    assert pt.check_cover(codes[1:], pers) in ("no leaves",) or "holds no leaf" in pt.check_cover(codes[1:], pers)
    assert "overlap" in pt.check_cover(np.concatenate([codes, codes[-1:]]), pers)
    back = pt.decode(json.loads(json.dumps(pt.encode(codes, "int64"))))
    assert np.array_equal(back, codes)


@pytest.fixture(scope="module")
def so101():
    return derive("so101")


@pytest.fixture(scope="module")
def so101_rho_min(so101):
    return eigenvalue_bound(so101, "min")


def test_the_partition_of_a_search_proves_its_value_again(so101, so101_rho_min):
    r = so101_rho_min
    assert r.guaranteed and r.proof is not None
    v = recheck(so101, "rho_min", r.value, r.proof)
    assert v.ok and v.tested == v.leaves > 100, v.message
    spot = recheck(so101, "rho_min", r.value, r.proof, only=16)
    assert spot.ok and spot.tested == 16


def test_a_tampered_eigenvalue_certificate_is_refused(so101, so101_rho_min):
    r = so101_rho_min
    tighter = recheck(so101, "rho_min", 1.1 * r.value, r.proof)
    assert not tighter.ok and "beyond what its leaves prove" in tighter.message
    # the targets raised with the value: now the leaves' own tests fail
    forged = copy.deepcopy(r.proof)
    forged["targets"] = pt.encode(1.1 * pt.decode(r.proof["targets"]), "float64")
    assert not (v := recheck(so101, "rho_min", 1.1 * r.value, forged)).ok and "fail their test" in v.message
    missing = copy.deepcopy(r.proof)
    codes, tg = pt.decode(r.proof["codes"]), pt.decode(r.proof["targets"])
    missing["codes"], missing["targets"] = pt.encode(codes[1:], "int64"), pt.encode(tg[1:], "float64")
    v = recheck(so101, "rho_min", r.value, missing)
    assert not v.ok and "do not cover the joint ranges" in v.message and "holds no leaf" in v.message
    assert not recheck(so101, "rho_min", r.value, None).ok


def test_a_coriolis_partition_proves_its_value_and_a_tampered_one_is_refused():
    model = derive("scara")
    r = coriolis_bound(model)
    assert recheck(model, "c", r.value, r.proof).ok
    assert "below a leaf's recorded bound" in recheck(model, "c", r.value / 1.1, r.proof).message
    forged = copy.deepcopy(r.proof)
    forged["bound"] = pt.encode(pt.decode(r.proof["bound"]) / 1.1, "float64")
    v = recheck(model, "c", r.value / 1.1, forged)
    assert not v.ok and "bound c above the value" in v.message


def test_a_shipped_certificate_is_verified_at_load_and_a_tampered_one_is_refused(tmp_path, monkeypatch, caplog):
    mf = build_model("so101", cache_dir=tmp_path)
    real = bd.shipped_bounds(mf.meta["spec"])
    if real["rho_min"].proof is None:
        pytest.skip("the shipped so101 certificate has no partition (python tests/regen_bounds.py so101)")
    b = real["rho_min"]
    spot_cache = tmp_path / "spot"
    assert bd.verify_shipped(mf, "rho_min", b, cache_dir=spot_cache)
    assert bd.verify_shipped(mf, "rho_min", b, recheck="full", cache_dir=tmp_path)
    # both verdicts are cached: a second request of either runs no test, and a full verdict serves a spot request
    monkeypatch.setattr(
        "cac_design.symbolic.spatial_recheck.recheck",
        lambda *a, **k: (_ for _ in ()).throw(AssertionError("re-checked again")),
    )
    assert bd.verify_shipped(mf, "rho_min", b, recheck="full", cache_dir=tmp_path)
    assert bd.verify_shipped(mf, "rho_min", b, cache_dir=tmp_path)
    assert bd.verify_shipped(mf, "rho_min", b, cache_dir=spot_cache)
    with pytest.raises(AssertionError, match="re-checked again"):  # a spot verdict does not serve a full request
        bd.verify_shipped(mf, "rho_min", b, recheck="full", cache_dir=spot_cache)
    with pytest.raises(AssertionError, match="re-checked again"):  # nor is any verdict used without the cache
        bd.verify_shipped(mf, "rho_min", b, cache_dir=tmp_path, use_cache=False)
    monkeypatch.undo()
    tampered = dataclasses.replace(b, value=1.1 * b.value)
    with caplog.at_level("WARNING", logger="cac_design"):
        assert not bd.verify_shipped(mf, "rho_min", tampered, cache_dir=tmp_path)
    assert "is rejected: the value" in caplog.text
    assert not bd.verify_shipped(mf, "rho_min", dataclasses.replace(b, proof=None), cache_dir=tmp_path)


@pytest.mark.parametrize("name", ["scara", "so101", "ur5", "panda"])
def test_every_shipped_certificate_carries_a_partition_that_covers_and_proves_it(name):
    """Every leaf is tested again for the small arms (a proof, a few seconds); for the UR5 and the Panda the cover,
    the value and the leaves nearest to failing (their full re-check: ``cac-design derive ROBOT --recheck``)."""
    from cac_design.spec.robot import load_robot
    from cac_design.symbolic.spatial_recheck import mass_model

    spec = load_robot(name)
    shipped = bd.shipped_bounds(spec.canonical())
    if shipped is None:
        pytest.skip(f"no shipped certificate for {name} (python tests/regen_bounds.py {name})")
    model = mass_model(spec)
    for q, b in shipped.items():
        v = recheck(model, q, b.value, b.proof, only=None if name in ("scara", "so101") else bd.SPOT_LEAVES)
        assert v.ok and v.tested in (v.leaves, bd.SPOT_LEAVES), (q, v.message)


def test_a_recheck_allows_another_machines_rounding_and_no_more():
    # the same leaves evaluated under another NumPy/BLAS build round differently in their last digits (a shipped
    # SO-101 c leaf: 3e-13 relative above its value under NumPy 2.2 with OpenBLAS's Haswell kernels): the re-check
    # allows RECHECK_RTOL for that, and a value lowered by ten times as much is refused
    from cac_design.codegen.bounds import shipped_bounds
    from cac_design.spec.robot import load_robot
    from cac_design.symbolic.spatial_recheck import RECHECK_RTOL, mass_model, recheck

    spec = load_robot("so101")
    b = (shipped_bounds(spec.canonical()) or {})["c"]
    model = mass_model(spec)
    assert 1e-12 < RECHECK_RTOL <= 1e-9
    v = recheck(model, "c", b.value, b.proof)
    assert v.ok, v.message
    assert not recheck(model, "c", b.value * (1 - 10 * RECHECK_RTOL), b.proof).ok

"""Admissible delay profiles of the studies: inside their box by an independent dense check, exact where claimed."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cac_design.errors import InputError
from cac_design.spec.delays import RecordedDelay
from cac_design.study.profiles import (
    DelayBox,
    HarmonicFamily,
    default_bounds,
    fit_trace,
    harmonic_delay,
    random_smooth_delay,
    resample_trace,
)

H = 20.0
#: an independent check: T and dT/dt on a 0.2 ms grid, compared with the box (rounding slack only)
GRID = np.linspace(0.0, H, 100_001)


def dense_bounds(T) -> tuple[float, float, float]:
    v, d1, _ = T.eval3(GRID)
    return float(v.min()), float(v.max()), float(np.abs(d1).max())


def assert_inside(T, box: DelayBox) -> None:
    lo, hi, rate = dense_bounds(T)
    assert lo >= box.floor - 1e-12, (lo, box)
    assert hi <= box.h + 1e-12, (hi, box)
    assert rate <= box.d + 1e-12, (rate, box)


boxes = st.builds(
    lambda h, d, f: DelayBox(h=h, d=d, floor=f * h),
    st.floats(0.01, 5.0),
    st.floats(0.0, 0.99),
    st.sampled_from([0.0, 0.0, 0.3, 0.9]),
)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(box=boxes, seed=st.integers(0, 2**31), harmonics=st.integers(1, 5))
def test_random_smooth_delays_stay_in_their_box(box, seed, harmonics):
    T = random_smooth_delay(np.random.default_rng(seed), box, H, harmonics=harmonics)
    assert_inside(T, box)
    assert len(T.frequencies) in (0, harmonics)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(box=boxes, z=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_every_point_of_the_search_family_is_admissible(box, z):
    fam = HarmonicFamily(box=box, horizon=H, harmonics=2)
    assert fam.dim == 7
    assert_inside(fam.profile(z), box)


def test_full_fill_reaches_the_box_and_zero_fill_is_constant():
    box = DelayBox(h=1.2, d=0.95)
    full = harmonic_delay(box, H, frequencies=(0.3,), phases=(0.0,), weights=(1.0,), fill=1.0, level=1.0)
    lo, hi, rate = dense_bounds(full)
    # slow: the range binds (T spans [0, h]); the rate stays below d
    assert hi == pytest.approx(1.2, rel=1e-6) and lo == pytest.approx(0.0, abs=1e-6) and rate < 0.95
    fast = harmonic_delay(box, H, frequencies=(8.0,), phases=(0.0,), weights=(1.0,), fill=1.0, level=0.0)
    assert dense_bounds(fast)[2] == pytest.approx(0.95, rel=1e-6)  # fast: the rate binds
    flat = harmonic_delay(box, H, frequencies=(8.0,), phases=(0.0,), weights=(1.0,), fill=0.0, level=0.25)
    assert flat.amplitudes == () and flat.offset == pytest.approx(0.3, rel=1e-6)
    fam = HarmonicFamily(box=box, horizon=H, harmonics=1)
    top = fam.profile(fam.constant_top())
    assert top.amplitudes == () and top.offset == pytest.approx(1.2, rel=1e-8)


def test_the_same_generator_state_gives_the_same_profile():
    box = DelayBox(h=0.6, d=0.9)
    a = random_smooth_delay(np.random.default_rng([3, 1, 0]), box, H)
    b = random_smooth_delay(np.random.default_rng([3, 1, 0]), box, H)
    c = random_smooth_delay(np.random.default_rng([3, 2, 0]), box, H)
    assert a == b and a != c


def test_a_window_inside_the_box_is_the_recorded_data_unchanged():
    t = np.linspace(0.0, 50.0, 501)
    v = 0.3 + 0.2 * np.sin(0.7 * t)  # |dT/dt| <= 0.14: inside (0.6, 0.9)
    # the recording continued by reflection, built independently: forwards, backwards, forwards
    tiled = np.concatenate([v, v[::-1][1:], v[1:]])
    starts = set()
    for seed in range(12):
        rs = resample_trace(np.random.default_rng(seed), t, v, DelayBox(h=0.6, d=0.9), H)
        assert rs.scale == 1.0 and rs.shift == 0.0
        k = int(round(rs.start / 0.1))
        assert 0 <= k < t.size - 1 and rs.start == pytest.approx(t[k], abs=1e-9)  # a knot of the recording
        n = len(rs.profile.values)
        np.testing.assert_array_equal(rs.profile.values, tiled[k : k + n])
        assert rs.profile.times[0] == 0.0 and rs.profile.times[-1] >= H
        starts.add(k)
    assert len(starts) > 6 and max(starts) > 300  # starts spread over the whole recording, windows reflected


def test_short_traces_are_mirror_tiled_continuously():
    t = np.linspace(0.0, 3.0, 31)
    v = 0.2 + 0.05 * t  # a ramp: tiling by reflection gives a triangle wave, never a jump
    rs = resample_trace(np.random.default_rng(0), t, v, DelayBox(h=1.0, d=0.9), H)
    vals = np.asarray(rs.profile.values)
    assert np.max(np.abs(np.diff(vals))) <= 0.05 * 0.1 + 1e-12  # neighbouring samples never jump
    assert rs.profile.times[-1] >= H
    assert_inside(rs.profile, DelayBox(h=1.0, d=0.9))


def test_traces_leaving_the_box_are_scaled_into_it_exactly():
    t = np.linspace(0.0, 30.0, 3001)
    v = 2.0 + 1.5 * np.sin(2.0 * t)  # above h and faster than d
    box = DelayBox(h=1.0, d=0.5, floor=0.1)
    rs = resample_trace(np.random.default_rng(2), t, v, box, H)
    assert rs.scale < 1.0
    assert_inside(rs.profile, box)
    b = rs.profile.bounds(H)
    assert b.d == pytest.approx(0.5, rel=1e-6) or b.h - b.t_min == pytest.approx(0.9, rel=1e-6)  # one bound binds


def test_fit_trace_scales_only_the_variation():
    t = np.linspace(0.0, 20.0, 2001)
    prof, s, c = fit_trace(t, 0.6 + 0.6 * np.sin(3 * t), DelayBox(h=1.0, d=0.9), H)
    raw = RecordedDelay(times=tuple(t), values=tuple(0.6 + 0.6 * np.sin(3 * t)))
    assert s == pytest.approx(0.9 / raw.bounds(H).d, rel=1e-8)  # the rate binds
    np.testing.assert_allclose(prof.values, c + s * np.asarray(raw.values), rtol=0, atol=1e-15)


def test_default_bounds_are_the_papers_for_scenario_a():
    from cac_design.spec.delays import paper_master, paper_slave

    assert default_bounds(paper_master().bounds(H)) == pytest.approx((0.6, 0.9), rel=1e-12)
    assert default_bounds(paper_slave().bounds(H)) == pytest.approx((1.2, 0.95), rel=1e-12)


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(h=0.0, d=0.5), "h"),
        (dict(h=1.0, d=1.0), "d"),
        (dict(h=1.0, d=0.5, floor=1.0), "floor"),
        (dict(h=float("nan"), d=0.1), "h"),
    ],
)
def test_bad_boxes_name_their_field(kw, field):
    with pytest.raises(InputError) as e:
        DelayBox(**kw)
    assert e.value.field == field

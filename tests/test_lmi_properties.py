"""Monotonicity properties of the LMI (hypothesis, derandomised): smaller h or d keeps it feasible; Ξ ⇒ Π."""

from __future__ import annotations

import dataclasses

from hypothesis import given, settings, strategies as st

from cac_design.analysis.lmi import check_lmi
from cac_design.analysis.lmi_inputs import LmiInputs

pos = st.floats(min_value=0.02, max_value=3.0, allow_nan=False)
rate = st.floats(min_value=0.0, max_value=0.99, allow_nan=False)
frac = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)
gain = st.floats(min_value=1.0, max_value=300.0, allow_nan=False)
lam = st.floats(min_value=0.05, max_value=2.0, allow_nan=False)


@st.composite
def points(draw):
    return LmiInputs(
        h_m=draw(pos),
        h_s=draw(pos),
        d_m=draw(rate),
        d_s=draw(rate),
        lam_m=draw(lam),
        lam_s=draw(lam),
        K_m=draw(gain),
        K_s=draw(gain),
        rho_m=draw(st.floats(0.1, 3.0)),
        rho_s=draw(st.floats(0.1, 3.0)),
        form=draw(st.sampled_from(["theorem", "proposition"])),
    )


FAST = settings(derandomize=True, max_examples=300, deadline=None)
SDP = settings(derandomize=True, max_examples=25, deadline=None)


@FAST
@given(points(), frac, frac)
def test_feasible_at_h_implies_feasible_at_smaller_h(x, a, b):
    small = dataclasses.replace(x, h_m=max(a * x.h_m, 1e-6), h_s=max(b * x.h_s, 1e-6))
    big_r, small_r = check_lmi(x, "closed-form"), check_lmi(small, "closed-form")
    assert small_r.margin <= big_r.margin + 1e-12
    if big_r.feasible:
        assert small_r.feasible


@FAST
@given(points(), frac, frac)
def test_feasible_at_d_implies_feasible_at_smaller_d(x, a, b):
    small = dataclasses.replace(x, d_m=a * x.d_m, d_s=b * x.d_s)
    if check_lmi(x, "closed-form").feasible:
        assert check_lmi(small, "closed-form").feasible


@FAST
@given(points())
def test_proposition_implies_theorem(x):
    prop = check_lmi(dataclasses.replace(x, form="proposition"), "closed-form")
    thm = check_lmi(dataclasses.replace(x, form="theorem"), "closed-form")
    assert thm.margin <= prop.margin + 1e-12
    if prop.feasible:
        assert thm.feasible


@SDP
@given(points(), frac)
def test_sdp_monotone_in_h(x, a):
    big = check_lmi(x, "sdp")
    small = check_lmi(dataclasses.replace(x, h_m=max(a * x.h_m, 1e-3), h_s=max(a * x.h_s, 1e-3)), "sdp")
    assert big.solver_status == "optimal" and small.solver_status == "optimal"
    assert small.margin <= big.margin + 1e-6 * (1 + abs(big.margin))
    if big.feasible:
        assert small.feasible


@FAST
@given(points(), st.floats(min_value=0.1, max_value=10.0))
def test_delay_margin_is_the_boundary_everywhere(x, ratio):
    from cac_design.analysis.margin import delay_margin

    h = delay_margin(x, ratio=ratio, method="closed-form").h_max
    if h == 0.0:  # gains too low: no delay bound at all is feasible
        assert min(x.alpha_m, x.alpha_s) <= 0
        assert not check_lmi(dataclasses.replace(x, h_m=1e-9, h_s=ratio * 1e-9), "closed-form").feasible
        return
    below = check_lmi(dataclasses.replace(x, h_m=h * (1 - 1e-6), h_s=ratio * h * (1 - 1e-6)), "closed-form")
    above = check_lmi(dataclasses.replace(x, h_m=h * (1 + 1e-6), h_s=ratio * h * (1 + 1e-6)), "closed-form")
    assert below.feasible and above.status.value == "infeasible"

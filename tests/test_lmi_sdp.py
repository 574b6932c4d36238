"""The SDP path: agreement with the closed form, certificates that can fail, DPP compilation, delay margin."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cac_design.analysis.certificate import certify_lmi, dual_bound
from cac_design.analysis.closed_form import margin_closed_form
from cac_design.analysis.lmi import LmiStatus, check_lmi
from cac_design.analysis.lmi_inputs import LmiInputs
from cac_design.analysis.margin import delay_margin
from cac_design.analysis.sdp import SDP_TOL, LmiSdp, get_sdp

RHO_M, RHO_S = 0.89419233, 1.6694597
PAPER = dict(h_m=0.6, h_s=1.2, d_m=0.9, d_s=0.95, lam_m=0.5, lam_s=0.5, K_m=100.0, K_s=100.0, rho_m=RHO_M, rho_s=RHO_S)


def paper(**kw) -> LmiInputs:
    return LmiInputs(**{**PAPER, **kw})


def _grid():
    rng = np.random.default_rng(11)
    pts = []
    for _ in range(40):
        pts.append(
            paper(
                h_m=rng.uniform(0.05, 2.5),
                h_s=rng.uniform(0.05, 2.5),
                d_m=rng.uniform(0, 0.99),
                d_s=rng.uniform(0, 0.99),
                lam_m=rng.uniform(0.1, 2.0),
                lam_s=rng.uniform(0.1, 2.0),
                K_m=rng.uniform(2.0, 200.0),
                K_s=rng.uniform(2.0, 200.0),
            )
        )
    return pts


def test_sdp_margin_agrees_with_closed_form_over_a_grid():
    verdicts = {"feasible": 0, "infeasible": 0}
    for x in _grid():
        sdp = check_lmi(x, "sdp")
        t_cf = margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)[0][0]
        assert sdp.solver_status == "optimal"
        assert abs(sdp.margin - t_cf) <= SDP_TOL * (1 + abs(t_cf)), (x, sdp.margin, t_cf)
        if abs(t_cf) > 10 * SDP_TOL * (1 + abs(t_cf)):  # away from the boundary the verdicts must be identical
            assert sdp.status.value == ("feasible" if t_cf < 0 else "infeasible")
            assert sdp.certificate.verified
            verdicts[sdp.status.value] += 1
    assert verdicts["feasible"] >= 5 and verdicts["infeasible"] >= 5


def test_face_case_agrees():
    x = paper(h_m=3.0, h_s=2.5, lam_m=5.0)
    t, r_m, r_s, face = margin_closed_form(x.h_m, x.h_s, x.alpha_m, x.alpha_s)
    assert face[0]  # optimum on R ⪰ εI
    res = check_lmi(x, "both")
    assert res.status is LmiStatus.INFEASIBLE and abs(res.margin_sdp - t[0]) <= SDP_TOL * (1 + abs(t[0]))


def test_paper_operating_point_all_methods():
    for m in ("sdp", "closed-form", "both"):
        res = check_lmi(paper(), m)
        assert res.feasible and res.status is LmiStatus.FEASIBLE
        assert res.certificate.verified and res.certificate.max_eig < 0
        assert res.margin == pytest.approx(-0.10431576346, abs=1e-7)
    assert check_lmi(paper(form="proposition"), "both").feasible


def test_certificate_can_fail():
    x = paper()
    good = check_lmi(x, "sdp")
    assert certify_lmi(x, good.R_m, good.R_s).verified
    for Rm, Rs in [(10 * np.eye(2), np.eye(2)), (1e-3 * np.eye(2), 1e-3 * np.eye(2)), (np.eye(2), -np.eye(2))]:
        c = certify_lmi(x, Rm, Rs)
        assert not c.verified
    assert certify_lmi(x, 1e-3 * np.eye(2), 1e-3 * np.eye(2)).max_eig > 0


def test_dual_bound_is_sound_and_certifies_infeasibility():
    rng = np.random.default_rng(5)
    feas = paper()
    for _ in range(200):  # no Z may refute a feasible LMI
        A = rng.normal(size=(8, 8))
        assert dual_bound(feas, A @ A.T) < 0
    infeas = paper(h_m=1.5, h_s=1.5)
    res = check_lmi(infeas, "sdp")
    assert res.status is LmiStatus.INFEASIBLE and res.certificate.dual_bound > 0 and res.certificate.verified


def test_problem_is_dpp_and_compiled_once():
    sdp = LmiSdp(2)
    assert sdp.is_dpp
    sdp.solve(paper())
    prog = sdp.problem._cache.param_prog
    assert prog is not None
    for h in (0.3, 0.9, 1.4):
        sdp.solve(paper(h_m=h))
    assert sdp.problem._cache.param_prog is prog  # parameters re-filled, no re-canonicalisation
    assert get_sdp(2) is get_sdp(2)


def test_n_dof_and_matrix_gains():
    x = paper(dof=3, K_m=np.diag([100.0, 150.0, 120.0]), K_s=100.0)
    res = check_lmi(x, "both")
    assert res.R_m.shape == (3, 3) and res.feasible
    assert res.margin == pytest.approx(check_lmi(paper(), "closed-form").margin, abs=1e-12)  # only k_i matters


@pytest.mark.parametrize("ratio", [None, 2.0])
def test_delay_margin_is_the_boundary(ratio):
    x = paper()
    dm = delay_margin(x, ratio=ratio, method="both")
    r = 1.0 if ratio is None else ratio
    assert dm.sdp_bracket[1] - dm.sdp_bracket[0] <= 1e-6
    assert abs(dm.sdp - dm.closed_form) <= 1e-6
    for h, ok in ((dm.h_max - 1e-6, True), (dm.h_max + 1e-6, False)):
        res = check_lmi(dataclasses.replace(x, h_m=h, h_s=r * h), "sdp")
        assert (res.margin < 0) is ok
        assert res.margin == pytest.approx(
            check_lmi(dataclasses.replace(x, h_m=h, h_s=r * h), "closed-form").margin, abs=1e-7
        )


def test_delay_margin_zero_when_gains_too_low():
    x = paper(K_s=1.0, d_m=0.9)  # ν_m > 1/λ_m
    assert x.alpha_m < 0
    assert delay_margin(x, method="closed-form").h_max == 0.0
    assert delay_margin(x, method="sdp").h_max <= 1e-6


class _FakeSdp:
    """Stands in for the compiled problem and returns a chosen (wrong) solution."""

    def __init__(self, **sol):
        from cac_design.analysis.sdp import SdpSolution

        self.sol = SdpSolution(**{"Z": None, "solve_time": 0.0, **sol})

    def solve(self, inputs):
        return self.sol


@pytest.mark.parametrize(
    "sol,status",
    [
        # the solver claims feasible, but this R does not make Π negative definite: numpy must refuse it
        ({"status": "optimal", "t": -0.1, "R_m": 10 * np.eye(2), "R_s": np.eye(2)}, LmiStatus.CHECK_FAILED),
        # the solver claims infeasible without a dual certificate
        ({"status": "optimal", "t": 0.3, "R_m": np.eye(2), "R_s": np.eye(2)}, LmiStatus.CHECK_FAILED),
        # an inaccurate solve whose R numpy does not confirm: no verdict
        (
            {"status": "optimal_inaccurate", "t": -0.104315763, "R_m": 10 * np.eye(2), "R_s": np.eye(2)},
            LmiStatus.INACCURATE,
        ),
        ({"status": "infeasible", "t": None, "R_m": None, "R_s": None}, LmiStatus.SOLVER_FAILED),
        ({"status": "solver_error: boom", "t": None, "R_m": None, "R_s": None}, LmiStatus.SOLVER_FAILED),
    ],
)
def test_untrustworthy_solves_are_never_feasible(monkeypatch, sol, status):
    import cac_design.analysis.sdp as sdp_mod

    monkeypatch.setattr(sdp_mod, "get_sdp", lambda dof, eps=None: _FakeSdp(**sol))
    for method in ("sdp", "both"):
        res = check_lmi(paper(), method)
        assert res.status is status and not res.feasible
        if res.certificate is not None:
            assert not res.certificate.verified or status is LmiStatus.INACCURATE


def test_an_inaccurate_solve_with_a_checked_certificate_is_a_verdict(monkeypatch):
    """optimal_inaccurate (Clarabel at n = 12, say) with an R that numpy confirms: the certificate proves it."""
    import cac_design.analysis.sdp as sdp_mod

    monkeypatch.setattr(
        sdp_mod,
        "get_sdp",
        lambda dof, eps=None: _FakeSdp(
            status="optimal_inaccurate", t=-0.104315763, R_m=1.0943 * np.eye(2), R_s=1.0945 * np.eye(2)
        ),
    )
    for method in ("sdp", "both"):
        res = check_lmi(paper(), method)
        assert res.status is LmiStatus.FEASIBLE and res.feasible and res.certificate.verified
        assert (
            res.certificate.max_eig < 0
            and "optimal_inaccurate" in res.detail
            and res.solver_status == "optimal_inaccurate"
        )
    # the same solve with an R that is not a certificate is no verdict
    monkeypatch.setattr(
        sdp_mod,
        "get_sdp",
        lambda dof, eps=None: _FakeSdp(
            status="optimal_inaccurate", t=-0.104315763, R_m=-1.0943 * np.eye(2), R_s=1.0945 * np.eye(2)
        ),
    )
    assert check_lmi(paper(), "sdp").status is LmiStatus.INACCURATE


def test_cli_exit_1_when_no_verdict(monkeypatch, capsys):
    import json

    import cac_design.analysis.sdp as sdp_mod
    from cac_design.cli import main

    monkeypatch.setattr(
        sdp_mod, "get_sdp", lambda dof, eps=None: _FakeSdp(status="optimal", t=-0.1, R_m=10 * np.eye(2), R_s=np.eye(2))
    )
    code = main(["lmi", "--rho-m", "0.89419233", "--rho-s", "1.6694597", "--json", "--method", "sdp"])
    d = json.loads(capsys.readouterr().out)
    assert (
        code == 1 and d["feasible"] is False and d["status"] == "check_failed" and d["certificate"]["verified"] is False
    )


def test_package_import_is_light():
    import subprocess
    import sys

    code = "import sys, cac_design.analysis as a; a.LmiInputs; a.margin_closed_form; print('cvxpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def test_delay_margin_bisection_uses_numpy_certificates_for_inaccurate_solves(monkeypatch):
    """Near the boundary Clarabel may return optimal_inaccurate: such a point counts only when numpy certifies it,
    and an undecided midpoint ends the bisection with the bracket actually reached (still holding the closed form)."""
    import cac_design.analysis.sdp as sdp_mod

    x = paper(dof=3, rho_m=0.7432952632324845, rho_s=0.7432952632324845)
    cf = delay_margin(x, method="closed-form").h_max
    real = sdp_mod.get_sdp(3)

    class Flaky:
        def __init__(self, band):
            self.band = band

        def solve(self, inputs):
            sol = real.solve(inputs)
            if abs(inputs.h_m - cf) < self.band:  # certified or not, the solver says 'inaccurate' here
                sol = dataclasses.replace(sol, status="optimal_inaccurate")
                if self.band < 1e-3:  # and very near the boundary its answer is useless
                    sol = dataclasses.replace(sol, R_m=1e-9 * np.eye(3), R_s=1e-9 * np.eye(3), Z=None)
            return sol

    monkeypatch.setattr(sdp_mod, "get_sdp", lambda dof, eps=None: Flaky(0.2))
    m = delay_margin(x, method="both")  # every solve within 0.2 of the margin is 'inaccurate' but certified
    assert m.sdp_bracket[0] <= cf <= m.sdp_bracket[1] and m.sdp_bracket[1] - m.sdp_bracket[0] <= 1e-7
    monkeypatch.setattr(sdp_mod, "get_sdp", lambda dof, eps=None: Flaky(5e-4))
    m = delay_margin(x, method="sdp")
    lo, hi = m.sdp_bracket
    assert lo <= cf <= hi and 1e-7 < hi - lo <= 4e-3 and m.tolerance == hi - lo  # honest, coarser accuracy

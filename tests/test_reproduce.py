"""The reproduction: committed results against the code, each verdict against its criterion, the study's mechanics.

Numbers are compared where they are determined: the derivations, the closed-form LMI margins and the simulations
to tight tolerances; the SDP's R_m, R_s are not unique at the optimum (the solver's path, hence what was solved
earlier in the process, moves them by ~1e-5), so SDP results are checked by what they certify — a margin within
the solver's tolerance of the exact closed form, a verified certificate, a delay margin bracketed — not by value.
"""

from __future__ import annotations

import copy
import importlib
import json
from pathlib import Path

import numpy as np
import pytest

import cac_design
from cac_design.reproduction import claims as cl, sensitivity as sens

rep = importlib.import_module("cac_design.reproduce")
# Importing the submodule rebinds the package attribute ``cac_design.reproduce`` from the public function (the
# package face) to the module, whatever the test order; give the face back its function.
cac_design.reproduce = rep.reproduce

COMMITTED = Path(__file__).resolve().parent.parent / "reports" / "paper"
REL = 1e-6  # simulations: adaptive step control on another machine may move the last digits

#: keys whose values depend on the SDP solver's path (checked by what they certify, see _check_sdp)
SDP_PATH_KEYS = {"R_m", "R_s", "margin_sdp", "max_eig", "min_eig_R", "sdp", "sdp_bracket", "n_solves"}


#: estimates of numerical error and counts of the integrator's work: they depend on the last bits of every
#: floating-point operation (another BLAS, another CPU moves an estimate of 1.7e-7 in its fourth digit), so they are
#: compared to their own scale: within a factor of DIAGNOSTIC_FACTOR of each other (and a count within 5 %)
DIAGNOSTIC_KEYS = {"gram_rel_error", "gram_rel_error_m", "gram_rel_error_s"}
COUNT_KEYS = {"steps", "n_steps", "evaluations"}
DIAGNOSTIC_FACTOR = 2.0


def _diagnostic_close(a: float, b: float) -> bool:
    if a == b:
        return True
    if a <= 0 or b <= 0:
        return max(abs(a), abs(b)) < 1e-12
    return max(a / b, b / a) <= DIAGNOSTIC_FACTOR


def _diff(a, b, path="", rel=REL, out=None, skip=frozenset()):
    """Every place where two JSON trees differ (numbers compared to ``rel``), ignoring keys in ``skip``."""
    out = [] if out is None else out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in skip:
                continue
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'committed' if k in a else 'new'}")
            elif k in DIAGNOSTIC_KEYS and isinstance(a[k], (int, float)) and isinstance(b[k], (int, float)):
                if not _diagnostic_close(float(a[k]), float(b[k])):
                    out.append(f"{path}.{k}: {a[k]!r} != {b[k]!r} (beyond a factor {DIAGNOSTIC_FACTOR:g})")
            elif k in COUNT_KEYS and isinstance(a[k], int) and isinstance(b[k], int):
                if abs(a[k] - b[k]) > 0.05 * max(abs(a[k]), abs(b[k])):
                    out.append(f"{path}.{k}: {a[k]!r} != {b[k]!r} (beyond 5 %)")
            else:
                _diff(a[k], b[k], f"{path}.{k}", rel, out, skip)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{path}[{i}]", rel, out, skip)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not np.isclose(a, b, rtol=rel, atol=1e-12):
            out.append(f"{path}: {a!r} != {b!r}")
    elif a != b:
        if not (isinstance(a, str) and isinstance(b, str) and _same_numbers_in_text(a, b, rel)):
            out.append(f"{path}: {a!r} != {b!r}")
    return out


def _same_numbers_in_text(a: str, b: str, rel: float) -> bool:
    import re

    num = r"-?\d+\.?\d*(?:[eE][-+]?\d+)?"
    if re.sub(num, "#", a) != re.sub(num, "#", b):
        return False
    return all(
        np.isclose(float(x), float(y), rtol=max(rel, 5e-3), atol=1e-12)  # text carries rounded numbers
        for x, y in zip(re.findall(num, a), re.findall(num, b))
    )


def _check_sdp(lmi: dict) -> list[str]:
    """What an SDP result certifies, whichever optimal R the solver returned."""
    bad = []
    for form, entry in lmi.items():
        r = entry["result"]
        if abs(r["margin_sdp"] - r["margin_closed_form"]) > 10 * r["tolerance"]:
            bad.append(f"{form}: SDP margin {r['margin_sdp']} vs closed form {r['margin_closed_form']}")
        if r["feasible"] and not r["certificate"]["verified"]:
            bad.append(f"{form}: certificate not verified")
        if r["feasible"] and not r["certificate"]["max_eig"] < 0:
            bad.append(f"{form}: lambda_max(Pi(R)) = {r['certificate']['max_eig']} is not negative")
        for key in ("delay_margin_equal", "delay_margin_paper_ratio"):
            dm = entry[key]
            lo, hi = dm["sdp_bracket"]
            if not (lo - 1e-9 <= dm["closed_form"] <= hi + 1e-9):
                bad.append(f"{form} {key}: closed form {dm['closed_form']} outside the SDP bracket [{lo}, {hi}]")
    return bad


@pytest.fixture(scope="module")
def committed():
    path = COMMITTED / "results.json"
    if not path.exists():
        pytest.fail("reports/paper/results.json is missing: run cac-design reproduce --out reports/paper --force")
    return json.loads(path.read_text())


def test_committed_report_carries_every_section(committed):
    md = (COMMITTED / "report.md").read_text()
    for heading in (
        "## Summary",
        "## The paper's claims",
        "## Settings that follow the paper's text",
        "## Sensitivity of the verdicts",
        "## Δ_J",
        "## Excitation and the convergence",
        "## Errata",
        "# Appendix",
        "## The criteria",
        "## Notes",
        "## Stability conditions",
        "## Settings chosen",
    ):
        assert heading in md
    assert md.index("## Errata") < md.index("# Appendix") < md.index("## Notes")
    assert set(committed["runs"]) == {r.id for r in rep.RUNS}
    for fig in committed["figures"].values():
        assert (COMMITTED / fig).is_file()
    for name in ("verdicts_force", "verdicts_gains", "delta_j_convergence", "A_diagnostics", "gain_sensitivity"):
        assert name in committed["figures"]
    allowed = {v.value for v in cl.Verdict}
    for c in committed["claims"]:
        assert c["verdict"] in allowed
    assert {c["id"] for c in committed["claims"]} >= {c.id for c in cl.CLAIMS}


def test_committed_errata_are_split_merged_and_reworded(committed):
    """Errors of the paper apart from notes; the printed regression identity merged into the theta_2 erratum it
    follows from; the label clash, the mu = 0 growth of P and the delay bound worded as they are; the missed errata
    present, the F_e in L2 hypothesis checked on Scenario B's run."""
    er = committed["errata"]
    assert {e["class"] for e in er} == {"error", "note"}
    items = [e["item"] for e in er]
    assert "model: Yo*theta (printed)" not in items and "model: theta_2" in items
    text = {e["text"] for e in er}
    assert any("label clash" in t and "consistent" in t for t in text)
    assert any("forgetting stops, and P grows without bound" in t for t in text)
    assert any("are bounds" in t and "suprema of the printed" in t and "0.5926" in t for t in text)
    missed = [e for e in er if e["item"] in {i for i, _ in rep.MISSED_ERRATA}]
    assert len(missed) >= len(rep.MISSED_ERRATA) and all(e["class"] == "error" for e in missed)
    fe = committed["runs"]["B-cac"]["wall_force_L2"]
    assert fe["int_Fe2"] > fe["tails"]["8"] > fe["tails"]["10"] > fe["tails"]["15"] >= 0
    assert any(f"{fe['int_Fe2']:.4g}" in t for t in text)
    unmatched = [
        t
        for t in (
            *__import__("cac_design.analysis", fromlist=["ERRATA"]).ERRATA,
            *__import__("cac_design.sim", fromlist=["ERRATA"]).ERRATA,
        )
        if not any(p in t for p, _k, _r in rep.ERRATA_CLASSES)
    ]
    assert not unmatched, unmatched  # every erratum of the lists is classed on purpose


def test_committed_files_claimed_identical_carry_no_wall_times(committed):
    text = (COMMITTED / "results.json").read_text()
    for key in ("integration_s", "setup_s", "total_s", "build_s", "real_time_factor"):
        assert f'"{key}"' not in text
    assert not (COMMITTED / "timings.json").exists() or "wall times" in (COMMITTED / "timings.json").read_text()


def test_committed_derivations_and_lmi_match_the_code(committed, tmp_path):
    derivs = rep._derivations(tmp_path, lambda _m: None)
    delays = rep._delays(committed["settings"]["horizon"]["value"])
    lmi = rep._lmi(derivs, delays, lambda _m: None)
    new = rep._jsonable({"derivations": derivs, "delays": delays, "lmi": lmi})
    old = {"derivations": committed["derivations"], "delays": committed["delays"], "lmi": committed["lmi"]}
    problems = _diff(old, new, rel=1e-9, skip=SDP_PATH_KEYS)
    assert not problems, problems[:10]
    assert not _check_sdp(committed["lmi"]) and not _check_sdp(new["lmi"])


def test_sdp_check_fails_when_a_certificate_does_not_hold(committed):
    lmi = copy.deepcopy(committed["lmi"])
    lmi["theorem"]["result"]["margin_sdp"] += 1e-3
    lmi["proposition"]["result"]["certificate"]["verified"] = False
    assert len(_check_sdp(lmi)) == 2


def test_committed_scenario_A_run_matches_the_code(committed, tmp_path):
    runs, _traj, _ev, analyses, _timing = rep._simulations(tmp_path, (rep.RUNS[0],), lambda _m: None)
    new = rep._jsonable(runs["A-cac"])
    problems = _diff(committed["runs"]["A-cac"], new)
    assert not problems, problems[:10]
    problems = _diff(committed["delta_j"]["A-cac"], rep._jsonable(analyses["A-cac"]))
    assert not problems, problems[:10]
    summary = json.loads((tmp_path / "runs" / "A-cac" / "summary.json").read_text())
    assert "timing" not in summary and "build_s" not in summary["integrator"]


def test_committed_sensitivity_classification_follows_from_its_points(committed):
    s = committed["sensitivity"]
    assert sens.classify(s["points"]) == s["claims"]
    nominal = {c["id"]: c["verdict"] for c in committed["claims"]}
    for ax in s["axes"]:
        (row,) = [r for r in s["points"][ax["key"]] if r["values"] == ax["nominal"]]
        assert all(nominal[k] == v for k, v in row["verdicts"].items()), ax["key"]


# ------------------------------------------------------------------------------------------------
# every verdict flips when its evidence crosses the criterion


@pytest.fixture()
def evidence(committed):
    """The nominal evidence by run id, as the committed results carry it."""
    keys = (
        "status",
        "t_sync",
        "sync_error_final",
        "t_conv",
        "theta_err_final",
        "theta_err_mean",
        "max_y_slave",
        "first_contact",
        "release",
        "robust",
        "wall",
        "grid",
        "travel_after_contact",
    )
    return {rid: {k: copy.deepcopy(r.get(k)) for k in keys} for rid, r in committed["runs"].items()}


def _set(ev, rid, path, value):
    d = ev[rid]
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value


#: claim id -> (run, evidence path, a value on the 'reproduced' side, a value on the other side)
FLIPS = {
    "sync_10s": [
        ("A-cac", ("t_sync",), 10.0, 12.5),
        ("A-cac", ("t_sync",), 8.0, 7.9),
        ("A-cac", ("t_sync",), 9.0, None),
    ],
    "master_A": [("A-cac", ("t_conv", "m"), 2.01, 4.2), ("A-cac", ("t_conv", "m"), 3.9, 1.5)],
    "master_B": [("B-cac", ("t_conv", "m"), 2.5, 5.0)],
    "slave_A": [("A-cac", ("t_conv", "s"), 14.0, None), ("A-cac", ("t_conv", "s"), 3.0, 16.0)],
    "filtered": [("A-cac-exact-filtered", ("t_conv", "m"), 10.0, None)],
    "baseline_no_conv": [("A-baseline", ("t_conv", "m"), None, 12.0), ("A-baseline", ("t_conv", "s"), None, 3.0)],
    "baseline_no_wall": [("B-baseline", ("max_y_slave",), 0.59, 0.61)],
    "baseline_10_wall": [("B-baseline-10Fh", ("first_contact",), 4.0, None)],
    "contact_release": [("B-cac", ("first_contact",), 7.9, 8.1), ("B-cac", ("sync_error_final",), 0.005, 0.02)],
    "theorem": [("A-cac", ("t_conv", "s"), 14.0, None)],
    "slave_better": [("A-cac", ("theta_err_mean", "s"), 0.1, 0.5), ("B-cac", ("theta_err_mean", "s"), 0.1, 5.0)],
}


@pytest.mark.parametrize("claim_id", sorted(FLIPS))
def test_each_verdict_flips_when_its_evidence_does(evidence, claim_id):
    claim = next(c for c in cl.CLAIMS if c.id == claim_id)
    for rid, path, good, bad in FLIPS[claim_id]:
        ev = copy.deepcopy(evidence)
        if claim_id == "contact_release":  # a valid contact time and a settled end, then vary one of them
            _set(ev, "B-cac", ("release",), 8.0)
            _set(ev, "B-cac", ("first_contact",), 6.5)
            _set(ev, "B-cac", ("sync_error_final",), 0.001)
        if claim_id == "contact_release":
            _set(ev, "B-cac", ("travel_after_contact",), {"m": 0.005, "s": 0.001})
        if claim_id == "theorem":
            _set(ev, "A-cac", ("t_conv", "m"), 2.0)
        if claim_id == "slave_better":
            for r, v in (("A-cac", 0.1), ("A-baseline", 0.2), ("B-cac", 0.1), ("B-baseline-10Fh", 0.2)):
                _set(ev, r, ("theta_err_mean", "s"), v)
        _set(ev, rid, path, good)
        assert claim.judge(ev)[0] is cl.Verdict.REPRODUCED, (rid, path, good)
        _set(ev, rid, path, bad)
        partial = claim_id == "theorem"  # one side converged: partial
        assert claim.judge(ev)[0] is (cl.Verdict.PARTIAL if partial else cl.Verdict.NOT_REPRODUCED), (rid, path, bad)


def test_stop_moving_and_one_sided_convergence_make_a_verdict_partial(evidence):
    """'stop moving' is part of criterion 8: contact and convergence without the stop is partial, not reproduced;
    the Theorem with neither side converged is not reproduced."""
    ev = copy.deepcopy(evidence)
    for path, v in ((("release",), 8.0), (("first_contact",), 6.5), (("sync_error_final",), 0.001)):
        _set(ev, "B-cac", path, v)
    _set(ev, "B-cac", ("travel_after_contact",), {"m": 0.005, "s": 0.001})
    assert cl.judge_contact_then_release(ev)[0] is cl.Verdict.REPRODUCED
    _set(ev, "B-cac", ("travel_after_contact",), {"m": cl.STOP_TOL * 1.5, "s": 0.001})
    assert cl.judge_contact_then_release(ev)[0] is cl.Verdict.PARTIAL
    _set(ev, "B-cac", ("sync_error_final",), 0.02)
    assert cl.judge_contact_then_release(ev)[0] is cl.Verdict.NOT_REPRODUCED
    _set(ev, "A-cac", ("t_conv",), {"m": None, "s": None})
    assert cl.judge_theorem(ev)[0] is cl.Verdict.NOT_REPRODUCED
    _set(ev, "A-cac", ("t_conv",), {"m": 2.0, "s": 3.0})
    assert cl.judge_theorem(ev)[0] is cl.Verdict.REPRODUCED


@pytest.mark.parametrize(
    "claim_id,scen,base,keys",
    [
        ("table_A_grid", "A", "A-baseline", ("position",)),
        ("table_B_grid", "B", "B-baseline-10Fh", ("position", "force")),
    ],
)
def test_grid_table_verdicts_flip_with_each_grid_value(evidence, claim_id, scen, base, keys):
    claim = next(c for c in cl.CLAIMS if c.id == claim_id)
    ev = copy.deepcopy(evidence)
    for k in keys:
        ev[f"{scen}-cac"]["grid"][k] = [1.0, 1.0]
        ev[base]["grid"][k] = [2.0, 2.0]
    assert claim.judge(ev)[0] is cl.Verdict.REPRODUCED
    for k in keys:
        for j in (0, 1):
            worse = copy.deepcopy(ev)
            worse[f"{scen}-cac"]["grid"][k][j] = 3.0
            assert claim.judge(worse)[0] is cl.Verdict.NOT_REPRODUCED, (k, j)


def test_committed_verdicts_flag_settings_chosen_from_their_sentence(committed):
    """The 2 s onset, the 6 s duration and the 100 N amplitude were read from the sentences they judge: those
    verdicts carry the flag, the Remark is marked as not a claim, and both Table-B verdicts are present."""
    by = {c["id"]: c for c in committed["claims"]}
    assert "the 2 s onset" in by["master_A"]["chosen_from"] and "the 2 s onset" in by["master_B"]["chosen_from"]
    assert {"the 6 s duration", "the 100 N amplitude"} <= set(by["contact_release"]["chosen_from"])
    assert by["filtered"]["kind"] == "remark" and by["table_B"]["verdict"] != by["table_B_grid"]["verdict"]
    md = (COMMITTED / "report.md").read_text()
    assert "not a claim (observed:" in md and "circular:" in md


@pytest.mark.parametrize(
    "claim_id,scen,base,keys",
    [
        ("table_A", "A", "A-baseline", ("position",)),
        ("table_B", "B", "B-baseline-10Fh", ("position", "force_reflection")),
    ],
)
def test_table_verdicts_flip_with_each_weighted_measure(evidence, claim_id, scen, base, keys):
    claim = next(c for c in cl.CLAIMS if c.id == claim_id)
    ev = copy.deepcopy(evidence)
    for k in keys:
        ev[f"{scen}-cac"]["robust"][k] = {"value": [0.1, 0.1], "error": [0, 0], "integrable": [False, False]}
        ev[base]["robust"][k] = {"value": [0.2, 0.2], "error": [0, 0], "integrable": [False, False]}
    assert claim.judge(ev)[0] is cl.Verdict.REPRODUCED
    for k in keys:
        for j in (0, 1):
            worse = copy.deepcopy(ev)
            worse[f"{scen}-cac"]["robust"][k]["value"][j] = 0.3
            assert claim.judge(worse)[0] is cl.Verdict.NOT_REPRODUCED, (k, j)
    if "force_reflection" in keys:  # no contact: no force measure, no verdict
        none = copy.deepcopy(ev)
        none[base]["robust"]["force_reflection"]["value"] = [None, None]
        assert claim.judge(none)[0] is cl.Verdict.NOT_EVALUATED


def test_a_failed_run_is_not_evaluated(evidence):
    ev = copy.deepcopy(evidence)
    ev["A-cac"]["status"] = "failed"
    assert cl.judge_sync(ev)[0] is cl.Verdict.NOT_EVALUATED


def test_every_claim_with_runs_has_a_flip_test():
    assert {c.id for c in cl.CLAIMS} == set(FLIPS) | {"table_A", "table_B", "table_A_grid", "table_B_grid"}


# ------------------------------------------------------------------------------------------------
# the study's mechanics


def test_windows_are_closed_intervals():
    assert cl.SYNC_WINDOW.contains(8.0) and cl.SYNC_WINDOW.contains(12.0) and not cl.SYNC_WINDOW.contains(12.01)
    assert not cl.SYNC_WINDOW.contains(None) and cl.SLAVE_WINDOW.contains(0.0)


def test_classify_reports_robust_and_dependent_claims():
    ax = sens.Axis(
        key="filter_pole",
        label="pole",
        params=("filter_pole",),
        units=("1/s",),
        grid=((5.0,), (20.0,)),
        runs=("A-cac-filtered",),
    )
    rows = [
        {"values": [5.0], "verdicts": {"filtered": "reproduced"}},
        {"values": [20.0], "verdicts": {"filtered": "not reproduced"}},
    ]
    out = sens.classify({"filter_pole": rows}, (ax,))
    assert out["filtered"]["robust"] is False and out["filtered"]["depends_on"] == ["filter_pole"]
    assert out["filtered"]["axes"]["filter_pole"]["holds_at"] == [[5.0]]
    rows[1]["verdicts"]["filtered"] = "reproduced"
    assert sens.classify({"filter_pole": rows}, (ax,))["filtered"]["robust"] is True


@pytest.mark.needs_compiler
def test_study_on_a_process_pool_equals_the_serial_study(committed):
    """Two points of one axis, serially and on two processes: identical results."""
    from cac_design.reproduction.runs import NOMINAL, RUNS_BY_ID

    ax = sens.Axis(
        key="filter_pole",
        label="pole",
        params=("filter_pole",),
        units=("1/s",),
        grid=((10.0,), (20.0,), (40.0,)),
        runs=("A-cac-filtered",),
    )
    nominal = {rid: sens.simulate_evidence(rid, NOMINAL) for rid in RUNS_BY_ID}
    serial = sens.run_study(nominal, axes=(ax,), workers=1)
    pooled = sens.run_study(nominal, axes=(ax,), workers=2)
    assert json.dumps(serial, sort_keys=True) == json.dumps(pooled, sort_keys=True)


def test_numerical_diagnostics_are_compared_to_their_own_scale():
    """An error estimate that moved in its fourth digit on another machine is the same figure; one that moved by an
    order of magnitude is not; a result beside it keeps the tight comparison."""
    old = {"gram_rel_error": 1.7072877905007782e-07, "steps": 1500, "theta_err_final": 0.1}
    assert not _diff(old, {"gram_rel_error": 1.7071951909428973e-07, "steps": 1512, "theta_err_final": 0.1})
    assert _diff(old, {"gram_rel_error": 2.5e-06, "steps": 1500, "theta_err_final": 0.1})
    assert _diff(old, {"gram_rel_error": 1.7e-07, "steps": 1700, "theta_err_final": 0.1})
    assert _diff(old, {"gram_rel_error": 1.7e-07, "steps": 1500, "theta_err_final": 0.1 * (1 + 1e-5)})


def test_significant_digits():
    assert rep.significant_digits(None) == 4 and rep.significant_digits(1e-12) == 4
    assert rep.significant_digits(4e-4) == 3 and rep.significant_digits(0.04) == 1


def test_report_says_what_it_lacks_without_pdflatex(committed):
    from cac_design.reporting import paper_report

    res = copy.deepcopy(committed)
    res["report"] = {"pdf": "pdflatex not found", "lacks": rep._lacks("pdflatex not found")}
    md = paper_report.markdown(res)
    assert "`report.pdf` and `report-page1.png` were not written (pdflatex not found)" in md
    assert "were not written" not in paper_report.markdown(committed)


def test_cli_warns_on_stderr_without_pdflatex(monkeypatch, tmp_path, capsys):
    from cac_design.cli import main

    def fake(out, **kw):
        return {"claims": [], "runs": {}, "report": {"pdf": "pdflatex not found"}}

    monkeypatch.setattr(rep, "reproduce", fake)
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert "pdflatex not found" in capsys.readouterr().err


@pytest.mark.slow
def test_full_reproduction_regenerates_the_committed_numbers(committed, tmp_path):
    results = rep.reproduce(tmp_path, compile_pdf=False, workers=2)
    new = json.loads((tmp_path / "results.json").read_text())
    old = copy.deepcopy(committed)
    for d in (old, new):  # differences of two integrations (1e-9 relative) are not reproducible to 1e-6
        d["tolerance"] = {k: v for k, v in d["tolerance"].items() if k not in ("runs", "worst")}
    problems = _diff(old, new, skip=SDP_PATH_KEYS | {"report"})
    assert not problems, problems[:20]
    assert not _check_sdp(new["lmi"])
    assert results["claims"] == new["claims"]


def test_readme_reproduction_section_quotes_the_committed_numbers(committed):
    """The documentation's summary of the reproduction states what results.json holds (not last version's numbers)."""
    page = (Path(__file__).resolve().parent.parent / "docs" / "howto" / "reproduce.md").read_text(encoding="utf-8")
    sec = page[page.index("# `cac-design reproduce --out DIR`") : page.index("**About the baseline.**")]
    runs, diag = committed["runs"], committed["diagnostics"]
    a = diag["A-cac"]
    lo, hi = diag["printed_slave_error_range"]
    expect = [
        f"{runs['B-cac']['first_contact']:.3g} s",
        f"{runs['A-cac']['t_sync']:.2g} s",
        f"{a['gram_eigenvalues_final_s'][0]:.2g} against {a['gram_eigenvalues_final_m'][0]:.2g}",
        f"{lo:.2f}–{hi:.2f}",
        f"{100 * diag['printed_bias_mismatch']:.1f} %",
        f"{a['decay_final_s']:.1f} once",
    ]
    g100 = [x for x in diag["exact_slave_converges_at"] if x[0] == 100.0 and x[1] == 1.0]
    if g100:
        expect.append(f"{g100[0][3]:.2g} from {g100[0][2]:.2g} s")
    missing = [e for e in expect if e not in sec]
    assert not missing, missing
    verdicts = {c["id"]: c["verdict"] for c in committed["claims"]}
    assert verdicts["slave_A"] == "not reproduced" and "the slave's do not with the law as printed" in sec
    assert verdicts["table_B"] == "not reproduced" and "but not on the weighted force measure" in sec
    assert verdicts["table_B_grid"] == "reproduced" and "better on\nthe paper's Δ_J on the 1 ms grid" in sec
    assert verdicts["theorem"] == "partial" and "Theorem 1 are partial" in sec
    ne = sum(e.get("class") == "error" for e in committed["errata"])
    assert f"{ne} errors of the paper and {len(committed['errata']) - ne} notes" in sec

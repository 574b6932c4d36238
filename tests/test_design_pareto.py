"""Pareto fronts of a design's evaluations: the non-dominated set, checked point by point against every evaluation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import cac_design as cd
from cac_design.design import Budget, design_gains
from cac_design.design.objective import PENALTY
from cac_design.design.pareto import AXES, non_dominated, parse_pairs

pytest.importorskip("cma")


def _dominated_by(b, a) -> bool:
    """b dominates a (both to be minimised): a plain loop, not the vectorised mask under test."""
    return all(x <= y for x, y in zip(b, a)) and any(x < y for x, y in zip(b, a))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=25))
def test_non_dominated_mask_against_pairwise_dominance(pts):
    keep = non_dominated(np.asarray(pts, float))
    for i, a in enumerate(pts):
        assert keep[i] == (not any(_dominated_by(b, a) for b in pts))


def _synthetic(prob, u):
    """Two conflicting terms of the gains (no simulation): tracking falls with K, effort rises with it; a
    candidate is feasible where the closed-form LMI holds with the problem's margin."""
    sc = prob.candidate(u)
    t = prob.lmi.value(sc)
    v = prob.lmi.violation(t)
    k = 0.5 * (sc.cac.master.K + sc.cac.slave.K)
    lam = 0.5 * (sc.cac.master.lam + sc.cac.slave.lam)
    terms = {
        "position": 1.0 / k + 0.05 * (lam - 0.7) ** 2,
        "effort": k / 100.0 + 0.02 * abs(lam - 0.5),
        "rms_tracking": 0.1 / k,
        "parameter": 1.0,
        "force": math.nan,
        "motion": 1.0,
    }
    rec = {
        "u": list(u),
        "gains": dict(zip(prob.space.names, prob.space.values(u))),
        "lmi_margin": t,
        "feasible": v == 0,
        "terms": terms if v == 0 else {},
        "runs": [],
    }
    rec["f"] = terms["position"] + terms["effort"] if v == 0 else PENALTY + v
    return rec


@pytest.fixture(scope="module")
def synthetic_design():
    return design_gains(
        cd.scenario("A"),
        free=["K", "lam"],
        max_torque=(80.0, 40.0),
        budget=Budget(popsize=8, generations=6, seed=2),
        worst_case=None,
        random_profiles=0,
        objective=_synthetic,
    )


@pytest.mark.parametrize(
    "axes", [("position", "effort"), ("position", "delay_scale"), ("position", "effort", "lmi_margin")]
)
def test_front_holds_exactly_the_non_dominated_feasible_evaluations(synthetic_design, axes):
    res = synthetic_design
    front = res.pareto(axes)
    recs = [(-1, res.before)] + list(enumerate(res.evaluations))
    feas = [(i, r) for i, r in recs if r["feasible"]]
    assert len(feas) < len(recs)  # some candidates break the LMI: the front must leave them out

    def vals(r):  # each axis as a quantity to minimise, computed here from the record and the closed form
        out = []
        for a in axes:
            if a == "delay_scale":
                out.append(-res.problem.lmi.delay_scale(res.problem.candidate(r["u"])))
            elif a == "lmi_margin":
                out.append(r["lmi_margin"])
            else:
                out.append(r["terms"][a])
        return out

    V = {i: vals(r) for i, r in feas}
    on = {p["evaluation"] for p in front.points}
    assert front.counts == {"records": len(recs), "feasible": len(feas), "front": len(on)}
    assert 2 <= len(on) < len(feas)
    for i, v in V.items():
        dominated = any(_dominated_by(w, v) for j, w in V.items() if j != i)
        assert (i in on) == (not dominated), i  # no front point dominated; every dominated evaluation out
    for p in front.points:
        r = res.before if p["evaluation"] == -1 else res.evaluations[p["evaluation"]]
        assert p["gains"] == pytest.approx(r["gains"])
        assert p["lmi_margin"] == r["lmi_margin"] <= -res.problem.lmi.margin
        assert p["h_m"] == pytest.approx(p["delay_scale"] * res.problem.lmi.base.h_m)
    if "delay_scale" in axes:  # the most certified point has s* > 1: it holds beyond the design's delay bounds
        assert max(p["delay_scale"] for p in front.points) > 1.0


def test_front_points_verified_by_the_sdp(synthetic_design):
    front = synthetic_design.pareto(("position", "effort"), verify=True)
    for p in front.points:
        assert p["sdp_status"] == "feasible"
        # the SDP's margin and the closed form's agree (the closed form is exact)
        assert p["sdp_margin"] == pytest.approx(p["lmi_margin"], rel=1e-3, abs=1e-6)


def test_bad_axes_are_refused(synthetic_design):
    with pytest.raises(cd.InputError, match="pareto"):
        parse_pairs("position:speed")
    with pytest.raises(cd.InputError, match="pareto"):
        parse_pairs("position")
    with pytest.raises(cd.InputError, match="force needs a wall"):
        synthetic_design.pareto(("force", "effort"))
    assert set(AXES) >= {"position", "effort", "delay_scale"}


def test_cli_writes_the_fronts(tmp_path, capsys, monkeypatch):
    from cac_design.cli import main
    from cac_design.design import run as run_mod

    real = run_mod.design_gains
    monkeypatch.setattr("cac_design.design.design_gains", lambda sc, **kw: real(sc, **{**kw, "objective": _synthetic}))
    out = tmp_path / "d"
    args = [
        "design",
        "--scenario",
        "A",
        "--max-torque",
        "80,40",
        "--free",
        "K,lam",
        "--popsize",
        "6",
        "--generations",
        "3",
        "--random-profiles",
        "0",
        "--no-worst-case",
        "--no-figures",
        "--out",
        str(out),
        "--pareto",
    ]
    main(args)
    text = capsys.readouterr().out
    assert "Pareto front position:effort" in text and "Pareto front position:delay_scale" in text
    for stem in ("pareto_position_effort", "pareto_position_delay_scale"):
        data = json.loads((out / f"{stem}.json").read_text())
        head = (out / f"{stem}.csv").read_text().splitlines()
        assert len(head) == 1 + data["counts"]["front"] and head[0].startswith("evaluation,generation,position,")
        assert all(p["sdp_status"] == "feasible" for p in data["points"])
    report = (out / "report.md").read_text()
    for a, b in (("position", "effort"), ("position", "delay_scale")):  # each front a section of the report
        sec = report.split(f"Pareto front: {a} against {b}")[1].split("Pareto front:")[0]
        data = json.loads((out / f"pareto_{a}_{b}.json").read_text())
        assert f"{data['counts']['front']} of {data['counts']['feasible']} feasible" in sec
        assert sec.count("\n| ") >= 2 + data["counts"]["front"]  # header, rule, one row per point
    before = (out / "pareto_position_effort.json").read_bytes()
    assert main(args) == 2  # the fronts are not overwritten without --force, refused before any work
    err = capsys.readouterr().err
    assert "pareto_position_effort.csv" in err and len(err.strip().splitlines()) == 1
    assert (out / "pareto_position_effort.json").read_bytes() == before


def test_front_figure_and_tables_are_written(synthetic_design, tmp_path):
    from cac_design.reporting.design_pareto import write_pareto

    fronts = [synthetic_design.pareto(p) for p in parse_pairs(None)]
    paths = write_pareto(tmp_path / "f", synthetic_design, fronts)
    names = sorted(p.name for p in paths)
    assert names == sorted(f"pareto_{a}_{b}.{e}" for a, b in parse_pairs(None) for e in ("csv", "json", "png", "pdf"))
    assert all(p.stat().st_size > 0 for p in paths)

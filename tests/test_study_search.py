"""Worst-case delays and certified-versus-observed maps: exact evaluations, a working optimiser, honest verdicts."""

from __future__ import annotations

import numpy as np
import pytest

import cac_design as cd
from cac_design.errors import InputError
from cac_design.study import search as search_mod
from cac_design.study.measures import Behaviour, run_measures
from cac_design.study.profiles import DelayBox
from cac_design.study.search import Design, SearchSettings, evaluate, local_search, with_delays
from cac_design.study.stabmap import category, parse_map_axis, stability_map
from cac_design.study.worker import RunContext
from cac_design.study.worstcase import worst_case_delays

H = 8.0


def short_pulse(**kw):
    """Scenario A with the operator's pulse on [1, 3] s: an 8 s horizon leaves a quiet window for delays up to 3 s."""
    from cac_design.spec.scenario import OperatorSpec

    return cd.scenario("A", horizon=H, operator=OperatorSpec(onset=1.0, duration=2.0), **kw)


@pytest.fixture(scope="module")
def design():
    return Design(scenario=short_pulse(), boxes=(DelayBox(h=0.6, d=0.9), DelayBox(h=1.2, d=0.95)))


def test_an_evaluation_is_the_simulation_of_its_scenario(design):
    from cac_design.sim.run import build, integrate, resolve

    z = np.random.default_rng(1).uniform(size=design.dim)
    row = evaluate(design, RunContext(), z)
    Tm, Ts = design.profiles(z)
    b = build(resolve(with_delays(design.scenario, Tm, Ts)))
    ref = run_measures(b, integrate(b), dt=design.scenario.output.dt)
    for k in ("growth", "rms_tracking", "max_sync_error", "steps", "behaviour", "h_m_run", "d_s_run"):
        assert row[k] == ref[k], k
    assert row["score"] == ref["growth"]


def test_the_local_search_climbs(design, monkeypatch):
    # the optimiser on a known objective: the score is −|z − z*|² (z* inside the cube), one "run" per step
    target = np.linspace(0.2, 0.8, design.dim)

    def fake(design_, ctx, z):
        return {"score": -float(np.sum((np.asarray(z) - target) ** 2)), "behaviour": "settled", "z": list(z)}

    monkeypatch.setattr(search_mod, "evaluate", fake)
    start = fake(design, None, np.full(design.dim, 0.95))
    rows = local_search(design, None, start, 120, [0, 1])
    best = max(r["score"] for r in rows)
    assert len(rows) == 120 and best > 0.02 * start["score"]  # 50× closer in squared distance
    again = local_search(design, None, start, 120, [0, 1])
    assert [r["score"] for r in again] == [r["score"] for r in rows]  # seeded: the same steps


def test_worst_case_search_result_replays(tmp_path):
    sc = short_pulse()
    wc = worst_case_delays(sc, settings=SearchSettings(restarts=4, local=4, local_starts=1, objective="tracking"))
    assert len(wc.evaluations) == 8
    assert wc.best["score"] == max(e["score"] for e in wc.evaluations)
    assert wc.best["score"] >= wc.evaluations[0]["score"]  # at least as bad as the constant delays h_i
    for T, box in zip(wc.recorded, wc.boxes):
        b = T.bounds(H)
        assert b.h <= box.h and b.d <= box.d and b.t_min >= 0.0
    # the saved trace is what simulate replays, number for number
    wc.write(tmp_path / "wc", figures=False)
    run = cd.simulate(tmp_path / "wc" / "scenario.toml")
    assert run.summary["Delta_J"]["Delta_p"] == [wc.replay["Delta_p_1"], wc.replay["Delta_p_2"]]
    assert run.summary["integrator"]["steps"] == wc.replay["steps"]
    # and the trace is close to the parametric profile it samples
    assert wc.replay["rms_tracking"] == pytest.approx(wc.harmonic["rms_tracking"], rel=1e-4)
    harm = cd.simulate(tmp_path / "wc" / "scenario_harmonic.toml")
    assert harm.summary["Delta_J"]["Delta_p"] == [wc.harmonic["Delta_p_1"], wc.harmonic["Delta_p_2"]]
    with pytest.raises(InputError) as e:  # existing results are not clobbered
        wc.write(tmp_path / "wc", figures=False)
    assert e.value.field == "out"


def test_a_divergence_stops_the_search_and_is_its_result():
    # not a physical plant (θ1 < 0): every run diverges, so the first restart is the witness
    sc = short_pulse(plant=cd.scenario("A").plant.__class__(theta_master=(-0.63, 0.1125, 0.0675, 0.225, 1.125)))
    wc = worst_case_delays(sc, settings=SearchSettings(restarts=5, local=5))
    assert wc.behaviour == "diverged" and wc.best["score"] == np.inf
    assert len(wc.evaluations) == 5  # the restarts run as one phase; no local search after a divergence


def test_map_verdicts_and_witness_propagation(monkeypatch):
    # searches stubbed: the point with h = 2.0, d = 0.5 "grows"; every box that contains it inherits the witness
    from cac_design.study import stabmap as sm

    def fake_search(design, ctx, settings, stream):
        bm = design.boxes[0]
        beh = "growing" if (bm.h, bm.d) == (2.0, 0.5) else ("settled" if bm.h < 1.5 else "bounded")
        best = {"score": 0.0, "behaviour": beh, "z": []}
        return {
            "own_behaviour": beh,
            "evaluations": 1,
            "best": best,
            "witness_profile": best if beh == "growing" else None,
            "failed_evaluations": 0,
            "wall_s": 0.0,
        }

    monkeypatch.setattr(sm, "search_point", fake_search)
    m = stability_map(short_pulse(), [("h", (0.5, 1.0, 2.0, 3.0)), ("d", (0.1, 0.5, 0.9))])
    grid = {(p["h_m"], p["d_m"]): p for p in m.points}
    assert grid[(2.0, 0.5)]["behaviour"] == "growing" and grid[(2.0, 0.5)]["witness"] == grid[(2.0, 0.5)]["index"]
    for (h, d), p in grid.items():
        dominated = h >= 2.0 and d >= 0.5
        assert (p["behaviour"] == "growing") == dominated, (h, d)
        if dominated:
            assert p["witness"] == grid[(2.0, 0.5)]["index"]
        assert p["lmi_feasible"] == (h <= 0.5)  # the paper's gains: certified up to h ≈ 0.98 at these d
        assert p["category"] == category(p["lmi_feasible"], p["behaviour"])
    counts = m.counts()
    assert sum(counts.values()) == 12 and counts["counterexample"] == 0
    cons = {c["d"]: c for c in m.conservatism()}
    assert cons[0.1]["certified_up_to"] == 0.5 and cons[0.1]["settled_up_to"] == 1.0
    assert cons[0.9]["first_unstable"] == 2.0 and cons[0.1]["first_unstable"] is None


def test_a_small_map_end_to_end(tmp_path):
    m = stability_map(
        short_pulse(),
        [parse_map_axis("h=0.4,2.5")],
        settings=SearchSettings(restarts=2, local=1, local_starts=1, harmonics=1),
    )
    assert [p["lmi_feasible"] for p in m.points] == [True, False]
    assert all(Behaviour(p["behaviour"]).decided for p in m.points)
    assert all(p["evaluations"] == 3 for p in m.points)
    names = sorted(p.name for p in m.write(tmp_path / "map"))
    assert names == ["map.csv", "map.json", "map.pdf", "map.png", "report.md", "report.tex"]
    text = (tmp_path / "map" / "report.md").read_text()
    assert "Certified versus observed" in text and "counterexample" in text


def test_no_quiet_window_means_no_verdict():
    from cac_design.study.measures import quiet_time

    sc = cd.scenario("A", horizon=10.0)  # the pulse ends at 8 s, its echo at 9.2 s: less than 2 s of quiet remain
    assert quiet_time(sc, 1.2) is None and quiet_time(cd.scenario("A"), 1.2) == pytest.approx(9.2)
    from cac_design.study import run_batch

    res = run_batch(sc, runs=2, seed=0)
    assert list(res.column("behaviour")) == ["undecided", "undecided"] and set(res.column("status")) == {"ok"}


def test_category_table():
    assert category(True, "settled") == "certified, stable"
    assert category(True, "diverged") == "counterexample"
    assert category(False, "settled") == "stable beyond the certificate"
    assert category(False, "growing") == "unstable, not certified"
    assert category(False, "bounded") == "bounded, not certified"
    assert category(True, "failed") == "failed"


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: SearchSettings(objective="energy"), "objective"),
        (lambda: SearchSettings(restarts=0), "restarts"),
        (lambda: parse_map_axis("k=1,2"), "axis"),
        (lambda: stability_map(cd.scenario("A"), [("h", (0.5,)), ("hm", (0.5,))]), "axis"),
        (lambda: stability_map(cd.scenario("A"), [("d", (0.5, 1.0))]), "axis"),
        (lambda: worst_case_delays(cd.scenario("A"), d_m=1.0), "d_m"),
        (lambda: worst_case_delays(cd.scenario("A", horizon=10.0)), "scenario.horizon"),  # force + echo end at 9.2 s
    ],
)
def test_bad_search_input_names_its_field(make, field):
    with pytest.raises(InputError) as e:
        make()
    assert e.value.field == field

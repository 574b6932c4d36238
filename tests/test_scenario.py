"""Scenario configuration: presets, TOML round trip, validation naming the key, CLI 'scenario'."""

import dataclasses
import tomllib

import pytest

from cac_design.cli import main
from cac_design.errors import InputError
from cac_design.spec.scenario import (
    PRESETS,
    CacGains,
    Scenario,
    from_dict,
    load_scenario,
    open_choices,
    scenario_to_toml,
)


def test_presets_hold_the_papers_values():
    a, b = PRESETS["A"], PRESETS["B"]
    assert a.environment.kind == "free" and b.environment.kind == "wall"
    assert b.environment.position == 0.6 and b.environment.stiffness == 1e4
    assert a.cac.master.K == 100.0 and a.cac.slave.lam == 0.5
    assert a.initial.theta_hat_m == (0.4, 0.1, 0.2, 0.32, 0.7)
    assert a.initial.theta_hat_s == (0.7, 0.2, 0.3, 0.5, 1.7)
    assert a.delay_master.offset == 0.3 and a.delay_master.amplitudes == (0.2, 0.1)
    assert a.delay_slave.frequencies == (1.5, 5.0)


@pytest.mark.parametrize("name", ["A", "B"])
def test_toml_round_trip(name):
    sc = PRESETS[name]
    assert from_dict(Scenario, tomllib.loads(scenario_to_toml(sc))) == sc


def test_cli_show_round_trip(tmp_path, capsys):
    assert main(["scenario", "show", "B"]) == 0
    text = capsys.readouterr().out
    f = tmp_path / "b.toml"
    f.write_text(text)
    assert load_scenario(f) == PRESETS["B"]
    assert main(["scenario", "validate", str(f)]) == 0


@pytest.mark.parametrize(
    "data,key",
    [
        ({"cac": {"master": {"Kx": 1.0}}}, "cac.master.Kx"),
        ({"cac": {"master": {"K": -1.0}}}, "cac.master.K"),
        ({"baseline": {"slave": {"lam": 0.0}}}, "baseline.slave.lam"),
        ({"horizon": "long"}, "horizon"),
        ({"integrator": {"rtol": -1e-6}}, "integrator.rtol"),
        (
            {"delay_master": {"kind": "sinusoids", "offset": 0.5, "amplitudes": [0.3], "frequencies": [4.0]}},
            "delay_master",
        ),
        ({"delay_slave": {"kind": "constant", "value": -0.1}}, "delay_slave.value"),
        ({"cac": {"slave": {"P0": 0.05, "kappa0": 0.1}}}, "cac.slave.P0"),
        ({"cac": {"variant": "other"}}, "cac.variant"),
        ({"operator": {"kind": "pulse", "duration": 0.0}}, "operator.duration"),
    ],
)
def test_bad_values_name_their_key(data, key):
    with pytest.raises(InputError) as ei:
        from_dict(Scenario, data)
    assert ei.value.field == key


def test_delay_rate_at_least_one_rejected():
    # d = 0.3 * 4 = 1.2 >= 1 violates Assumption 1
    with pytest.raises(InputError, match="d < 1"):
        from_dict(
            Scenario, {"delay_master": {"kind": "sinusoids", "offset": 0.5, "amplitudes": [0.3], "frequencies": [4.0]}}
        )


def test_cli_bad_config_exit_2_names_key(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text("[cac.master]\nK = 100.0\nbogus = 1\n")
    assert main(["simulate", "--config", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "cac.master.bogus" in err and len(err.strip().splitlines()) == 1


def test_open_choices_have_reasons():
    oc = open_choices()
    for key in (
        "operator.amplitude",
        "operator.onset",
        "operator.duration",
        "cac.master.Gamma",
        "cac.master.mu0",
        "cac.master.kappa0",
        "cac.master.P0",
        "cac.filter_pole",
        "horizon",
        "initial.history",
        "integrator.rtol",
    ):
        assert key in oc and oc[key]["reason"]


def test_gains_are_frozen_and_replaceable():
    g = CacGains()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.K = 1.0
    assert dataclasses.replace(g, K=50.0).K == 50.0


from hypothesis import given, settings, strategies as st  # noqa: E402

_pos = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(
    K=_pos,
    lam=_pos,
    Gamma=st.lists(_pos, min_size=5, max_size=5),
    kappa0=st.floats(1e-3, 1.0),
    horizon=st.floats(0.5, 100.0),
    amp=st.floats(-50, 50),
)
def test_toml_round_trip_property(K, lam, Gamma, kappa0, horizon, amp):
    g = CacGains(K=K, lam=lam, Gamma=tuple(Gamma), kappa0=kappa0, P0=1.0)
    sc = dataclasses.replace(
        PRESETS["A"],
        horizon=horizon,
        operator=dataclasses.replace(PRESETS["A"].operator, amplitude=amp),
        cac=dataclasses.replace(PRESETS["A"].cac, master=g),
    )
    assert from_dict(Scenario, tomllib.loads(scenario_to_toml(sc))) == sc


def test_recorded_profiles_through_the_cli(tmp_path):
    (tmp_path / "d.csv").write_text("t,T\n0,0.2\n0.5,0.3\n1.0,0.25\n2.0,0.2\n")
    (tmp_path / "f.csv").write_text("t,F\n0,0\n0.2,5\n0.8,5\n1.0,0\n")
    cfg = tmp_path / "rec.toml"
    cfg.write_text(
        'horizon = 1.0\ncontroller = "baseline"\n'
        '[delay_master]\nkind = "recorded"\nfile = "d.csv"\n'
        '[operator]\nkind = "recorded"\nfile = "f.csv"\n'
        "[output]\nfigures = false\n"
    )
    out = tmp_path / "o"
    assert main(["simulate", "--config", str(cfg), "--out", str(out), "--no-compile"]) == 0
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["delays"]["master"]["method"] == "exact per PCHIP interval"
    assert s["delays"]["master"]["h"] == pytest.approx(0.3)
    (tmp_path / "bad.csv").write_text("0,0.1\n0.1,0.3\n")  # slope 2: violates d < 1
    cfg.write_text('horizon = 1.0\n[delay_master]\nkind = "recorded"\nfile = "bad.csv"\n')
    assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "o2"), "--no-compile"]) == 2


@pytest.mark.parametrize("kind", ["force", "delay"])
def test_recorded_traces_reject_non_finite_and_unordered_rows(kind):
    from cac_design.errors import InputError
    from cac_design.spec.delays import RecordedDelay
    from cac_design.spec.forces import RecordedForce

    cls, field = (RecordedForce, "operator.file") if kind == "force" else (RecordedDelay, "delays.file")
    for times, values in (
        ((0.0, 1.0, 2.0), (0.1, float("nan"), 0.2)),
        ((0.0, 2.0, 1.0), (0.1, 0.2, 0.3)),
        ((0.0,), (0.1,)),
    ):
        with pytest.raises(InputError) as exc:
            cls(times=times, values=values, source="trace.csv")
        assert exc.value.field == field

"""Scenario configuration: presets, TOML round trip, validation naming the key, CLI 'scenario'."""

import dataclasses
import tomllib

import pytest

from cac_design.cli import main
from cac_design.errors import InputError
from cac_design.spec.scenario import (PRESETS, CacGains, Scenario, from_dict, load_scenario, open_choices,
                                      scenario_to_toml)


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


@pytest.mark.parametrize("data,key", [
    ({"cac": {"master": {"Kx": 1.0}}}, "cac.master.Kx"),
    ({"cac": {"master": {"K": -1.0}}}, "cac.master.K"),
    ({"baseline": {"slave": {"lam": 0.0}}}, "baseline.slave.lam"),
    ({"horizon": "long"}, "horizon"),
    ({"integrator": {"rtol": -1e-6}}, "integrator.rtol"),
    ({"delay_master": {"kind": "sinusoids", "offset": 0.5, "amplitudes": [0.3], "frequencies": [4.0]}},
     "delay_master"),
    ({"delay_slave": {"kind": "constant", "value": -0.1}}, "delay_slave.value"),
    ({"cac": {"slave": {"P0": 0.05, "kappa0": 0.1}}}, "cac.slave.P0"),
    ({"cac": {"variant": "other"}}, "cac.variant"),
    ({"operator": {"kind": "pulse", "duration": 0.0}}, "operator.duration"),
])
def test_bad_values_name_their_key(data, key):
    with pytest.raises(InputError) as ei:
        from_dict(Scenario, data)
    assert ei.value.field == key


def test_delay_rate_at_least_one_rejected():
    # d = 0.3 * 4 = 1.2 >= 1 violates Assumption 1
    with pytest.raises(InputError, match="d < 1"):
        from_dict(Scenario, {"delay_master": {"kind": "sinusoids", "offset": 0.5, "amplitudes": [0.3],
                                              "frequencies": [4.0]}})


def test_cli_bad_config_exit_2_names_key(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text("[cac.master]\nK = 100.0\nbogus = 1\n")
    assert main(["simulate", "--config", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "cac.master.bogus" in err and len(err.strip().splitlines()) == 1


def test_open_choices_have_reasons():
    oc = open_choices()
    for key in ("operator.amplitude", "operator.onset", "operator.duration", "cac.master.Gamma", "cac.master.mu0",
                "cac.master.kappa0", "cac.master.P0", "cac.filter_pole", "horizon", "initial.history",
                "integrator.rtol"):
        assert key in oc and oc[key]["reason"]


def test_gains_are_frozen_and_replaceable():
    g = CacGains()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.K = 1.0
    assert dataclasses.replace(g, K=50.0).K == 50.0

"""Bounds as a stage of their own: built on demand per quantity, cached under their own key, shipped for built-ins."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from test_lmi_resolve import ARM3  # the README's three-link arm

from cac_design.codegen import bounds as bd, build as bld, build_model, certify_bounds
from cac_design.errors import InputError
from cac_design.spec.robot import load_robot
from cac_design.symbolic.certify import certify
from cac_design.symbolic.model import derive


@pytest.fixture
def arm3(tmp_path):
    path = tmp_path / "arm3.toml"
    path.write_text(ARM3)
    return path


def _no_search(monkeypatch):
    def fail(*a, **k):
        raise AssertionError("a bound was searched for")

    monkeypatch.setattr(bd, "search_bound", fail)


def test_build_model_certifies_no_bound(arm3, tmp_path, monkeypatch):
    _no_search(monkeypatch)
    mf = build_model(arm3, cache_dir=tmp_path / "c")
    assert mf.meta["identities_hold"] and not mf.bound_memo
    assert not (tmp_path / "c" / "bounds").exists()
    assert "rho_min" not in mf.meta and "c_bound" not in mf.meta


def test_each_bound_is_the_certification_of_the_symbolic_layer_and_is_cached(arm3, tmp_path, monkeypatch):
    cache = tmp_path / "c"
    mf = build_model(arm3, cache_dir=cache)
    cert = certify(derive(load_robot(arm3)))
    got = certify_bounds(mf, ("rho_max", "c"), cache_dir=cache)
    assert got["rho_max"] == cert.rho_max and got["c"] == cert.c
    assert mf.rho_max == cert.rho_max.value  # the attribute reads the same record
    entries = sorted(p.name for p in (cache / "bounds").iterdir() if not p.name.startswith("."))
    assert len(entries) == 2  # one entry per quantity asked for; rho_min was not
    # a fresh model object (another process) reads them from the cache, with no search
    bld._MEMO.clear()
    _no_search(monkeypatch)
    again = build_model(arm3, cache_dir=cache)
    assert again is not mf and again.bound("c", cache_dir=cache) == cert.c
    assert again.bound("rho_max", cache_dir=cache) == cert.rho_max


def test_sampled_bounds_lie_inside_the_guaranteed_ones_and_near_the_attained_values(arm3, tmp_path):
    mf = build_model(arm3, cache_dir=tmp_path)
    g = certify_bounds(mf, cache_dir=tmp_path)
    s = certify_bounds(mf, mode="sampled")
    assert not any(b.guaranteed for b in s.values()) and all("NOT guaranteed" in b.method for b in s.values())
    assert g["rho_min"].value <= s["rho_min"].value <= g["rho_min"].value / 0.9
    assert 0.9 * g["rho_max"].value <= s["rho_max"].value <= g["rho_max"].value
    assert s["c"].value <= g["c"].value
    # the tight constant of P3: the sampled ascent and the search's own sampling agree to a few per cent
    assert s["c"].value == pytest.approx(g["c"].attained, rel=0.03)


def test_sampled_c_is_the_tight_constant_of_a_two_link_arm():
    """For the paper's master C(q, x)y = l1 l2 m2 sin q2 (…): the tight constant is θ₂ · max |sin q2| · ‖·‖,
    computed here on a fine grid of (q2, x, y) directions."""
    mf = build_model("paper-master")
    s = certify_bounds(mf, "c", mode="sampled")["c"]
    th = np.linspace(-np.pi, np.pi, 721)
    best = 0.0
    for q2 in (np.pi / 2, -np.pi / 2):
        for a in th[::4]:
            x = np.array([np.cos(a), np.sin(a)])
            C = np.asarray(mf.C([0.0, q2], x))
            best = max(best, float(np.linalg.svd(C, compute_uv=False)[0]))
    assert s.value == pytest.approx(best, rel=1e-3)


def test_none_mode_computes_nothing(monkeypatch):
    _no_search(monkeypatch)
    mf = build_model("paper-slave")
    b = certify_bounds(mf, mode="none")
    assert all(np.isnan(x.value) and not x.guaranteed and "not computed" in x.method for x in b.values())


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"which": "rho"}, "which"),
        ({"mode": "exact"}, "bounds"),
        ({"budget": 0}, "budget"),
        ({"time_limit": -1.0}, "time_limit"),
    ],
)
def test_bad_requests_name_their_field(kw, field):
    mf = build_model("paper-master")
    with pytest.raises(InputError) as e:
        certify_bounds(mf, **kw)
    assert e.value.field == field


@pytest.mark.parametrize("name", ["scara", "so101", "ur5", "panda"])
def test_shipped_certificates_hold_for_todays_built_in_specs(name):
    path = bd.shipped_dir() / f"{name}.json"
    if not path.is_file():
        pytest.skip(f"no shipped certificate for {name} (python tests/regen_bounds.py {name})")
    data = json.loads(path.read_text())
    assert data["spec_sha256"] == bd.spec_digest(load_robot(name).canonical())
    for q, d in data["bounds"].items():
        assert d["guaranteed"] and d["method"].startswith("guaranteed")
        assert (d["value"] <= d["attained"]) if q == "rho_min" else (d["value"] >= d["attained"])


def test_a_built_in_arm_uses_its_shipped_certificate_and_an_edited_one_searches(tmp_path, monkeypatch):
    _no_search(monkeypatch)
    mf = build_model("scara", cache_dir=tmp_path)
    b = mf.bounds(cache_dir=tmp_path)
    assert all(x.guaranteed and "shipped certificate" in x.method for x in b.values())
    # the bounds cache holds the three re-check verdicts and no bound of its own
    entries = sorted((tmp_path / "bounds").iterdir())
    assert len(entries) == 3
    assert all((e / "recheck.json").is_file() and not (e / "bound.json").exists() for e in entries)
    spec = load_robot("scara")
    body = dataclasses.replace(
        spec.bodies[1], inertial=dataclasses.replace(spec.bodies[1].inertial, mass=spec.bodies[1].inertial.mass * 1.1)
    )
    edited = dataclasses.replace(spec, bodies=(spec.bodies[0], body, *spec.bodies[2:]))
    assert bd.shipped_bounds(edited.canonical()) is None
    with pytest.raises(AssertionError, match="searched"):
        build_model(edited, cache_dir=tmp_path).bound("rho_max", cache_dir=tmp_path)


def test_a_shipped_certificate_that_fails_at_a_sampled_state_is_not_used(tmp_path, monkeypatch):
    mf = build_model("scara", cache_dir=tmp_path)
    real = bd.shipped_bounds(mf.meta["spec"])
    wrong = {**real, "rho_max": dataclasses.replace(real["rho_max"], value=0.5 * real["rho_max"].value)}
    monkeypatch.setattr(bd, "shipped_bounds", lambda canonical: wrong)
    searched = dataclasses.replace(real["rho_max"], method="searched")
    monkeypatch.setattr(bd, "search_bound", lambda *a, **k: searched)
    mf.bound_memo.clear()  # (the model may be this process's built one, with bounds at hand)
    assert certify_bounds(mf, "rho_max", cache_dir=tmp_path, use_cache=False)["rho_max"] == searched
    kept = certify_bounds(mf, "rho_min", cache_dir=tmp_path, use_cache=False)["rho_min"]
    assert kept.value == real["rho_min"].value and kept.guaranteed and "verified at load" in kept.method
    mf.bound_memo.clear()  # the wrong certificate's outcome is not this model's bound


@pytest.mark.slow
def test_the_shipped_scara_certificate_is_what_the_search_proves_today():
    """The search, run again, proves the shipped values (box counts are deterministic: same numbers, same text)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from regen_bounds import main

    assert main(["scara", "--check"]) == 0


def test_boxes_on_two_worker_processes_give_the_serial_numbers_bit_for_bit():
    from cac_design.symbolic.spatial_bounds import coriolis_bound, eigenvalue_bound

    model = derive("scara")
    for run in (lambda w: eigenvalue_bound(model, "min", workers=w), lambda w: coriolis_bound(model, workers=w)):
        serial, parallel = run(None), run(2)
        assert serial.guaranteed and serial.boxes > 100
        assert repr(dataclasses.replace(serial, seconds=0)) == repr(dataclasses.replace(parallel, seconds=0))
        assert json.dumps(serial.proof, sort_keys=True) == json.dumps(parallel.proof, sort_keys=True)


def test_a_time_limit_during_the_first_grid_gives_no_guaranteed_coriolis_bound():
    from cac_design.symbolic.spatial_bounds import coriolis_bound

    res = coriolis_bound(derive("so101"), time_limit=1e-9)
    assert not res.guaranteed and np.isnan(res.value) and "time limit" in res.method and res.attained > 0


def test_a_request_without_search_takes_only_what_is_at_hand(tmp_path, monkeypatch):
    from pathlib import Path

    urdf = Path(__file__).resolve().parent / "data" / "arm3_vertical.urdf"
    mf = build_model(urdf, cache_dir=tmp_path)
    real_search = bd.search_bound
    _no_search(monkeypatch)
    b = mf.bound("rho_max", search=False, cache_dir=tmp_path)
    assert np.isnan(b.value) and not b.guaranteed and "not computed" in b.method and not mf.bound_memo
    monkeypatch.setattr(bd, "search_bound", real_search)
    searched = mf.bound("rho_max", cache_dir=tmp_path)
    assert searched.guaranteed
    bld._MEMO.clear()
    _no_search(monkeypatch)
    again = build_model(urdf, cache_dir=tmp_path)  # another process: the cache entry is at hand
    assert again.bound("rho_max", search=False, cache_dir=tmp_path) == searched


def test_a_plain_python_session_sees_long_work_on_stderr_unless_logging_is_configured(tmp_path):
    """Without any logging set-up the first notice installs a stderr handler at INFO; the command line's own handler
    (or any the application installed) and $CAC_DESIGN_LOG=off keep it out."""
    import os
    import subprocess
    import sys

    code = (
        "import time\nfrom cac_design.progress import Stages\n"
        "with Stages('a long job') as st:\n    st.stage('first')\n    time.sleep(0.3)\n"
    )
    env = {**os.environ, "CAC_DESIGN_NOTICE_AFTER": "0.1"}
    env.pop("CAC_DESIGN_LOG", None)
    plain = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "cac_design: a long job: first ..." in plain.stderr and "done in" in plain.stderr
    off = subprocess.run(
        [sys.executable, "-c", code], env={**env, "CAC_DESIGN_LOG": "off"}, capture_output=True, text=True
    )
    assert off.stderr == ""
    configured = subprocess.run(
        [sys.executable, "-c", "import logging; logging.basicConfig(level=logging.WARNING)\n" + code],
        env=env,
        capture_output=True,
        text=True,
    )
    assert configured.stderr == ""

"""Compile once per structure: every number is a run-time input; the cache heals; scenarios size themselves."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from cac_design.cli import main
from cac_design.codegen import build, build_model, cache
from cac_design.codegen.compiler import have_compiler
from cac_design.errors import InputError
from cac_design.sim import SimStatus, blocks, simulate
from cac_design.sim.resolve import resolve
from cac_design.spec.robot import PRESETS as ROBOTS
from cac_design.spec.scenario import PRESETS, CacGains, CacSpec, PlantSpec

needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler")


@pytest.fixture
def count_builds(monkeypatch):
    """Counts kernel generations (each structure built) and C compilations."""
    from cac_design.codegen import compiler

    counts = {"kernels": 0, "compilations": 0}
    real_kernels, real_compile = blocks.kernels, compiler.compile_shared

    def kernels(bs):
        counts["kernels"] += 1
        return real_kernels(bs)

    def compile_shared(jobs):
        counts["compilations"] += len(jobs)
        return real_compile(jobs)

    monkeypatch.setattr(blocks, "kernels", kernels)
    monkeypatch.setattr(compiler, "compile_shared", compile_shared)
    return counts


@needs_cc
def test_gain_and_parameter_sweep_builds_once(tmp_path, count_builds):
    A = dataclasses.replace(PRESETS["A"], horizon=0.4)
    mm, ms = build_model("paper-master"), build_model("paper-slave")
    rng = np.random.default_rng(0)
    results = []
    for k in np.linspace(60.0, 150.0, 10):
        gains = CacSpec(master=CacGains(K=float(k)), slave=CacGains(K=float(k), Gamma=2.0))
        results.append(simulate(dataclasses.replace(A, cac=gains), models=(mm, ms), cache_dir=tmp_path))
    for _ in range(10):
        plant = PlantSpec(
            theta_master=tuple(mm.theta * rng.uniform(0.8, 1.2, 5)),
            theta_slave=tuple(ms.theta * rng.uniform(0.8, 1.2, 5)),
        )
        results.append(simulate(dataclasses.replace(A, plant=plant), models=(mm, ms), cache_dir=tmp_path))
    assert all(r.status is SimStatus.OK for r in results)
    # master and slave share one structure (same kinematics, different masses): one kernel library in all
    assert count_builds["kernels"] == 1 and count_builds["compilations"] <= 2  # kernels (+ the engine once)
    assert len({tuple(r.summary["integrator"]["kernels"]) for r in results}) == 1
    # the numbers really reached the compiled code: every run differs
    finals = {tuple(np.round(r.states[-1], 12)) for r in results}
    assert len(finals) == len(results)
    # a heavier robot (new derivation, other masses) still uses the same kernels
    base = ROBOTS["paper-master"]
    heavy = dataclasses.replace(
        base, name="heavy-master", links=tuple(dataclasses.replace(li, mass=li.mass * 1.3) for li in base.links)
    )
    r = simulate(A, models=(build_model(heavy), ms), cache_dir=tmp_path)
    assert r.status is SimStatus.OK and count_builds["kernels"] == 1


@needs_cc
def test_structure_changes_build_anew_norm_does_not(tmp_path, count_builds):
    A = dataclasses.replace(PRESETS["A"], horizon=0.2)
    simulate(A, cache_dir=tmp_path)
    simulate(dataclasses.replace(A, cac=dataclasses.replace(A.cac, norm="frobenius")), cache_dir=tmp_path)
    assert count_builds["kernels"] == 1  # μ's norm is the engine's, not the kernels'
    simulate(A, variant="exact", cache_dir=tmp_path)
    simulate(A, controller="baseline", cache_dir=tmp_path)
    assert count_builds["kernels"] == 3


@needs_cc
def test_corrupt_kernel_library_is_rebuilt(tmp_path, count_builds):
    A = dataclasses.replace(PRESETS["A"], horizon=0.3, controller="baseline")
    r1 = simulate(A, cache_dir=tmp_path)
    blocks._LOADED.clear()
    (entry,) = [p for p in (tmp_path / "blocks").iterdir() if not p.name.startswith(".")]
    (so,) = entry.glob("kernels-*.so")
    # a truncated library on disk; written beside and renamed into place, as a crashed writer would leave it: the
    # copy this process has loaded stays mapped intact (truncating the mapped file in place would make any later
    # use or destruction of its Functions, e.g. a cache eviction, die of SIGBUS)
    bad = so.with_name(so.name + ".truncated")
    bad.write_bytes(so.read_bytes()[: so.stat().st_size // 3])
    os.replace(bad, so)
    r2 = simulate(A, cache_dir=tmp_path)
    assert count_builds["kernels"] == 2 and cache.verify(entry)
    np.testing.assert_array_equal(r1.data, r2.data)
    assert not [p for p in (tmp_path / "blocks").iterdir() if p.name.startswith(".")]  # no debris


def test_model_key_includes_the_package_source(monkeypatch):
    spec = ROBOTS["paper-master"]
    k1 = build.cache_key(spec, "sx")
    from cac_design import io as cio

    monkeypatch.setitem(cio._SRC_MEMO, build.MODEL_SOURCES, "another source")
    assert build.cache_key(spec, "sx") != k1


def _arm3(path, mass=1.0):
    path.write_text(f"""name = "arm3"
gravity = 9.81
[[links]]
length = 0.4
mass = {mass}
com = 0.2
inertia = 0.01
[[links]]
length = 0.3
mass = {0.8 * mass}
com = 0.15
inertia = 0.006
[[links]]
length = 0.2
mass = {0.5 * mass}
com = 0.1
inertia = 0.002
""")
    return path


@pytest.mark.slow
def test_three_link_pair_sized_from_its_robots(tmp_path):
    _arm3(tmp_path / "m.toml")
    _arm3(tmp_path / "s.toml", mass=1.5)
    sc = tmp_path / "s3.toml"
    sc.write_text('master = "m.toml"\nslave = "s.toml"\nhorizon = 1.0\n[output]\nfigures = false\n')
    assert main(["scenario", "validate", str(sc)]) == 0
    out = tmp_path / "run"
    assert main(["simulate", "--config", str(sc), "--out", str(out)]) == 0
    import json

    summ = json.loads((out / "summary.json").read_text())
    assert summ["scenario"]["initial"]["qm"] == [0.0, 0.0, 0.0]
    assert len(summ["scenario"]["initial"]["theta_hat_m"]) == len(summ["models"]["master"]["theta"])
    assert "initial.theta_hat_m" in summ["derived"]
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[1:4] == ["qm1", "qm2", "qm3"]


def test_wrong_sizes_are_input_errors_at_validate(tmp_path, capsys):
    sc = tmp_path / "bad.toml"
    sc.write_text("[initial]\nqm = [0.0, 0.0, 0.0]\n")
    assert main(["scenario", "validate", str(sc)]) == 2
    err = capsys.readouterr().err
    assert "initial.qm" in err and "needs 2 entries" in err and err.count("\n") == 1
    sc.write_text("[cac.master]\nK = [100.0, 100.0, 100.0]\n")
    assert main(["scenario", "validate", str(sc)]) == 2
    assert "cac.master.K" in capsys.readouterr().err
    sc.write_text("[operator]\ndirection = [0.0, 1.0, 0.0]\n")
    with pytest.raises(InputError, match="operator.direction"):
        from cac_design.spec.scenario import load_scenario

        resolve(load_scenario(sc))
    sc.write_text("[plant]\ntheta_master = [1.0]\n")
    assert main(["scenario", "validate", str(sc)]) == 2
    assert "plant.theta_master" in capsys.readouterr().err


@pytest.mark.slow
@needs_cc
def test_a_long_build_says_so_on_a_non_terminal_stderr(tmp_path):
    # the notice threshold is 1 s; 0 here so that the test does not depend on how fast this machine compiles
    env = dict(os.environ, CAC_DESIGN_CACHE=str(tmp_path / "cache"), CAC_DESIGN_NOTICE_AFTER="0")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cac_design.cli",
            "simulate",
            "--scenario",
            "A",
            "--out",
            str(tmp_path / "o"),
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stderr.splitlines()
    assert any(line.startswith("cac-design simulate: building simulator kernels") for line in lines)
    assert any(
        line.startswith("cac-design simulate: built simulator kernels") and line.endswith(" s") for line in lines
    )
    p2 = subprocess.run(
        [
            sys.executable,
            "-m",
            "cac_design.cli",
            "simulate",
            "--scenario",
            "A",
            "--out",
            str(tmp_path / "o"),
            "--no-figures",
            "--force",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    # warm: nothing is built, so nothing is said of building (the measuring stage, a second or so, may say so)
    assert p2.returncode == 0 and all("measuring the run of A" in line for line in p2.stderr.splitlines()), p2.stderr


@pytest.mark.slow
@needs_cc
def test_so101_pair_end_to_end(tmp_path, capsys):
    # a spatial 5-joint pair: 3D force at the tip, a wall plane, the LMI from the robots, contact while pushing
    assert main(["simulate", "--scenario", "so101", "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    import json

    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["status"] == "ok" and s["lmi"]["feasible"] and s["lmi"]["matrix"] == "Ξ"
    (t_contact, what), *_ = s["contact_events"]
    assert what == "contact" and 2.0 < t_contact < 6.0  # while the operator pushes (2 s to 6 s)
    assert len(s["scenario"]["operator"]["direction"]) == 3 and s["scenario"]["environment"]["normal"] == [
        0.0,
        1.0,
        0.0,
    ]
    assert len(s["scenario"]["initial"]["theta_hat_m"]) == len(s["models"]["master"]["theta"]) == 31


@pytest.mark.slow
@needs_cc
def test_ur5_wrist_roll_sees_no_torque_and_no_rounding_zeros(tmp_path):
    # the ur5 preset pushes along y through the tool axis: the last joint (wrist 3, about that axis) sees no torque
    # from the operator's or the wall's force.  Its Jᵀf is rounding noise (±1e-17, a sign change at every step),
    # which was read as ~1,800 zeros of den, 95 % of the measures' quadrature and a robust measure with error 0.016.
    # Now: den ≡ 0 on that joint (the Δ = 0 branch, no weighted measure), a few located zeros elsewhere, and every
    # other joint's measure converged.
    assert main(["simulate", "--scenario", "ur5", "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    import json

    d = json.loads((tmp_path / "r" / "summary.json").read_text())["Delta_J"]
    assert d["robust_force"][5] is None and d["Delta_f"][5] == 0.0 and d["singularities"]["force"][5] == []
    assert all(len(s) <= 5 for s in d["singularities"]["force"])
    assert all(v is not None and v > 0.1 for v in d["robust_force"][:5])
    assert all(e < 1e-6 for e in d["robust_errors"]["force"][:5])

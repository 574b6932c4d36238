"""LMI inputs from robots and scenarios: provenance, precedence, delay bounds, errors naming library fields."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cac_design.analysis import PAPER_RHO_MAX, check_lmi, lmi_inputs_for, resolve_lmi_inputs
from cac_design.cli import main
from cac_design.errors import InputError
from cac_design.spec.scenario import PRESETS, BaselineGains, BaselineSpec, CacGains, CacSpec, OperatorSpec

#: the paper's delay profiles (Section Simulations): T_m = 0.3 + 0.2 sin 2t + 0.1 sin 5t,
#: T_s = 0.8 + 0.3 sin 1.5t + 0.1 sin 5t; bounds for all t by the triangle inequality, and the
#: values DESIGN notes read off the paper (h_m ≤ 0.6, h_s ≤ 1.2, d_m = 0.9, d_s = 0.95)
PAPER_BOUNDS = {"h_m": 0.3 + 0.2 + 0.1, "h_s": 0.8 + 0.3 + 0.1, "d_m": 0.2 * 2 + 0.1 * 5, "d_s": 0.3 * 1.5 + 0.1 * 5}

ARM3 = """
name = "arm3"
gravity = 9.81
[[links]]
length = 0.4
mass = 1.2
com = 0.2
inertia = 0.01
[[links]]
length = 0.3
mass = 0.8
com = 0.15
inertia = 0.006
[[links]]
length = 0.2
mass = 0.4
"""


def _lam_max_2link(l1, l2, m1, m2):
    """λ_max(M) of a 2-link point-mass arm at q2 = 0, by the 2×2 eigenvalue formula (independent of the pipeline)."""
    t1, t2, t3 = l1**2 * (m1 + m2) + l2**2 * m2, l1 * l2 * m2, l2**2 * m2
    a, b, c = t1 + 2 * t2, t3 + t2, t3
    return 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)


def test_tabulated_paper_rho_is_the_models_and_the_formula():
    from cac_design.codegen import build_model

    assert PAPER_RHO_MAX["paper-master"] == pytest.approx(_lam_max_2link(0.5, 0.3, 1.5, 0.75), rel=1e-15)
    assert PAPER_RHO_MAX["paper-slave"] == pytest.approx(_lam_max_2link(0.5, 0.3, 2.5, 1.5), rel=1e-15)
    for name, rho in PAPER_RHO_MAX.items():
        assert build_model(name).rho_max == pytest.approx(rho, rel=1e-12)


@pytest.mark.parametrize("name", ["A", "B"])
def test_presets_give_the_paper_point_and_the_proposition(name):
    r = resolve_lmi_inputs(name)
    x = r.inputs
    for k, v in PAPER_BOUNDS.items():
        assert getattr(x, k) == pytest.approx(v, rel=1e-15), k
    assert (x.lam_m, x.lam_s, x.k_m, x.k_s, x.dof) == (0.5, 0.5, 100.0, 100.0, 2)
    assert x.rho_m == pytest.approx(PAPER_RHO_MAX["paper-master"], rel=1e-12)
    assert x.form.value == "proposition" and x.form.matrix == "Ξ"  # both scenarios have the operator's force
    assert r.robots == ("paper-master", "paper-slave") and r.scenario == name and r.controller == "cac"
    assert "operator force" in r.sources["form"] and "delay_master" in r.sources["h_m"]
    assert (name == "B") == ("wall" in r.sources["form"])
    # the Proposition's margin at the paper point, from the exact condition of the closed form
    res = check_lmi(x, "closed-form")
    assert res.feasible and res.certificate.kind == "primal" and res.certificate.proves == "feasibility"


def test_global_bounds_dominate_the_horizon_bounds():
    g = resolve_lmi_inputs("A")
    h = resolve_lmi_inputs("A", delay_bounds="horizon")
    for side, s in (("master", "m"), ("slave", "s")):
        rec = g.delay_bounds[side]
        assert getattr(h.inputs, f"h_{s}") == rec["h"] < getattr(g.inputs, f"h_{s}") == rec["h_global_bound"]
        assert getattr(h.inputs, f"d_{s}") <= getattr(g.inputs, f"d_{s}") + 1e-12
    assert g.delay_bounds["choice"] == "global" and "all t" in g.delay_bounds["note"]
    assert h.delay_bounds["choice"] == "horizon" and "[0, 20 s]" in h.sources["h_m"]
    # the LMI is monotone in h and d: the smaller horizon bounds have the larger (more negative) margin
    assert check_lmi(h.inputs, "closed-form").margin < check_lmi(g.inputs, "closed-form").margin


def test_form_follows_the_scenario_forces():
    a = PRESETS["A"]
    free = dataclasses.replace(a, operator=OperatorSpec(kind="none"))
    assert resolve_lmi_inputs(free).inputs.form.value == "theorem"
    assert resolve_lmi_inputs(dataclasses.replace(a, force_scale=0.0)).inputs.form.value == "theorem"
    wall_only = dataclasses.replace(PRESETS["B"], operator=OperatorSpec(kind="none"))
    assert resolve_lmi_inputs(wall_only).inputs.form.value == "proposition"
    assert resolve_lmi_inputs(a, form="theorem").sources["form"] == "given"


def test_explicit_values_override_the_scenario():
    r = resolve_lmi_inputs("A", h_m=0.3, K_s=50.0, lam_m=0.7, rho_s=2.0)
    x = r.inputs
    assert (x.h_m, x.k_s, x.lam_m, x.rho_s) == (0.3, 50.0, 0.7, 2.0)
    assert x.h_s == pytest.approx(PAPER_BOUNDS["h_s"])
    assert {r.sources[k] for k in ("h_m", "k_s", "lam_m", "rho_s")} == {"given"}
    assert lmi_inputs_for("A", h_m=0.3, K_s=50.0, lam_m=0.7, rho_s=2.0) == x


def test_baseline_gains_and_diagonal_K():
    sc = dataclasses.replace(
        PRESETS["A"],
        controller="baseline",
        cac=CacSpec(master=CacGains(K=(120.0, 80.0), lam=0.4)),
        baseline=BaselineSpec(master=BaselineGains(K=(60.0,), lam=0.3), slave=BaselineGains(K=70.0, lam=0.2)),
    )
    r = resolve_lmi_inputs(sc)
    x = r.inputs
    assert (x.lam_m, x.lam_s, x.k_m, x.k_s) == (0.3, 0.2, 60.0, 70.0)
    assert np.array_equal(x.K_m, np.diag([60.0, 60.0])) and r.controller == "baseline"
    assert r.sources["k_m"].endswith("baseline.master.K") and any("informative" in n for n in r.notes)
    y = resolve_lmi_inputs(sc, controller="cac").inputs  # K = diag(120, 80): k_m = λ_min = 80
    assert (y.lam_m, y.k_m) == (0.4, 80.0) and np.array_equal(y.K_m, np.diag([120.0, 80.0]))


class _Model:
    def __init__(self, name, dof, rho_max):
        self.name, self.dof, self.rho_max = name, dof, rho_max


def test_built_models_give_rho_and_dof():
    r = resolve_lmi_inputs(models=(_Model("a", 3, 1.5), _Model("b", 3, 2.5)), h_m=0.2, h_s=0.2)
    x = r.inputs
    assert (x.dof, x.rho_m, x.rho_s, np.shape(x.K_m)) == (3, 1.5, 2.5, (3, 3))
    assert r.sources["rho_s"] == "models[1].rho_max" and r.robots == ("a", "b")
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(models=(_Model("a", 3, 1.5), _Model("b", 2, 2.5)))
    assert ei.value.field == "models[1]" and "same n" in ei.value.reason
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(models=(_Model("a", 3, 1.5), _Model("b", 3, 2.5)), dof=2)
    assert ei.value.field == "dof"
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(models=(_Model("a", 3, 1.5), _Model("b", 3, 2.5)), K_m=np.eye(2))
    assert ei.value.field == "K_m"
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(models=(_Model("a", 2, -1.0), _Model("b", 2, 2.5)))
    assert ei.value.field == "models[0]" and "rho_max" in ei.value.reason


def test_without_robots_n_other_than_2_needs_rho():
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(dof=3)
    assert ei.value.field == "rho_m"
    x = resolve_lmi_inputs(dof=3, rho_m=1.0, rho_s=2.0).inputs
    assert x.dof == 3 and x.rho_m == 1.0
    assert resolve_lmi_inputs(K_m=np.eye(3) * 50, K_s=50.0, rho_m=1.0, rho_s=1.0).inputs.dof == 3


@pytest.mark.parametrize(
    "toml,field,reason",
    [
        (
            "[delay_master]\nkind = 'sinusoids'\noffset = 0.7\namplitudes = [0.3, 0.3]\nfrequencies = [2.0, 2.0]\n"
            "phases = [0.0, 3.141592653589793]\n",
            "scenario.delay_master",
            "delay-rate bound d must lie in [0, 1)",
        ),
        ("[delay_slave]\nkind = 'constant'\nvalue = 0.0\n", "scenario.delay_slave", "delay bound h must be > 0"),
        ("[cac.master]\nK = [100.0, 50.0, 20.0]\n", "scenario.cac.master.K", "needs 1 or 2 diagonal entries"),
        ("[cac.master]\nlam = 0.0\n", "scenario.cac.master.lam", "must be > 0"),
        ("horizon = 'long'\n", "scenario.horizon", "must be a number"),
        ("master = 'no-such-robot.toml'\n", "scenario.master", "nor a spec file"),
        ("[delay_master]\nkind = 'recorded'\nfile = 'missing.csv'\n", "scenario.delay_master.file", "not found"),
        ("x = = 1\n", "scenario", "not valid TOML"),
    ],
)
def test_scenario_errors_name_the_scenario_field(tmp_path, toml, field, reason):
    f = tmp_path / "s.toml"
    f.write_text(toml)
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(f)
    assert ei.value.field == field and reason in ei.value.reason


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"scenario": "Z"}, "scenario"),
        ({"master": "nope"}, "master"),
        ({"slave": "nope.toml"}, "slave"),
        ({"controller": "cac"}, "controller"),
        ({"scenario": "A", "controller": "pid"}, "controller"),
        ({"scenario": "A", "delay_bounds": "sometimes"}, "delay_bounds"),
        ({"h_s": -1.0}, "h_s"),
        ({"scenario": "A", "K_m": [[1.0, 2.0], [0.0, 1.0]]}, "K_m"),
        ({"dof": 0}, "dof"),
        ({"form": "lemma"}, "form"),
    ],
)
def test_library_errors_name_library_fields(kwargs, field):
    with pytest.raises(InputError) as ei:
        resolve_lmi_inputs(**kwargs)
    assert ei.value.field == field and not ei.value.field.startswith("--")


def test_recorded_delay_beside_the_scenario_file(tmp_path):
    (tmp_path / "tm.csv").write_text("t,T\n0,0.1\n1,0.4\n2,0.25\n3,0.3\n")
    (tmp_path / "s.toml").write_text("[delay_master]\nkind = 'recorded'\nfile = 'tm.csv'\n")
    r = resolve_lmi_inputs(tmp_path / "s.toml")
    assert r.inputs.h_m == 0.4  # the PCHIP interpolant never overshoots the data
    slopes = np.abs(np.diff([0.1, 0.4, 0.25, 0.3]))
    assert slopes.max() <= r.inputs.d_m < 1.0  # |dT/dt| reaches at least the steepest secant (mean value theorem)


def test_robot_files_named_by_a_scenario_file(tmp_path):
    (tmp_path / "arm3.toml").write_text(ARM3)
    (tmp_path / "s.toml").write_text("master = 'arm3.toml'\nslave = 'arm3.toml'\n")
    from cac_design.codegen import build_model

    model = build_model(tmp_path / "arm3.toml")
    r = resolve_lmi_inputs(tmp_path / "s.toml")
    x = r.inputs
    assert x.dof == 3 == model.dof and x.rho_m == x.rho_s == model.rho_max
    assert np.array_equal(x.K_m, 100.0 * np.eye(3)) and r.robots == ("arm3", "arm3")
    assert check_lmi(x).status.value in ("feasible", "infeasible")  # SDP and closed form agree at n = 3


# -- the command line ----------------------------------------------------------------------------------


def _json(capsys, *argv):
    code = main(["lmi", "--json", *argv])
    return code, json.loads(capsys.readouterr().out)


def test_cli_scenario_json(capsys):
    code, d = _json(capsys, "--scenario", "B", "--max-delay")
    assert code == 0
    for key in ("feasible", "margin", "R_m", "R_s", "certificate", "h_max", "inputs"):  # the contract
        assert key in d
    assert d["matrix"] == "Ξ" and d["equation"] == "LMI_XI" and d["inputs"]["form"] == "proposition"
    assert d["scenario"] == "B" and d["robots"] == {"master": "paper-master", "slave": "paper-slave"}
    assert (
        d["delay_bounds"]["choice"] == "global" and d["delay_bounds"]["master"]["h_global_bound"] == d["inputs"]["h_m"]
    )
    x = resolve_lmi_inputs("B").inputs
    assert d["margin"] == check_lmi(x, "closed-form").margin
    code, d = _json(
        capsys, "--scenario", "B", "--hm", "0.2", "--k", "50", "--form", "theorem", "--method", "closed-form"
    )
    assert d["inputs"]["h_m"] == 0.2 and d["inputs"]["k_s"] == 50.0 and d["matrix"] == "Π"
    assert d["sources"]["h_m"] == "--hm" and d["sources"]["k_s"] == "--k" and d["sources"]["form"] == "--form"


def test_cli_master_slave(capsys, tmp_path):
    (tmp_path / "arm3.toml").write_text(ARM3)
    arm = str(tmp_path / "arm3.toml")
    from cac_design.codegen import build_model

    code, d = _json(capsys, "--master", arm, "--slave", arm, "--method", "closed-form")
    assert code == 0 and d["inputs"]["dof"] == 3 and len(d["R_m"]) == 3
    assert d["inputs"]["rho_m"] == build_model(arm).rho_max
    assert "build_model" in d["sources"]["rho_m"]
    assert main(["lmi", "--master", arm, "--slave", "paper-slave"]) == 2
    assert "--slave" in capsys.readouterr().err
    assert main(["lmi", "--master", arm, "--slave", arm, "--dof", "2"]) == 2
    assert "--dof: the robots have n = 3" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv,where",
    [
        (["--scenario", "Z"], "--scenario"),
        (["--master", "nope"], "--master"),
        (["--controller", "cac"], "--controller"),
        (["--dof", "3"], "--rho-m"),
        (["--scenario", "A", "--lam", "-1"], "--lam"),
        (["--sweep", "hm=0.1,0.2", "--sweep", "h=1,2"], "--sweep h"),
    ],
)
def test_cli_errors_name_flags(capsys, argv, where):
    assert main(["lmi", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"cac-design lmi: error: {where}:")


def test_cli_text_names_the_matrix_and_what_was_verified(capsys):
    assert main(["lmi", "--scenario", "A"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("LMI of the Proposition: Ξ ≺ 0") and "min_R λ_max(Ξ)" in out
    assert "certificate of feasibility (primal" in out and "from scenario A" in out
    for method, kind in (("both", "dual"), ("sdp", "dual"), ("closed-form", "exact closed form")):
        assert main(["lmi", "--h", "1.5", "--method", method]) == 0
        out = capsys.readouterr().out
        assert out.startswith("LMI of the Theorem: Π ≺ 0, eq. (LMI_PI)") and "INFEASIBLE" in out
        assert f"certificate of infeasibility ({kind}" in out and "verified" in out
        assert "verified = True" not in out and "feasibility (primal" not in out


def test_cli_lmi_imports_no_sympy(tmp_path):
    """No robot named: neither SymPy nor CasADi; robots named and cached: no SymPy."""
    from cac_design.codegen import build_model

    # warm the (session) cache the child inherits: the models and the bound the LMI reads, ρ^M (a bound is a stage
    # of its own, cached under its own key; without this the test passed only after another test had computed it)
    for name in ("paper-master", "paper-slave"):
        assert build_model(name).rho_max > 0
    code = textwrap.dedent("""
        import sys
        from cac_design.cli import main
        assert main(sys.argv[1:]) == 0
        print(sorted(m for m in ("sympy", "casadi") if m in sys.modules))
    """)
    base = ["lmi", "--json", "--method", "closed-form"]
    for extra, expect in (
        ([], "[]"),
        (["--master", "paper-master", "--slave", "paper-slave"], "['casadi']"),
        (["--scenario", "A"], "['casadi']"),
    ):
        p = subprocess.run([sys.executable, "-c", code, *base, *extra], capture_output=True, text=True, check=True)
        assert p.stdout.strip().splitlines()[-1] == expect, (extra, p.stderr)

"""Bugs met on the way from a URDF to a studied pair: each fix checked against an independent fact."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cac_design as cd
from cac_design.cli import main
from cac_design.study.plan import spatial_sampler
from cac_design.study.spec import ParameterVariation

#: a three-link URDF arm (its model builds in seconds: no large arm's bounds to wait for)
ARM = Path(__file__).parent / "data" / "arm3_vertical.urdf"


@pytest.fixture(scope="module")
def arm():
    """The spatial arm of these tests: the three-link URDF."""
    return cd.build_model(ARM)


# ------------------------------------------------------------------------------------------------
# batch --params on a spatial arm: physical draws from the model's own numbers


def test_spatial_sampler_nominal_and_linear_in_the_masses(arm):
    smp = spatial_sampler("master", arm, ParameterVariation(spread=0.2))
    nominal = dict(zip(smp.names, smp.values))
    assert np.allclose(smp.theta_fn(**nominal), arm.theta, rtol=1e-12, atol=1e-14)
    # every mass, inertia scale and joint coefficient times f, centres of mass kept: π = f π0, so θ = f θ0
    f = 1.37
    scaled = {n: (v if n[:2] in ("cx", "cy", "cz") else f * v) for n, v in nominal.items()}
    assert np.allclose(smp.theta_fn(**scaled), f * np.asarray(arm.theta), rtol=1e-12, atol=1e-14)
    # a centre of mass moved changes θ (it is perturbed, not dropped)
    moved = dict(nominal, cz3=nominal["cz3"] + 0.01)
    assert not np.allclose(smp.theta_fn(**moved), arm.theta)


def test_spatial_draws_are_physical_robots(arm):
    """Each drawn θ gives a positive definite M at random postures (M q̈ = Yo(q, 0, q̈) θ − G)."""
    smp = spatial_sampler("master", arm, ParameterVariation(spread=0.2))
    rng = np.random.default_rng(3)
    n = arm.dof
    lim = np.clip(arm.joint_limits, -np.pi, np.pi)
    for _ in range(10):
        th, f = smp.sample(rng)
        assert np.all(np.abs(f - 1) <= 0.2)
        q = rng.uniform(lim[:, 0], lim[:, 1])
        G = np.asarray(arm.Yo(q, np.zeros(n), np.zeros(n))) @ th
        M = np.column_stack([np.asarray(arm.Yo(q, np.zeros(n), e)) @ th - G for e in np.eye(n)])
        assert np.allclose(M, M.T, atol=1e-10) and np.linalg.eigvalsh(M).min() > 0


def test_batch_params_plan_on_a_spatial_arm():
    """`batch runs --scenario so101 --params 0.2` (any URDF arm) drew nothing before (AttributeError in the plan)."""
    from cac_design.study import BatchSpec
    from cac_design.study.plan import make_plan

    sc = cd.scenario_from_robots(str(ARM), str(ARM), horizon=0.5)
    plan = make_plan(BatchSpec(scenario=sc, runs=3, seed=1, parameters=ParameterVariation(spread=0.2)))
    assert set(plan.samplers) == {"master", "slave"}
    thetas = [np.asarray(r.scenario.plant.theta_master) for r in plan.recipes]
    assert len({t.tobytes() for t in thetas}) == 3
    row = plan.recipes[0].info
    assert 0.8 <= row["factor_m_m2"] <= 1.2 and 0.8 <= row["factor_s_Ic3"] <= 1.2 and "factor_m_cz1" in row


# ------------------------------------------------------------------------------------------------
# the LMI's largest delay along the scenario's own ratio


def test_lmi_margin_along_the_scenarios_ratio(capsys):
    assert main(["lmi", "--scenario", "A", "--max-delay", "--json"]) == 0
    own = json.loads(capsys.readouterr().out)
    x = own["inputs"]
    assert own["h_max_detail"]["ratio"] == pytest.approx(x["h_s"] / x["h_m"])
    assert main(["lmi", "--scenario", "A", "--max-delay", "--json", "--ratio", "1"]) == 0
    equal = json.loads(capsys.readouterr().out)
    # closed form: h_m^max = √(α_m α_s)/(1 + ratio), so h_m^max (1 + ratio) does not depend on the ray
    r = own["h_max_detail"]["ratio"]
    assert r == pytest.approx(2.0)
    assert own["h_max"] * (1 + r) == pytest.approx(equal["h_max"] * 2, rel=1e-6)


# ------------------------------------------------------------------------------------------------
# Ctrl-C: "interrupted", never "done", and exit code 130


def test_interrupted_stage_says_so(monkeypatch, caplog, capsys):
    import logging

    from cac_design.cli import derive as derive_cli
    from cac_design.progress import Stages

    monkeypatch.setenv("CAC_DESIGN_NOTICE_AFTER", "0")

    def run(args):
        with Stages("certifying arm") as st:
            st.stage("rho_max by branch and bound")
            raise KeyboardInterrupt

    monkeypatch.setattr(derive_cli, "run", run)
    with caplog.at_level(logging.INFO, logger="cac_design"):
        assert main(["derive", "paper-master"]) == 130
    said = [r.getMessage() for r in caplog.records]
    assert any("interrupted after" in m and "rho_max by branch and bound" in m for m in said), said
    assert not any(": done in" in m for m in said)
    assert "interrupted" in capsys.readouterr().err
    with caplog.at_level(logging.INFO, logger="cac_design"):
        caplog.clear()
        with pytest.raises(ValueError), Stages("arm") as st:
            st.stage("one")
            raise ValueError("x")
    assert any("failed after" in r.getMessage() for r in caplog.records)


# ------------------------------------------------------------------------------------------------
# divergences named in the paper's symbols, with a hint


def test_packed_entries_match_the_controllers_layout():
    from cac_design.sim.controllers import tri_indices
    from cac_design.sim.names import describe_state

    p = 7
    for k, (i, j) in enumerate(tri_indices(p)):
        assert describe_state(f"Pds{k + 1}", p).startswith(f"P_s[{i + 1},{j + 1}] ")
    assert describe_state("thm3").startswith("θ̂_m[3]") and describe_state("gap") == "gap"


def test_blow_up_message_speaks_the_papers_symbols():
    from cac_design.spec.scenario import PlantSpec

    sc = cd.scenario("A", horizon=1.0, plant=PlantSpec(theta_master=(-0.63, 0.1125, 0.0675, 0.225, 1.125)))
    res = cd.simulate(sc)
    msg = res.message
    assert msg.startswith("blow-up: |") and "hint: " in msg and "cac-design lmi" in msg
    head = msg.split("|")[1]
    internal = head[head.index("[", head.index(")")) + 1 : -1]  # the internal name, kept in brackets at the end
    assert head.startswith(("P_m[", "q_m", "q̇_m", "θ̂_m", "z_m")) and internal.rstrip("0123456789") in (
        "Pdm",
        "qm",
        "dqm",
        "thm",
        "zm",
    )


# ------------------------------------------------------------------------------------------------
# scenario files: errors name the file and suggest the nearest key or robot


def test_scenario_file_errors_name_the_file_and_suggest(tmp_path, capsys):
    bad = tmp_path / "pair.toml"
    bad.write_text("horizn = 5.0\n")
    assert main(["scenario", "validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "horizn" in err and "did you mean 'horizon'?" in err and str(bad) in err
    bad.write_text("[cac.master]\nlamda = 0.5\n")
    assert main(["simulate", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'lam'?" in capsys.readouterr().err
    bad.write_text('master = "ur55"\nslave = "ur5"\n')
    assert main(["scenario", "validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "pair.toml" in err and "did you mean 'ur5'?" in err
    assert main(["simulate", "--scenario", "so10", "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'so101'?" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------
# preset descriptions say what the settings do


def test_preset_descriptions_follow_their_settings():
    from cac_design.spec.scenario import PRESETS

    for name in ("ur5", "so101"):
        sc = PRESETS[name]
        op, env = sc.operator, sc.environment
        assert op.kind == "pulse"
        assert f"from {op.onset:g} s to {op.onset + op.duration:g} s" in sc.description
        assert f"{op.amplitude:g} N" in sc.description and f"{env.axis} = {env.position:g} m" in sc.description
    assert "from 2 s to 8 s" in PRESETS["ur5"].description  # onset 2 + duration 6
    assert f"y = {PRESETS['B'].environment.position:g} m" in PRESETS["B"].description


# ------------------------------------------------------------------------------------------------
# one version, single-sourced


def test_the_version_has_one_source():
    import tomllib
    from pathlib import Path

    setuptools_config = pytest.importorskip("setuptools.config.pyprojecttoml")
    root = Path(cd.__file__).resolve().parent.parent
    project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        conf = setuptools_config.read_configuration(root / "pyproject.toml")
    assert conf["project"]["version"] == cd.__version__
    out = subprocess.run(
        [sys.executable, "-m", "cac_design.cli", "--version"], capture_output=True, text=True, cwd=root
    )
    assert out.stdout.strip() == f"cac-design {cd.__version__}"


# ------------------------------------------------------------------------------------------------
# derive prints θ and the grouping at the precision the numerical grouping supports


def test_grouping_coefficients_and_theta_at_their_precision():
    import sympy as sp

    from cac_design.cli.derive import _theta_lines
    from cac_design.symbolic.describe import at_precision, coef_str

    m4, m5, Iyy2 = sp.symbols("m4 m5 Iyy2")
    e = at_precision(9.604e-5 * m4 + 9.6039999999e-5 * m5 - 2.54e-11 * Iyy2 + 0.999999999998289 * Iyy2)
    assert coef_str(e) == "Iyy2 + 9.604e-5*m4 + 9.604e-5*m5"
    assert coef_str(at_precision(0.0184552225 * m4)) == "0.0184552225*m4"  # the data's own decimals are kept
    assert float(at_precision(0.0182778 * m4).coeff(m4)) == 0.0182778  # snapped values are exact doubles
    text = "\n".join(_theta_lines([f"theta{k}" for k in range(1, 37)], [0.5] * 30 + [-1.0842e-19] + [0.25] * 5))
    assert "theta31 = 0," in text and "e-19" not in text
    assert all(len(line) <= 110 for line in text.splitlines()) and text.count("theta") == 37


# ------------------------------------------------------------------------------------------------
# report figures: alt text is the caption's first sentence, Markdown has no LaTeX


def test_figure_alt_text_and_markdown_without_latex():
    from cac_design.reporting.doc import Doc

    cap = (
        "Scenario B (slave against a wall at y = 0.6 m of stiffness 10000 N/m): λ_min(P_m) of eq. (update_P); "
        "dotted: κ_0 = 0.1. Both sides settle at κ_0 (the Gram matrix is: Fig. A_diagnostics)."
    )
    md = Doc("t").figure("B_excitation", cap).render_markdown()
    alt = md[md.index("![") + 2 : md.index("](")]
    assert alt.startswith("Scenario B (slave against a wall at y = 0.6 m of stiffness 10000 N/m)")
    assert alt.endswith("κ₀ = 0.1") and "Both sides" not in alt
    assert "\\_{" not in md and "$" not in md and "`A_diagnostics`" in md


# ------------------------------------------------------------------------------------------------
# measures read only the core of the state (not the p(p + 1)/2 entries of P_d per sample)


def test_outputs_do_not_read_the_tail_of_the_state():
    from cac_design.sim.measure import _on_core
    from cac_design.sim.resolve import resolve
    from cac_design.sim.run import build

    built = build(resolve(cd.scenario("B")))
    rng = np.random.default_rng(5)
    for blk in built.system.blocks:
        meta = blk.lib.meta
        nx, ny = int(meta["nx"]), int(meta["ny"])
        assert ny < nx  # the proposed controller's P_d and s
        out, event = blk.lib.functions["out"], blk.lib.functions["event"]
        x = np.asarray(blk.x0, float) + 0.1 * rng.standard_normal(nx)
        u = rng.standard_normal(out.size1_in(1))
        aux = np.zeros(out.size1_in(3))
        x_other_tail = x.copy()
        x_other_tail[ny:] = rng.standard_normal(nx - ny) * 10
        full = np.asarray(out(x, u, blk.par, aux)).ravel()
        assert np.array_equal(full, np.asarray(out(x_other_tail, u, blk.par, aux)).ravel())
        core = np.asarray(_on_core(out, nx, ny)(x[:ny], u, blk.par, aux)).ravel()
        assert np.array_equal(core, full)
        assert float(_on_core(event, nx, ny)(x[:ny], blk.par)) == float(event(x, blk.par))


def test_excitation_in_chunks_is_the_whole_grids(monkeypatch):
    """The chunked Gram integral and eigenvalue series equal the one-pass computation exactly."""
    from cac_design.analysis import metrics
    from cac_design.sim import measure
    from cac_design.sim.resolve import resolve
    from cac_design.sim.run import build, integrate

    built = build(resolve(cd.scenario("A", horizon=2.0)))
    sol = integrate(built)
    t = np.linspace(0.0, sol.t_final, 1001)
    rows = np.arange(0, 1001, 10)
    monkeypatch.setattr(measure, "EXCITATION_CHUNK", 10**6)
    whole = measure.excitation(built, sol, t, rows=rows)
    monkeypatch.setattr(measure, "EXCITATION_CHUNK", 37)
    chunked = measure.excitation(built, sol, t, rows=rows)
    for tag in ("m", "s"):
        for key in ("lambda_min_P", "lambda_max_P", "mu", "lambda_min_Pd", "decay", "gram", "bias"):
            assert np.array_equal(whole[tag][key], chunked[tag][key]), (tag, key)
    # and the one pass is metrics.gram_matrix's cumulative trapezoid
    sl, offs = built.slices, built.system.offsets()
    from cac_design.sim.controllers import unpack_sym_np

    p = built.resolved.models[0].n_params
    pd = sol.histories[0].evaluate(t, np.arange(sl["Pd_m"].start, sl["Pd_m"].stop) - offs[0])
    G = metrics.gram_matrix(t, unpack_sym_np(pd, p), whole["m"]["mu"])
    assert np.array_equal(np.linalg.eigvalsh(G[rows]), whole["m"]["gram"])
    # the grid check (spacing halved, chunked too) is the one pass on the halved grid
    t2 = np.union1d(t, 0.5 * (t[1:] + t[:-1]))
    pd2 = sol.histories[0].evaluate(t2, np.arange(sl["Pd_m"].start, sl["Pd_m"].stop) - offs[0])
    g2 = np.linalg.eigvalsh(
        metrics.gram_matrix(t2, unpack_sym_np(pd2, p), measure.excitation(built, sol, t2, series=False)["m"]["mu"])[-1]
    )
    checked = measure.excitation(built, sol, t, rows=rows, check_grid=True)["m"]
    assert checked["gram_rel_error"] == float(np.max(np.abs(g2 - whole["m"]["gram"][-1]) / np.abs(g2))) > 0


def test_estimate_figure_of_an_arm_with_zero_base_parameters_warns_nothing():
    """θ̂_k/θ_k is drawn only where θ_k ≠ 0 (the UR5 has 19 zero base parameters): no divide-by-zero warning."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    from cac_design.reporting.figures import plot_estimates
    from cac_design.reporting.style import figure_style

    t = np.linspace(0.0, 1.0, 11)
    theta = np.array([0.5, 0.0, 2.0, 0.0])
    th = np.outer(1.0 + 0.1 * t, theta) + 0.01
    with figure_style(), warnings.catch_warnings():  # the shared style's fonts: a glyph they lack warns at draw
        warnings.simplefilter("error")
        fig, ax = plt.subplots()
        plot_estimates(ax, t, th, theta, side="s")
        fig.savefig(io.BytesIO(), format="png")
    assert len(ax.lines) == 2 + 1  # the two nonzero ratios and the true value
    assert any(r"2 parameters with $\theta_k = 0$ not drawn" in x.get_text() for x in ax.texts)
    plt.close(fig)

"""``cac-design lmi`` through :func:`cac_design.cli.main`: JSON contract, exit codes, bad input, output safety."""

from __future__ import annotations

import json

import pytest

from cac_design.cli import main

RHO = ["--rho-m", "0.89419233", "--rho-s", "1.6694597"]


def run_json(capsys, *argv):
    code = main(["lmi", *RHO, "--json", *argv])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_json_contract_at_paper_point(capsys):
    code, d = run_json(capsys, "--max-delay")
    assert code == 0
    for key in ("feasible", "margin", "R_m", "R_s", "certificate", "h_max", "inputs"):
        assert key in d
    assert set(d["certificate"]) >= {"max_eig", "verified"}
    assert d["feasible"] is True and d["certificate"]["verified"] is True and d["certificate"]["max_eig"] < 0
    assert d["margin"] == pytest.approx(-0.10431576346, abs=1e-9)
    assert d["h_max"] == pytest.approx(0.99953739616, abs=1e-9)
    x = d["inputs"]
    assert (x["h_m"], x["h_s"], x["d_m"], x["d_s"], x["lam_m"], x["k_s"]) == (0.6, 1.2, 0.9, 0.95, 0.5, 100.0)
    assert len(d["R_m"]) == 2 and d["status"] == "feasible" and d["method"] == "both" and d["errata"]


def test_h_max_only_when_asked(capsys):
    _, d = run_json(capsys, "--method", "closed-form")
    assert "h_max" not in d and d["solver"] is None


def test_flags_set_channels(capsys):
    _, d = run_json(
        capsys, "--h", "0.3", "--hs", "0.4", "--d", "0.5", "--lam", "0.7", "--k", "50", "--method", "closed-form"
    )
    x = d["inputs"]
    assert (x["h_m"], x["h_s"], x["d_m"], x["d_s"], x["lam_m"], x["lam_s"], x["k_m"], x["k_s"]) == (
        0.3,
        0.4,
        0.5,
        0.5,
        0.7,
        0.7,
        50,
        50,
    )
    _, d = run_json(capsys, "--form", "proposition", "--ratio", "2", "--max-delay", "--method", "closed-form")
    assert d["inputs"]["form"] == "proposition" and d["h_max_detail"]["ratio"] == 2.0


def test_infeasible_is_a_result_unless_check(capsys):
    code, d = run_json(capsys, "--h", "1.5")
    assert code == 0 and d["feasible"] is False and d["status"] == "infeasible"
    assert d["certificate"]["verified"] is True and d["certificate"]["dual_bound"] > 0
    assert main(["lmi", *RHO, "--h", "1.5", "--check"]) == 3
    capsys.readouterr()
    assert main(["lmi", *RHO, "--check"]) == 0


@pytest.mark.parametrize(
    "argv,flag",
    [
        (["--h", "-1"], "--h"),
        (["--hm", "0"], "--hm"),
        (["--dm", "1.2"], "--dm"),
        (["--d", "1"], "--d"),
        (["--lam-s", "0"], "--lam-s"),
        (["--k", "-5"], "--k"),
        (["--ks", "0"], "--ks"),
        (["--rho-m", "0"], "--rho-m"),
        (["--h", "abc"], "--h"),
        (["--hs", "nan"], "--hs"),
        (["--ratio", "0", "--max-delay"], "--ratio"),
        (["--sweep", "hm=1:2"], "--sweep"),
        (["--sweep", "zz=1,2"], "--sweep"),
        (["--sweep", "dm=0:1.5:3"], "--sweep dm"),
        (["--sweep", "hm=0.1,x"], "--sweep"),
        (["--form", "lemma"], "--form"),
        (["--jobs", "0"], "--jobs"),
    ],
)
def test_bad_input_exit_2_one_line_naming_the_flag(capsys, tmp_path, argv, flag):
    out = tmp_path / "out"
    code = main(["lmi", *RHO, *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and flag in err
    assert not out.exists()  # nothing half-written


def test_out_writes_and_refuses_to_clobber(capsys, tmp_path):
    out = tmp_path / "single"
    assert main(["lmi", *RHO, "--out", str(out), "--method", "closed-form"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["report.md", "report.tex", "result.json"]
    before = (out / "result.json").read_text()
    capsys.readouterr()
    assert main(["lmi", *RHO, "--h", "1.5", "--out", str(out), "--method", "closed-form"]) == 2
    assert "--out" in capsys.readouterr().err and (out / "result.json").read_text() == before
    assert main(["lmi", *RHO, "--h", "1.5", "--out", str(out), "--force", "--method", "closed-form"]) == 0
    assert json.loads((out / "result.json").read_text())["feasible"] is False


def test_sweep_writes_all_files(capsys, tmp_path):
    out = tmp_path / "sw"
    code = main(["lmi", *RHO, "--sweep", "hm=0.1:2:5", "--sweep", "dm=0,0.5,0.95", "--out", str(out), "--jobs", "2"])
    assert code == 0
    assert capsys.readouterr().err == ""  # no progress bar when stderr is not a terminal
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["sweep.csv", "sweep.json", "map.png", "map.pdf", "report.md", "report.tex"]
    )
    d = json.loads((out / "sweep.json").read_text())
    assert d["n_points"] == 15 and d["method"] == "both"
    assert set(d["columns"]["status"]) <= {"feasible", "infeasible"}
    lines = (out / "sweep.csv").read_text().splitlines()
    assert len(lines) == 16 and lines[0].startswith("h_m,h_s,d_m,d_s")
    capsys.readouterr()
    assert main(["lmi", *RHO, "--sweep", "hm=0.1:2:5", "--out", str(out)]) == 2  # no clobber
    assert main(["lmi", *RHO, "--sweep", "hm=0.1:2:5", "--sweep", "h=1,2"]) == 2  # hm twice


def test_sweep_check_exit_3(capsys):
    assert main(["lmi", *RHO, "--sweep", "h=0.2,1.5", "--method", "closed-form", "--check"]) == 3
    assert main(["lmi", *RHO, "--sweep", "h=0.2,0.5", "--method", "closed-form", "--check"]) == 0


def test_readable_output(capsys):
    assert main(["lmi", *RHO]) == 0
    out = capsys.readouterr().out
    assert "FEASIBLE" in out and "margin" in out and "largest delay" in out and "certificate" in out


def test_default_rho_is_the_paper_robots(capsys):
    code = main(["lmi", "--json", "--method", "closed-form"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    assert d["inputs"]["rho_m"] == pytest.approx(0.89419233, rel=1e-7)
    assert d["inputs"]["rho_s"] == pytest.approx(1.6694597, rel=1e-7)
    assert "paper-master" in d["sources"]["rho_m"] and "tabulated" in d["sources"]["rho_m"]
    pytest.importorskip("cac_design.codegen")
    code = main(["lmi", "--json", "--method", "closed-form", "--master", "paper-master", "--slave", "paper-slave"])
    e = json.loads(capsys.readouterr().out)
    assert "build_model" in e["sources"]["rho_m"] and e["robots"]["master"] == "paper-master"
    assert e["margin"] == pytest.approx(d["margin"], rel=1e-12)  # the tabulated ρ^M are the models'


def test_one_axis_sweep_and_map_axes(capsys, tmp_path):
    out = tmp_path / "one"
    assert main(["lmi", *RHO, "--sweep", "k=2:200:12", "--method", "closed-form", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_points"] == 12 and (out / "map.png").stat().st_size > 1000
    out2 = tmp_path / "two"
    argv = [
        "lmi",
        *RHO,
        "--sweep",
        "hm=0.1:2:4",
        "--sweep",
        "lam=0.2,0.5",
        "--sweep",
        "ds=0,0.9",
        "--map-axes",
        "lam,hm",
        "--method",
        "closed-form",
        "--out",
        str(out2),
    ]
    assert main(argv) == 0 and (out2 / "map.pdf").exists()
    assert main([*argv[:-2], "--map-axes", "hm,zz"]) == 2
    assert "--map-axes" in capsys.readouterr().err

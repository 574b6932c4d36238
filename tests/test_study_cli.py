"""``cac-design batch``: outputs, replay, exit codes and one-line errors naming the flag."""

from __future__ import annotations

import csv
import json

import pytest

import cac_design as cd
from cac_design.cli import main


@pytest.fixture()
def config(tmp_path):
    """Scenario A with the operator's pulse on [1, 3] s (an 8 s horizon leaves a quiet window)."""
    p = tmp_path / "short.toml"
    p.write_text(
        'name = "short"\nhorizon = 8.0\n[operator]\nonset = 1.0\nduration = 2.0\n'
        "[initial]\nqm = [0.0, 0.0]\nqs = [0.0, 0.0]\ntheta_hat_m = [0.4, 0.1, 0.2, 0.32, 0.7]\n"
        "theta_hat_s = [0.7, 0.2, 0.3, 0.5, 1.7]\n"
    )
    return p


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_batch_runs_writes_its_table_report_and_figures(tmp_path, config, capsys):
    out = tmp_path / "b"
    code = main(
        [
            "batch",
            "runs",
            "--config",
            str(config),
            "--serial",
            "--runs",
            "3",
            "--params",
            "--grid",
            "k=80,100",
            "--force-amplitude",
            "80,120",
            "--out",
            str(out),
            "--json",
            "--export",
            "4",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["runs"] == 6 and summary["points"] == 2 and summary["executor"] == "serial"
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "batch.json",
        "grid.pdf",
        "grid.png",
        "measures.pdf",
        "measures.png",
        "report.md",
        "report.tex",
        "runs",
        "runs.csv",
    ]
    table = rows(out / "runs.csv")
    assert [int(r["run"]) for r in table] == list(range(6))
    assert all(r["status"] == "ok" for r in table) and {r["k"] for r in table} == {"80.0", "100.0"}
    assert all(80.0 <= float(r["force_amplitude"]) <= 120.0 for r in table)
    report = (out / "report.md").read_text()
    assert "Monte-Carlo batch" in report and "±20 %" in report
    # the exported run replays to the table's numbers
    assert (
        main(
            [
                "simulate",
                "--config",
                str(out / "runs" / "00004" / "scenario.toml"),
                "--out",
                str(tmp_path / "s"),
                "--no-figures",
            ]
        )
        == 0
    )
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["Delta_J"]["Delta_p"][0] == float(table[4]["Delta_p_1"])


def test_batch_replay_draws_the_run_again(tmp_path, config, capsys):
    out = tmp_path / "b"
    assert (
        main(
            [
                "batch",
                "runs",
                "--config",
                str(config),
                "--serial",
                "--runs",
                "3",
                "--params",
                "0.1",
                "--out",
                str(out),
                "--no-figures",
            ]
        )
        == 0
    )
    assert main(["batch", "replay", str(out), "--run", "2", "--out", str(tmp_path / "r")]) == 0
    sim = cd.simulate(tmp_path / "r" / "scenario.toml")
    # the same quadrature as the table's; simulate() adds its error estimate (panel halving)
    assert sim.summary["Delta_J"]["robust_position"][1] == pytest.approx(
        float(rows(out / "runs.csv")[2]["robust_2"]), rel=1e-8
    )
    assert main(["batch", "replay", str(out), "--run", "2", "--out", str(tmp_path / "r")]) == 2  # not clobbered
    assert "--out" in capsys.readouterr().err


def test_existing_results_are_not_clobbered(tmp_path, config, capsys):
    out = tmp_path / "b"
    args = ["batch", "runs", "--config", str(config), "--serial", "--runs", "1", "--out", str(out), "--no-figures"]
    assert main(args) == 0
    before = (out / "runs.csv").read_text()
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "--force" in err[0]
    assert (out / "runs.csv").read_text() == before
    assert main(args + ["--force", "--seed", "3"]) == 0
    assert (out / "runs.csv").read_text() != before


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--runs", "0"], "--runs"),
        (["--dm", "1.0"], "--dm"),
        (["--h", "1", "--hm", "1"], "--h"),
        (["--grid", "k=1:2"], "--grid"),
        (["--params", "1.5"], "--params"),
        (["--workers", "2", "--serial"], "--serial"),
        (["--force-duration", "3,1"], "--force-duration"),
        (["--delays", "recorded"], "--trace"),
        (["--workers", "0"], "--workers"),
        (["--export", "99"], "--export"),
    ],
)
def test_bad_input_is_one_line_naming_the_flag(tmp_path, extra, flag, capsys):
    args = ["batch", "runs", "--scenario", "A", "--out", str(tmp_path / "x")]
    if "--serial" not in extra and "--workers" not in extra:
        args.append("--serial")
    assert main(args + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_a_bad_scenario_file_names_the_file_and_key(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text("[cac.master]\nK = -1.0\n")
    assert main(["batch", "runs", "--config", str(p), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "cac.master.K" in err and "must be > 0" in err


def test_worst_case_writes_a_trace_that_simulate_replays(tmp_path, config, capsys):
    out = tmp_path / "w"
    assert (
        main(
            [
                "batch",
                "worst-case",
                "--config",
                str(config),
                "--serial",
                "--restarts",
                "3",
                "--local",
                "2",
                "--local-starts",
                "1",
                "--objective",
                "tracking",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["evaluations"] == 5 and summary["objective"] == "tracking"
    assert {
        "delay_master.csv",
        "delay_slave.csv",
        "scenario.toml",
        "scenario_harmonic.toml",
        "evaluations.csv",
        "worst.json",
        "report.md",
        "report.tex",
        "worst.png",
        "worst.pdf",
    } <= {p.name for p in out.iterdir()}
    assert main(["simulate", "--config", str(out / "scenario.toml"), "--out", str(tmp_path / "s"), "--no-figures"]) == 0
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    w = json.loads((out / "worst.json").read_text())
    assert s["Delta_J"]["Delta_p"] == [w["replay"]["Delta_p_1"], w["replay"]["Delta_p_2"]]
    assert len(rows(out / "evaluations.csv")) == 5


def test_map_writes_the_verdicts(tmp_path, config, capsys):
    out = tmp_path / "m"
    assert (
        main(
            [
                "batch",
                "map",
                "--config",
                str(config),
                "--serial",
                "--sweep",
                "h=0.5,2",
                "--restarts",
                "2",
                "--local",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    line = capsys.readouterr().out
    assert "2 points" in line
    table = rows(out / "map.csv")
    assert [r["lmi_feasible"] for r in table] == ["true", "false"]
    assert (out / "map.png").is_file() and "Certified versus observed" in (out / "report.md").read_text()
    assert main(["batch", "map", "--scenario", "A", "--serial", "--sweep", "k=1,2", "--out", str(tmp_path / "n")]) == 2
    assert "--sweep" in capsys.readouterr().err


def test_batch_help_lists_the_subcommands(capsys):
    assert main(["batch", "--help"]) == 0
    text = capsys.readouterr().out
    for sub in ("runs", "worst-case", "map", "replay"):
        assert sub in text


@pytest.mark.slow
def test_batch_runs_on_a_local_cluster_match_serial(tmp_path, config):
    a, b = tmp_path / "serial", tmp_path / "dask"
    common = ["batch", "runs", "--config", str(config), "--runs", "4", "--params", "--seed", "8", "--no-figures"]
    assert main(common + ["--serial", "--out", str(a)]) == 0
    assert main(common + ["--workers", "2", "--out", str(b)]) == 0
    assert (a / "runs.csv").read_text() == (b / "runs.csv").read_text()


def test_the_readme_batch_tour_parses():
    import re
    import shlex
    from pathlib import Path

    from cac_design.cli import build_parser

    readme = (Path(__file__).resolve().parents[1] / "docs" / "howto" / "batch.md").read_text(encoding="utf-8")
    start = readme.index("# `cac-design batch`")
    block = re.search(r"```bash\n(.*?)```", readme[start:], re.S).group(1)
    lines = [ln.split("#")[0].strip() for ln in block.splitlines() if ln.strip().startswith("cac-design")]
    assert len(lines) >= 6
    for ln in lines:
        argv = shlex.split(ln)[1:]
        ns = build_parser(only=argv[0]).parse_args(argv)
        assert ns.command == argv[0]

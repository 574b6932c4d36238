"""The path of a new arm, end to end, as a user takes it: URDF → scenario new → validate → simulate → lmi →
batch runs --params → batch worst-case.  Each step's outcome is asserted and its time printed (``-s`` shows them).

The arm is a three-link URDF of its own (tests/data/arm3_vertical.urdf, joints about y in a vertical plane):
its model builds in seconds from an empty cache, so the walk does not wait on a large arm's bounds.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest

from cac_design.cli import main

ARM = Path(__file__).parent / "data" / "arm3_vertical.urdf"


@pytest.fixture
def step(capsys):
    times: list[tuple[str, float]] = []

    def run(name: str, *argv: str) -> tuple[int, str, str]:
        t0 = time.perf_counter()
        rc = main(list(argv))
        times.append((name, time.perf_counter() - t0))
        out = capsys.readouterr()
        return rc, out.out, out.err

    yield run
    with capsys.disabled():
        print(
            "\nwalk-through: "
            + ", ".join(f"{n} {t:.1f} s" for n, t in times)
            + f"; total {sum(t for _, t in times):.1f} s"
        )


def test_from_a_urdf_to_a_studied_pair(tmp_path, step):
    urdf = tmp_path / "arm3.urdf"
    shutil.copy(ARM, urdf)
    pair = tmp_path / "pair.toml"
    rc, out, _ = step(
        "scenario new",
        "scenario",
        "new",
        "--master",
        str(urdf),
        "--slave",
        str(urdf),
        "--horizon",
        "4",
        "--out",
        str(pair),
    )
    assert rc == 0 and pair.is_file() and out.startswith("wrote ")
    text = pair.read_text()
    assert 'master = "arm3.urdf"' in text and "# start posture:" in text and "# operator:" in text

    rc, out, err = step("validate", "scenario", "validate", str(pair))
    assert rc == 0 and out.splitlines()[-1].startswith("# valid: ") and "3 joints" in out.splitlines()[-1]

    run = tmp_path / "run"
    rc, out, err = step("simulate", "simulate", "--config", str(pair), "--no-figures", "--out", str(run))
    assert rc == 0 and out.startswith("ok: ") and "warning" not in err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["joint_ranges"]["inside"]
    assert [e[1] for e in summary["contact_events"]][:1] == ["contact"]  # the sized push reaches the wall

    rc, out, _ = step("lmi", "lmi", "--scenario", str(pair), "--json", "--max-delay")
    lmi = json.loads(out)
    assert (
        rc == 0
        and lmi["feasible"]
        and lmi["h_max_detail"]["ratio"] == pytest.approx(lmi["inputs"]["h_s"] / lmi["inputs"]["h_m"])
    )

    rc, out, _ = step(
        "batch runs",
        "batch",
        "runs",
        "--config",
        str(pair),
        "--runs",
        "4",
        "--params",
        "0.2",
        "--serial",
        "--no-figures",
        "--json",
        "--out",
        str(tmp_path / "batch"),
    )
    batch = json.loads(out)
    assert rc == 0 and batch["status"] == {"ok": 4} and batch["behaviour"]["diverged"] == 0

    rc, out, _ = step(
        "worst-case",
        "batch",
        "worst-case",
        "--config",
        str(pair),
        "--restarts",
        "2",
        "--local",
        "4",
        "--serial",
        "--no-figures",
        "--json",
        "--out",
        str(tmp_path / "worst"),
    )
    worst = json.loads(out)
    assert rc == 0 and worst["lmi_certified"] and worst["replay"]["behaviour"] not in ("diverged", "failed")
    assert (tmp_path / "worst").is_dir()

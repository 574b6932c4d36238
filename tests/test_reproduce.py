"""The committed reproduction (reports/paper) against what the code produces now."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cac_design import reproduce as rep

COMMITTED = Path(__file__).resolve().parent.parent / "reports" / "paper"
REL = 1e-6  # simulations: adaptive step control on another machine may move the last digits


def _diff(a, b, path="", rel=REL, out=None):
    """Every place where two JSON trees differ (numbers compared to ``rel``)."""
    out = [] if out is None else out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'committed' if k in a else 'new'}")
            else:
                _diff(a[k], b[k], f"{path}.{k}", rel, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{path}[{i}]", rel, out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not np.isclose(a, b, rtol=rel, atol=1e-12):
            out.append(f"{path}: {a!r} != {b!r}")
    elif a != b:
        if not (isinstance(a, str) and isinstance(b, str) and _same_numbers_in_text(a, b, rel)):
            out.append(f"{path}: {a!r} != {b!r}")
    return out


def _same_numbers_in_text(a: str, b: str, rel: float) -> bool:
    import re

    num = r"-?\d+\.?\d*(?:[eE][-+]?\d+)?"
    if re.sub(num, "#", a) != re.sub(num, "#", b):
        return False
    return all(np.isclose(float(x), float(y), rtol=max(rel, 5e-3), atol=1e-12)  # text carries rounded numbers
               for x, y in zip(re.findall(num, a), re.findall(num, b)))


@pytest.fixture(scope="module")
def committed():
    path = COMMITTED / "results.json"
    if not path.exists():
        pytest.fail("reports/paper/results.json is missing: run cac-design reproduce --out reports/paper --force")
    return json.loads(path.read_text())


def test_committed_report_carries_every_section(committed):
    md = (COMMITTED / "report.md").read_text()
    for heading in ("## The paper's claims", "## Δ_J", "## Stability conditions", "## Errata", "## Settings chosen"):
        assert heading in md
    assert set(committed["runs"]) == {r.id for r in rep.RUNS}
    for fig in committed["figures"].values():
        assert (COMMITTED / fig).is_file()
    for c in committed["claims"]:
        assert c["verdict"] in {"reproduced", "not reproduced", "not evaluated", "contradicted by the paper's own numbers", "consistent"}


def test_committed_derivations_and_lmi_match_the_code(committed, tmp_path):
    derivs = rep._derivations(tmp_path, lambda _m: None)
    delays = rep._delays(committed["settings"]["horizon"]["value"])
    lmi = rep._lmi(derivs, delays, lambda _m: None)
    new = rep._jsonable({"derivations": derivs, "delays": delays, "lmi": lmi})
    old = {"derivations": committed["derivations"], "delays": committed["delays"], "lmi": committed["lmi"]}
    problems = _diff(old, new, rel=1e-7)
    assert not problems, problems[:10]


def test_committed_scenario_A_run_matches_the_code(committed, tmp_path):
    runs, _traj = rep._simulations(tmp_path, (rep.RUNS[0],), lambda _m: None)
    new = rep._jsonable(runs["A-cac"])
    problems = _diff(committed["runs"]["A-cac"], new)
    assert not problems, problems[:10]


@pytest.mark.slow
def test_full_reproduction_regenerates_the_committed_numbers(committed, tmp_path):
    results = rep.reproduce(tmp_path, compile_pdf=False)
    new = json.loads((tmp_path / "results.json").read_text())
    problems = _diff(committed, new)
    assert not problems, problems[:20]
    assert results["claims"] == new["claims"]
    if new == committed:  # bit-for-bit numbers (same platform): the rendered report is identical too
        assert (tmp_path / "report.md").read_text() == (COMMITTED / "report.md").read_text()

"""Symbolic regression tests against the golden files (regenerate: python tests/regen_golden.py).

Compared symbolically (the difference expands to zero) and numerically at random points,
never as text, so a SymPy release that prints terms differently does not break them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from golden_robots import QUANTITIES, ROBOTS  # noqa: E402

from cac_design.symbolic.model import derive  # noqa: E402

GOLDEN = Path(__file__).resolve().parent / "golden"


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def pair(request):
    stored = json.loads((GOLDEN / f"{request.param}.json").read_text())
    return stored, derive(ROBOTS[request.param])


def test_golden_quantities_match(pair):
    stored, model = pair
    rng = np.random.default_rng(5)
    assert stored["theta_names"] == list(model.theta_names)
    for key in QUANTITIES + ("theta",):
        old = sp.sympify(stored[key])  # our own canonical srepr file, not user input
        new = getattr(model, key) if key != "theta" else sp.Matrix(model.theta)
        assert old.shape == new.shape, key
        assert (old - new).applyfunc(sp.expand) == sp.zeros(*old.shape), key
        syms = sorted(new.free_symbols | old.free_symbols, key=str)
        f_old, f_new = sp.lambdify(syms, old, "numpy"), sp.lambdify(syms, new, "numpy")
        for _ in range(3):
            x = rng.uniform(0.1, 2.0, len(syms))
            np.testing.assert_allclose(
                np.array(f_new(*x), dtype=float), np.array(f_old(*x), dtype=float), rtol=1e-12, atol=1e-12
            )


# ------------------------------------------------------------------------------------------------
# the paper robots' golden files against an independent source: the paper's printed model, errata applied

import golden_paper  # noqa: E402

PAPER_ROBOTS = ("paper-master", "paper-slave")


def _zero(e) -> bool:
    return sp.simplify(sp.expand(e)) == 0


def _same(a: sp.Matrix, b: sp.Matrix) -> list[int]:
    """Indices of the entries where two matrices differ (empty: equal)."""
    assert a.shape == b.shape
    return [k for k, (x, y) in enumerate(zip(a, b)) if not _zero(x - y)]


def paper_mismatches(stored: dict) -> dict[str, list[int]]:
    """Every golden quantity of a paper robot that disagrees with the corrected printed model (empty: none)."""
    g = {k: sp.sympify(v) for k, v in stored.items() if k != "theta_names"}
    ex = golden_paper.expected()
    th = g["theta"]
    checks = {k: (g[k], ex[k]) for k in ("M", "C", "G", "J", "Yo", "theta")}
    checks.update(
        {
            "Y": (g["Y"] * th, ex["Y*theta"]),
            "Y_Mdq": (g["Y_Mdq"] * th, ex["Y_Mdq*theta"]),
            "Y_CtG": (g["Y_CtG"] * th, ex["Y_CtG*theta"]),
            "fk": (g["fk"].jacobian([golden_paper.q1, golden_paper.q2]), ex["dfk/dq"]),
            "fk(0)": (g["fk"].subs({golden_paper.q1: 0, golden_paper.q2: 0}), ex["fk(0)"]),
        }
    )
    return {k: bad for k, (a, b) in checks.items() if (bad := _same(a, b))}


@pytest.mark.parametrize("robot", PAPER_ROBOTS)
def test_paper_golden_files_agree_with_the_papers_printed_model(robot):
    stored = json.loads((GOLDEN / f"{robot}.json").read_text())
    assert paper_mismatches(stored) == {}


def test_the_independent_source_is_the_printed_model_with_exactly_its_errata():
    """The corrections are the two known errata and nothing else; the transcription agrees with the package's."""
    from cac_design.symbolic.model import derive
    from cac_design.symbolic.paper import printed_model

    pr, co = golden_paper.printed(), golden_paper.corrected()
    changed = {k: _same(pr[k], co[k]) for k in pr}
    assert {k: v for k, v in changed.items() if v} == {"G": [0], "theta": [1]}
    assert set(golden_paper.ERRATA) == {"G_1", "theta_2"}
    pkg = printed_model(derive("paper-master"))  # two transcriptions of the same page
    assert all(_same(pkg[k], pr[k]) == [] for k in pr)


def test_a_wrong_golden_file_fails_against_the_printed_model():
    """A golden file regenerated from a wrong derivation (here: θ₂ as printed, G₁ without g) is caught."""
    stored = json.loads((GOLDEN / "paper-master.json").read_text())
    pr = golden_paper.printed()
    bad = dict(stored, theta=sp.srepr(pr["theta"]), G=sp.srepr(pr["G"]))
    found = paper_mismatches(bad)
    assert found["theta"] == [1] and found["G"] == [0]
    assert "Y" in found  # Y θ no longer reproduces M a + C b − G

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
            np.testing.assert_allclose(np.array(f_new(*x), dtype=float), np.array(f_old(*x), dtype=float),
                                       rtol=1e-12, atol=1e-12)

"""The restricted expression parser: correct trees, and nothing but the allowed names."""

from __future__ import annotations

import pytest
import sympy as sp

from cac_design.errors import InputError
from cac_design.symbolic.parse import parse_expression

x, y = sp.symbols("x y")
TABLE = {"x": x, "y": y}


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x + y*2", x + 2 * y),
        ("x^2*y", x**2 * y),
        ("x**2**3", x ** (2**3)),  # right-associative
        ("-x^2", -(x**2)),
        ("(x + y)/4", (x + y) / 4),
        ("2.5*x - 1e-3", sp.Rational(5, 2) * x - sp.Rational(1, 1000)),
        ("sin(x)*cos(y) + sqrt(x)", sp.sin(x) * sp.cos(y) + sp.sqrt(x)),
        ("x - y - x", -y),
        ("x/y/2", x / y / 2),
    ],
)
def test_parses_to_the_expected_tree(text, expected):
    assert sp.simplify(parse_expression(text, TABLE) - expected) == 0


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("__import__('os')", "unexpected character"),
        ("__import__(os)", "unknown name '__import__'"),
        ("z + 1", "unknown name 'z'"),
        ("x +", "end of input"),
        ("x + (y", "expected ')'"),
        ("x; y", "unexpected character ';'"),
        ("x.real", "unexpected"),
        ("exp(x)", "unknown name 'exp'"),
        ("", "non-empty"),
    ],
)
def test_rejects_everything_else(text, fragment):
    with pytest.raises(InputError) as exc:
        parse_expression(text, TABLE, field="parameterization.t1")
    assert exc.value.field == "parameterization.t1"
    assert fragment in str(exc.value)

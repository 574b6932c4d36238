"""The physical-parameter map of planar models: θ as plain trees, evaluated without SymPy, equal to lambdify."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp

from cac_design.spec.robot import LinkSpec, RobotSpec
from cac_design.study.plan import evaluate_tree
from cac_design.symbolic.model import derive
from cac_design.symbolic.physical import expression_tree, physical_parameter_map


def _robots():
    yield "paper-master"
    yield RobotSpec(
        name="three",
        links=(
            LinkSpec(length=0.4, mass=1.3, com=0.17, inertia=0.021),
            LinkSpec(length=0.35, mass=0.9, com=0.15, inertia=0.013),
            LinkSpec(length=0.2, mass=0.4, com=0.08, inertia=0.004),
        ),
    )


@pytest.mark.parametrize("robot", list(_robots()), ids=lambda r: r if isinstance(r, str) else r.name)
def test_trees_equal_the_lambdified_theta_bit_for_bit(robot):
    """Against the independent path the study used before: lambdify of θ(g at its value), at random parameters."""
    dm = derive(robot)
    phys = json.loads(json.dumps(physical_parameter_map(dm)))  # what the model cache stores and reads back
    params = list(dm.params)
    assert phys["names"] == [p.name for p in params]
    assert phys["values"] == [float(dm.values[p]) for p in params]
    kin = set().union(*(e.free_symbols for e in (dm.fk, dm.J)))
    assert set(phys["kinematic"]) == {p.name for p in params if p in kin}
    fn = sp.lambdify(params, [sp.sympify(t).subs(dm.g, dm.values[dm.g]) for t in dm.theta], "math")
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = {p.name: float(v) for p, v in zip(params, rng.uniform(0.05, 3.0, len(params)))}
        want = fn(*[x[p.name] for p in params])
        got = [evaluate_tree(t, x) for t in phys["theta"]]
        assert [v.hex() for v in got] == [float(v).hex() for v in want]


def test_tree_shapes_and_what_is_refused():
    a, b = sp.symbols("a b")
    assert expression_tree(a**2 * (a + b) - 3 * b / 2) == [
        "-",
        ["*", ["**", "a", 2], ["+", "a", "b"]],
        ["*", ["/", 3, 2], "b"],
    ]
    assert evaluate_tree(["neg", ["**", "a", 2]], {"a": 3.0}) == -9.0
    with pytest.raises(ValueError, match="not a polynomial"):
        expression_tree(sp.sin(a))
    assert math.isclose(evaluate_tree(expression_tree(a / 3 + 0.25), {"a": 1.5}), 0.75)


def test_a_model_without_the_map_is_refused_in_physical_mode_and_theta_mode_needs_none():
    from types import SimpleNamespace

    from cac_design.errors import InputError
    from cac_design.study.plan import theta_sampler
    from cac_design.study.spec import ParameterVariation

    mf = SimpleNamespace(theta=[1.0, 2.0], theta_names=("theta1", "theta2"), meta={"kind": "planar"})
    with pytest.raises(InputError, match="carries no map from its physical parameters"):
        theta_sampler("master", mf, ParameterVariation(spread=0.2))
    s = theta_sampler("master", mf, ParameterVariation(spread=0.2, mode="theta"))
    th, f = s.sample(np.random.default_rng(0))
    assert np.allclose(th, np.array([1.0, 2.0]) * f)


def test_the_built_planar_model_carries_the_map_and_the_sampler_reproduces_its_theta(tmp_path):
    """Through ModelFunctions only: the nominal parameters give the model's own θ."""
    import cac_design as cd
    from cac_design.study.plan import theta_sampler
    from cac_design.study.spec import ParameterVariation

    mf = cd.build_model("paper-master", cache_dir=tmp_path)
    phys = mf.meta["physical_parameters"]
    assert phys["names"] == ["m1", "l1", "m2", "l2"] and phys["kinematic"] == ["l1", "l2"]
    s = theta_sampler("master", mf, ParameterVariation(spread=0.2))
    assert s.names == ("m1", "m2")
    vals = dict(s.fixed) | dict(zip(s.names, s.values))
    # the model's θ is evaluated exactly (rationals), the sampler's in floats: equal to rounding
    assert np.allclose(s.theta_fn(**vals), mf.theta, rtol=1e-14, atol=0)

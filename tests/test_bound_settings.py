"""The tuning of the spatial branch and bound: one frozen settings object that the searches read."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import pytest

from cac_design.symbolic.model import derive
from cac_design.symbolic.spatial_bounds import SETTINGS, BoundSettings, coriolis_bound, eigenvalue_bound

PACKAGE = Path(__file__).resolve().parents[1] / "cac_design" / "symbolic" / "spatial_bounds"


@pytest.fixture(scope="module")
def scara():
    return derive("scara")


def test_the_settings_are_frozen_and_a_change_names_a_field():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SETTINGS.eigen_budget = 1  # type: ignore[misc]
    with pytest.raises(TypeError):
        SETTINGS.replace(no_such_field=1)
    assert SETTINGS.replace(hull_margin=0.9).hull_margin == 0.9 and SETTINGS.hull_margin == 0.8


def test_no_tuning_constant_is_left_at_module_level():
    """Every module of the package: no upper-case module-level assignment (the constants live in BoundSettings) but
    the machine epsilon and the interval operations, which are not tuning."""
    for f in PACKAGE.glob("*.py"):
        for node in ast.parse(f.read_text(encoding="utf-8")).body:
            targets = (
                node.targets
                if isinstance(node, ast.Assign)
                else [node.target]
                if isinstance(node, ast.AnnAssign)
                else []
            )
            names = [t.id for t in targets if isinstance(t, ast.Name)]
            assert all(n in ("SETTINGS", "_EPS", "_DUAL_INTERVAL") or not n.lstrip("_").isupper() for n in names), (
                f.name,
                names,
            )


def test_every_field_is_documented_with_a_comment():
    src = (PACKAGE / "settings.py").read_text(encoding="utf-8").splitlines()
    fields = {f.name for f in dataclasses.fields(BoundSettings)}
    for i, line in enumerate(src):
        name = line.strip().split(":")[0]
        if name in fields:
            assert src[i - 1].strip().startswith("#:"), f"{name} has no comment of its own"


def test_the_goal_of_the_settings_is_the_goal_keyword(scara):
    """A setting reaches the search: the goal given by the settings and by the keyword give the same bound, bit for
    bit, and a lower goal a lower (still guaranteed) bound at that target."""
    by_kw = eigenvalue_bound(scara, "max", goal=0.9)
    by_settings = eigenvalue_bound(scara, "max", settings=SETTINGS.replace(eigen_goal=0.9))
    default = eigenvalue_bound(scara, "max")
    assert by_kw.value == by_settings.value and by_kw.boxes == by_settings.boxes
    assert json.dumps(by_kw.proof, sort_keys=True) == json.dumps(by_settings.proof, sort_keys=True)
    assert by_kw.guaranteed and "target 0.9 of" in by_kw.method and "target 0.97 of" in default.method
    assert default.value < by_kw.value  # rho_M: the bound at 0.9 of the sampled maximum lies further above it
    assert by_kw.tightness == pytest.approx(0.9, abs=0.01)


def test_the_initial_grid_follows_its_setting(scara):
    coarse = coriolis_bound(scara, settings=SETTINGS.replace(initial_boxes=16, c_initial_width=3.2))
    assert coarse.guaranteed and coarse.boxes != coriolis_bound(scara).boxes


def test_settings_of_another_type_are_refused(scara):
    with pytest.raises(TypeError, match="BoundSettings"):
        eigenvalue_bound(scara, "min", settings={"eigen_goal": 0.9})  # type: ignore[arg-type]

"""Robot specs: presets, validation with errors naming the field, TOML round trip."""

from __future__ import annotations

import dataclasses

import pytest

from cac_design.errors import InputError
from cac_design.spec import PRESETS, LinkSpec, RobotSpec, load_robot, spec_from_dict, spec_to_toml


def test_paper_presets_have_the_papers_numbers():
    m, s = PRESETS["paper-master"], PRESETS["paper-slave"]
    assert [l.mass for l in m.links] == [1.5, 0.75]
    assert [l.mass for l in s.links] == [2.5, 1.5]
    assert [l.length for l in m.links] == [0.5, 0.3] == [l.length for l in s.links]
    assert m.gravity == 9.81 and all(l.is_point_mass for l in m.links)


def test_specs_are_hashable_and_replaceable():
    m = PRESETS["paper-master"]
    assert hash(m) == hash(dataclasses.replace(m))
    heavier = dataclasses.replace(m, links=(LinkSpec(length=0.5, mass=2.0), m.links[1]))
    assert heavier != m and heavier.links[0].mass == 2.0


@pytest.mark.parametrize(
    "links, field",
    [
        ((LinkSpec(length=0.5, mass=-1.0),), "links[0].mass"),
        ((LinkSpec(length=0.0, mass=1.0),), "links[0].length"),
        ((LinkSpec(length=0.5, mass=1.0), LinkSpec(length=0.3, mass=0.0)), "links[1].mass"),
        ((LinkSpec(length=0.5, mass=1.0, com=0.7),), "links[0].com"),
        ((LinkSpec(length=0.5, mass=1.0, inertia=-0.1),), "links[0].inertia"),
        ((LinkSpec(length="long", mass=1.0),), "links[0].length"),
    ],
)
def test_bad_links_name_the_field(links, field):
    with pytest.raises(InputError) as exc:
        RobotSpec(name="bad", links=links)
    assert exc.value.field == field
    assert str(exc.value).startswith(field)


def test_bad_top_level_fields():
    with pytest.raises(InputError, match="gravity"):
        RobotSpec(name="x", links=(LinkSpec(length=1, mass=1),), gravity=-9.81)
    with pytest.raises(InputError, match="gravity_direction"):
        RobotSpec(name="x", links=(LinkSpec(length=1, mass=1),), gravity_direction=(1.0, 1.0))
    with pytest.raises(InputError, match="links"):
        RobotSpec(name="x", links=())
    with pytest.raises(InputError, match="name"):
        RobotSpec(name="has space", links=(LinkSpec(length=1, mass=1),))


def test_toml_errors_name_the_key():
    with pytest.raises(InputError, match=r"^colour"):
        spec_from_dict({"name": "a", "links": [{"length": 1, "mass": 1}], "colour": "red"})
    with pytest.raises(InputError, match=r"links\[0\]\.mas\b"):
        spec_from_dict({"name": "a", "links": [{"length": 1, "mas": 1}]})
    with pytest.raises(InputError, match=r"links\[0\]\.mass: missing"):
        spec_from_dict({"name": "a", "links": [{"length": 1}]})
    with pytest.raises(InputError, match=r"^links: missing"):
        spec_from_dict({"name": "a"})
    with pytest.raises(InputError, match=r"parameterization\.t1"):
        spec_from_dict({"name": "a", "links": [{"length": 1, "mass": 1}], "parameterization": {"t1": 3}})


def test_toml_round_trip(tmp_path):
    spec = RobotSpec(
        name="arm3",
        links=(
            LinkSpec(length=0.4, mass=1.0, com=0.2, inertia=0.01),
            LinkSpec(length=0.3, mass=0.5),
            LinkSpec(length=0.2, mass=0.2, com=0.1),
        ),
    )
    path = tmp_path / "arm3.toml"
    path.write_text(spec_to_toml(spec))
    assert load_robot(str(path)) == spec
    assert load_robot("paper-slave") is PRESETS["paper-slave"]


def test_unreadable_spec_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(InputError, match="ROBOT.*not valid TOML"):
        load_robot(str(bad))
    with pytest.raises(InputError, match="ROBOT"):
        load_robot(str(tmp_path / "missing.toml"))

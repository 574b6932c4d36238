"""``cac-design derive`` for URDF and DH robots: summary, JSON (expressions on request), documents, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from sympy.parsing.sympy_parser import parse_expr

from cac_design.cli import main

pytestmark = pytest.mark.slow  # each derive certifies (branch and bound, seconds)


def _run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def scara_json(tmp_path_factory):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["derive", "scara", "--json", "--expressions"])
    assert code == 0
    return json.loads(buf.getvalue())


def test_json_carries_structure_parameters_bounds_and_expressions(scara_json):
    d = scara_json
    assert d["dof"] == 4 and d["kind"] == "urdf" and d["chain"] == {**d["chain"], "base": "base", "tip": "tool"}
    assert [j["type"] for j in d["joints"]] == ["revolute", "revolute", "prismatic", "continuous"]
    assert d["all_hold"] and all(c["holds"] for c in d["certificates"])
    assert d["bounds"]["guaranteed"]["rho_min"] and d["bounds"]["rho_min"] > 0
    assert len(d["theta"]["names"]) == len(d["base_parameters"]["expressions"]) == len(d["Yo"][0])
    # the expression strings parse with SymPy in the declared symbols and give Yo θ = M ddq + C dq + G + D
    names = {s: sp.Symbol(s) for k in ("q", "dq", "ddq") for s in d["symbols"][k]}
    rng = np.random.default_rng(0)
    point = {names[s]: float(v) for s, v in zip(names, rng.uniform(-1, 1, len(names)))}
    point[names["q3"]] = 0.1

    def ev(e):
        return float(parse_expr(e, local_dict=names).subs(point))

    Yo = np.array([[ev(e) for e in row] for row in d["Yo"]])
    M = np.array([[ev(e) for e in row] for row in d["M"]])
    C = np.array([[ev(e) for e in row] for row in d["C"]])
    G = np.array([ev(e) for e in d["G"]])
    dq = np.array([point[names[f"dq{k}"]] for k in range(1, 5)])
    ddq = np.array([point[names[f"ddq{k}"]] for k in range(1, 5)])
    fric = np.array(
        [j["viscous"] * v + j["coulomb"] * np.tanh(v / d["friction"]["eps"]) for j, v in zip(d["joints"], dq)]
    )
    np.testing.assert_allclose(Yo @ np.array(d["theta"]["values"]), M @ ddq + C @ dq + G + fric, rtol=1e-10, atol=1e-12)


def test_json_omits_expressions_unless_asked(capsys):
    code, out, _ = _run(capsys, "derive", "so101", "--json", "--bound-seconds", "1")
    d = json.loads(out)
    assert d["expressions_included"] is False and "M" not in d and d["dof"] == 5
    assert d["chain"]["locked_joints"] == [["gripper", 0.0]]
    assert len(out) < 200_000


def test_summary_documents_and_no_clobbering(capsys, tmp_path):
    code, out, _ = _run(capsys, "derive", "scara", "--out", str(tmp_path))
    assert code == 0 and "certificates: all hold" in out and "base -> tool" in out
    md = (tmp_path / "scara.md").read_text()
    assert "## Base parameters" in md and "## Bounds" in md and "quill" in md
    assert (tmp_path / "scara.tex").read_text().startswith("\\documentclass")
    assert json.loads((tmp_path / "scara.json").read_text())["robot"] == "scara"
    code, _, err = _run(capsys, "derive", "scara", "--out", str(tmp_path))
    assert code == 2 and "--force" in err


def test_unproven_positive_definiteness_is_not_reported_as_all_hold(capsys, tmp_path):
    path = tmp_path / "singular.urdf"
    from test_spatial_bounds import SINGULAR

    path.write_text(SINGULAR)
    code, out, err = _run(capsys, "derive", str(path), "--bound-seconds", "1")
    assert code == 1 and "FAILED" in out and "all hold" not in out


@pytest.mark.parametrize(
    "args, field",
    [
        (["derive", "ur5", "--tip", "no_such_link"], "tip"),
        (["derive", "paper-master", "--base", "x"], "base"),
    ],
)
def test_bad_chain_selection_exits_2_with_one_line(capsys, args, field):
    code, _, err = _run(capsys, *args)
    assert code == 2 and err.count("\n") == 1 and field in err


def test_bad_urdf_file_exits_2_and_writes_nothing(capsys, tmp_path):
    path = tmp_path / "loop.urdf"
    path.write_text(
        '<robot name="x"><link name="a"/><link name="b"/>'
        '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>'
        '<joint name="j2" type="continuous"><parent link="a"/><child link="b"/></joint></robot>'
    )
    out_dir = tmp_path / "out"
    code, _, err = _run(capsys, "derive", str(path), "--out", str(out_dir))
    assert code == 2 and "joints.j2.child" in err and err.count("\n") == 1 and not out_dir.exists()


def test_dh_spec_file_derives(capsys, tmp_path):
    path = tmp_path / "rr.toml"
    path.write_text(
        'name = "rr"\nkind = "dh"\ngravity = [0.0, 0.0, 0.0]\n'
        "[[links]]\na = 0.4\nmass = 1.0\ncom = [-0.2, 0.0, 0.0]\ninertia = { xx = 0.001, yy = 0.01, zz = 0.01 }\n"
        "[[links]]\na = 0.3\nmass = 0.5\ncom = [-0.15, 0.0, 0.0]\ninertia = { xx = 0.0005, yy = 0.004, zz = 0.004 }\n"
    )
    code, out, _ = _run(capsys, "derive", str(path), "--json")
    d = json.loads(out)
    assert code == 0 and d["kind"] == "dh" and d["dh"][0]["a"] == 0.4 and d["all_hold"]

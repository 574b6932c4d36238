"""``cac-design derive``: the JSON contract of DESIGN.md, documents, bad input, no clobbering."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sympy.parsing.sympy_parser import parse_expr

from cac_design.cli import main


def _run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_contract(capsys):
    code, out, _ = _run(capsys, "derive", "paper-master", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["dof"] == 2
    assert (
        d["symbols"]["q"] == ["q1", "q2"]
        and d["symbols"]["dq"] == ["dq1", "dq2"]
        and d["symbols"]["ddq"] == ["ddq1", "ddq2"]
    )
    assert len(d["M"]) == 2 and len(d["M"][0]) == 2 and len(d["C"]) == 2 and len(d["G"]) == 2
    assert len(d["J"]) == 2 and len(d["Yo"]) == 2 and len(d["Yo"][0]) == 5
    assert d["theta"]["names"] == ["theta1", "theta2", "theta3", "theta4", "theta5"]
    np.testing.assert_allclose(d["theta"]["values"], [0.63, 0.1125, 0.0675, 0.225, 1.125])
    assert d["theta"]["expressions"][1] == "l1*l2*m2"
    assert d["bounds"]["rho_max"] == pytest.approx(0.8941923316, rel=1e-9)
    assert set(d["bounds"]) >= {"rho_min", "rho_max", "c"}
    assert isinstance(d["errata"], list) and any(e["item"] == "theta_2" for e in d["errata"])
    # the strings parse with SymPy in the declared symbols and reproduce Yo θ = M ddq + C dq + G numerically
    names = {s: __import__("sympy").Symbol(s) for s in d["symbols"]["q"] + d["symbols"]["dq"] + d["symbols"]["ddq"]}
    env = dict(names)
    Yo = [[parse_expr(e, local_dict=env) for e in row] for row in d["Yo"]]
    M = [[parse_expr(e, local_dict=env) for e in row] for row in d["M"]]
    C = [[parse_expr(e, local_dict=env) for e in row] for row in d["C"]]
    G = [parse_expr(e, local_dict=env) for e in d["G"]]
    assert all(s.name in names for row in Yo + M + C for e in row for s in e.free_symbols)
    point = {
        names["q1"]: 0.3,
        names["q2"]: -1.1,
        names["dq1"]: 0.7,
        names["dq2"]: 0.2,
        names["ddq1"]: -0.4,
        names["ddq2"]: 1.3,
    }
    ev = lambda e: float(e.subs(point))  # noqa: E731
    th = np.array(d["theta"]["values"])
    ddq, dq = np.array([-0.4, 1.3]), np.array([0.7, 0.2])
    lhs = np.array([[ev(e) for e in row] for row in Yo]) @ th
    rhs = (
        np.array([[ev(e) for e in row] for row in M]) @ ddq
        + np.array([[ev(e) for e in row] for row in C]) @ dq
        + np.array([ev(e) for e in G])
    )
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12)


def test_documents_are_written_and_not_clobbered(capsys, tmp_path):
    code, out, _ = _run(capsys, "derive", "paper-slave", "--out", str(tmp_path))
    assert code == 0 and "certificates: all hold" in out
    md = (tmp_path / "paper-slave.md").read_text()
    assert "## Errata" in md and "l_{1} l_{2} m_{2}" in md and "## Certificates" in md  # θ₂ = l₁l₂m₂, typeset
    assert (tmp_path / "paper-slave.tex").read_text().startswith("\\documentclass")
    before = (tmp_path / "paper-slave.md").read_text()
    code, _, err = _run(capsys, "derive", "paper-slave", "--out", str(tmp_path))
    assert code == 2 and "--out" in err and "--force" in err
    assert (tmp_path / "paper-slave.md").read_text() == before
    code, _, _ = _run(capsys, "derive", "paper-slave", "--out", str(tmp_path), "--force")
    assert code == 0


def test_the_reproduction_writes_the_documents_derive_writes(capsys, tmp_path):
    from cac_design.reproduce import _derivations

    code, _, _ = _run(capsys, "derive", "paper-slave", "--out", str(tmp_path / "derive"))
    assert code == 0
    _derivations(tmp_path / "reproduce", lambda *a, **k: None)
    for ext in ("json", "md", "tex"):
        name = f"paper-slave.{ext}"
        assert (tmp_path / "reproduce" / "derivations" / name).read_bytes() == (tmp_path / "derive" / name).read_bytes()


@pytest.mark.parametrize(
    "content, field",
    [
        ('name = "a"\n[[links]]\nlength = 1.0\nmass = -2.0\n', "links[0].mass"),
        ('name = "a"\ncolour = 1\n[[links]]\nlength = 1.0\nmass = 2.0\n', "colour"),
        ('name = "a"\n[[links]]\nlength = "x"\nmass = 2.0\n', "links[0].length"),
        ('name = "a"\n[[links]]\nlength = 1.0\nmass = 2.0\n[parameterization]\nt = "m1 +* l1"\n', "parameterization.t"),
    ],
)
def test_bad_spec_files_exit_2_with_one_line_naming_the_field(capsys, tmp_path, content, field):
    path = tmp_path / "robot.toml"
    path.write_text(content)
    out_dir = tmp_path / "out"
    code, out, err = _run(capsys, "derive", str(path), "--out", str(out_dir))
    assert code == 2
    assert err.count("\n") == 1 and field in err
    assert not out_dir.exists()


def test_user_spec_file_derives(capsys, tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(
        'name = "arm"\n[[links]]\nlength = 0.4\nmass = 1.0\ncom = 0.2\ninertia = 0.01\n'
        "[[links]]\nlength = 0.3\nmass = 0.5\n"
    )
    code, out, _ = _run(capsys, "derive", str(path), "--json")
    d = json.loads(out)
    assert code == 0 and d["theta"]["parameterization"] == "automatic" and d["dof"] == 2


@pytest.mark.needs_latex
def test_derivation_latex_compiles(capsys, tmp_path):
    from cac_design.reporting.tables import compile_pdf, have_pdflatex

    if not have_pdflatex():
        pytest.skip("pdflatex not installed (install texlive-latex-base and texlive-latex-recommended)")
    assert main(["derive", "paper-master", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    pdf = compile_pdf(tmp_path / "paper-master.tex")
    assert pdf.stat().st_size > 10_000 and pdf.read_bytes().startswith(b"%PDF")

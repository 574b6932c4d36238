"""The documented limits: the documentation's table agrees with cac_design.limits, and the command line enforces them.

Each enforced limit is tried just over it (exit 2, one line on stderr that names the field and quotes the
limit, in this process through ``cac_design.cli.main``) and, where that is cheap, just at or under it
(accepted: by the command line, or by the parser or spec reader where the run itself would take minutes).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import sympy as sp

from cac_design import limits
from cac_design.cli import main
from cac_design.errors import InputError
from cac_design.symbolic.parse import parse_expression

DOCS = Path(__file__).resolve().parent.parent / "docs"
PAGE = DOCS / "reference" / "limits.md"


# ------------------------------------------------------------------------------------------ documented table


def _readme_rows() -> list[tuple[str, str, str]]:
    """The rows of the limits table as the documentation shows it (rendered from LIMITS when the docs are built)."""
    import sys

    assert "_generated/limits.md" in PAGE.read_text(encoding="utf-8"), f"{PAGE.name} does not show the table"
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import cacdocs
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    body = cacdocs.limits_table()
    rows = []
    for line in body.splitlines():
        m = re.match(r"^\|\s*`((?:MAX|MIN)_[A-Z_]+)`\s*\|\s*`?([^|`]+?)`?\s*\|\s*(.+?)\s*\|\s*$", line)
        if m:
            rows.append((m.group(1), m.group(2), m.group(3).replace("\\|", "|")))  # a cell's \| is a |
    return rows


def _value(cell: str) -> float:
    return float(cell.replace("_", "").replace(",", ""))


def test_every_limit_is_in_the_readme_table_with_its_value():
    rows = _readme_rows()
    names = [r[0] for r in rows]
    assert len(names) == len(set(names)), "a limit is listed twice"
    table = {name: (value, what) for name, value, what in rows}
    for name, value, what in limits.LIMITS:
        assert name in table, f"{name} is missing from the documented limits table"
        assert getattr(limits, name) == value
        shown, described = table[name]
        assert _value(shown) == value, (name, shown, value)
        assert isinstance(value, float) or float(value).is_integer()
        assert described == what, (name, described, what)
    assert set(table) == {name for name, _, _ in limits.LIMITS}, (
        "the documentation lists a limit the code does not have"
    )


def test_limits_table_lists_every_module_level_limit():
    """LIMITS itself is complete: every MAX_*/MIN_* name of the module is in it, once."""
    module = sorted(n for n in vars(limits) if re.fullmatch(r"(MAX|MIN)_[A-Z_]+", n))
    listed = [name for name, _, _ in limits.LIMITS]
    assert sorted(listed) == module and len(listed) == len(set(listed))


# ------------------------------------------------------------------------------------------------ CLI


def _cli(capsys, argv: list[str]) -> tuple[int, list[str]]:
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    return rc, [line for line in err.splitlines() if line.strip()]


def _refused(capsys, argv: list[str], field: str, limit: object) -> str:
    rc, lines = _cli(capsys, argv)
    assert rc == 2, lines
    assert len(lines) == 1, lines
    line = lines[0]
    assert f"error: {field}: " in line, line
    assert "limit" in line and str(limit) in line, line
    assert "Traceback" not in line
    return line


def _robot(tmp_path: Path, expr: str | None = None, links: int = 1) -> str:
    text = 'name = "r"\n' + "[[links]]\nlength = 0.5\nmass = 1.0\n" * links
    if expr is not None:
        text += f'[parameterization]\ntheta1 = "{expr}"\n'
    p = tmp_path / "robot.toml"
    p.write_text(text)
    return str(p)


SYMS = {"l1": sp.Symbol("l1"), "m1": sp.Symbol("m1")}

#: (class, text just over the limit, text at the limit, the limit as quoted)
EXPRESSIONS = [
    ("length", "l1" + "+m1" * 3333, "l1" + "+m1" * 3332 + "+1", limits.MAX_EXPRESSION_LENGTH),
    ("depth", "(" * 65 + "l1" + ")" * 65, "(" * 64 + "l1" + ")" * 64, limits.MAX_EXPRESSION_DEPTH),
    ("exponent", "l1^17", "l1^16", limits.MAX_EXPONENT),
    ("literal", "1." + "0" * 38 + "1*l1", "1." + "0" * 37 + "1*l1", limits.MAX_LITERAL_LENGTH),
]


@pytest.mark.parametrize("what,over,at,limit", EXPRESSIONS, ids=[e[0] for e in EXPRESSIONS])
def test_expression_limits(capsys, tmp_path, what, over, at, limit):
    if what == "length":
        assert len(over) == limit + 1 and len(at) == limit
    if what == "literal":
        assert len(over.split("*")[0]) == limit + 1 and len(at.split("*")[0]) == limit
    _refused(capsys, ["derive", _robot(tmp_path, over)], "parameterization.theta1", limit)
    parse_expression(at, SYMS, field="parameterization.theta1")  # at the limit: parsed
    with pytest.raises(InputError) as ei:
        parse_expression(over, SYMS, field="parameterization.theta1")
    assert ei.value.field == "parameterization.theta1"


def test_dof_limit(capsys):
    line = _refused(capsys, ["lmi", "--dof", str(limits.MAX_DOF + 1)], "--dof", limits.MAX_DOF)
    assert "--rho" not in line  # the limit is named before what that n would need
    rc, lines = _cli(
        capsys, ["lmi", "--dof", str(limits.MAX_DOF), "--rho-m", "1", "--rho-s", "1", "--method", "closed-form"]
    )
    assert rc == 0 and lines == []


def test_links_limit(capsys, tmp_path):
    from cac_design.spec.robot import load_robot

    _refused(capsys, ["derive", _robot(tmp_path, links=limits.MAX_DOF + 1)], "links", limits.MAX_DOF)
    assert load_robot(_robot(tmp_path, links=limits.MAX_DOF)).dof == limits.MAX_DOF  # read (deriving takes minutes)


SWEEP = ["lmi", "--method", "closed-form"]


def test_sweep_point_limits(capsys):
    n = limits.MAX_SWEEP_POINTS
    _refused(capsys, SWEEP + ["--sweep", "hm=0.1:1:1001", "--sweep", "hs=0.1:1:1000"], "--sweep", n)
    _refused(capsys, SWEEP + ["--sweep", f"hm=0.1:1:{limits.MAX_AXIS_POINTS + 1}"], "--sweep", limits.MAX_AXIS_POINTS)
    # four axes of 65536 points: 2**64 points, which overflows a 64-bit count; refused, and counted exactly
    line = _refused(
        capsys,
        SWEEP
        + [
            "--sweep",
            "hm=0.1:1:65536",
            "--sweep",
            "hs=0.1:1:65536",
            "--sweep",
            "dm=0:0.9:65536",
            "--sweep",
            "ds=0:0.9:65536",
        ],
        "--sweep",
        n,
    )
    assert str(2**64) in line
    rc, lines = _cli(capsys, SWEEP + ["--sweep", "hm=0.1:1:1000", "--sweep", "hs=0.1:1:1000"])  # exactly the limit
    assert rc == 0 and lines == []


def _scenario(tmp_path: Path, text: str, name: str = "s.toml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_horizon_sample_limits(capsys, tmp_path):
    out = str(tmp_path / "out")
    tiny = _scenario(tmp_path, "horizon = 1.0\n[output]\ndt = 1e-7\nfigures = false\n")
    line = _refused(capsys, ["simulate", "--config", tiny, "--out", out], "output.dt", limits.MAX_SAMPLES)
    assert "10000001 samples" in line
    edge = _scenario(tmp_path, "horizon = 1.0\n[output]\ndt = 1e-6\nfigures = false\n", "edge.toml")
    line = _refused(capsys, ["simulate", "--config", edge, "--out", out], "output.dt", limits.MAX_SAMPLES)
    assert "1000001 samples" in line  # one over: the count is exact, not "1e+06"
    huge = _scenario(tmp_path, f"horizon = {limits.MAX_HORIZON * 1.00001}\n", "huge.toml")
    _refused(capsys, ["simulate", "--config", huge, "--out", out], "horizon", f"{limits.MAX_HORIZON:g}")
    assert not (tmp_path / "out").exists()  # refused before any output directory was made
    at = _scenario(tmp_path, "horizon = 1.0\n[output]\ndt = 1.000001e-6\n", "at.toml")  # 1,000,000 samples
    rc, lines = _cli(capsys, ["scenario", "validate", at])
    # no complaint; progress lines of building and certifying the robots appear when no earlier test has cached them
    assert rc == 0 and [line for line in lines if "error" in line or "warning" in line] == [], lines
    constant = '[delay_{0}]\nkind = "constant"\nvalue = 0.5\n'  # (the sinusoids' delay-bound grid has its limit)
    longest = _scenario(
        tmp_path,
        f"horizon = {limits.MAX_HORIZON}\n[output]\ndt = 0.2\nmetrics_dt = 0.2\n"
        + constant.format("master")
        + constant.format("slave"),
        "longest.toml",
    )
    rc, lines = _cli(capsys, ["scenario", "validate", longest])
    assert rc == 0 and lines == []


def _delay_csv(tmp_path: Path, rows: int) -> str:
    p = tmp_path / "delay.csv"
    with p.open("w") as fh:
        fh.write("t,T\n")
        fh.write("".join(f"{i * 1e-6:.6f},0.1\n" for i in range(rows)))
    return _scenario(tmp_path, 'horizon = 0.5\n[delay_master]\nkind = "recorded"\nfile = "delay.csv"\n', "rec.toml")


def test_csv_row_limit(capsys, tmp_path):
    sc = _delay_csv(tmp_path, limits.MAX_CSV_ROWS + 1)
    _refused(capsys, ["scenario", "validate", sc], f"{sc}: delay_master: file", limits.MAX_CSV_ROWS)
    _refused(
        capsys,
        ["simulate", "--config", sc, "--out", str(tmp_path / "o")],
        f"{sc}: delay_master: file",
        limits.MAX_CSV_ROWS,
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_csv_at_the_row_limit_is_read(capsys, tmp_path):
    sc = _delay_csv(tmp_path, limits.MAX_CSV_ROWS)
    rc, lines = _cli(capsys, ["scenario", "validate", sc])
    assert rc == 0 and lines == []

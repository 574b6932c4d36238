"""Property-based fuzzing of every input channel: what a hostile user can hand the command line.

Each *class* generates cases with hypothesis — malformed and extreme CLI flags of ``lmi``, ``simulate``,
``derive`` and ``batch``; robot TOML files; parameterization expressions; scenario TOML files; recorded CSV
traces; output directories — runs each through ``cac_design.cli.main`` in this process (stdout and
stderr captured) and checks the README's promises:

* the exit code is 0, 2 or 3 (1 only where documented: an integrator failure of ``simulate``, which is a
  result with its one-line ``solver failure`` message);
* no traceback, no ``internal error``; an exit 2 has exactly one ``error:`` line on stderr, and it names a
  field (``FIELD: reason``);
* nothing half-written: no staging directory or temporary file is left anywhere, a refused run leaves an
  existing output directory exactly as it was, and a successful one wrote its whole set;
* bounded time per case (:data:`CASE_SECONDS`).

``tests/test_fuzz.py`` runs the quick profile in the test suite.  The long profile is this script::

    python tests/fuzz.py --cases 10000          # prints, per class: cases, exit 0/1/2/3, failures

(about 9 minutes on the 2-core reference machine; ``--classes lmi,scenario`` restricts it).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, seed as hypothesis_seed, settings, strategies as st

#: seconds a single case may take (a derivation of a two-link robot, a two-second simulation, a small sweep)
CASE_SECONDS = 60.0

# ------------------------------------------------------------------------------------------------ values

#: numbers as text, weighted towards the edges: limits, overflow, underflow, non-finite, not numbers
NUMBER_TEXT = st.one_of(
    st.sampled_from(
        [
            "0",
            "-0",
            "1",
            "-1",
            "0.5",
            "2",
            "100",
            "1e12",
            "1.0000001e12",
            "1e-12",
            "9.9e-13",
            "1e308",
            "-1e308",
            "1e-300",
            "5e-324",
            "1e400",
            "nan",
            "inf",
            "-inf",
            "NaN",
            "0.9999999999999999",
            "1.0",
            "0.95",
            "1e10",
            "1e160",
            "1e-160",
            "x",
            "",
            "1e",
            "--1",
            "0x10",
            "1_000",
            "١",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**25), max_value=10**25).map(str),
    st.text(max_size=6),
)

#: numbers as values (for TOML), the same edges
NUMBERS = st.one_of(
    st.sampled_from(
        [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            2.0,
            100.0,
            1e12,
            1.0000001e12,
            1e-12,
            9.9e-13,
            1e308,
            -1e308,
            1e-300,
            5e-324,
            float("nan"),
            float("inf"),
            float("-inf"),
            0.9999999999999999,
            1e10,
            1e160,
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
)

#: any TOML value: numbers, strings, booleans, short lists, small tables
TOML_VALUES = st.recursive(
    st.one_of(NUMBERS, st.text(max_size=12), st.booleans()),
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text("abcxyz_", min_size=1, max_size=4), inner, max_size=3)
    ),
    max_leaves=8,
)


def _toml(doc: dict) -> str:
    import tomli_w

    return tomli_w.dumps(doc)


# ------------------------------------------------------------------------------------------------ cases


@dataclasses.dataclass
class Case:
    """One command line and the files it needs; paths in ``argv`` may use ``{d}`` for the case's directory."""

    cls: str
    argv: list[str]
    files: dict[str, bytes] = dataclasses.field(default_factory=dict)
    out: str | None = None  # the output directory under {d} whose contents are checked
    seed_out: dict[str, bytes] | None = None  # files put into the output directory beforehand
    allow_exit_1: bool = False  # simulate: an integrator failure is a result (exit 1, one line)
    success_files: tuple[str, ...] = ()  # what a successful run must have written into the output directory
    env: dict[str, str] = dataclasses.field(default_factory=dict)

    def describe(self) -> str:
        return " ".join(self.argv)[:300]


@dataclasses.dataclass
class Outcome:
    rc: int | None
    stdout: str
    stderr: str
    seconds: float
    problems: list[str]


class CaseTimeout(BaseException):
    """Raised in the case by the alarm (a BaseException: the CLI's catch-all must not swallow it)."""


def _alarm(_sig: int, _frame: Any) -> None:
    raise CaseTimeout()


ERROR_LINE = re.compile(r"^cac-design(?: [a-z-]+){0,2}: error: (?:argument )?(?P<field>[^:]+?): \S")
FAILURE_LINE = re.compile(r"^cac-design [a-z-]+: solver failure: \S")


def _snapshot(d: Path) -> dict[str, bytes]:
    out = {}
    if d.is_dir():
        for p in sorted(d.rglob("*")):
            if p.is_file():
                out[str(p.relative_to(d))] = p.read_bytes()
    return out


def _leftovers(root: Path) -> list[str]:
    bad = []
    for p in root.rglob("*"):
        n = p.name
        if (
            n.startswith(".cac-design-partial-")
            or (n.startswith(".") and n.endswith(".tmp"))
            or n.startswith(".build-")
        ):
            bad.append(str(p.relative_to(root)))
    return bad


def run_case(case: Case, root: Path, timeout: float = CASE_SECONDS) -> Outcome:
    """Run ``case`` in a fresh directory below ``root`` through ``cli.main``; return what happened and what broke."""
    from cac_design.cli import main

    d = Path(tempfile.mkdtemp(prefix="case-", dir=root))
    for name, data in case.files.items():
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    out = d / case.out if case.out else None
    if out is not None and case.seed_out is not None:
        for name, data in case.seed_out.items():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            (out / name).write_bytes(data)
    before = _snapshot(out) if out is not None else {}
    argv = [a.replace("{d}", str(d)) for a in case.argv]
    so, se = io.StringIO(), io.StringIO()
    problems: list[str] = []
    old_env = {k: os.environ.get(k) for k in case.env}
    os.environ.update(case.env)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.perf_counter()
    rc: int | None = None
    try:
        with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
            rc = main(argv)
    except CaseTimeout:
        problems.append(f"took longer than {timeout:g} s")
    except SystemExit as exc:  # pragma: no cover - main() returns its code
        problems.append(f"SystemExit({exc.code}) escaped main()")
    except BaseException as exc:  # noqa: BLE001 - anything escaping main() is a finding
        problems.append(f"{type(exc).__name__} escaped main(): {exc}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    dt = time.perf_counter() - t0
    err = se.getvalue()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if "Traceback" in err or "internal error" in err:
        problems.append("traceback or internal error on stderr")
    errors = [ln for ln in lines if ": error: " in ln]
    if rc == 2:
        if len(errors) != 1:
            problems.append(f"exit 2 with {len(errors)} error lines")
        elif not ERROR_LINE.match(errors[0]):
            problems.append("the error line names no field")
        elif lines[-1] != errors[0]:
            problems.append("the error line is not the last line")
    elif rc == 1:
        failures = [ln for ln in lines if FAILURE_LINE.match(ln)]
        if not case.allow_exit_1:
            problems.append("exit 1 where the promise is 0, 2 or 3")
        elif len(failures) != 1 or errors:
            problems.append("exit 1 without exactly one 'solver failure' line")
    elif rc in (0, 3):
        if errors:
            problems.append(f"exit {rc} with an error line")
    elif rc is not None:
        problems.append(f"exit code {rc}")
    left = _leftovers(d)
    if left:
        problems.append(f"leftovers: {left[:3]}")
    if out is not None:
        after = _snapshot(out)
        wrote_result = rc == 0 or (rc == 1 and case.allow_exit_1)  # an integrator failure keeps its partial results
        if not wrote_result and rc != 3:
            changed = [k for k in before if after.get(k) != before[k]]
            new = [k for k in after if k not in before]
            if changed or new:
                problems.append(f"a refused or failed run changed {changed[:3]} / wrote {new[:3]}")
        elif wrote_result and case.success_files:
            missing = [f for f in case.success_files if f not in after]
            if missing:
                problems.append(f"a run that wrote its result did not write {missing}")
    shutil.rmtree(d, ignore_errors=True)
    return Outcome(rc=rc, stdout=so.getvalue(), stderr=err, seconds=dt, problems=problems)


# ------------------------------------------------------------------------------------------------ output dirs

OUT_KINDS = st.sampled_from(["none", "fresh", "nested", "existing", "collide", "file", "below-file", "proc"])


def _with_out(case: Case, kind: str, names: tuple[str, ...], force: bool) -> Case:
    """Give ``case`` an ``--out`` of the given kind (a fresh, nested, colliding, file or unwritable location)."""
    if kind == "none":
        return case
    if kind in ("fresh", "existing", "collide"):
        case.out = "out"
        case.argv += ["--out", "{d}/out"]
        if kind == "existing":
            case.seed_out = {"unrelated.txt": b"keep"}
        if kind == "collide":
            case.seed_out = {(names[0] if names else "arm.md"): b"an earlier result"}
        case.success_files = names
    elif kind == "nested":
        case.out = "a/b/c"
        case.argv += ["--out", "{d}/a/b/c"]
        case.success_files = names
    elif kind == "file":
        case.files["afile"] = b"x"
        case.argv += ["--out", "{d}/afile"]
    elif kind == "below-file":
        case.files["afile"] = b"x"
        case.argv += ["--out", "{d}/afile/sub"]
    else:
        case.argv += ["--out", "/proc/cac-design-fuzz/out"]
    if force:
        case.argv.append("--force")
        if case.out and kind == "collide":
            case.seed_out = dict(case.seed_out or {})
    return case


# ------------------------------------------------------------------------------------------------ class: lmi flags

LMI_FLOATS = (
    "--h",
    "--hm",
    "--hs",
    "--d",
    "--dm",
    "--ds",
    "--lam",
    "--lam-m",
    "--lam-s",
    "--k",
    "--km",
    "--ks",
    "--rho-m",
    "--rho-s",
    "--ratio",
)
SWEEP_NAMES = ("h", "hm", "hs", "d", "dm", "ds", "k", "km", "ks", "lam", "lam_m", "lam_s", "rho_m", "rho_s", "x", "")


@st.composite
def sweep_specs(draw: Any) -> str:
    name = draw(st.sampled_from(SWEEP_NAMES))
    if draw(st.booleans()):
        num = draw(
            st.one_of(
                st.integers(1, 6), st.sampled_from(["0", "-3", "1000001", "65536", "1e3", "x", "99999999999999999999"])
            )
        )
        return f"{name}={draw(NUMBER_TEXT)}:{draw(NUMBER_TEXT)}:{num}"
    vals = draw(st.lists(NUMBER_TEXT, min_size=0, max_size=4))
    return f"{name}=" + ",".join(vals)


@st.composite
def lmi_cases(draw: Any) -> Case:
    argv = ["lmi"]
    for flag in draw(st.lists(st.sampled_from(LMI_FLOATS), max_size=4, unique=True)):
        argv += [flag, draw(NUMBER_TEXT)]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--dof", draw(st.sampled_from(["1", "2", "3", "12", "13", "400", "0", "-1", "x", "1e3"]))]
        if draw(st.booleans()):
            argv += ["--rho-m", "1", "--rho-s", "1"]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--method", draw(st.sampled_from(["sdp", "closed-form", "both", "SDP", "x"]))]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--form", draw(st.sampled_from(["theorem", "proposition", "x"]))]
    if draw(st.integers(0, 5)) == 0:
        argv += ["--jobs", draw(st.sampled_from(["1", "2", "0", "64", "65", "1000000", "x"]))]
    if draw(st.integers(0, 6)) == 0:
        argv += ["--scenario", draw(st.sampled_from(["A", "B", "C", "{d}", "{d}/missing.toml"]))]
    sweeps = draw(st.lists(sweep_specs(), max_size=2)) if draw(st.integers(0, 2)) == 0 else []
    for s in sweeps:
        argv += ["--sweep", s]
    for flag in ("--check", "--json", "--max-delay"):
        if draw(st.booleans()):
            argv.append(flag)
    names = (
        ("sweep.csv", "sweep.json", "report.md", "report.tex") if sweeps else ("report.md", "report.tex", "result.json")
    )
    case = Case(cls="lmi", argv=argv)
    kind = draw(OUT_KINDS) if draw(st.integers(0, 2)) == 0 else "none"
    return _with_out(case, kind, names, draw(st.booleans()))


# ------------------------------------------------------------------------------------------------ class: expressions

EXPR_ATOMS = st.one_of(
    st.sampled_from(["m1", "m2", "l1", "l2", "c1", "I1", "g", "q1", "x", "theta1", "__import__", "exp", "os"]),
    NUMBER_TEXT.filter(lambda s: s.strip() != ""),
    st.sampled_from(["0", "1", "2", "16", "17", "99999999", "1e99", "1e101", "1e-101", "0.5", "9" * 45]),
)


def _expression_tree(depth: int) -> st.SearchStrategy[str]:
    if depth <= 0:
        return EXPR_ATOMS
    sub = _expression_tree(depth - 1)
    return st.one_of(
        EXPR_ATOMS,
        st.tuples(sub, st.sampled_from(["+", "-", "*", "/", "^", "**", "", " ", "%", "//"]), sub).map(
            lambda t: f"{t[0]}{t[1]}{t[2]}"
        ),
        sub.map(lambda s: f"({s})"),
        st.tuples(st.sampled_from(["sin", "cos", "sqrt", "exp", "abs", ""]), sub).map(lambda t: f"{t[0]}({t[1]})"),
        sub.map(lambda s: f"-{s}"),
    )


#: θ₁ of the paper's parameterization times a constant: still a base, so the derivation goes through
SCALED_THETA1 = st.one_of(
    st.sampled_from(
        [
            "2",
            "1e99",
            "1e-99",
            "sqrt(2)",
            "sin(1)",
            "(1+1)",
            "-1",
            "0",
            "1/3",
            "2^16",
            "2^17",
            "cos(0)^16",
            "sqrt(sqrt(2))",
            "1e100",
            "1e101",
        ]
    ),
    NUMBER_TEXT,
).map(lambda k: f"{k}*(l2^2*m2 + l1^2*(m1 + m2))")

EXPRESSIONS = st.one_of(
    _expression_tree(3),
    SCALED_THETA1,
    st.text(max_size=40),
    st.sampled_from(
        [
            "9^9^9^9",
            "m1**99999999",
            "(" * 3000 + "m1" + ")" * 3000,
            "sqrt(-1)*m1",
            "m1/0",
            "0^(-1)",
            "+".join(["m1"] * 5000),
            "*".join(["(m1+l1+m2+l2)"] * 40),
            "((m1+l1)^16)^16",
            "m1^m2",
            "l2^2*m2 + l1^2*(m1 + m2)",
            "sin(1e99)*m1",
            "1" * 5000,
            "m1 " * 4000,
        ]
    ),
    st.integers(1, 12).map(lambda n: "(" * (n * 8) + "m1" + ")" * (n * 8)),
)

#: the paper's master with its five θ; the fuzzed expression replaces θ₁
PAPER_ROBOT = (
    'name = "pm"\n[[links]]\nlength = 0.5\nmass = 1.5\n[[links]]\nlength = 0.3\nmass = 0.75\n[parameterization]\n'
)
PAPER_THETA = {"theta2": "l1*l2*m2", "theta3": "l2^2*m2", "theta4": "l2*m2", "theta5": "l1*(m1 + m2)"}


@st.composite
def expression_cases(draw: Any) -> Case:
    expr = draw(EXPRESSIONS)
    body = (
        PAPER_ROBOT + "theta1 = " + json.dumps(expr) + "\n" + "".join(f'{k} = "{v}"\n' for k, v in PAPER_THETA.items())
    )
    return Case(cls="expressions", argv=["derive", "{d}/r.toml"], files={"r.toml": body.encode("utf-8")})


def check_parser(expr: str) -> list[str]:
    """The parser alone: a finite real SymPy expression or an InputError naming the field, quickly."""
    import sympy as sp

    from cac_design.errors import InputError
    from cac_design.symbolic.parse import parse_expression

    table = {n: sp.Symbol(n, positive=True) for n in ("m1", "m2", "l1", "l2", "c1", "I1")}
    t0 = time.perf_counter()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, 10.0)
    try:
        e = parse_expression(expr, table, field="parameterization.theta1")
        if e.has(sp.I, sp.zoo, sp.nan, sp.oo):
            return ["a non-finite or complex result"]
    except InputError as exc:
        if exc.field != "parameterization.theta1":
            return [f"InputError names {exc.field!r}"]
    except CaseTimeout:
        return ["the parser took longer than 10 s"]
    except BaseException as exc:  # noqa: BLE001
        return [f"{type(exc).__name__}: {exc}"[:200]]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    if time.perf_counter() - t0 > 5.0:
        return [f"the parser took {time.perf_counter() - t0:.1f} s"]
    return []


# ------------------------------------------------------------------------------------------------ class: robots

LINK_KEYS = ("length", "mass", "com", "inertia", "joint", "extra")


#: plausible physical numbers (the robot still derives) beside the hostile ones
PLAUSIBLE = st.one_of(st.floats(0.05, 2.0), st.sampled_from([0.3, 0.5, 1.0, 1e-6, 1e6, 1e-12, 1e12]))


def _mutate(draw: Any, doc: dict[str, Any], paths: list[tuple[str, ...]], values: st.SearchStrategy[Any]) -> None:
    """Set, delete or add one entry of ``doc`` (a path of keys; integers index lists)."""
    path = draw(st.sampled_from(paths))
    tab: Any = doc
    for k in path[:-1]:  # an earlier mutation may have replaced a part of the path: then mutate the top level
        try:
            tab = tab[int(k)] if isinstance(tab, list) else tab[k]
        except (KeyError, IndexError, TypeError, ValueError):
            tab = doc
            break
    last = path[-1]
    how = draw(st.integers(0, 9))
    if isinstance(tab, dict):
        if how == 0:
            tab.pop(last, None)
        elif how == 1:
            tab[draw(st.sampled_from(["unknown", "extra", "Links", "mass2"]))] = draw(TOML_VALUES)
        else:
            tab[last] = draw(values)


@st.composite
def robot_docs(draw: Any) -> bytes:
    """A valid planar arm of one or two links with zero to two hostile mutations (or, rarely, raw garbage)."""
    mode = draw(st.integers(0, 14))
    if mode == 0:  # raw bytes: not UTF-8, not TOML, truncated, nested too deeply
        return draw(
            st.one_of(
                st.binary(max_size=64),
                st.sampled_from([b"\xff\xfe\x00", b'name = "a', b"[[links]]\n", b"a = [[[[[[[[[[[[" * 300]),
            )
        )
    n = draw(st.sampled_from([1, 2, 2]))
    doc: dict[str, Any] = {"name": "arm", "links": []}
    for _ in range(n):
        link: dict[str, Any] = {"length": draw(PLAUSIBLE), "mass": draw(PLAUSIBLE)}
        if draw(st.booleans()):
            link["com"] = link["length"] * draw(st.floats(0.0, 1.0))
            link["inertia"] = draw(st.floats(0.0, 0.1))
        doc["links"].append(link)
    if draw(st.integers(0, 3)) == 0:
        doc["gravity"] = draw(st.one_of(st.just(0.0), PLAUSIBLE))
    paths: list[tuple[str, ...]] = [
        ("name",),
        ("kind",),
        ("gravity",),
        ("gravity_direction",),
        ("links",),
        ("description",),
    ]
    for i in range(n):
        paths += [("links", str(i), k) for k in LINK_KEYS]
    hostile = st.one_of(
        NUMBERS,
        TOML_VALUES,
        st.sampled_from(["x" * 101, "", "..", "a b", "dh", "urdf", "planar"]),
        st.lists(st.fixed_dictionaries({"length": NUMBERS, "mass": NUMBERS}), min_size=13, max_size=14),
    )
    for _ in range(draw(st.sampled_from([0, 1, 1, 2]))):
        _mutate(draw, doc, paths, hostile)
    if draw(st.integers(0, 3)) == 0:
        doc["parameterization"] = {f"theta{k + 1}": draw(EXPRESSIONS) for k in range(draw(st.integers(0, 3)))}
    try:
        return _toml(doc).encode("utf-8")
    except Exception:  # a value tomli_w cannot write (e.g. a mixed list): then its repr as text
        return repr(doc).encode("utf-8")


@st.composite
def robot_cases(draw: Any) -> Case:
    body = draw(robot_docs())
    argv = ["derive", "{d}/robot.toml"]
    if draw(st.integers(0, 3)) == 0:
        argv.append("--json")
    if draw(st.integers(0, 5)) == 0:
        argv += ["--bound-seconds", draw(NUMBER_TEXT)]
    case = Case(cls="robots", argv=argv, files={"robot.toml": body})
    kind = draw(OUT_KINDS) if draw(st.integers(0, 3)) == 0 else "none"
    return _with_out(case, kind, (), draw(st.booleans()))


# ------------------------------------------------------------------------------------------------ class: CSV traces


@st.composite
def csv_traces(draw: Any) -> bytes:
    mode = draw(st.integers(0, 9))
    if mode == 0:
        return draw(st.binary(max_size=80))
    if mode == 1:
        return draw(
            st.sampled_from(
                [
                    b"0,0.1\n1,0.2\n\xff\xfe\n",
                    b"t,T\n",
                    b"",
                    b"0,0.1\n",
                    b"0," + b"1" * 5000 + b"\n",
                    b'"0,0.1\n1,0.2\n',
                    b"0,0.1,9\n1,0.2,9\n",
                    b"# only a comment\n",
                ]
            )
        )
    n = draw(st.integers(2, 40))
    rows = []
    t = 0.0
    for _ in range(n):
        t += (
            draw(st.sampled_from([0.5, 1.0, 0.01, 0.25, 0.1]))
            if mode > 3
            else draw(st.sampled_from([0.5, 1.0, 0.01, 0.0, -1.0]))
        )
        v = draw(st.floats(0.0, 0.6)) if mode > 3 else draw(st.one_of(st.floats(0.0, 0.6), NUMBERS))
        rows.append(f"{t!r},{v!r}" if draw(st.integers(0, 60)) else f"{draw(NUMBER_TEXT)},{draw(NUMBER_TEXT)}")
    head = draw(st.sampled_from(["", "t,T\n", "# recorded\n", "time, value\n"]))
    return (head + "\n".join(rows) + "\n").encode("utf-8")


@st.composite
def csv_cases(draw: Any) -> Case:
    trace = draw(csv_traces())
    where = draw(st.sampled_from(["delay_master", "delay_slave", "operator"]))
    body = f'horizon = 2.0\n[{where}]\nkind = "recorded"\nfile = "trace.csv"\n'
    return Case(
        cls="csv", argv=["scenario", "validate", "{d}/s.toml"], files={"s.toml": body.encode(), "trace.csv": trace}
    )


# ------------------------------------------------------------------------------------------------ class: scenarios

SECTIONS = {
    "": ("horizon", "controller", "force_scale", "master", "slave", "name", "unknown"),
    "delay_master": ("kind", "offset", "amplitudes", "frequencies", "phases", "value", "file"),
    "delay_slave": ("kind", "offset", "amplitudes", "frequencies", "phases", "value"),
    "operator": ("kind", "amplitude", "onset", "duration", "direction", "frequency", "phase", "rise_time"),
    "environment": ("kind", "position", "stiffness", "axis", "normal"),
    "initial": ("qm", "qs", "dqm", "theta_hat_m", "theta_hat_s", "theta_hat_factor", "history"),
    "plant": ("theta_master", "theta_slave"),
    "cac.master": ("K", "lam", "Gamma", "delta", "alpha", "mu0", "kappa0", "P0"),
    "cac.slave": ("K", "lam", "Gamma", "P0"),
    "cac": ("variant", "prediction", "norm", "filter_pole"),
    "baseline.master": ("K", "lam", "Gamma"),
    "integrator": ("method", "rtol", "atol", "h0", "hmax", "max_steps", "compile"),
    "output": ("dt", "metrics_dt", "convergence_threshold", "figures"),
}
SCENARIO_VALUES = st.one_of(
    NUMBERS,
    st.lists(NUMBERS, min_size=0, max_size=6),
    st.sampled_from(
        [
            "sinusoids",
            "constant",
            "recorded",
            "pulse",
            "sine",
            "none",
            "wall",
            "free",
            "x",
            "y",
            "z",
            "cac",
            "baseline",
            "exact",
            "filtered",
            "rodas4",
            "scipy-bdf",
            "paper-master",
            "paper-slave",
            "missing.toml",
            "rest",
            "",
        ]
    ),
    st.booleans(),
    TOML_VALUES,
)


#: plausible scenario values by key (the scenario stays valid, at an unusual point)
PLAUSIBLE_SCENARIO: dict[str, st.SearchStrategy[Any]] = {
    "horizon": st.floats(0.1, 5.0),
    "force_scale": st.floats(0.0, 10.0),
    "offset": st.floats(0.0, 1.0),
    "amplitudes": st.lists(st.floats(-0.2, 0.2), min_size=2, max_size=2),
    "frequencies": st.lists(st.floats(0.0, 10.0), min_size=2, max_size=2),
    "value": st.floats(0.0, 1.0),
    "amplitude": st.floats(-200.0, 200.0),
    "onset": st.floats(0.0, 3.0),
    "duration": st.floats(0.01, 3.0),
    "position": st.floats(-1.0, 1.0),
    "stiffness": st.floats(0.0, 1e5),
    "qm": st.lists(st.floats(-3, 3), min_size=2, max_size=2),
    "qs": st.lists(st.floats(-3, 3), min_size=2, max_size=2),
    "theta_hat_factor": st.floats(-1.0, 2.0),
    "K": st.one_of(st.floats(1.0, 500.0), st.lists(st.floats(1.0, 500.0), min_size=2, max_size=2)),
    "lam": st.floats(0.01, 5.0),
    "Gamma": st.floats(0.0, 10.0),
    "P0": st.floats(0.1, 10.0),
    "kappa0": st.floats(0.001, 0.1),
    "mu0": st.floats(0.0, 5.0),
    "filter_pole": st.floats(1.0, 100.0),
    "rtol": st.sampled_from([1e-3, 1e-4, 1e-6]),
    "dt": st.sampled_from([0.01, 0.005, 0.1]),
}


@st.composite
def scenario_docs(draw: Any) -> tuple[dict[str, Any], bool]:
    """A short scenario (one second of preset A) with one to three mutations, plausible or hostile, and whether it
    is also simulated."""
    doc: dict[str, Any] = {"horizon": 1.0}
    for _ in range(draw(st.integers(1, 3))):
        section = draw(st.sampled_from(sorted(SECTIONS)))
        key = draw(st.sampled_from(SECTIONS[section]))
        value = (
            draw(PLAUSIBLE_SCENARIO[key])
            if key in PLAUSIBLE_SCENARIO and draw(st.integers(0, 2))
            else draw(SCENARIO_VALUES)
        )
        tab = doc
        for part in [p for p in section.split(".") if p]:
            sub = tab.get(part)
            if not isinstance(sub, dict):
                sub = tab[part] = {}
            tab = sub
        tab[key] = value
    if draw(st.integers(0, 6)) == 0:  # an inline robot
        doc["master"] = {
            "name": "inl",
            "links": [
                {"length": draw(st.one_of(st.just(0.5), NUMBERS)), "mass": 1.5},
                {"length": 0.3, "mass": draw(st.one_of(st.just(0.75), NUMBERS))},
            ],
        }
    simulate = draw(st.integers(0, 3)) == 0
    if simulate:  # a run that goes ahead stays short: one second, no step or grid settings that make it long
        doc.pop("integrator", None)
        doc.pop("output", None)
        h = doc.get("horizon")
        if isinstance(h, (int, float)) and not isinstance(h, bool) and h == h and abs(h) < 1e6 and h > 2.0:
            doc["horizon"] = 1.0
    return doc, simulate


@st.composite
def scenario_cases(draw: Any) -> Case:
    doc, simulate = draw(scenario_docs())
    try:
        body = _toml(doc).encode("utf-8")
    except Exception:
        body = repr(doc).encode("utf-8")
    if draw(st.integers(0, 12)) == 0:
        body = draw(st.sampled_from([b"horizon = 2.0\n\xff", b"[[[", b"horizon = ", b"a = " + b"[" * 2000]))
    files = {"s.toml": body, "missing.toml": b"x = 1\n"}
    if simulate:
        case = Case(
            cls="scenario", argv=["simulate", "--config", "{d}/s.toml", "--no-figures"], files=files, allow_exit_1=True
        )
        return _with_out(
            case,
            draw(st.sampled_from(["fresh", "collide", "below-file"])),
            ("summary.json", "trajectory.csv", "trajectory.npz"),
            draw(st.booleans()),
        )
    command = draw(
        st.sampled_from([["scenario", "validate", "{d}/s.toml"]] * 3 + [["lmi", "--scenario", "{d}/s.toml"]])
    )
    return Case(cls="scenario", argv=command, files=files)


# ------------------------------------------------------------------------------------------------ class: other flags


@st.composite
def flag_cases(draw: Any) -> Case:
    """simulate and batch flags (the run itself kept short), and the scenario/derive commands' arguments."""
    which = draw(st.sampled_from(["simulate", "batch", "derive", "scenario", "top"]))
    if which == "simulate":
        argv = ["simulate", "--scenario", draw(st.sampled_from(["A", "B", "C", ""])), "--no-figures"]
        for flag in draw(
            st.lists(st.sampled_from(["--rtol", "--force-scale", "--fps", "--duration"]), max_size=2, unique=True)
        ):
            argv += [flag, draw(NUMBER_TEXT)]
        if draw(st.booleans()):
            argv += ["--animate", draw(st.sampled_from(["a.gif", "a.png", "../a.gif", "x/a.gif", "a.mp4"]))]
        for flag, choices in (("--controller", ["cac", "baseline", "x"]), ("--variant", ["printed", "exact", "y"])):
            if draw(st.integers(0, 3)) == 0:
                argv += [flag, draw(st.sampled_from(choices))]
        case = Case(cls="flags", argv=argv, allow_exit_1=True)
        # every refused case is refused before the run; a run that goes ahead is the full 20 s scenario
        return _with_out(
            case,
            draw(st.sampled_from(["fresh", "collide", "file", "below-file", "proc"])),
            ("summary.json", "trajectory.csv"),
            draw(st.booleans()),
        )
    if which == "batch":
        sub = draw(st.sampled_from(["runs", "worst-case", "map", "replay", "x"]))
        argv = ["batch", sub]
        if sub == "replay":
            argv += ["{d}", "--run", draw(st.sampled_from(["0", "-1", "x", "99999999999"]))]
        else:
            argv += ["--scenario", draw(st.sampled_from(["A", "B", "Z"])), "--serial", "--no-figures"]
            for flag in draw(
                st.lists(
                    st.sampled_from(
                        [
                            "--runs",
                            "--horizon",
                            "--h",
                            "--d",
                            "--floor",
                            "--harmonics",
                            "--restarts",
                            "--local",
                            "--workers",
                            "--params",
                            "--force-amplitude",
                            "--band",
                            "--trace-dt",
                            "--seed",
                        ]
                    ),
                    min_size=1,
                    max_size=3,
                    unique=True,
                )
            ):
                argv += [flag, draw(NUMBER_TEXT)]
            if sub == "map":
                argv += ["--sweep", draw(sweep_specs())]
            if "--runs" not in argv and sub == "runs":
                argv += ["--runs", draw(st.sampled_from(["0", "10000001", "x"]))]  # refused: no batch is run here
            if sub == "worst-case" and "--restarts" not in argv:
                argv += ["--restarts", draw(st.sampled_from(["0", "-2", "x"]))]
            if sub == "map" and "--restarts" not in argv:
                argv += ["--restarts", draw(st.sampled_from(["0", "x"]))]
            argv += ["--seed", "-1"]  # always refused before any run: batches are tested by their own tests
        files = {"batch.json": draw(st.sampled_from([b"{}", b"[]", b"\xff", b'{"spec": 1}', b"nul"]))}
        case = Case(cls="flags", argv=argv, files=files)
        return _with_out(
            case,
            draw(st.sampled_from(["fresh", "collide", "file", "below-file", "proc"])),
            ("batch.json",),
            draw(st.booleans()),
        )
    if which == "derive":
        robot = draw(st.sampled_from(["paper-master", "paper-slave", "nope", "{d}", "{d}/x.urdf", "{d}/x.toml", ""]))
        argv = ["derive", robot]
        if draw(st.booleans()):
            argv += [draw(st.sampled_from(["--base", "--tip"])), draw(st.text(max_size=5))]
        if draw(st.booleans()):
            argv += ["--codegen", draw(st.sampled_from(["none", "sx", "x"]))]
        files = {
            "x.urdf": draw(
                st.sampled_from([b"<robot name='r'/>", b"<robot>", b"\xff", b"<a/>", b"<!DOCTYPE x><robot/>"])
            ),
            "x.toml": b"name = 1\n",
        }
        case = Case(cls="flags", argv=argv, files=files)
        return _with_out(
            case, draw(OUT_KINDS), ("paper-master.md",) if robot == "paper-master" else (), draw(st.booleans())
        )
    if which == "scenario":
        argv = ["scenario", draw(st.sampled_from(["show", "validate", "list", "x"]))]
        argv += draw(st.lists(st.sampled_from(["A", "B", "{d}", "{d}/none.toml", "ur5", "-x"]), max_size=2))
        return Case(cls="flags", argv=argv)
    argv = draw(
        st.lists(
            st.one_of(
                st.sampled_from(["lmi", "derive", "--help", "--version", "-h", "x", "--", "-"]), st.text(max_size=6)
            ),
            max_size=3,
        )
    )
    return Case(cls="flags", argv=argv)


# ------------------------------------------------------------------------------------------------ the classes

#: class name -> the strategy of its cases
CLASSES: dict[str, st.SearchStrategy[Case]] = {
    "lmi": lmi_cases(),
    "expressions": expression_cases(),
    "robots": robot_cases(),
    "scenario": scenario_cases(),
    "csv": csv_cases(),
    "flags": flag_cases(),
}


def contract(case: Case, root: Path) -> Outcome:
    """Run a case and, for expression cases, the parser alone too."""
    res = run_case(case, root)
    if case.cls == "expressions":
        body = case.files["r.toml"].decode("utf-8")
        expr = json.loads(body.split("theta1 = ", 1)[1].split("\n", 1)[0])
        res.problems += check_parser(expr)
    return res


def warm_cache() -> None:
    """Build the paper robots' models and Scenario A's kernels once, so that cases time their own work."""
    from cac_design.cli import main

    with (
        contextlib.redirect_stdout(io.StringIO()),
        contextlib.redirect_stderr(io.StringIO()),
        tempfile.TemporaryDirectory() as d,
    ):
        main(["simulate", "--scenario", "A", "--no-figures", "--out", str(Path(d) / "w")])


def run_profile(cases: int, classes: list[str], seed: int | None, report: Callable[[str], None] = print) -> int:
    """The long profile: ``cases`` cases spread over ``classes``; prints counts; returns the number of failures."""
    root = Path(tempfile.mkdtemp(prefix="cac-fuzz-"))
    os.environ.setdefault("CAC_DESIGN_CACHE", str(root / "cache"))
    warm_cache()
    per = max(1, -(-cases // len(classes)))  # at least ``cases`` in all
    counts: dict[str, Counter] = {c: Counter() for c in classes}
    examples: list[str] = []
    t0 = time.perf_counter()
    for name in classes:
        tc = time.perf_counter()
        one = _profile_case(name, per, seed, root, counts, examples)
        one()
        c = counts[name]
        report(
            f"{name:12s} cases {c['cases']:6d}  exit 0 {c['exit 0']:6d}  exit 1 {c['exit 1']:5d}  "
            f"exit 2 {c['exit 2']:6d}  exit 3 {c['exit 3']:5d}  failures {c['failures']:4d}  "
            f"({time.perf_counter() - tc:.0f} s, {c['seconds'] / max(1, c['cases']):.2f} s per case)"
        )
    total = sum((counts[c] for c in classes), Counter())
    report(
        f"{'total':12s} cases {total['cases']:6d}  exit 0 {total['exit 0']:6d}  exit 1 {total['exit 1']:5d}  "
        f"exit 2 {total['exit 2']:6d}  exit 3 {total['exit 3']:5d}  failures {total['failures']:4d}  "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    for e in examples:
        report("  " + e)
    shutil.rmtree(root, ignore_errors=True)
    return total["failures"]


def _profile_case(
    name: str, per: int, seed: int | None, root: Path, counts: dict[str, Counter], examples: list[str]
) -> Callable[[], None]:
    """The hypothesis test of one class for the long profile: records outcomes instead of failing."""

    @settings(
        max_examples=per,
        deadline=None,
        database=None,
        derandomize=seed is None,
        suppress_health_check=list(HealthCheck),
    )
    @given(CLASSES[name])
    def one(case: Case) -> None:
        res = contract(case, root)
        c = counts[name]
        c["cases"] += 1
        c[f"exit {res.rc}"] += 1
        c["seconds"] += res.seconds
        if res.problems:
            c["failures"] += 1
            if len(examples) < 50:
                examples.append(f"[{name}] {'; '.join(res.problems)} :: {case.describe()}")

    return hypothesis_seed(seed)(one) if seed is not None else one


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="The long fuzz profile: counts per input class.")
    ap.add_argument("--cases", type=int, default=10_000, help="cases in all, at least (spread evenly over the classes)")
    ap.add_argument("--classes", default=",".join(CLASSES), help="comma-separated classes (default: all)")
    ap.add_argument("--seed", type=int, default=None, help="random cases (default: derandomized, reproducible)")
    ns = ap.parse_args(argv)
    classes = [c.strip() for c in ns.classes.split(",") if c.strip()]
    unknown = [c for c in classes if c not in CLASSES]
    if unknown:
        ap.error(f"unknown classes {unknown} (known: {', '.join(CLASSES)})")
    return 1 if run_profile(ns.cases, classes, ns.seed) else 0


if __name__ == "__main__":
    sys.exit(main())

"""The quick fuzz profile: every input class of tests/fuzz.py, and a few hostile inputs at the real entry point.

The properties (hypothesis, derandomized) assert for every generated case: exit 0, 2 or 3 (1 only for an
integrator failure of ``simulate``), no traceback, one line on stderr naming a field for exit 2, nothing
half-written and bounded time.  ``CAC_DESIGN_FUZZ_EXAMPLES`` sets the examples per class (default 25);
``python tests/fuzz.py --cases 10000`` is the long profile.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import fuzz
import pytest
from hypothesis import HealthCheck, given, settings

EXAMPLES = int(os.environ.get("CAC_DESIGN_FUZZ_EXAMPLES", "25"))
settings.register_profile(
    "fuzz-ci",
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
settings.register_profile(
    "fuzz-long", max_examples=2000, deadline=None, database=None, suppress_health_check=list(HealthCheck)
)
PROFILE = settings.get_profile(os.environ.get("CAC_DESIGN_FUZZ_PROFILE", "fuzz-ci"))


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    fuzz.warm_cache()
    return tmp_path_factory.mktemp("fuzz")


def _check(case, root):
    res = fuzz.contract(case, root)
    assert not res.problems, f"{res.problems}\ncase: {case.describe()}\nexit {res.rc}\nstderr:\n{res.stderr[-2000:]}"


#: the classes that run the whole derivation or many commands per case go with the slow tests
SLOW_CLASSES = {"robots", "flags"}


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CLASSES else n for n in sorted(fuzz.CLASSES)]
)
def test_fuzz_class(name, root):
    @PROFILE
    @given(fuzz.CLASSES[name])
    def prop(case):
        _check(case, root)

    prop()


@settings(PROFILE, max_examples=max(EXAMPLES * 4, 100))
@given(fuzz.EXPRESSIONS)
def test_fuzz_parser_alone(expr):
    assert fuzz.check_parser(expr) == []


HOSTILE = [
    (
        ["derive", "{d}/pow.toml"],
        {"pow.toml": b'name = "a"\n[[links]]\nlength = 0.5\nmass = 1.0\n[parameterization]\ntheta1 = "9^9^9^9"\n'},
        "parameterization.theta1",
    ),
    (["lmi", "--h", "1e308"], {}, "--h"),
    (["lmi", "--sweep", "h=0.1:1:1000000000", "--method", "closed-form"], {}, "--sweep"),
    (["simulate", "--config", "{d}/u.toml", "--out", "{d}/o"], {"u.toml": b"horizon = 2.0\n# \xff\xfe\n"}, "--config"),
    (["simulate", "--config", "{d}", "--out", "{d}/o"], {}, "--config"),
    (["scenario", "validate", "{d}/n.toml"], {"n.toml": b"[operator]\namplitude = nan\n"}, "operator.amplitude"),
    (["lmi", "--out", "{d}/afile/sub"], {"afile": b"x"}, "--out"),
]


@pytest.mark.parametrize("argv,files,field", HOSTILE, ids=[" ".join(h[0][:3]) for h in HOSTILE])
def test_hostile_inputs_at_the_real_entry_point(tmp_path, argv, files, field):
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    exe = Path(sys.executable).parent / "cac-design"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "cac_design.cli"]
    p = subprocess.run(
        cmd + [a.replace("{d}", str(tmp_path)) for a in argv],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "CAC_DESIGN_NOTICE_AFTER": "1000"},
    )
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"error: {field}: " in lines[0], lines[0]
    assert not list(tmp_path.rglob(".cac-design-partial-*")) and not (tmp_path / "o").exists()

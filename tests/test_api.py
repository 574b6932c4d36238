"""The package face: every public name resolves, loads nothing heavy on import, has an Examples section that runs,
and the README's example script works end to end."""

import doctest
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import cac_design as cd

ROOT = Path(__file__).resolve().parent.parent
PUBLIC = [n for n in cd.__all__ if not n.startswith("__")]


def test_import_is_light():
    code = (
        "import sys, cac_design as cd; heavy = [m for m in ('sympy', 'cvxpy', 'matplotlib', 'casadi', 'scipy') "
        "if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


@pytest.mark.parametrize("name", PUBLIC)
def test_public_name_has_examples_that_run(name):
    obj = getattr(cd, name)
    assert "Examples" in (obj.__doc__ or ""), f"cd.{name} has no Examples section"
    finder = doctest.DocTestFinder(recurse=False)
    tests = [t for t in finder.find(obj, name, module=importlib.import_module(obj.__module__)) if t.examples]
    assert tests, f"cd.{name}: no runnable example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"cd.{name}: {res.failed} of {res.attempted} examples failed"


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        cd.simulat  # noqa: B018


@pytest.mark.slow
def test_example_script_runs(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "three_link_teleoperator.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert "LMI Ξ" in p.stdout and "simulation: ok" in p.stdout
    assert (tmp_path / "three_link.png").stat().st_size > 10_000


def test_dir_lists_the_face_only():
    """``dir(cd)`` shows the public names and the lazily loaded ``deploy``, not the loader's own helpers."""
    code = "import cac_design as cd; print(' '.join(dir(cd)))"
    names = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert set(names) == set(cd.__all__) | {"deploy"}
    assert "deploy" not in cd.__all__ and cd.deploy.__name__ == "cac_design.deploy"

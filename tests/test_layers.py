"""The import order of the package (DESIGN.md, "Third stage"), checked at every import by ``check_layers``."""

from __future__ import annotations

import textwrap

import check_layers


def test_no_new_upward_import_and_no_stale_entry():
    new, stale, _ = check_layers.check()
    assert not new, "imports against the layer order:\n" + "\n".join(map(str, new))
    assert not stale, f"KNOWN entries that no longer occur (remove them): {stale}"


def test_the_scan_sees_function_level_relative_and_sympy_imports(tmp_path):
    """The scanner itself, on a small package with one of each violation and one allowed import."""
    pkg = tmp_path / "cac_design"
    (pkg / "spec").mkdir(parents=True)
    (pkg / "sim").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "spec" / "__init__.py").write_text("")
    (pkg / "sim" / "__init__.py").write_text("from ..spec import x\n")  # downward: allowed
    (pkg / "spec" / "scenario.py").write_text(
        textwrap.dedent("""
        import numpy
        def f():
            from ..sim import delays
        def g():
            import cac_design.reporting.figures
    """)
    )
    (pkg / "sim" / "run.py").write_text("import sympy as sp\n")
    found = sorted((v.module, v.target, v.line) for v in check_layers.scan(pkg))
    assert found == [("sim.run", "sympy", 1), ("spec.scenario", "reporting", 6), ("spec.scenario", "sim", 4)]


def test_no_function_above_the_size_limits_that_is_not_listed():
    """Complexity ≤ 25 and ≤ 80 lines per function (``check_complexity``); the listed ones may only shrink."""
    import check_complexity

    problems, _ = check_complexity.check()
    assert not problems, "\n".join(problems)


def test_the_size_check_sees_a_long_and_a_branchy_function(tmp_path):
    import check_complexity

    pkg = tmp_path / "cac_design"
    pkg.mkdir()
    branchy = (
        "def branchy(x):\n" + "".join(f"    if x == {i}:\n        return {i}\n" for i in range(30)) + "    return -1\n"
    )
    long = "def long():\n" + "".join(f"    a{i} = {i}\n" for i in range(85)) + "    return 0\n"
    small = "class K:\n    def small(self):\n        return 1\n"
    (pkg / "m.py").write_text(branchy + "\n\n" + long + "\n\n" + small)
    found = check_complexity.measure(pkg)
    assert found == {"cac_design/m.py:branchy": (31, 62), "cac_design/m.py:long": (1, 87)}

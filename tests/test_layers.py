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


def test_results_write_through_the_writers_the_reporting_layer_registers():
    """``DesignResult.write`` & co. find their writer in ``study.writers``, filled by ``reporting.writers``.

    In a fresh interpreter: a lower-layer module imported on its own has the writers (the package face ran
    first and loaded the registration), the registry names exactly the reporting functions, and importing the
    package stays light (registration loads neither matplotlib nor the report modules).
    """
    import subprocess
    import sys

    code = textwrap.dedent("""
        import sys
        from cac_design.study import writers
        print(sorted(writers._WRITERS))
        print([m for m in ("matplotlib", "sympy", "cac_design.reporting.design_report") if m in sys.modules])
        from cac_design.reporting.design_report import write_design
        from cac_design.reporting.stabmap_report import write_stability_map
        from cac_design.reporting.worstcase_report import write_worst_case
        calls = []
        for mod, name in ((sys.modules["cac_design.reporting.design_report"], "write_design"),
                          (sys.modules["cac_design.reporting.stabmap_report"], "write_stability_map"),
                          (sys.modules["cac_design.reporting.worstcase_report"], "write_worst_case")):
            setattr(mod, name, lambda out, res, _n=name, **kw: calls.append((_n, out, res, kw)) or [])
        writers.write_result("design", "d", 1, force=True, figures=False)
        writers.write_result("stability_map", "m", 2, force=False, figures=True)
        writers.write_result("worst_case", "w", 3, force=False, figures=False)
        print(calls)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0] == "['design', 'stability_map', 'worst_case']"
    assert out[1] == "[]"
    assert out[2] == (
        "[('write_design', 'd', 1, {'force': True, 'figures': False}), "
        "('write_stability_map', 'm', 2, {'force': False, 'figures': True}), "
        "('write_worst_case', 'w', 3, {'force': False, 'figures': False})]"
    )


def test_an_unregistered_writer_is_a_clear_error():
    import pytest

    from cac_design.study import writers

    saved = dict(writers._WRITERS)
    try:
        writers._WRITERS.clear()
        with pytest.raises(LookupError, match="no document writer registered for 'worst_case'"):
            writers.write_result("worst_case", "out", object())
        with pytest.raises(ValueError, match="unknown result kind"):
            writers.register_writer("nope", print)
    finally:
        writers._WRITERS.update(saved)

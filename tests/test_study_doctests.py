"""The Examples sections of the study API and its report writers run as doctests; every public name has one."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "cac_design.study.profiles",
    "cac_design.study.measures",
    "cac_design.study.spec",
    "cac_design.study.plan",
    "cac_design.study.batch",
    "cac_design.executors",
    "cac_design.study.search",
    "cac_design.study.worstcase",
    "cac_design.study.stabmap",
    "cac_design.reporting.batch_report",
    "cac_design.reporting.worstcase_report",
    "cac_design.reporting.stabmap_report",
]


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=True)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {name} failed (see the report above)"
    if not name.endswith("search"):  # the search's internals: examples where they help, none required
        assert res.attempted > 0, f"{name} has no examples"
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {name} failed (see the report above)"


def test_every_public_study_name_has_an_example():
    import cac_design.study as study

    missing = [name for name in study.__all__ if "Examples" not in (getattr(study, name).__doc__ or "")]
    assert not missing, f"public names without an Examples section: {missing}"

"""The Examples sections of the analysis API, io and errors run as doctests."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "cac_design.analysis.lmi_inputs",
    "cac_design.analysis.resolve",
    "cac_design.analysis.lmi",
    "cac_design.analysis.certificate",
    "cac_design.analysis.margin",
    "cac_design.analysis.closed_form",
    "cac_design.analysis.sweep",
    "cac_design.io",
    "cac_design.errors",
]


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=True)
    assert res.attempted > 0, f"{name} has no examples"
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {name} failed (see the report above)"


def test_every_public_analysis_function_has_an_example():
    import cac_design.analysis as analysis

    missing = []
    for name in analysis.__all__:
        obj = getattr(analysis, name)
        if callable(obj) and not isinstance(obj, type) and "Examples" not in (obj.__doc__ or ""):
            missing.append(name)
    assert not missing, f"public functions without an Examples section: {missing}"

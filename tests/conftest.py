"""Shared fixtures: an isolated code cache per test session, and the paper robots' derivations."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Every test session builds generated code into its own cache directory."""
    if "CAC_DESIGN_CACHE" not in os.environ or os.environ.get("CAC_DESIGN_TEST_FRESH_CACHE", "1") == "1":
        os.environ["CAC_DESIGN_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield


@pytest.fixture(scope="session")
def paper_models():
    from cac_design.symbolic.model import derive

    return {name: derive(name) for name in ("paper-master", "paper-slave")}

"""The package's version, the single source (``pyproject.toml`` reads it; every document that names the version
imports it from here)."""

__version__ = "0.2.0"

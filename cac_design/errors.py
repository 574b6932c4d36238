"""Error types shared by every stage; the CLI maps them to exit codes."""

from __future__ import annotations


class CacError(Exception):
    """Base class of the toolkit's own errors."""


class InputError(CacError, ValueError):
    """Bad user input: the CLI prints the one-line message and exits with code 2.

    Parameters
    ----------
    field
        Name of the offending field, key or option (e.g. ``"links[1].mass"``, ``"--d"``).
    value
        The value that was given.
    reason
        What is wrong with it, e.g. ``"must be > 0"``.
    """

    def __init__(self, field: str, value: object, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {value!r})")


class SolverError(CacError, RuntimeError):
    """A numerical method failed (inaccurate SDP, integrator failure, NaN); never a success."""

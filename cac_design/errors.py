"""Error types shared by every stage; the CLI maps them to exit codes (and library fields to its flags)."""

from __future__ import annotations

from collections.abc import Iterable

#: characters of the offending value quoted in a message (a long expression or list is cut, so the message
#: stays one readable line)
VALUE_REPR_LIMIT = 200


def _short_repr(value: object) -> str:
    try:
        text = repr(value)
    except Exception:  # a value whose repr fails (or exceeds Python's int-to-str limit)
        text = f"<{type(value).__name__}>"
    text = " ".join(text.splitlines())
    if len(text) > VALUE_REPR_LIMIT:
        text = text[: VALUE_REPR_LIMIT - 1] + "…"
    return text


class CacError(Exception):
    """Base class of the toolkit's own errors."""


class InputError(CacError, ValueError):
    """Bad user input: the CLI prints the one-line message and exits with code 2.

    Library code names the field in its own vocabulary (``"h_m"``, ``"sweep axis hm"``,
    ``"scenario.delay_master"``, ``"out"``); the command line maps such names to its flags.

    Parameters
    ----------
    field
        Name of the offending field, key or argument (e.g. ``"links[1].mass"``, ``"d_m"``).
    value
        The value that was given.
    reason
        What is wrong with it, e.g. ``"must be > 0"``.

    Examples
    --------
    >>> err = InputError("h_m", -1.0, "must be > 0")
    >>> str(err)
    'h_m: must be > 0 (got -1.0)'
    >>> str(err.with_field("--hm"))
    '--hm: must be > 0 (got -1.0)'
    """

    def __init__(self, field: str, value: object, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {_short_repr(value)})")

    def with_field(self, field: str) -> InputError:
        """The same error naming ``field`` instead (e.g. a library field renamed to a CLI flag)."""
        return InputError(field, self.value, self.reason)

    def __reduce__(self) -> tuple[type[InputError], tuple[str, object, str]]:
        # picklable across processes (the default would call InputError(message))
        return (type(self), (self.field, self.value, self.reason))


def did_you_mean(word: object, choices: Iterable[str]) -> str:
    """``"; did you mean 'horizon'?"`` for the choice nearest ``word`` (difflib), else ``""``.

    Examples
    --------
    >>> did_you_mean("horizn", ["horizon", "controller"]), did_you_mean("zzz", ["horizon"])
    ("; did you mean 'horizon'?", '')
    """
    import difflib

    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    if not close:
        close = [c for c in choices if c.lower() == word.lower()]
    return f"; did you mean '{close[0]}'?" if close else ""


class SolverError(CacError, RuntimeError):
    """A numerical method failed (inaccurate SDP, integrator failure, NaN); never a success.

    Examples
    --------
    >>> from cac_design.errors import SolverError
    >>> try:
    ...     raise SolverError("SDP inaccurate at h_m = 0.9")
    ... except RuntimeError as e:
    ...     print(type(e).__name__, e)
    SolverError SDP inaccurate at h_m = 0.9
    """

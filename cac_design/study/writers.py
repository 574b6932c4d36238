"""The writers of the results' documents: a registry that the layers computing results declare and the
reporting layer fills.

A study or a design computes a result (:class:`~cac_design.study.worstcase.WorstCaseResult`,
:class:`~cac_design.study.stabmap.StabilityMap`, :class:`~cac_design.design.run.DesignResult`); writing its
files and report is the reporting layer's work, which sits above.  So that ``result.write(out)`` keeps working
without the result's module knowing of reporting, the result looks its writer up here by kind::

    register_writer("worst_case", write_worst_case)    # done by cac_design.reporting.writers on import
    writer("worst_case")(out, result, force=..., figures=...)

Who fills the registry: :mod:`cac_design.reporting.writers` registers the writers of every kind when it is
imported, and the package face (``cac_design/__init__.py``) imports it, so that any import of the package (every
``import cac_design.…`` runs the face first) has the writers in place — the way a plotting library's backends
register themselves with the library that draws through them.  The registry imports nothing of the package.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

#: a writer: ``(out, result, *, force, figures, **options) -> paths written``
Writer = Callable[..., list[Path]]

#: the kinds of result with a document, and their writers once registered
KINDS = ("design", "stability_map", "worst_case")

_WRITERS: dict[str, Writer] = {}


def register_writer(kind: str, fn: Writer) -> None:
    """Make ``fn`` the writer of results of ``kind`` (one of :data:`KINDS`); a later registration replaces it."""
    if kind not in KINDS:
        raise ValueError(f"unknown result kind {kind!r} (one of {', '.join(KINDS)})")
    _WRITERS[kind] = fn


def writer(kind: str) -> Writer:
    """The registered writer of ``kind``; ``LookupError`` if the reporting layer has registered none."""
    try:
        return _WRITERS[kind]
    except KeyError:
        raise LookupError(
            f"no document writer registered for {kind!r}: import cac_design (which loads cac_design.reporting.writers)"
        ) from None


def write_result(kind: str, out: str | Path, result: Any, **options: Any) -> list[Path]:
    """Write ``result`` of ``kind`` into ``out`` with the registered writer (``options``: ``force``, ``figures`` …)."""
    return writer(kind)(out, result, **options)


__all__ = ["KINDS", "Writer", "register_writer", "write_result", "writer"]

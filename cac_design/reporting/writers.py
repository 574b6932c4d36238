"""The reporting layer's writers, registered with the results that use them (:mod:`cac_design.study.writers`).

Importing this module registers, for each kind of result, the function of this layer that writes its files and
report: ``design`` → :func:`~cac_design.reporting.design_report.write_design`, ``stability_map`` →
:func:`~cac_design.reporting.stabmap_report.write_stability_map`, ``worst_case`` →
:func:`~cac_design.reporting.worstcase_report.write_worst_case`.  The package face imports it, so
``result.write(out)`` finds them.  Registration is cheap: each writer's module (and matplotlib with it) loads on
the first write, not here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..study.writers import register_writer


def _write_design(out: str | Path, result: Any, **options: Any) -> list[Path]:
    from .design_report import write_design

    return write_design(out, result, **options)


def _write_stability_map(out: str | Path, result: Any, **options: Any) -> list[Path]:
    from .stabmap_report import write_stability_map

    return write_stability_map(out, result, **options)


def _write_worst_case(out: str | Path, result: Any, **options: Any) -> list[Path]:
    from .worstcase_report import write_worst_case

    return write_worst_case(out, result, **options)


def register() -> None:
    """Register this layer's writers (done on import; again after a test has replaced one)."""
    register_writer("design", _write_design)
    register_writer("stability_map", _write_stability_map)
    register_writer("worst_case", _write_worst_case)


register()

__all__ = ["register"]

"""Small conveniences of the package face (:mod:`cac_design`): scenarios by name or file, writing a run."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .spec.scenario import Scenario, as_scenario

if TYPE_CHECKING:
    from .sim.run import SimResult


def scenario(source: str | os.PathLike | Scenario = "A", **changes: Any) -> Scenario:
    """A scenario: a preset name (``"A"``, ``"B"``), a scenario TOML file, or a :class:`Scenario` — with changes.

    Parameters
    ----------
    source
        Preset name, path of a scenario file, or a scenario.
    **changes
        Fields to replace (``horizon=10.0``, ``controller="baseline"``, ``master="arm3.toml"`` …); nested
        fields are replaced whole (``cac=CacSpec(...)``).

    Returns
    -------
    Scenario
        Frozen and validated; a file's relative names (robots, traces) stay relative to the file, so pass
        its directory as ``base_dir`` to :func:`cac_design.simulate` (or use ``simulate(path)``).

    Examples
    --------
    >>> import cac_design as cd
    >>> sc = cd.scenario("B", horizon=10.0)
    >>> sc.name, sc.horizon, sc.environment.kind, sc.environment.position
    ('B', 10.0, 'wall', 0.6)
    """
    return as_scenario(source, **changes)


def write_run(result: SimResult, out: str | os.PathLike, *, force: bool = False, figures: bool = True) -> list[Path]:
    """Write a simulated run as ``cac-design simulate`` does: trajectory.csv/.npz, summary.json, figures.

    Refuses (:class:`~cac_design.errors.InputError` naming ``out``) to overwrite existing results unless
    ``force``; every file is written atomically.

    Examples
    --------
    >>> import tempfile, cac_design as cd
    >>> run = cd.simulate(cd.scenario("A", horizon=1.0))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sorted(p.name for p in cd.write_run(run, d, figures=False))
    ['summary.json', 'trajectory.csv', 'trajectory.npz']
    """
    from .reporting.run_files import write_outputs

    return write_outputs(result, out, force, figures=figures)

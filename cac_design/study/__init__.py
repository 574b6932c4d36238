"""Studies over many runs: Monte-Carlo batches, worst-case delays, certified-versus-observed stability maps.

Public API (imported lazily: importing this package loads neither Dask nor SymPy):

- :func:`run_batch` → :class:`BatchResult` — N variations of a scenario (:class:`BatchSpec`): random admissible
  delays (:class:`DelayVariation`), perturbed physical parameters (:class:`ParameterVariation`), random operator
  forces (:class:`ForceVariation`), gains over a grid (:func:`parse_grid`); per-run measures, statistics;
- :func:`worst_case_delays` → :class:`WorstCaseResult` — the admissible delay profile that maximises the tracking
  error or the growth of the loop, found by random restarts and local optimisation;
- :func:`stability_map` → :class:`StabilityMap` — over an (h, d) grid, the LMI verdict beside the behaviour
  observed under the worst delays found;
- :class:`SerialExecutor`, :class:`DaskExecutor` — where the runs are computed (in process, a Dask LocalCluster,
  or an existing scheduler); results are identical;
- :class:`Behaviour`, :class:`ObservedCriteria` — how a run's observed behaviour is classified;
- :class:`DelayBox`, :class:`HarmonicFamily`, :func:`random_smooth_delay`, :func:`resample_trace` — admissible
  delay profiles.
"""

from __future__ import annotations

from .._lazy import attach as _attach

_LAZY = {
    "run_batch": "batch",
    "BatchSpec": "spec",
    "BatchResult": "batch",
    "DelayVariation": "spec",
    "ParameterVariation": "spec",
    "ForceVariation": "spec",
    "parse_grid": "spec",
    "run_scenario": "batch",
    "export_run": "batch",
    "worst_case_delays": "worstcase",
    "WorstCaseResult": "worstcase",
    "stability_map": "stabmap",
    "StabilityMap": "stabmap",
    # the executors live below analysis (cac_design.executors), which runs its SDP sweeps on them
    "SerialExecutor": ".executors",
    "DaskExecutor": ".executors",
    "make_executor": ".executors",
    "Behaviour": "measures",
    "ObservedCriteria": "measures",
    "DelayBox": "profiles",
    "HarmonicFamily": "profiles",
    "random_smooth_delay": "profiles",
    "resample_trace": "profiles",
    "harmonic_delay": "profiles",
}

__getattr__, __dir__, __all__ = _attach(__name__, {name: f".{mod}" for name, mod in _LAZY.items()})
del _attach

"""The typed summary of a simulation run (``summary.json`` is its :meth:`SimSummary.to_dict`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True, kw_only=True)
class TrackingMeasures:
    """Δ_J of Section "New tracking performance measures" (per joint), and the robust measure beside it."""

    Delta_p: list[float]
    Delta_f: list[float] | None
    Delta_f_reflection: list[float] | None
    robust_position: list[float]
    quadrature: str
    forces: str
    notes: list[str]
    robust_force: list[float] | None = None
    robust_force_reflection: list[float] | None = None
    robust_errors: dict = field(default_factory=dict)
    integrable: dict = field(default_factory=dict)
    singularities: dict = field(default_factory=dict)
    robust_quadrature: str = ""


@dataclass(frozen=True, kw_only=True)
class FinalState:
    q_error: list[float]
    qm: list[float]
    qs: list[float]
    theta_hat_m: list[float]
    theta_hat_s: list[float]
    theta_rel_error_m: float
    theta_rel_error_s: float


@dataclass(frozen=True, kw_only=True)
class Convergence:
    threshold: float
    definition: str
    t_master: float | None
    t_slave: float | None


@dataclass(frozen=True, kw_only=True)
class Timing:
    """Wall times (s): integration alone, setup (resolve + build), the whole call; simulated / integration time."""

    integration_s: float
    setup_s: float
    total_s: float
    real_time_factor: float | None


@dataclass(frozen=True, kw_only=True)
class SimSummary:
    """Everything a run reports besides its trajectories; mapping-style access (``summary["status"]``)
    reads the JSON form."""

    status: str
    message: str
    controller: str
    controller_label: str
    scenario: dict
    derived: dict
    open_choices: dict
    models: dict
    delays: dict
    lmi: dict
    t_final: float
    horizon: float
    Delta_J: TrackingMeasures
    final: FinalState
    convergence: Convergence
    excitation: dict | None
    contact_events: list
    integrator: dict
    timing: Timing
    actuators: dict = field(default_factory=dict)
    joint_ranges: dict | None = None  # where the robots left their certified joint ranges (joint_ranges.range_report)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready summary (``summary.json``)."""
        if "d" not in self._cache:
            d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if not f.name.startswith("_")}
            self._cache["d"] = {
                k: dataclasses.asdict(v) if dataclasses.is_dataclass(v) and not isinstance(v, type) else v
                for k, v in d.items()
            }
        return self._cache["d"]

    def with_record(self, record: dict[str, Any]) -> SimSummary:
        """This summary with ``record`` as its JSON form (what :meth:`to_dict`, ``summary["key"]`` and
        ``summary.json`` give): a record edited after the run, e.g. the reproduction's without its wall times.
        The fields keep the run's values."""
        return dataclasses.replace(self, _cache={"d": record})

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.to_dict().get(key, default)

    def keys(self):
        return self.to_dict().keys()

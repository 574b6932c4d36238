"""``export_controller``: a scenario's proposed controller as self-contained C, one directory per side.

Per side ``DIR/<side>/``: the sources of :mod:`.emit`, a shared library ``lib<prefix>.so`` built from them
(for :func:`~.binding.load`), and ``<prefix>.json`` (dimensions, the parameter layout, the status bits and
where every default came from).
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..io import OutputSet
from ..sim.resolve import ResolvedRun, resolve
from ..spec.scenario import Scenario
from .emit import INTEGRATORS, STRICT_FLAGS, emit_side, param_fields
from .law import law_functions

if TYPE_CHECKING:
    from ..codegen import ModelFunctions

log = logging.getLogger("cac_design")

SIDES = ("master", "slave")

#: the exported controller's status bits (the same numbers as in ``<prefix>.h``)
STATUS_BITS = {
    "NO_PACKET": 1,
    "DELAY_HIGH": 2,
    "RATE_HIGH": 4,
    "FALLBACK": 8,
    "TORQUE_LIMIT": 16,
    "TIMING": 32,
    "NONFINITE": 64,
    "P_FLOOR": 128,
}

#: the guard's defaults (documented in the header): release below 90 % of the bounds after 0.2 s inside them;
#: the delay rate is the slope t_send against arrival time, filtered with a 20 ms time constant
GUARD_DEFAULTS = {"release_fraction": 0.9, "dwell": 0.2, "rate_time_constant": 0.02}

#: the integrator of the adaptation that the export uses by default (see docs: chosen by measured accuracy)
DEFAULT_INTEGRATOR = "implicit"

#: export rates accepted (Hz): from LeRobot's loops to haptic devices
MIN_RATE, MAX_RATE = 1.0, 1.0e5


def _resolved(scenario: Scenario | ResolvedRun | str | os.PathLike) -> ResolvedRun:
    if isinstance(scenario, ResolvedRun):
        return scenario
    if not isinstance(scenario, Scenario):
        from ..spec.scenario import PRESETS, get_scenario, load_scenario

        if isinstance(scenario, str) and scenario in PRESETS:
            return resolve(get_scenario(scenario))
        path = Path(str(scenario))
        if not path.is_file():
            raise InputError("scenario", str(scenario), f"is neither a preset ({', '.join(PRESETS)}) nor a file")
        return resolve(load_scenario(path), base_dir=path.resolve().parent)
    return resolve(scenario)


def _efforts(mf: ModelFunctions) -> list[float]:
    """The joints' effort limits of the robot description (infinite where none is given)."""
    bodies = ((mf.meta or {}).get("spec") or {}).get("bodies") or []
    out = [math.inf] * mf.dof
    for k, b in enumerate(bodies[: mf.dof]):
        e = (b.get("joint") or {}).get("effort")
        if e is not None and e > 0:
            out[k] = float(e)
    return out


def side_values(r: ResolvedRun, side: str, rate: float, integrator: str = DEFAULT_INTEGRATOR) -> dict:
    """Every default of ``<prefix>_params`` for one side of a resolved scenario."""
    i = SIDES.index(side)
    mf = r.models[i]
    g = getattr(r.scenario.cac, side)
    ini = r.scenario.initial
    # the master receives the slave's signals with the slave's delay T_s, and vice versa
    b = r.bounds[1 - i]
    n, p = mf.dof, mf.n_params

    def vec(v: float | tuple[float, ...], m: int) -> list[float]:
        return [float(v)] * m if not isinstance(v, tuple) else [float(x) for x in v] * (m if len(v) == 1 else 1)

    return {
        "K": vec(g.K, n),
        "lambda": g.lam,
        "Gamma": vec(g.Gamma, p),
        "delta": g.delta,
        "alpha": g.alpha,
        "mu0": g.mu0,
        "kappa0": g.kappa0,
        "P0": vec(g.P0, p),
        "filter_pole": r.scenario.cac.filter_pole,
        "theta_hat0": list(ini.theta_hat_m if i == 0 else ini.theta_hat_s),
        "h": float(b.h_global),
        "d": float(b.d_global),
        "h_tolerance": 1.0 / rate,
        **GUARD_DEFAULTS,
        "dt_nominal": 1.0 / rate,
        "dt_max": 10.0 / rate,
        "integrator": INTEGRATORS[integrator],
        "effort": _efforts(mf),
        "rate": rate,
    }


def sampling_rate_floor(mf: ModelFunctions, K: ArrayLike, q0: ArrayLike) -> float:
    """The rate (Hz) below which the held damping torque −K q̇ alone destabilises the sampled loop at q(0).

    With τ = −K q̇ held over a period Δt, q̇ is multiplied by I − Δt M(q)⁻¹K per period: stable only if
    Δt λ_max(M⁻¹K) < 2, i.e. a rate above λ_max(M(q₀)⁻¹K)/2.  A necessary condition (the rest of the law and
    other configurations can only ask for more), not a certificate.
    """
    M = np.asarray(mf.M(np.asarray(q0, float)), float)
    Kd = np.diag(np.broadcast_to(np.asarray(K, float), (mf.dof,)))
    return float(np.max(np.linalg.eigvals(np.linalg.solve(M, Kd)).real) / 2.0)


def _build_shared(sources: Iterable[Path], so: Path) -> None:
    from ..codegen.compiler import compile_shared

    compile_shared([(list(sources), so, "-O2")])


def _export_side(r: ResolvedRun, side: str, rate: float, where: Path, integrator: str) -> Path:
    i = SIDES.index(side)
    mf = r.models[i]
    prefix = f"cac_{side}"
    cac = r.scenario.cac
    law = law_functions(mf, variant=cac.variant, prediction=cac.prediction, name=prefix)
    values = side_values(r, side, rate, integrator)
    where.mkdir(parents=True, exist_ok=True)
    src = emit_side(law, prefix=prefix, values=values, where=where)
    so = where / f"lib{prefix}.so"
    _build_shared(src.sources, so)
    ini = r.scenario.initial
    floor = sampling_rate_floor(mf, values["K"], ini.qm if i == 0 else ini.qs)
    if rate < floor:
        log.warning(
            "%s: %g Hz is below %.4g Hz, where the held damping torque -K dq alone destabilises the sampled "
            "loop at q(0) (K / lambda_min(M)); raise the rate or lower K",
            side,
            rate,
            floor,
        )
    meta = {
        "prefix": prefix,
        "side": side,
        "n": mf.dof,
        "p": mf.n_params,
        "rate": rate,
        "variant": cac.variant,
        "prediction": cac.prediction,
        "norm": cac.norm,
        "robot": mf.name,
        "theta_names": list(mf.theta_names),
        "joint_names": list(mf.joint_names),
        "params": [[name, m] for name, m, _ in param_fields(mf.dof, mf.n_params)],
        "defaults": dict(values),
        "status_bits": STATUS_BITS,
        "integrators": INTEGRATORS,
        "library": so.name,
        "strict_flags": list(STRICT_FLAGS),
        "scenario": r.scenario.name,
        "sampling_rate_floor_hz": floor,
        "sampling_rate_floor": "lambda_max(M(q0)^-1 K) / 2: below it the held damping torque alone is unstable",
        "bounds_source": f"the {'slave' if i == 0 else 'master'} channel's delay profile "
        f"(h_global, d_global over all t)",
    }
    (where / f"{prefix}.json").write_text(json.dumps(meta, indent=2) + "\n")
    return where


def export_controller(
    scenario: Scenario | ResolvedRun | str | os.PathLike,
    *,
    side: str = "both",
    rate: float = 1000.0,
    out: str | os.PathLike = "export",
    force: bool = False,
    integrator: str = DEFAULT_INTEGRATOR,
) -> dict[str, Path]:
    """Export the scenario's proposed controller as C99 sources and a shared library, per side.

    Parameters
    ----------
    scenario
        A :class:`~cac_design.spec.scenario.Scenario`, a preset name or a scenario TOML file (or a resolved run).
    side
        ``"master"``, ``"slave"`` or ``"both"``.
    rate
        The control rate (Hz): the nominal period, the guard's delay tolerance (one period of the sender's
        packets) and the example loop's rate.
    out
        Output directory; ``out/master`` and/or ``out/slave`` are written (refused if they hold files, unless
        ``force``).
    integrator
        ``"implicit"`` (the stiff pair (θ̂, z) by a linearly implicit Euler step, the rest by forward Euler) or
        ``"euler"`` (forward Euler throughout); a run-time parameter.

    Returns
    -------
    dict
        ``{side: directory}``.

    Notes
    -----
    The law is eqs. (taum)/(taus), (updatelaw_m), (updatelaw_z), (update_P), (update_lambda) with the scenario's
    variant and prediction (see :mod:`.law`); only the proposed controller is exported.
    """
    if side not in ("master", "slave", "both"):
        raise InputError("side", side, "must be 'master', 'slave' or 'both'")
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and MIN_RATE <= rate <= MAX_RATE):
        raise InputError("rate", rate, f"must be a number of Hz in [{MIN_RATE:g}, {MAX_RATE:g}]")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, f"must be one of {', '.join(INTEGRATORS)}")
    r = _resolved(scenario)
    if r.scenario.controller != "cac":
        raise InputError(
            "scenario.controller", r.scenario.controller, "only the proposed controller ('cac') is exported"
        )
    if r.scenario.cac.norm != "spectral":
        raise InputError(
            "scenario.cac.norm",
            r.scenario.cac.norm,
            "the exported controller implements the spectral norm of eq. (update_lambda) only",
        )
    from ..codegen.compiler import have_compiler

    if not have_compiler():
        raise InputError("compiler", None, "no C compiler found (set CC or install gcc)")
    sides = SIDES if side == "both" else (side,)
    with OutputSet(out, list(sides), force) as oset:

        def write(stage: Path) -> list[Path]:
            return [_export_side(r, s, float(rate), stage / s, integrator) for s in sides]

        dirs = oset.commit(write)
    return dict(zip(sides, [Path(d) for d in dirs]))

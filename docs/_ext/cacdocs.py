"""Pages of the documentation generated from the code that holds their content.

* ``_generated/limits.md``: the limits table, from :data:`cac_design.limits.LIMITS`;
* ``_generated/scenario-fields.md``: every field of a scenario file with its default (from the dataclasses of
  :mod:`cac_design.spec.scenario`), its unit (:data:`UNITS` below) and its reason (the field's
  ``metadata["reason"]`` where the code gives one, else :data:`MEANING` below).

The build fails (a warning, and the build runs with warnings as errors) when a scenario field has no unit or no
reason here or in the code, or when this file names a field the code does not have: a new field cannot go
undocumented, and a removed one cannot linger.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

#: the unit of every scenario field ("–" for a name, a flag or a dimensionless number), keyed by the field's
#: name inside its section (``cac.master.K`` and ``cac.slave.K`` share ``cac.*.K``)
UNITS: dict[str, str] = {
    "name": "–",
    "description": "–",
    "master": "–",
    "slave": "–",
    "horizon": "s",
    "controller": "–",
    "force_scale": "–",
    "delay_*.kind": "–",
    "delay_*.offset": "s",
    "delay_*.amplitudes": "s",
    "delay_*.frequencies": "rad/s",
    "delay_*.phases": "rad",
    "delay_*.value": "s",
    "delay_*.file": "path",
    "operator.kind": "–",
    "operator.amplitude": "N",
    "operator.onset": "s",
    "operator.duration": "s",
    "operator.direction": "– (unit vector in task space)",
    "operator.frequency": "rad/s",
    "operator.phase": "rad",
    "operator.rise_time": "s",
    "operator.file": "path",
    "environment.kind": "–",
    "environment.position": "m",
    "environment.stiffness": "N/m",
    "environment.axis": "–",
    "environment.normal": "– (vector in task space)",
    "initial.qm": "rad (m for a prismatic joint)",
    "initial.dqm": "rad/s",
    "initial.qs": "rad (m for a prismatic joint)",
    "initial.dqs": "rad/s",
    "initial.theta_hat_m": "units of θ",
    "initial.theta_hat_s": "units of θ",
    "initial.theta_hat_factor": "–",
    "initial.history": "–",
    "plant.theta_master": "units of θ",
    "plant.theta_slave": "units of θ",
    "cac.variant": "–",
    "cac.prediction": "–",
    "cac.norm": "–",
    "cac.filter_pole": "1/s",
    "cac.*.K": "N m s/rad",
    "cac.*.lam": "1/s",
    "cac.*.Gamma": "–",
    "cac.*.delta": "–",
    "cac.*.alpha": "–",
    "cac.*.mu0": "1/s",
    "cac.*.kappa0": "–",
    "cac.*.P0": "–",
    "baseline.*.K": "N m s/rad",
    "baseline.*.lam": "1/s",
    "baseline.*.Gamma": "–",
    "integrator.method": "–",
    "integrator.rtol": "–",
    "integrator.atol": "state units",
    "integrator.h0": "s",
    "integrator.hmax": "s",
    "integrator.max_steps": "steps",
    "integrator.compile": "–",
    "output.dt": "s",
    "output.metrics_dt": "s",
    "output.convergence_threshold": "–",
    "output.figures": "–",
    "actuators.saturate": "–",
    "actuators.effort_master": "N m (N for a prismatic joint)",
    "actuators.effort_slave": "N m (N for a prismatic joint)",
}

#: what a field means, for the fields whose default is structural rather than a choice the paper leaves open
#: (those carry their reason in the code)
MEANING: dict[str, str] = {
    "name": "the scenario's name in reports and summaries",
    "description": "free text shown in reports",
    "master": "a built-in robot, a robot file (relative to the scenario file) or the robot inline as a table; "
    "default: the paper's master",
    "slave": "as `master`; default: the paper's slave",
    "controller": "`cac` (the proposed controller) or `baseline` (the comparison's reconstruction)",
    "delay_*.kind": "`sinusoids` T = offset + Σ a sin(ω t + φ), `constant` T = value, `recorded` a CSV of (t, T)",
    "delay_*.offset": "mean delay of a `sinusoids` profile; the default profile is the paper's (Section Simulations)",
    "delay_*.amplitudes": "a_k of a `sinusoids` profile (the paper's, for the default)",
    "delay_*.frequencies": "ω_k of a `sinusoids` profile, as many as amplitudes",
    "delay_*.phases": "φ_k of a `sinusoids` profile (empty: zeros)",
    "delay_*.value": "the delay of a `constant` profile",
    "delay_*.file": "CSV of (t, T) of a `recorded` profile, relative to the scenario file (see the how-to on traces)",
    "operator.frequency": "ω of a `sine` force",
    "operator.phase": "φ of a `sine` force",
    "operator.rise_time": "rise of a `ramp` force",
    "operator.file": "CSV of (t, F) of a `recorded` force",
    "environment.kind": "`free` motion (Scenario A) or a `wall` (Scenario B)",
    "environment.axis": "the wall's normal as an axis of the task space, unless `normal` is given",
    "environment.normal": "the wall's normal vector (empty: `axis`)",
    "initial.qm": "q_m(0); empty: 0 (the paper's zero initial conditions), moved into the joint limits",
    "initial.dqm": "q̇_m(0); must be 0 (the `rest` history and the Remark's filter assume it)",
    "initial.qs": "q_s(0); empty: as `qm`",
    "initial.dqs": "q̇_s(0); must be 0",
    "initial.theta_hat_m": "θ̂_m(0); empty: `theta_hat_factor` · θ of the model",
    "initial.theta_hat_s": "θ̂_s(0); empty: `theta_hat_factor` · θ of the model",
    "initial.theta_hat_factor": "θ̂(0) as a multiple of the model's θ where not given (0: no prior knowledge)",
    "plant.theta_master": "the true master's θ when it differs from the model's (model error); empty: the model's",
    "plant.theta_slave": "the true slave's θ; empty: the model's",
    "integrator.h0": "the first step",
    "integrator.max_steps": "the integrator stops (and reports it) after this many steps",
    "output.figures": "write the preview figures of `simulate --out`",
    "actuators.effort_master": "|τ| limits of the master's joints; empty: the robot description's (URDF/DH effort)",
    "actuators.effort_slave": "|τ| limits of the slave's joints; empty: the robot description's",
}


def _pattern(key: str) -> str:
    """``cac.master.K`` -> ``cac.*.K``; ``delay_slave.kind`` -> ``delay_*.kind``."""
    parts = key.split(".")
    if parts[0] in ("delay_master", "delay_slave"):
        parts[0] = "delay_*"
    if len(parts) == 3 and parts[1] in ("master", "slave"):
        parts[1] = "*"
    return ".".join(parts)


def scenario_fields() -> list[dict]:
    """Every leaf field of the default :class:`~cac_design.spec.scenario.Scenario`: key, default, unit, reason."""
    from cac_design.spec.scenario import Scenario

    rows: list[dict] = []

    def walk(obj, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            key, value = f"{prefix}{f.name}", getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value, key + ".")
                continue
            pat = _pattern(key)
            rows.append(
                {
                    "key": key,
                    "pattern": pat,
                    "default": value,
                    "unit": UNITS.get(pat),
                    "reason": f.metadata.get("reason") or MEANING.get(pat),
                    "open": "reason" in f.metadata,
                }
            )

    walk(Scenario(), "")
    return rows


def problems() -> list[str]:
    """Fields without a unit or a reason, and names in :data:`UNITS`/:data:`MEANING` that are no field."""
    rows = scenario_fields()
    out = [f"scenario field {r['key']}: no unit in docs/_ext/cacdocs.py UNITS" for r in rows if r["unit"] is None]
    out += [f"scenario field {r['key']}: no reason in the code nor in MEANING" for r in rows if not r["reason"]]
    known = {r["pattern"] for r in rows}
    out += [f"UNITS names {k}, which is no scenario field" for k in UNITS if k not in known]
    out += [f"MEANING names {k}, which is no scenario field" for k in MEANING if k not in known]
    return out


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def scenario_fields_table() -> str:
    """The Markdown table of every scenario field."""
    lines = ["| key | default | unit | reason |", "|---|---|---|---|"]
    for r in scenario_fields():
        reason = r["reason"] or ""
        lines.append(f"| `{r['key']}` | `{_cell(_toml(r['default']))}` | {_cell(r['unit'] or '')} | {_cell(reason)} |")
    return "\n".join(lines) + "\n"


def _limit_value(v) -> str:
    return (f"{v:_}" if v >= 1000 else str(v)) if isinstance(v, int) else f"{v:g}"


def limits_table() -> str:
    """The Markdown table of :data:`cac_design.limits.LIMITS`, in its order."""
    from cac_design.limits import LIMITS

    lines = ["| limit | value | what it bounds |", "|---|---|---|"]
    for name, value, what in LIMITS:
        lines.append(f"| `{name}` | `{_limit_value(value)}` | {_cell(what)} |")
    return "\n".join(lines) + "\n"


#: modules documented whole in the API reference, after the package face
API_MODULES = ("cac_design.analysis", "cac_design.study", "cac_design.deploy", "cac_design.errors", "cac_design.limits")


def _autodoc_entries(module, names) -> list[str]:
    import inspect

    out = [f".. currentmodule:: {module.__name__}", ""]
    for name in names:
        obj = getattr(module, name)
        kind = "autoclass" if inspect.isclass(obj) else "autofunction" if callable(obj) else "autodata"
        out += [f".. {kind}:: {name}", ""]
    return out


def api_page() -> str:
    """The API reference: every name of ``cac_design.__all__``, then those of :data:`API_MODULES` (each module's
    ``__all__``; the packages load their names lazily, so they are listed one by one)."""
    import importlib

    import cac_design

    head = "The package face (``import cac_design as cd``)"
    out = [head, "-" * len(head), ""]
    out += _autodoc_entries(cac_design, sorted(n for n in cac_design.__all__ if not n.startswith("__")))
    face = [getattr(cac_design, n) for n in cac_design.__all__ if not n.startswith("__")]
    for modname in API_MODULES:
        mod = importlib.import_module(modname)
        public = getattr(mod, "__all__", None) or [
            n for n, v in vars(mod).items() if not n.startswith("_") and getattr(v, "__module__", None) == modname
        ]
        names = [n for n in public if not (modname == "cac_design.limits" and n.isupper())]
        names = [
            n for n in names if not any(getattr(mod, n) is f for f in face)
        ]  # documented once, on the package face
        head = f"``{modname}``"
        out += [head, "-" * len(head), "", (mod.__doc__ or "").strip().split("\n\n")[0], ""]
        out += _autodoc_entries(mod, names)
    return "\n".join(out)


def write_generated(srcdir: Path) -> list[str]:
    """Write the generated pages under ``srcdir/_generated``; return the problems found."""
    out = srcdir / "_generated"
    out.mkdir(exist_ok=True)
    for name, text in (
        ("limits.md", limits_table()),
        ("scenario-fields.md", scenario_fields_table()),
        ("api.rst", api_page()),
    ):
        path = out / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:  # unchanged files keep their mtime
            path.write_text(text, encoding="utf-8")
    return problems()


def _literal_tables(app, what, name, obj, options, lines) -> None:
    """A docstring table docutils cannot parse (text in a column margin) is shown as preformatted text.

    Only the docstrings named in :data:`PREFORMATTED_TABLES`; each is a table to be widened in its module.
    """
    if name not in PREFORMATTED_TABLES:
        return
    borders = [k for k, ln in enumerate(lines) if re.fullmatch(r"\s*=+(\s+=+)+\s*", ln)]
    if not borders:
        return
    first, last = borders[0], borders[-1]
    lines[first : last + 1] = ["::", ""] + ["    " + ln for ln in lines[first : last + 1]] + [""]


#: docstrings whose simple table does not parse (a cell wider than its column): shown preformatted
PREFORMATTED_TABLES = {"cac_design.ModelFunctions"}


def _on_builder_inited(app) -> None:
    from sphinx.util import logging

    log = logging.getLogger(__name__)
    for p in write_generated(Path(app.srcdir)):
        log.warning(p)


def setup(app):
    app.connect("builder-inited", _on_builder_inited)
    app.connect("autodoc-process-docstring", _literal_tables)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

"""cac-design: composite adaptive bilateral teleoperation, derived, analysed and simulated.

The workflow, from one import (``import cac_design as cd``; every name loads lazily, so importing the
package loads neither SymPy nor cvxpy nor matplotlib)::

    master = cd.build_model("paper-master")          # or a TOML spec, or cd.RobotSpec(...) built in code
    sc = cd.scenario("A")                            # a preset, a scenario file, or cd.Scenario(...) in code
    lmi = cd.check_lmi(cd.lmi_inputs(sc))            # the Theorem/Proposition LMI at the scenario's gains and delays
    margin = cd.delay_margin(cd.lmi_inputs(sc))      # the largest delay bound those gains tolerate
    run = cd.simulate(sc)                            # the delayed loop: run.t, run.data, run.column("qm1"), run.summary

Robots: :func:`build_model` (→ :class:`ModelFunctions`: numpy-friendly ``M(q)``, ``C(q, dq)``, ``G(q)``,
``J(q)``, ``Yo(q, dq, ddq)`` …), :func:`derive` (the SymPy derivation), :class:`RobotSpec`,
:class:`LinkSpec`, :func:`load_robot`.  Scenarios: :func:`scenario`, :class:`Scenario`,
:func:`load_scenario`, :func:`scenario_to_toml`.  Stability: :func:`lmi_inputs`, :func:`check_lmi`,
:func:`delay_margin`, :class:`LmiInputs`, :class:`LmiResult`.  Simulation: :func:`simulate`,
:func:`write_run`, :class:`SimResult`, :class:`SimStatus`.  Studies (Monte-Carlo, worst cases, maps; on Dask
through :mod:`cac_design.study`): :func:`run_batch`, :func:`worst_case_delays`, :func:`stability_map`.
Gain design (CMA-ES through the delayed loop, certified, within the effort limits; :mod:`cac_design.design`):
:func:`design_gains`.
Documents: :func:`reproduce_paper`, :func:`animate`.
Errors: :class:`InputError` (bad input, naming the field), :class:`SolverError`.

Everything else (``cac_design.sim.blocks``, ``cac_design.codegen.cache`` …) is internal: it may change
between releases.
"""

from __future__ import annotations

from ._lazy import attach as _attach
from ._version import __version__ as __version__

# the document writers of the results (DesignResult.write, WorstCaseResult.write, StabilityMap.write): the
# reporting layer registers them with cac_design.study.writers on this import, so that the lower layers write
# through them without importing reporting (registration is light: the writers' modules load on first use)
from .reporting import writers as _writers

#: public name -> (module, attribute)
_FACE = {
    "build_model": ("cac_design.codegen", "build_model"),
    "ModelFunctions": ("cac_design.codegen", "ModelFunctions"),
    "certify_bounds": ("cac_design.codegen", "certify_bounds"),
    "derive": ("cac_design.symbolic.model", "derive"),
    "RobotSpec": ("cac_design.spec.robot", "RobotSpec"),
    "LinkSpec": ("cac_design.spec.robot", "LinkSpec"),
    "load_robot": ("cac_design.spec.robot", "load_robot"),
    "scenario": ("cac_design.api", "scenario"),
    "Scenario": ("cac_design.spec.scenario", "Scenario"),
    "load_scenario": ("cac_design.spec.scenario", "load_scenario"),
    "scenario_to_toml": ("cac_design.spec.scenario", "scenario_to_toml"),
    "lmi_inputs": ("cac_design.analysis.resolve", "lmi_inputs_for"),
    "LmiInputs": ("cac_design.analysis.lmi_inputs", "LmiInputs"),
    "check_lmi": ("cac_design.analysis.lmi", "check_lmi"),
    "LmiResult": ("cac_design.analysis.lmi", "LmiResult"),
    "delay_margin": ("cac_design.analysis.margin", "delay_margin"),
    "simulate": ("cac_design.sim.run", "simulate"),
    "SimResult": ("cac_design.sim.run", "SimResult"),
    "SimStatus": ("cac_design.sim.solver", "SimStatus"),
    "scenario_from_robots": ("cac_design.sim.template", "scenario_from_robots"),
    "write_run": ("cac_design.api", "write_run"),
    "reproduce_paper": ("cac_design.reproduce", "reproduce"),
    "animate": ("cac_design.reporting.animation", "animate"),
    # studies over many runs (cac_design.study): batches, worst-case delays, certified-versus-observed maps
    "run_batch": ("cac_design.study.batch", "run_batch"),
    "worst_case_delays": ("cac_design.study.worstcase", "worst_case_delays"),
    "stability_map": ("cac_design.study.stabmap", "stability_map"),
    # validation on an independent physics engine (MuJoCo; the "mujoco" extra)
    "validate_mujoco": ("cac_design.validate.run", "validate_mujoco"),
    # gain design (cac_design.design): CMA-ES through the delayed loop, certified, within the effort limits
    "design_gains": ("cac_design.design.run", "design_gains"),
    "InputError": ("cac_design.errors", "InputError"),
    "SolverError": ("cac_design.errors", "SolverError"),
}

__getattr__, __dir__, __all__ = _attach(
    __name__,
    {name: f"{mod}:{attr}" for name, (mod, attr) in _FACE.items()},
    extra=("__version__",),
    # the exported controllers: cd.deploy.export_controller, cd.deploy.load, cd.deploy.sampled_loop
    submodules=("deploy",),
)
del _attach, _writers

"""cac-design: composite adaptive bilateral teleoperation, derived, analysed and simulated.

Public API (stable):

- :mod:`cac_design.spec` — robot descriptions (:class:`RobotSpec`) and presets;
- :mod:`cac_design.symbolic` — SymPy derivation (:func:`derive`) into a :class:`DerivedModel`;
- :mod:`cac_design.codegen` — CasADi Functions (:func:`build_model`) into a :class:`ModelFunctions`;
- :mod:`cac_design.analysis` — the LMI conditions of the paper's Theorem and Proposition;
- :mod:`cac_design.sim` — the delayed master–slave loop;
- :mod:`cac_design.reporting` — Markdown/LaTeX reports.
"""

__version__ = "0.1.0"

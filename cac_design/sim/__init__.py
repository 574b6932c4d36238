"""The delayed master–slave loop: delays, operator and wall, the two controllers, the RODAS4 engine.

Public API: :func:`simulate` (scenario → :class:`SimResult`), :func:`write_outputs`,
:class:`SimStatus`.  This package never imports SymPy: it consumes
:class:`~cac_design.codegen.ModelFunctions`.
"""

from .engine import SimStatus
from .output import write_outputs
from .run import SimResult, simulate

__all__ = ["simulate", "write_outputs", "SimResult", "SimStatus"]

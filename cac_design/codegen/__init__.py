"""Code generation: CasADi Functions (and compiled C) from the symbolic derivation.

:func:`build_model` is the entry point; a cache hit needs neither SymPy nor a compiler.
"""

from .bounds import certify_bounds
from .build import build_model, cache_key, cache_root
from .functions import ModelFunctions

__all__ = ["build_model", "cache_key", "cache_root", "certify_bounds", "ModelFunctions"]

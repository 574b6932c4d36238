"""SymPy expressions as NumPy functions, without the cost of ``lambdify(..., "numpy")``'s first call.

``sympy.lambdify(args, expr, "numpy")`` builds its namespace with ``from numpy import *``, which in NumPy 2
loads the lazily imported submodules listed in ``numpy.__all__`` (``f2py``, ``testing``, …): a few tenths of a
second on the first derivation of a process, that is on every cold ``simulate``.  :func:`numpy_function` prints
the same code with the same printer (:class:`sympy.printing.numpy.NumPyPrinter`, lambdify's settings for
``"numpy"``) and runs it in a namespace of NumPy's already loaded names, so the function and its values are
those of ``lambdify(..., "numpy")``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import sympy as sp

_NAMESPACE: dict[str, Any] | None = None


def _namespace() -> dict[str, Any]:
    """NumPy's and numpy.linalg's loaded public names, with lambdify's NumPy defaults and translations."""
    global _NAMESPACE
    if _NAMESPACE is None:
        ns = {k: v for k, v in vars(np).items() if not k.startswith("_")}
        ns.update({k: v for k, v in vars(np.linalg).items() if not k.startswith("_")})
        ns.update(I=1j, Heaviside=np.heaviside)  # sympy.utilities.lambdify's NUMPY_DEFAULT, NUMPY_TRANSLATIONS
        _NAMESPACE = ns
    return _NAMESPACE


def numpy_function(args, expr) -> Callable:
    """``sympy.lambdify(args, expr, modules="numpy")``, printed alike, without importing NumPy's lazy submodules.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> float(numpy_function([x], sp.sin(x) ** 2 + sp.Rational(1, 3))(0.5)) == float(
    ...     sp.lambdify([x], sp.sin(x) ** 2 + sp.Rational(1, 3), "numpy")(0.5))
    True
    """
    from sympy.printing.numpy import NumPyPrinter

    printer = NumPyPrinter(
        {"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True, "user_functions": {}}
    )
    return sp.lambdify(args, expr, modules=[dict(_namespace())], printer=printer)

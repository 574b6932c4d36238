"""The one lazy loader of the package's faces (PEP 562).

A package ``__init__`` that wants its public names loaded on first use declares them and calls :func:`attach`::

    from .._lazy import attach

    __getattr__, __dir__, __all__ = attach(__name__, {"simulate": ".run", "SimResult": ".run"})

Each name maps to the module that defines it (relative to the package, or absolute), optionally as
``"module:attribute"`` when the public name differs from the attribute, or ``"module:"`` for the module itself. Importing the package then loads none of
those modules; ``dir()`` and ``__all__`` list exactly the declared names (and the package's own public globals), not
the loader's helpers.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def attach(
    package: str, names: Mapping[str, str], extra: tuple[str, ...] = (), submodules: tuple[str, ...] = ()
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package`` with the lazily loaded ``names``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : mapping
        Public name → ``"module"``, ``"module:attribute"`` or ``"module:"`` (the module itself); a leading dot:
        relative to ``package``.
    extra : tuple of str
        Further public names the package defines itself (e.g. ``"__version__"``), listed in ``__all__``.
    submodules : tuple of str
        Sub-packages reachable as attributes (``cd.deploy``), loaded on first use and listed by ``dir()`` but not
        in ``__all__`` (a star-import does not load them).
    """
    table = dict(names) | {name: f"{package}.{name}:" for name in submodules}
    public = sorted(set(names) | set(extra))
    listed = sorted(set(public) | set(submodules))

    def __getattr__(name: str) -> Any:
        target = table.get(name)
        if target is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, sep, attr = target.partition(":")
        loaded = importlib.import_module(module, package) if module.startswith(".") else importlib.import_module(module)
        value = loaded if sep and not attr else getattr(loaded, attr or name)
        setattr(sys.modules[package], name, value)  # later look-ups skip the loader
        return value

    def __dir__() -> list[str]:
        return list(listed)

    return __getattr__, __dir__, public

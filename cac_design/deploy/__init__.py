"""Deploy: the proposed controller as self-contained C99 for either side, its binding, and the sampled-data loop.

Public API: :func:`export_controller` (scenario → ``DIR/master``, ``DIR/slave``), :func:`load` (an exported side →
:class:`Controller`, ctypes), :func:`sampled_loop` (exported controllers at their rate against the simulator's
plant and delays), :data:`STATUS_BITS`.
"""

__all__ = ["export_controller", "load", "Controller", "sampled_loop", "SampledResult", "STATUS_BITS"]


def __getattr__(name):  # lazy: importing the package must not load CasADi
    if name in ("export_controller", "STATUS_BITS"):
        from . import export

        return getattr(export, name)
    if name in ("load", "Controller"):
        from . import binding

        return getattr(binding, name)
    if name in ("sampled_loop", "SampledResult"):
        from . import sampled

        return getattr(sampled, name)
    raise AttributeError(name)

"""Deploy: the proposed controller as self-contained C99 for either side, its binding, and the sampled-data loop.

Public API: :func:`export_controller` (scenario → ``DIR/master``, ``DIR/slave``), :func:`load` (an exported side →
:class:`Controller`, ctypes), :func:`sampled_loop` (exported controllers at their rate against the simulator's
plant and delays), :data:`STATUS_BITS`.
"""

from .._lazy import attach as _attach

# lazy: importing the package must not load CasADi
__getattr__, __dir__, __all__ = _attach(
    __name__,
    {
        "export_controller": ".export",
        "STATUS_BITS": ".export",
        "load": ".binding",
        "Controller": ".binding",
        "sampled_loop": ".sampled",
        "SampledResult": ".sampled",
    },
)
del _attach

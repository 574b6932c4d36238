"""The integrator as an object: :class:`Rosenbrock` integrates a :class:`~.system.DelaySystem` into a :class:`Solution`.

The method (default RODAS4), the step-size controller's constants, the tolerances and the backend
are the solver's; the problem is the system's.  ``backend="compiled"`` runs the C engine
(:mod:`.engine_c`), ``"python"`` the reference engine (:mod:`.engine_py`); both implement the same
algorithm and are tested against each other.
"""

from __future__ import annotations

import enum
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .history import DenseHistory
from .system import DelaySystem

if TYPE_CHECKING:
    import casadi as ca

    from ..spec.signals import PiecewiseSignal
    from .system import Channel, Slot
from .tableau import RODAS4, RosenbrockTableau, StepControl


class SimStatus(enum.Enum):
    """Outcome of an integration (and of a simulation run): ``OK`` or ``FAILED`` (the run keeps what it computed).

    Examples
    --------
    >>> from cac_design.sim.solver import SimStatus
    >>> SimStatus("ok") is SimStatus.OK, SimStatus.FAILED.value
    (True, 'failed')
    """

    OK = "ok"
    FAILED = "failed"


#: engine status codes and what they mean
FAILURES = {2: "max_steps", 3: "delay_iteration", 4: "nonfinite", 5: "underflow", 6: "blowup", 7: "kernel", 8: "memory"}


@dataclass(frozen=True, kw_only=True, eq=False)
class Solution:
    """What an integration produced: the blocks' dense histories, events, statistics and the outcome.

    ``failure`` is None or ``(kind, t, h, state index)`` with kind in :data:`FAILURES`' values; a failed
    integration keeps everything it computed up to ``t_final``.
    """

    status: SimStatus
    failure: tuple | None
    t_final: float
    histories: tuple[DenseHistory, ...]
    events: tuple[tuple[float, int, int], ...]
    stats: dict
    wall_time: float
    backend: str

    def evaluate(self, t: ArrayLike, block: int = 0, idx: ArrayLike | None = None) -> np.ndarray:
        """States of a block on the times ``t`` from its dense history."""
        return self.histories[block].evaluate(t, idx)


@dataclass(frozen=True, kw_only=True)
class Rosenbrock:
    """Adaptive (or fixed-step) Rosenbrock integration of delayed block systems.

    Parameters
    ----------
    rtol, atol
        Tolerances of the embedded error estimate (accept when the RMS of the scaled error ≤ 1).
    h0, hmax
        First and largest step.
    max_steps
        Accepted steps before the run stops as a failure.
    fixed_step
        Take every step of size ``h0`` without error control (for order tests).
    backend
        ``"compiled"`` or ``"python"``.
    tableau, control
        The method (:data:`~.tableau.RODAS4`) and the controller's constants (:class:`~.tableau.StepControl`).

    Examples
    --------
    Robertson's stiff chemical kinetics (Hairer & Wanner II, §IV.1) as a one-block system:

    >>> import casadi as ca
    >>> from cac_design.sim.solver import Rosenbrock, ode_system
    >>> y = ca.SX.sym("y", 3)
    >>> f = ca.vertcat(-0.04 * y[0] + 1e4 * y[1] * y[2], 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2,
    ...                3e7 * y[1] ** 2)
    >>> sol = Rosenbrock(rtol=1e-8, atol=1e-12, backend="python").integrate(ode_system(y, f, [1, 0, 0]), 40.0)
    >>> [round(v, 6) for v in sol.evaluate([40.0])[0]]
    [0.715827, 9.2e-05, 0.284081]
    """

    rtol: float = 1e-6
    atol: float = 1e-8
    h0: float = 1e-4
    hmax: float = np.inf
    max_steps: int = 500_000
    fixed_step: bool = False
    backend: str = "compiled"
    tableau: RosenbrockTableau = field(default=RODAS4)
    control: StepControl = field(default_factory=StepControl)

    def engine(
        self, system: DelaySystem, t_end: float, cache_dir: str | os.PathLike | None = None
    ) -> Any:  # a CEngine or a PyEngine (one run/history interface)
        kw: dict[str, Any] = dict(
            rtol=self.rtol,
            atol=self.atol,
            h0=self.h0,
            hmax=min(self.hmax, 1e300),
            t_end=t_end,
            max_steps=self.max_steps,
            fixed_step=self.fixed_step,
        )
        if self.backend == "compiled":
            from .engine_c import CEngine

            return CEngine(system, self.tableau, self.control, cache_dir=cache_dir, **kw)
        if self.backend == "python":
            from .engine_py import PyEngine

            return PyEngine(system, self.tableau, self.control, **kw)
        raise ValueError(f"backend: must be 'compiled' or 'python' (got {self.backend!r})")

    def integrate(
        self,
        system: DelaySystem,
        t_end: float,
        *,
        progress: Callable[[float], None] | None = None,
        progress_interval: float | None = None,
        cache_dir: str | os.PathLike | None = None,
    ) -> Solution:
        """Integrate ``system`` from its rest state at t = 0 to ``t_end``.

        ``progress(t)`` is called every ``progress_interval`` of simulated time (default t_end/100);
        the step sequence does not depend on it.
        """
        eng = self.engine(system, t_end, cache_dir)
        t0 = time.perf_counter()
        try:
            dt = progress_interval or t_end / 100.0
            stop = dt if progress is not None else np.inf
            while True:
                st = eng.run(stop)
                if st != 0:
                    break
                if progress is not None:
                    progress(min(stop, t_end))
                stop += dt
            wall = time.perf_counter() - t0
            if self.backend == "compiled":
                r = eng.report()
                rep = {f: getattr(r, f) for f, _ in r._fields_}
            else:
                rep = eng.report_dict()
            hist = []
            for i, b in enumerate(system.blocks):
                t, h, c = eng.history(i)
                hist.append(DenseHistory.from_arrays(b.x0, t, h, c))
            events = tuple(eng.events(rep["nev"]))
        finally:
            eng.close()
        failure = None
        if rep["status"] != 1:
            failure = (FAILURES.get(rep["status"], "unknown"), rep["fail_t"], rep["fail_h"], rep["fail_index"])
        stats = {
            k: int(rep[k])
            for k in ("steps", "rejected", "step_calls", "delay_iterations", "nonfinite_rejections", "aux_failures")
        }
        return Solution(
            status=SimStatus.OK if failure is None else SimStatus.FAILED,
            failure=failure,
            t_final=float(rep["t"]),
            histories=tuple(hist),
            events=events,
            stats=stats,
            wall_time=wall,
            backend=self.backend,
        )


def ode_system(
    x: ca.SX,
    xdot: ca.SX,
    x0: ArrayLike,
    *,
    name: str = "ode",
    compiled: bool | None = None,
    cache_dir: str | os.PathLike | None = None,
    u: ca.SX | None = None,
    channels: Sequence[Channel] = (),
    signals: Sequence[PiecewiseSignal] = (),
    slots: Sequence[Slot] = (),
) -> DelaySystem:
    """A one-block system from a CasADi SX right-hand side (for tests and small studies).

    ``u`` (optional SX inputs) with ``slots``/``channels``/``signals`` as in :mod:`.system` give delayed
    equations, e.g. x'(t) = −x(t − 1): ``u = x(t − T)`` through a channel from the block to itself.
    ``compiled`` None: compiled if a C compiler exists.
    """
    import casadi as ca

    from ..codegen.compiler import have_compiler
    from .blocks import BlockStructure, build_libraries
    from .system import BlockInstance

    if compiled is None:
        compiled = have_compiler()
    u = ca.SX(0, 1) if u is None else u
    bs = BlockStructure(
        key=("ode", name, str(xdot), str(x), str(u)),
        x=x,
        u=u,
        p=ca.SX(0, 1),
        aux=ca.SX(0, 1),
        xdot=xdot,
        ny=int(x.numel()),
        state_names=tuple(f"{name}{i + 1}" for i in range(int(x.numel()))),
    )
    (lib,) = build_libraries([(bs.key, lambda: bs, name)], compiled=compiled, cache_dir=cache_dir)
    blk = BlockInstance(name=name, lib=lib, par=np.zeros(0), x0=np.asarray(x0, float), slots=tuple(slots))
    return DelaySystem(blocks=(blk,), channels=tuple(channels), signals=tuple(signals))

"""Boxes of a branch and bound evaluated on worker processes, with the numbers of a serial run.

The boxes of one round are independent: each chunk of boxes is one call of a pure function of the search's
constant data (the trigonometric expansion, its layout, the arc hull) and the chunk's own arrays.  The constant
data is set before the workers fork (:class:`BoxPool`), so they inherit it instead of unpickling it per call; the
chunks are the serial run's, evaluated in order of submission and gathered in order, so the results are those of
the serial run, bit for bit (tested).  Chunks go out in waves of one per worker, and the time limit is checked
between waves, so a cap holds within one chunk's time.

The boxes are evaluated with one BLAS thread per process (:func:`one_blas_thread`; the parallelism is the
workers'): a box's products are small (5 × 5 times 5 × 47,250 for a UR5 hull box), and on them a threaded BLAS
spends its time waking and parking threads (measured: ``docs/explanation/bounds.md``).
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

#: the constant data of the search in progress, inherited by the forked workers
_SHARED: dict[str, Any] = {}


def _call(name: str, args: tuple) -> Any:
    return _SHARED["functions"][name](*_SHARED["constants"][name], *args)


def one_blas_thread():
    """A context that limits the BLAS (and OpenMP) pools of this process to one thread (a no-op without
    threadpoolctl); per box the results are the same either way (OpenBLAS splits a product over its output
    blocks, each summed in one thread's kernel)."""
    try:
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def _init_worker() -> None:
    one_blas_thread()  # kept for the worker's life (the call sets the limit; its context is never exited)


class BoxPool:
    """Evaluate chunks of boxes serially (``workers`` None or 1) or on ``workers`` forked processes.

    :meth:`bind` gives the functions (name → function) and the leading arguments every call of each takes (name →
    tuple); the workers fork at the first :meth:`run` after it, and inherit them.
    """

    def __init__(self, workers: int | None = None):
        self.workers = 1 if workers is None else int(workers)
        self.functions: dict[str, Callable] = {}
        self.constants: dict[str, tuple] = {}
        self._ex: ProcessPoolExecutor | None = None
        self._blas: Any = None

    def bind(self, functions: dict[str, Callable], constants: dict[str, tuple]) -> BoxPool:
        self.close()
        self.functions, self.constants = functions, constants
        return self

    def __enter__(self) -> BoxPool:
        self._blas = one_blas_thread()
        self._blas.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
        if self._blas is not None:
            self._blas.__exit__(None, None, None)
            self._blas = None

    def close(self) -> None:
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=True)
            self._ex = None
            _SHARED.clear()

    def _executor(self) -> ProcessPoolExecutor | None:
        if self._ex is None and self.workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            _SHARED.clear()
            _SHARED.update(functions=self.functions, constants=self.constants)
            self._ex = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("fork"), initializer=_init_worker
            )
        return self._ex

    def spans(self, spans: list[tuple[int, int]]) -> list[tuple[int, int]]:
        """``spans`` (slices of a round's boxes) cut into at least two per worker when there are several workers,
        so that a round of one large chunk still runs on every worker (per box, the results do not depend on how
        the boxes are grouped: tested)."""
        if self.workers <= 1:
            return spans
        out = []
        for a, b in spans:
            pieces = max(1, min(b - a, 2 * self.workers // max(1, len(spans))))
            edges = [a + (b - a) * k // pieces for k in range(pieces + 1)]
            out += [(x, y) for x, y in zip(edges[:-1], edges[1:]) if y > x]
        return out

    def run(self, name: str, chunks: Sequence[tuple], deadline: float | None = None) -> list:
        """The results of ``name`` on each chunk's arguments, in order; shorter when the deadline passed first."""
        out: list = []
        ex = self._executor()
        if ex is None:
            for args in chunks:
                if deadline is not None and time.perf_counter() > deadline:
                    break
                out.append(self.functions[name](*self.constants[name], *args))
            return out
        for k in range(0, len(chunks), self.workers):
            if deadline is not None and time.perf_counter() > deadline:
                break
            futs = [ex.submit(_call, name, args) for args in chunks[k : k + self.workers]]
            out.extend(f.result() for f in futs)
        return out


def check_workers(workers: int | None) -> int | None:
    """``workers`` as given (None: serial), or a ValueError for a count below 1 or above the CPUs × 4."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 4 * (os.cpu_count() or 1):
        raise ValueError(f"workers: {workers!r} must be a whole number from 1 to {4 * (os.cpu_count() or 1)}")
    return workers


__all__ = ["BoxPool", "check_workers", "one_blas_thread"]

"""Where a study's runs are computed: in this process, on a Dask LocalCluster, or on an existing Dask scheduler.

An executor maps a module-level function over a list of argument tuples and returns the results in the
order of the tasks, whatever the order they finish in; studies split their work into the same tasks on
every executor and seed every run from its index, so a study gives identical numbers on
:class:`SerialExecutor` and on :class:`DaskExecutor` (tested on a LocalCluster).

:class:`DaskExecutor` is a context manager.  With ``scheduler=None`` it starts a
``distributed.LocalCluster`` of ``workers`` single-threaded worker processes (the default: one per CPU)
and closes it on exit; with ``scheduler="tcp://host:8786"`` it connects a client to a running cluster and
leaves the cluster alone.  On entering, it checks that every worker runs the same cac-design (version and
source hash) as this process — a different build could give different numbers.

What a worker needs: the package installed (the same version: ``pip install cac-design`` or the same
checkout, installed with ``pip install -e .``), a C compiler for the compiled engine (else the slower
Python engine is used, with identical equations but not identical rounding; bit-identical numbers across
machines need the same compiler and C math library on all of them), and a code cache
(``$CAC_DESIGN_CACHE``, default ``~/.cache/cac-design``).  A worker builds each robot pair's kernels at most
once (a cache shared between machines, or filled beforehand, means it builds nothing); builds are atomic,
so workers sharing a cache never see a half-written entry.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Sequence
from typing import Any

from .errors import InputError

log = logging.getLogger("cac_design")

Progress = Callable[[int], None] | None


def package_fingerprint() -> str:
    """Version and source hash of the installed package (what must agree between a client and its workers).

    Examples
    --------
    >>> fp = package_fingerprint()
    >>> fp.split(":")[0] == __import__("cac_design").__version__, len(fp.split(":")[1])
    (True, 64)
    """
    return _fingerprint()


def _fingerprint() -> str:
    # what a worker reports (module-level, so that Dask sends it by reference and the worker's own package answers)
    from ._version import __version__
    from .io import source_hash

    return f"{__version__}:{source_hash('.')}"


class SerialExecutor:
    """Run every task in this process, in order.

    Examples
    --------
    >>> with SerialExecutor() as ex:
    ...     ex.map(pow, [(2, 3), (3, 2)])
    [8, 9]
    """

    name = "serial"
    workers = 1

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def describe(self) -> dict[str, Any]:
        return {"executor": "serial", "workers": 1}

    def map(
        self,
        fn: Callable[..., Any],
        tasks: Sequence[tuple],
        *,
        weights: Sequence[int] | None = None,
        progress: Progress = None,
    ) -> list[Any]:
        out = []
        for k, args in enumerate(tasks):
            out.append(fn(*args))
            if progress is not None:
                progress(weights[k] if weights is not None else 1)
        return out


class DaskExecutor:
    """Run tasks on Dask: a LocalCluster of ``workers`` processes, or the cluster of ``scheduler``.

    Parameters
    ----------
    workers
        Worker processes of the LocalCluster (default: ``os.cpu_count()``); ignored with ``scheduler``.
    scheduler
        Address of a running scheduler (``tcp://host:8786``), e.g. from ``dask scheduler`` and
        ``dask worker tcp://host:8786 --nthreads 1`` on each machine, or a deployment (``dask-jobqueue``,
        ``dask-kubernetes``, ``dask-cloudprovider``, ``dask-mpi``): any route that yields a scheduler address.
    threads_per_worker
        Threads per LocalCluster worker (1: the engine is single-threaded and holds the GIL while it runs).
    timeout
        Seconds to wait for the scheduler.

    Examples
    --------
    >>> with DaskExecutor(workers=2) as ex:                       # doctest: +SKIP
    ...     ex.map(pow, [(2, 3), (3, 2)])
    [8, 9]
    """

    name = "dask"

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        threads_per_worker: int = 1,
        timeout: float = 20.0,
    ):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise InputError("workers", workers, "must be an integer >= 1")
        from .limits import MAX_WORKERS

        if workers is not None and workers > MAX_WORKERS:
            raise InputError("workers", workers, f"too many worker processes (limit {MAX_WORKERS})")
        if scheduler is not None and (not isinstance(scheduler, str) or "://" not in scheduler):
            raise InputError("scheduler", scheduler, "must be an address like tcp://host:8786")
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        self.scheduler = scheduler
        self.threads_per_worker = threads_per_worker
        self.timeout = timeout
        self._client: Any = None
        self._cluster: Any = None

    # -- lifecycle ---------------------------------------------------------------------------
    def __enter__(self) -> DaskExecutor:
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - a core dependency
            raise InputError("executor", "dask", "needs the 'distributed' package (pip install distributed)") from None
        if self.scheduler is None:
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=self.threads_per_worker,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.scheduler, timeout=f"{self.timeout}s")
            except (OSError, TimeoutError) as exc:
                raise InputError("scheduler", self.scheduler, f"cannot connect ({exc})") from None
            n = len(self._client.scheduler_info().get("workers", {}))
            if n == 0:
                self.close()
                raise InputError("scheduler", self.scheduler, "has no workers")
            self.workers = n
        try:
            self._check_workers()
        except BaseException:
            self.close()
            raise
        return self

    def _check_workers(self) -> None:
        mine = package_fingerprint()
        theirs = self._client.run(_fingerprint)
        bad = {w: fp for w, fp in theirs.items() if fp != mine}
        if bad:
            w, fp = next(iter(bad.items()))
            raise InputError(
                "scheduler" if self.scheduler else "workers",
                self.scheduler or self.workers,
                f"worker {w} runs cac-design {fp[:24]}..., this process {mine[:24]}...: install the "
                "same version everywhere",
            )

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> dict[str, Any]:
        return {
            "executor": "dask",
            "workers": self.workers,
            "scheduler": self.scheduler or "LocalCluster",
            "threads_per_worker": self.threads_per_worker if self.scheduler is None else None,
        }

    # -- work --------------------------------------------------------------------------------
    def map(
        self,
        fn: Callable[..., Any],
        tasks: Sequence[tuple],
        *,
        weights: Sequence[int] | None = None,
        progress: Progress = None,
    ) -> list[Any]:
        if self._client is None:
            raise RuntimeError("DaskExecutor.map outside its 'with' block")
        from distributed import as_completed

        token = uuid.uuid4().hex[:12]
        name = getattr(fn, "__name__", "task")
        futures = [
            self._client.submit(fn, *args, pure=False, key=f"cac-{name}-{token}-{k}") for k, args in enumerate(tasks)
        ]
        where = {f.key: k for k, f in enumerate(futures)}
        out: list[Any] = [None] * len(futures)
        try:
            for fut in as_completed(futures):
                k = where[fut.key]
                out[k] = fut.result()
                if progress is not None:
                    progress(weights[k] if weights is not None else 1)
        except BaseException:
            self._client.cancel(futures)
            raise
        return out


def make_executor(
    workers: int | None = None, scheduler: str | None = None, serial: bool = False
) -> SerialExecutor | DaskExecutor:
    """The executor the command line asks for: serial, a LocalCluster of ``workers``, or a scheduler.

    Examples
    --------
    >>> make_executor(serial=True).name, make_executor(workers=2).workers
    ('serial', 2)
    """
    if serial:
        return SerialExecutor()
    return DaskExecutor(workers=workers, scheduler=scheduler)


def chunks(n: int, workers: int, *, per_worker: int = 4, largest: int = 16) -> list[range]:
    """Split ``range(n)`` into consecutive chunks: about ``per_worker`` per worker, at most ``largest`` long.

    Examples
    --------
    >>> [len(c) for c in chunks(10, 2)]
    [2, 2, 2, 2, 2]
    """
    size = max(1, min(largest, -(-n // max(1, workers * per_worker))))
    return [range(i, min(n, i + size)) for i in range(0, n, size)]


__all__ = ["DaskExecutor", "SerialExecutor", "chunks", "make_executor", "package_fingerprint"]

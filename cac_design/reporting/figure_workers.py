"""Preview figures drawn in parallel by forked worker processes (what ``cac-design simulate`` uses).

Drawing a run's seven preview figures costs about 0.75 s of CPU, and importing matplotlib another 0.3 s; both
are pure Python under one interpreter lock, so threads do not help.  :class:`FigureWorkers` forks its workers
*before* the simulation: each imports matplotlib and warms its text caches while the simulation runs on the
other core, then waits for the result on a pipe.  :meth:`FigureWorkers.draw` sends each worker the run (a
light copy: the output arrays and the summary) and a share of the figures, and collects the files they wrote.
The command's own process never imports matplotlib.

Every failure falls back to drawing in this process: no ``fork`` on this platform, one CPU, a process
that already runs other threads (:func:`can_fork`), ``CAC_DESIGN_FIGURE_WORKERS=0``, a worker that died or reported an error — so the figures are the same files
whichever way they were drawn (``tests/test_figure_workers.py`` compares them byte for byte).  Workers exit on
their own when this process closes the pipe or dies; they never run its exit handlers (``os._exit``).

Only for a command-line process (which forks before it has threads): a library caller draws with
:func:`~cac_design.reporting.figures.make_figures`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
import signal
import sys
from multiprocessing.connection import Connection, Pipe
from pathlib import Path

from .figures import FIGURE_NAMES, FIGURE_STEMS

#: ``$CAC_DESIGN_FIGURE_WORKERS``: number of worker processes (0: draw in this process; default 2)
WORKERS_ENV = "CAC_DESIGN_FIGURE_WORKERS"
#: relative drawing cost of each preview figure (measured on Scenario B; only the split between workers uses it)
COST = {
    "joints": 0.094,
    "endeffector": 0.176,
    "theta_m": 0.126,
    "theta_s": 0.112,
    "forces": 0.093,
    "delays": 0.06,
    "excitation": 0.092,
}
#: seconds a worker may take for its share before this process draws it itself
TIMEOUT_S = 120.0
#: seconds an idle worker has to exit once the pipes are closed (a refused run closes them at once)
CLOSE_GRACE_S = 2.0


def _worker(jobs: Connection, replies: Connection) -> None:  # pragma: no cover - runs in the forked child
    """The child: import and warm matplotlib, then draw one job; never returns."""
    code = 0
    try:
        import io

        from .figures import make_figures
        from .style import figure_style, new_figure

        with figure_style(quick=True):  # fonts, mathtext's parser and the Agg renderer, while the run computes
            fig, axes = new_figure("column")
            axes[0, 0].plot([0.0, 1.0], [0.0, -1.0], label="$q_{m1}$")
            axes[0, 0].set_xlabel("$t$ (s)")
            axes[0, 0].legend()
            fig.savefig(io.BytesIO(), format="png")
            import matplotlib.pyplot as plt

            plt.close(fig)
        job = jobs.recv()
        try:
            assert isinstance(job, tuple) and len(job) == 3  # (light SimResult, out, stems) from draw()
            paths = make_figures(job[0], Path(job[1]), quick=True, only=job[2])
            replies.send(("ok", [str(p) for p in paths]))
        except BaseException as exc:  # reported, then drawn by the parent
            replies.send(("error", f"{type(exc).__name__}: {exc}"))
    except BaseException:  # EOF (the parent is done or gone), Ctrl-C, anything else
        code = 1
    finally:
        os._exit(code)


def can_fork() -> bool:
    """Whether workers may be forked here: ``os.fork`` exists, two CPUs or more, and this process runs one
    thread (a fork copies only the calling thread; a lock another thread held would never be released in the
    child, e.g. the import lock)."""
    import threading

    return hasattr(os, "fork") and (os.cpu_count() or 1) >= 2 and threading.active_count() == 1


def split(stems: tuple[str, ...], n: int) -> list[list[str]]:
    """Shares of ``stems`` for ``n`` workers, longest first onto the least loaded (each share in drawing order)."""
    shares: list[list[str]] = [[] for _ in range(n)]
    load = [0.0] * n
    for s in sorted(stems, key=lambda s: -COST.get(s, 0.1)):
        k = load.index(min(load))
        shares[k].append(s)
        load[k] += COST.get(s, 0.1)
    return [sorted(sh, key=stems.index) for sh in shares if sh]


class FigureWorkers:
    """Worker processes for a run's preview figures; a context manager (closing reaps them).

    Examples
    --------
    >>> import tempfile, pathlib, cac_design as cd
    >>> with FigureWorkers(2) as fw:                      # forked now: they import matplotlib meanwhile
    ...     run = cd.simulate(cd.scenario("A", horizon=2.0))
    ...     with tempfile.TemporaryDirectory() as d:
    ...         files = fw.draw(run, pathlib.Path(d))
    ...         sorted(p.name for p in files) == sorted(FIGURE_NAMES)
    True
    """

    def __init__(self, n: int | None = None):
        if n is None:
            try:
                n = int(os.environ.get(WORKERS_ENV, "2"))
            except ValueError:
                n = 2
        if not can_fork():
            n = 0
        self.workers: list[tuple[int, Connection, Connection]] = []  # (pid, jobs to it, its replies)
        self.used = False
        #: the figures the last :meth:`draw` drew in this process (all of them without workers)
        self.drawn_here: list[str] = []
        for _ in range(max(0, min(int(n), len(FIGURE_STEMS)))):
            self._fork()

    def _fork(self) -> None:
        job_r, job_w = Pipe(duplex=False)
        reply_r, reply_w = Pipe(duplex=False)
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            pid = os.fork()
        except OSError:
            for c in (job_r, job_w, reply_r, reply_w):
                c.close()
            return
        if pid == 0:  # pragma: no cover - the child
            job_w.close()
            reply_r.close()
            for _pid, j, r in self.workers:  # the siblings' pipes are not ours
                j.close()
                r.close()
            _worker(job_r, reply_w)
        job_r.close()
        reply_w.close()
        self.workers.append((pid, job_w, reply_r))

    def draw(self, result, out: Path) -> list[Path]:
        """Draw the preview figures of ``result`` into ``out`` (as ``make_figures(..., quick=True)``); the paths
        in :data:`~.figures.FIGURE_NAMES` order."""
        from .figures import make_figures

        out = Path(out)
        if self.used or not self.workers:
            self.drawn_here = list(FIGURE_STEMS)
            return make_figures(result, out, quick=True)
        self.used = True
        light = dataclasses.replace(result, states=None, history=None, loop_meta={}, slices={})
        shares = split(FIGURE_STEMS, len(self.workers))
        sent: list[tuple[tuple[int, Connection, Connection], list[str]]] = []
        left: list[str] = []
        for w, share in zip(self.workers, shares):
            try:
                w[1].send((light, str(out), share))
                sent.append((w, share))
            except OSError:  # the worker is gone
                left += share
        for w, share in sent:
            try:
                msg = w[2].recv() if w[2].poll(TIMEOUT_S) else None
                ok = isinstance(msg, tuple) and msg[0] == "ok" and all((out / f"{s}.png").is_file() for s in share)
            except (EOFError, OSError, pickle.UnpicklingError, ValueError):
                ok = False
            if not ok:  # stopped for good before its share is drawn here, so that nothing writes it twice
                with contextlib.suppress(OSError):
                    os.kill(w[0], signal.SIGKILL)
                left += share
        self.drawn_here = sorted(left, key=FIGURE_STEMS.index)
        if left:
            make_figures(result, out, quick=True, only=left)
        return [out / name for name in FIGURE_NAMES]

    def close(self) -> None:
        """Close the pipes and reap every worker (one that never got a job is killed: it holds nothing)."""
        for _pid, j, r in self.workers:
            j.close()
            r.close()
        import time

        # workers that never got a job hold nothing (they only import): stopped at once, so that a refused or
        # failed run does not wait for matplotlib's import
        deadline = time.monotonic() + (CLOSE_GRACE_S if self.used else 0.0)
        for pid, _j, _r in self.workers:
            with contextlib.suppress(ChildProcessError, OSError):
                while os.waitpid(pid, os.WNOHANG) == (0, 0):  # still running (e.g. importing matplotlib)
                    if time.monotonic() > deadline:
                        os.kill(pid, signal.SIGKILL)
                        os.waitpid(pid, 0)
                        break
                    time.sleep(0.005)
        self.workers = []

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""Preview figures drawn in parallel by forked processes (what ``cac-design simulate`` uses).

Drawing a run's seven preview figures costs about 0.75 s of CPU, and importing matplotlib another 0.3 s; both
are pure Python under one interpreter lock, so threads do not help.  :class:`FigureWorkers` forks one worker
*before* the simulation: it imports matplotlib and warms its text caches while the simulation runs on the
other core, then waits for the result on a pipe.  :meth:`FigureWorkers.draw` sends it the run (a light copy: the
output arrays and the summary); the worker then forks the other drawing processes from itself — they inherit
matplotlib already imported and warmed, so the import is paid once, not once per process (on a first run, when
the model build and the compilers want both cores, that is half a second of CPU) — gives each a share of the
figures, draws its own, and collects theirs.  The command's own process never imports matplotlib.

Every failure falls back to drawing in this process: no ``fork`` on this platform, one CPU, a process
that already runs other threads (:func:`can_fork`), ``CAC_DESIGN_FIGURE_WORKERS=0``, a worker that died or reported
an error (a drawing process of its own that fails is drawn by the worker) — so the figures are the same files
whichever way they were drawn (``tests/test_figure_workers.py`` compares them byte for byte).  The worker and its
drawing processes form one process group, stopped together; they exit on their own when this process closes the
pipe or dies, and never run its exit handlers (``os._exit``).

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

#: ``$CAC_DESIGN_FIGURE_WORKERS``: number of drawing processes (0: draw in this process; default 2)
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


def _worker(jobs: Connection, replies: Connection, processes: int) -> None:  # pragma: no cover - forked child
    """The worker: import and warm matplotlib, then draw one job on ``processes`` processes; never returns."""
    code = 0
    try:
        with contextlib.suppress(OSError):
            os.setpgid(0, 0)  # its drawing processes join its group: FigureWorkers stops them all at once
        _warm()
        job = jobs.recv()
        try:
            assert isinstance(job, tuple) and len(job) == 3  # (light SimResult, out, stems) from draw()
            paths = _draw_share(job[0], Path(job[1]), split(tuple(job[2]), processes))
            replies.send(("ok", [str(p) for p in paths]))
        except BaseException as exc:  # reported, then drawn by the parent
            replies.send(("error", f"{type(exc).__name__}: {exc}"))
    except BaseException:  # EOF (the parent is done or gone), Ctrl-C, anything else
        code = 1
    finally:
        os._exit(code)


def _warm() -> None:  # pragma: no cover - runs in the forked worker
    """Fonts, mathtext's parser and the Agg renderer, while the run computes."""
    import io

    from .style import figure_style, new_figure

    with figure_style(quick=True):
        fig, axes = new_figure("column")
        axes[0, 0].plot([0.0, 1.0], [0.0, -1.0], label="$q_{m1}$")
        axes[0, 0].set_xlabel("$t$ (s)")
        axes[0, 0].legend()
        fig.savefig(io.BytesIO(), format="png")
        import matplotlib.pyplot as plt

        plt.close(fig)


def _draw_share(result, out: Path, shares: list[list[str]]) -> list[Path]:  # pragma: no cover - in the worker
    """Draw ``shares[0]`` here and each other share in a process forked from here (inheriting matplotlib); a share
    whose process fails or dies is drawn here afterwards.  The paths of every share's files."""
    from .figures import make_figures

    forks: list[tuple[int, list[str]]] = []
    for share in shares[1:]:
        try:
            pid = os.fork()
        except OSError:
            shares[0] = shares[0] + share
            continue
        if pid == 0:
            ok = 1
            try:
                make_figures(result, out, quick=True, only=share)
                ok = 0
            finally:
                os._exit(ok)
        forks.append((pid, share))
    paths = list(make_figures(result, out, quick=True, only=shares[0]))
    for pid, share in forks:
        _, status = os.waitpid(pid, 0)
        if not (
            os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and all((out / f"{s}.png").is_file() for s in share)
        ):
            make_figures(result, out, quick=True, only=share)
        paths += [out / f"{s}.png" for s in share]
    return paths


def _kill(pid: int) -> None:
    """Stop the worker ``pid`` and its drawing processes (its process group; the worker alone if it has none)."""
    with contextlib.suppress(OSError):
        if os.getpgid(pid) == pid:
            os.killpg(pid, signal.SIGKILL)
            return
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGKILL)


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
    """The worker process of a run's preview figures, which draws on ``n`` processes (default
    ``$CAC_DESIGN_FIGURE_WORKERS`` or 2; 0: none, :meth:`draw` draws here); a context manager (closing reaps it).

    Examples
    --------
    >>> import tempfile, pathlib, cac_design as cd
    >>> with FigureWorkers(2) as fw:                      # forked now: it imports matplotlib meanwhile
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
        #: the drawing processes (the worker and the ones it forks when it gets the run)
        self.processes = max(0, min(int(n), len(FIGURE_STEMS)))
        self.workers: list[tuple[int, Connection, Connection]] = []  # (pid, jobs to it, its replies): one or none
        self.used = False
        #: the figures the last :meth:`draw` drew in this process (all of them without workers)
        self.drawn_here: list[str] = []
        if self.processes:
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
            _worker(job_r, reply_w, self.processes)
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
        shares = [list(FIGURE_STEMS)]  # the worker splits them between its drawing processes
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
                _kill(w[0])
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
                        _kill(pid)
                        os.waitpid(pid, 0)
                        break
                    time.sleep(0.005)
        self.workers = []

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

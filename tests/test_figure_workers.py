"""Preview figures drawn by forked workers are the files make_figures writes, whatever goes wrong."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import cac_design as cd
from cac_design.reporting import figure_workers as fw
from cac_design.reporting.figures import FIGURE_NAMES, FIGURE_STEMS, make_figures

pytestmark = pytest.mark.skipif(not hasattr(os, "fork") or not os.path.isdir("/proc"), reason="needs os.fork and /proc")


@pytest.fixture(scope="module")
def run():
    return cd.simulate(cd.scenario("B", horizon=3.0))


@pytest.fixture(scope="module")
def serial(run, tmp_path_factory):
    d = tmp_path_factory.mktemp("serial")
    make_figures(run, d, quick=True)
    return {n: (d / n).read_bytes() for n in FIGURE_NAMES}


def _files(d):
    return {n: (d / n).read_bytes() for n in FIGURE_NAMES}


def _children():
    """PIDs whose parent is this process (zombies included: an unreaped worker counts)."""
    me, kids = os.getpid(), set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == me:
                kids.add(int(d))
    return kids


def test_shares_cover_every_figure_once():
    for n in range(1, len(FIGURE_STEMS) + 1):
        shares = fw.split(FIGURE_STEMS, n)
        flat = [s for sh in shares for s in sh]
        assert sorted(flat) == sorted(FIGURE_STEMS) and len(shares) == n
        assert all(sh == sorted(sh, key=FIGURE_STEMS.index) for sh in shares)


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_workers_write_the_serial_files(run, serial, tmp_path, n):
    before = _children()
    with fw.FigureWorkers(n) as w:
        assert len(w.workers) == (1 if n and fw.can_fork() else 0)  # one worker, which draws on n processes
        assert w.processes == (n if fw.can_fork() else 0)
        paths = w.draw(run, tmp_path)
        assert w.drawn_here == ([] if w.workers else list(FIGURE_STEMS))
    assert [p.name for p in paths] == list(FIGURE_NAMES)
    assert _files(tmp_path) == serial
    assert _children() <= before  # every worker reaped
    assert not [p for p in tmp_path.iterdir() if p.name not in FIGURE_NAMES]  # no temporary files left


_DEAD_WORKER = """
import os, signal, sys
from pathlib import Path
import cac_design as cd
from cac_design.reporting import figure_workers as fw
from cac_design.reporting.figures import FIGURE_STEMS
with fw.FigureWorkers(2) as w:  # forked first, as the command does
    assert w.workers, "no worker forked"
    run = cd.simulate(cd.scenario("B", horizon=3.0))
    os.kill(w.workers[0][0], signal.SIGKILL)
    os.waitpid(w.workers[0][0], 0)
    w.draw(run, Path(sys.argv[1]))
    assert w.drawn_here == list(FIGURE_STEMS), w.drawn_here  # the dead worker's figures: all of them
"""


@pytest.mark.slow
def test_a_dead_worker_is_replaced_by_drawing_here(serial, tmp_path):
    # in a process of its own: one with other threads (a Dask test's IO loop, earlier in the suite) forks no worker
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one CPU: no workers")
    p = subprocess.run(
        [sys.executable, "-c", _DEAD_WORKER, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items() if k != fw.WORKERS_ENV},
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert _files(tmp_path) == serial


def test_a_failing_worker_is_replaced_by_drawing_here(run, serial, tmp_path, monkeypatch):
    import cac_design.reporting.figures as figs

    parent = os.getpid()
    real = figs.make_figures

    def broken_in_children(*a, **k):
        if os.getpid() != parent:
            raise RuntimeError("no figures here")
        return real(*a, **k)

    monkeypatch.setattr(figs, "make_figures", broken_in_children)  # inherited by the forked workers
    with fw.FigureWorkers(2) as w:
        if not w.workers:
            pytest.skip("no workers here (one CPU, or other threads in this process)")
        w.draw(run, tmp_path)
        assert w.drawn_here == list(FIGURE_STEMS)  # every worker reported its error: all drawn here
    assert _files(tmp_path) == serial


def test_a_failing_drawing_process_is_replaced_by_the_worker(run, serial, tmp_path, monkeypatch):
    import cac_design.reporting.figures as figs

    parent = os.getpid()
    real = figs.make_figures
    failed = tmp_path / "failed"
    failed.mkdir()
    out = tmp_path / "out"
    out.mkdir()

    def broken_in_drawers(*a, **k):  # fails in the processes the worker forks (their parent is the worker)
        if os.getpid() != parent and os.getppid() != parent:
            (failed / str(os.getpid())).touch()
            raise RuntimeError("no figures here")
        return real(*a, **k)

    monkeypatch.setattr(figs, "make_figures", broken_in_drawers)
    with fw.FigureWorkers(3) as w:
        if not w.workers:
            pytest.skip("no workers here (one CPU, or other threads in this process)")
        w.draw(run, out)
        assert w.drawn_here == []  # every share drawn by the worker, none here
    assert len(list(failed.iterdir())) == 2  # both drawing processes it forked failed
    assert _files(out) == serial


def test_no_fork_while_another_thread_runs():
    import threading

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not fw.can_fork()
        with fw.FigureWorkers(2) as w:
            assert w.workers == []
    finally:
        stop.set()
        t.join()


def test_idle_workers_are_stopped_at_once():
    import time

    before = _children()
    t0 = time.monotonic()
    with fw.FigureWorkers(2):
        pass
    assert time.monotonic() - t0 < 1.0 and _children() <= before


@pytest.mark.slow
def test_the_command_writes_the_same_figures_with_and_without_workers(tmp_path):
    exe = [sys.executable, "-m", "cac_design.cli", "simulate", "--scenario", "A", "--rtol", "1e-4"]
    sets = {}
    for n in ("0", "2"):
        out = tmp_path / f"w{n}"
        p = subprocess.run(
            exe + ["--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, fw.WORKERS_ENV: n},
        )
        assert p.returncode == 0, p.stderr
        said = [line for line in p.stderr.splitlines() if "measuring the run" not in line]  # a slow stage says so
        assert not said or "Building" in p.stderr or "built" in p.stderr, p.stderr
        sets[n] = _files(out)
    assert sets["0"] == sets["2"]


def test_the_module_example_runs():
    import doctest

    res = doctest.testmod(fw, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0

"""Fault injection: runs killed mid-write and mid-build, corrupt cache entries, concurrent runs, unusable caches.

Every test runs the real command line in subprocesses (``cac-design simulate`` on a one-second Scenario A
without figures: about half a second with a warm cache) and compares what it wrote with an undisturbed run:
``trajectory.csv`` byte for byte, ``trajectory.npz`` array for array, ``summary.json`` without its wall-clock
keys (``timing`` and ``integrator.build_s``).  Runs are held at known points by ``tests/fault_runner.py``, which
starts the command line with one library function wrapped (``staged``: staging directory written, commit not
begun; ``commit``: after each move of a commit; ``build``: a cache build directory exists) so that the run waits
until a file that the test creates exists; the test waits for the state it wants by polling with a timeout, then
kills (SIGKILL) or releases the run.  The library carries no test hook.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cac_design.codegen import cache as cc

NAMES = ("summary.json", "trajectory.csv", "trajectory.npz")
SCENARIO_A = "horizon = 1.0\n[output]\nfigures = false\n"
SCENARIO_B = 'horizon = 1.0\ncontroller = "baseline"\n[output]\nfigures = false\n'  # another result, same files
KINDS = ("models", "blocks", "engine")
TIMEOUT = 120.0

_EXE = Path(sys.executable).parent / "cac-design"
CMD = [str(_EXE)] if _EXE.exists() else [sys.executable, "-m", "cac_design.cli"]
#: the command line with a run held at a point until a file exists: [*HELD, POINT, GATE, ARGS...]
HELD = [sys.executable, str(Path(__file__).with_name("fault_runner.py"))]


# ------------------------------------------------------------------------------------------------ helpers


def _env(cache: Path) -> dict[str, str]:
    return {**os.environ, "CAC_DESIGN_CACHE": str(cache), "CAC_DESIGN_NOTICE_AFTER": "1000"}


def _argv(config: Path, out: Path, *flags: str, hold: tuple[str, str] | None = None) -> list[str]:
    """The command line of a run; ``hold=(POINT, GATE)``: held at POINT until the file GATE exists."""
    cmd = CMD if hold is None else [*HELD, *hold]
    return [*cmd, "simulate", "--config", str(config), "--out", str(out), *flags]


def _run(config: Path, out: Path, cache: Path, *flags: str, preexec_fn=None):
    return subprocess.run(
        _argv(config, out, *flags),
        env=_env(cache),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        preexec_fn=preexec_fn,
    )


def _start(config: Path, out: Path, cache: Path, *flags: str, hold: tuple[str, str] | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        _argv(config, out, *flags, hold=hold),
        env=_env(cache),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=TIMEOUT)
    return proc.returncode, err


def _wait_for(what: str, cond, proc: subprocess.Popen | None = None, timeout: float = TIMEOUT):
    """Poll ``cond()`` until it is truthy (its value is returned); fail on timeout or if ``proc`` ends first."""
    t_end = time.monotonic() + timeout
    while True:
        got = cond()
        if got:
            return got
        if proc is not None and proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the run ended (exit {proc.returncode}) before {what}: {err[-2000:]}")
        if time.monotonic() > t_end:
            if proc is not None:
                proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.005)


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == -signal.SIGKILL


def _stages(out: Path) -> list[Path]:
    return sorted(out.glob(".cac-design-partial-*"))


def _staged(out: Path, names=NAMES) -> Path | None:
    """The staging directory of ``out`` once it holds every one of ``names``."""
    for s in _stages(out):
        if all((s / n).is_file() for n in names):
            return s
    return None


def _strip(summary: dict) -> dict:
    """The summary without what depends on the wall clock."""
    summary = json.loads(json.dumps(summary))
    summary.pop("timing", None)
    summary.get("integrator", {}).pop("build_s", None)
    return summary


def _result(out: Path) -> dict:
    """What a run wrote, in the form in which runs are compared."""
    with np.load(out / "trajectory.npz") as z:
        npz = {k: z[k].tolist() for k in sorted(z.files)}
    return {
        "listing": sorted(p.name for p in out.iterdir()),
        "trajectory.csv": (out / "trajectory.csv").read_bytes(),
        "trajectory.npz": npz,
        "summary.json": _strip(json.loads((out / "summary.json").read_text())),
    }


def _same(out: Path, ref: dict, *, staging: int = 0) -> None:
    """``out`` holds exactly ``ref``'s files (and ``staging`` staging directories of runs still alive)."""
    got = _result(out)
    assert len(_stages(out)) == staging, got["listing"]
    listing = [n for n in got["listing"] if not n.startswith(".cac-design-partial-")]
    assert listing == sorted(NAMES), got["listing"]  # the whole set, and nothing else (no leftovers)
    assert got["trajectory.csv"] == ref["trajectory.csv"]
    assert got["trajectory.npz"] == ref["trajectory.npz"]
    assert got["summary.json"] == ref["summary.json"]


def _ok(p) -> None:
    assert p.returncode == 0, p.stderr[-3000:]


def _leftovers(root: Path) -> list[str]:
    return sorted(
        str(p.relative_to(root))
        for p in root.rglob("*")
        if p.name.startswith((".build-", ".trash-", ".cac-design-partial-"))
        or (p.name.startswith(".") and p.name.endswith(".tmp"))
    )


def _entries(cache: Path) -> dict[str, list[str]]:
    return {
        k: sorted(p.name for p in (cache / k).iterdir() if not p.name.startswith("."))
        for k in KINDS
        if (cache / k).is_dir()
    }


def _all_verify(cache: Path) -> None:
    for kind, keys in _entries(cache).items():
        for key in keys:
            assert cc.entry_problem(cache / kind / key, key=key) is None, (kind, key)


# ------------------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """Scenario files, a warm private cache and the undisturbed reference runs of both scenarios."""
    d = tmp_path_factory.mktemp("faults")
    a, b = d / "a.toml", d / "b.toml"
    a.write_text(SCENARIO_A)
    b.write_text(SCENARIO_B)
    cache = d / "warm-cache"
    refs, entries = {}, {}
    for name, cfg in (("A", a), ("B", b)):
        out = d / f"ref-{name}"
        _ok(_run(cfg, out, cache))
        refs[name] = _result(out)
        entries[name] = _entries(cache)  # after A: A's entries; after B: both runs' (B adds its blocks)
        assert refs[name]["listing"] == sorted(NAMES)
    assert refs["A"]["trajectory.csv"] != refs["B"]["trajectory.csv"]  # a mixed set would show
    assert sorted(_entries(cache)) == sorted(KINDS) and not _leftovers(cache)
    return {"dir": d, "A": a, "B": b, "cache": cache, "refs": refs, "entries_A": entries["A"]}


@pytest.fixture
def gate(tmp_path):
    """A file name for a held run to wait on, and the function that releases it."""
    path = tmp_path / "go"

    def release() -> None:
        path.write_text("go")

    return str(path), release


# ------------------------------------------------------------------------------------------------ killed runs


def test_run_killed_before_its_commit_leaves_only_staging_and_the_rerun_cleans_up(work, tmp_path, gate):
    out = tmp_path / "out"
    go, _ = gate
    proc = _start(work["A"], out, work["cache"], hold=("staged", go))
    _wait_for("the staging directory to hold the whole set", lambda: _staged(out), proc)
    _kill(proc)
    # what an atomic write killed outside a staging directory leaves (the writer's PID is dead now)
    tmp = out / f".summary.json.{proc.pid}-k1ll3d.tmp"
    tmp.write_text("{")
    left = sorted(p.name for p in out.iterdir())
    assert not any((out / n).exists() for n in NAMES), left  # no result, complete-looking or not
    assert len(_stages(out)) == 1 and left == sorted([_stages(out)[0].name, tmp.name])

    p = _run(work["A"], out, work["cache"])  # no --force: the leftovers are not a result
    _ok(p)
    _same(out, work["refs"]["A"])  # staging directory and temporary file removed, the set identical


def test_run_killed_during_its_commit_is_completed_by_the_next_command(work, tmp_path, gate):
    out = tmp_path / "out"
    go, _ = gate
    proc = _start(work["A"], out, work["cache"], hold=("commit", go))
    moved = _wait_for("the first file to move into place", lambda: [n for n in NAMES if (out / n).exists()], proc)
    _kill(proc)
    assert 1 <= len(moved) < len(NAMES)  # killed between two moves of its commit
    assert len(_stages(out)) == 1 and (_stages(out)[0] / ".commit").is_file()

    # the next command on the directory rolls the commit forward: the killed run's whole set, which is complete
    # and is never overwritten without --force
    p = _run(work["A"], out, work["cache"])
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "error: --out: already holds " in lines[0] and "--force" in lines[0], lines
    _same(out, work["refs"]["A"])
    _ok(_run(work["A"], out, work["cache"], "--force"))
    _same(out, work["refs"]["A"])


@pytest.mark.slow
def test_build_killed_in_the_cache_leaves_its_directory_and_the_next_run_removes_it(work, tmp_path, gate):
    cache = tmp_path / "cache"
    go, _ = gate
    proc = _start(work["A"], tmp_path / "killed", cache, hold=("build", go))
    builds = _wait_for("a build directory", lambda: sorted(cache.glob("*/.build-*")), proc)
    _kill(proc)
    assert all(b.is_dir() for b in builds) and _leftovers(cache)
    assert not (tmp_path / "killed").exists() or not any((tmp_path / "killed" / n).exists() for n in NAMES)
    # the next run comes later than the clean-up's one-second guard (a build directory younger than that is never
    # taken for a dead one: its owner may not hold its lock yet); on an idle machine it could otherwise start sooner
    back = time.time() - 5.0
    for b in builds:
        os.utime(b, (back, back))

    p = _run(work["A"], tmp_path / "out", cache)
    _ok(p)
    _same(tmp_path / "out", work["refs"]["A"])
    assert _leftovers(cache) == []
    assert _entries(cache) == work["entries_A"]
    _all_verify(cache)


# ------------------------------------------------------------------------------------------------ corrupt entries


def _entry(cache: Path, kind: str) -> Path:
    """The entry of ``kind`` to corrupt (of the two models, the master's)."""
    entries = [e for e in sorted((cache / kind).iterdir()) if not e.name.startswith(".")]
    if kind == "models":
        entries = [e for e in entries if json.loads((e / "model.json").read_text())["name"] == "paper-master"]
    (e,) = entries
    return e


def _one(entry: Path, pattern: str) -> Path:
    (p,) = sorted(entry.glob(pattern))
    return p


def _rewrite_manifest(entry: Path) -> None:
    """A manifest that matches the (tampered) files, so that only loading the entry can tell."""
    man = json.loads((entry / cc.MANIFEST).read_text())
    cc.write_manifest(entry, man.get("meta"), kind=man.get("kind"), key=man.get("key"))


# each corruption replaces files rather than rewriting them in place, as a process that maps a library expects


def _truncate(cache: Path, entry: Path, pattern: str) -> None:
    f = _one(entry, pattern)
    data = f.read_bytes()
    f.unlink()
    f.write_bytes(data[: len(data) // 2])


def _garbage(cache: Path, entry: Path, pattern: str) -> None:
    f = _one(entry, pattern)
    n = f.stat().st_size
    f.unlink()
    f.write_bytes(bytes((i * 131 + 7) % 256 for i in range(n)))  # same size: only the hash differs


def _foreign_so(cache: Path, entry: Path, pattern: str) -> None:
    """Another entry's (valid) shared library under this entry's library name, the manifest made to match."""
    f = _one(entry, pattern)
    other = _one(_entry(cache, "engine" if entry.parent.name == "blocks" else "blocks"), "*.so")
    f.unlink()
    shutil.copyfile(other, f)
    _rewrite_manifest(entry)


def _foreign_file(cache: Path, entry: Path, pattern: str) -> None:
    """Another entry's file under this entry's name, the manifest left alone."""
    f = _one(entry, pattern)
    f.unlink()
    shutil.copyfile(_one(_entry(cache, "engine"), "engine.json"), f)


def _bad_json(cache: Path, entry: Path, pattern: str) -> None:
    f = _one(entry, pattern)
    f.unlink()
    f.write_text("{}")
    _rewrite_manifest(entry)


def _manifest_truncated(cache: Path, entry: Path, pattern: str) -> None:
    f = entry / cc.MANIFEST
    data = f.read_bytes()
    f.unlink()
    f.write_bytes(data[:100])


def _manifest_missing(cache: Path, entry: Path, pattern: str) -> None:
    (entry / cc.MANIFEST).unlink()


def _manifest_edited(cache: Path, entry: Path, edit) -> None:
    f = entry / cc.MANIFEST
    man = json.loads(f.read_text())
    edit(man)
    f.unlink()
    f.write_text(json.dumps(man))


def _manifest_wrong_key(cache: Path, entry: Path, pattern: str) -> None:
    _manifest_edited(cache, entry, lambda man: man.update(key="0" * 24))


def _manifest_wrong_hash(cache: Path, entry: Path, pattern: str) -> None:
    _manifest_edited(cache, entry, lambda man: man["files"].update({sorted(man["files"])[0]: "0" * 64}))


def _copy_of_other_entry(cache: Path, entry: Path, pattern: str) -> None:
    """The other robot's model entry copied under this one's key (its manifest names the other key)."""
    (other,) = [e for e in (cache / "models").iterdir() if e != entry and not e.name.startswith(".")]
    shutil.rmtree(entry)
    shutil.copytree(other, entry)


def _entry_is_a_file(cache: Path, entry: Path, pattern: str) -> None:
    shutil.rmtree(entry)
    entry.write_text("not an entry")


#: (kind, the file of the entry, the corruption, the check of the cache that catches it: the first failing one of
#: cache.entry_problem -- manifest, key, size, hash -- or "load" for files that match their manifest but do not load)
CORRUPTIONS = [
    ("blocks", "kernels-*.so", _truncate, "size"),  # the compiled step library
    ("blocks", "kernels-*.so", _garbage, "hash"),
    ("blocks", "kernels-*.so", _foreign_so, "load"),
    ("blocks", "block.json", _foreign_file, "size"),
    ("blocks", "block.json", _bad_json, "load"),
    ("blocks", "rhs.casadi", _garbage, "hash"),
    ("blocks", "manifest.json", _manifest_truncated, "manifest"),
    ("blocks", "manifest.json", _manifest_wrong_key, "key"),
    ("blocks", "manifest.json", _manifest_wrong_hash, "hash"),
    ("engine", "engine-*.so", _truncate, "size"),  # the integration engine
    ("engine", "engine-*.so", _garbage, "hash"),
    ("engine", "engine-*.so", _foreign_so, "load"),
    ("engine", "engine.json", _bad_json, "load"),
    ("engine", "manifest.json", _manifest_missing, "manifest"),
    ("models", "M.casadi", _truncate, "size"),  # a robot model
    ("models", "M.casadi", _garbage, "hash"),
    ("models", "model.json", _bad_json, "load"),
    ("models", "manifest.json", _manifest_wrong_hash, "hash"),
    ("models", "manifest.json", _copy_of_other_entry, "key"),
    ("models", "manifest.json", _entry_is_a_file, "manifest"),
]


#: one corruption of each kind of entry and of each check runs in the quick suite, the others with the slow tests
QUICK_CORRUPTIONS = {
    ("blocks", "kernels-*.so", "size"),
    ("engine", "engine-*.so", "load"),
    ("models", "manifest.json", "key"),
    ("blocks", "manifest.json", "manifest"),
    ("models", "M.casadi", "hash"),
}


@pytest.mark.parametrize(
    "kind,pattern,corrupt,check",
    [
        pytest.param(
            k,
            p,
            c,
            ch,
            id=f"{k}-{p.split('-')[0].split('.')[0]}-{c.__name__.strip('_')}",
            marks=() if (k, p, ch) in QUICK_CORRUPTIONS else pytest.mark.slow,
        )
        for k, p, c, ch in CORRUPTIONS
    ],
)
def test_a_corrupt_cache_entry_is_detected_and_rebuilt(work, tmp_path, kind, pattern, corrupt, check):
    cache = tmp_path / "cache"
    for k, keys in work["entries_A"].items():  # the entries of Scenario A's run: one of each kind but models
        for key in keys:
            shutil.copytree(work["cache"] / k / key, cache / k / key)
    entry = _entry(cache, kind)
    key = entry.name
    corrupt(cache, entry, pattern)
    before = cc.entry_problem(entry, key=key)
    if check == "load":  # the files match the manifest: only loading the entry tells
        assert before is None
    else:
        assert before is not None and before.startswith(check + ":"), before

    p = _run(work["A"], tmp_path / "out", cache)
    _ok(p)
    _same(tmp_path / "out", work["refs"]["A"])
    said = [line for line in p.stderr.splitlines() if line.strip()]
    if check == "load":
        assert len(said) == 1 and f"cache entry {kind}/{key} does not load" in said[0], said
    else:
        assert said == []
    assert cc.entry_problem(entry, key=key) is None  # rebuilt in place of the corrupt one
    assert _entries(cache) == work["entries_A"] and _leftovers(cache) == []
    _all_verify(cache)


# ------------------------------------------------------------------------------------------------ concurrent runs


@pytest.mark.slow
def test_two_runs_into_one_empty_cache(work, tmp_path):
    cache = tmp_path / "cache"
    env = {"CAC_DESIGN_NOTICE_AFTER": "0"}  # every build says so: shows that both runs built
    procs = [
        subprocess.Popen(
            _argv(work["A"], tmp_path / f"out{i}"),
            env={**_env(cache), **env},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    results = [_finish(p) for p in procs]
    for rc, err in results:
        assert rc == 0, err[-3000:]
    for i in range(2):
        _same(tmp_path / f"out{i}", work["refs"]["A"])
    built = [
        {line.split(" built ", 1)[1].rsplit(" in ", 1)[0] for line in err.splitlines() if " built " in line}
        for _, err in results
    ]
    assert built[0] & built[1], built  # the runs raced: at least one entry was built by both
    assert _entries(cache) == work["entries_A"]  # one entry per key
    assert _leftovers(cache) == []
    _all_verify(cache)


def _error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("cac-design simulate: error: --out: already holds "), lines[0]
    return lines[0]


def test_two_runs_into_one_out_at_once(work, tmp_path):
    out = tmp_path / "out"
    procs = [_start(work[s], out, work["cache"]) for s in ("A", "B")]
    (rc_a, err_a), (rc_b, err_b) = (_finish(p) for p in procs)
    assert sorted([rc_a, rc_b]) == [0, 2], (err_a, err_b)
    winner, loser_err = ("A", err_b) if rc_a == 0 else ("B", err_a)
    _error_line(loser_err)
    _same(out, work["refs"][winner])  # the winner's whole set, nothing of the loser's


def test_a_run_that_finds_its_files_written_meanwhile_writes_nothing(work, tmp_path, gate):
    """Both runs pass the check before the work; the second to commit is refused at its commit."""
    out = tmp_path / "out"
    go, release = gate
    held = _start(work["A"], out, work["cache"], hold=("staged", go))
    _wait_for("the held run's staging directory", lambda: _staged(out), held)
    _ok(_run(work["B"], out, work["cache"]))  # the other run starts, works and commits meanwhile
    release()
    rc, err = _finish(held)
    assert rc == 2
    assert "written by another run while this one worked" in _error_line(err)
    _same(out, work["refs"]["B"])


@pytest.mark.slow
def test_two_forced_runs_into_one_out_leave_one_complete_set(work, tmp_path, gate):
    out = tmp_path / "out"
    _ok(_run(work["B"], out, work["cache"]))  # an old result, replaced below
    go, release = gate
    held = _start(work["A"], out, work["cache"], "--force", hold=("staged", go))
    _wait_for("the held run's staging directory", lambda: _staged(out), held)
    _ok(_run(work["B"], out, work["cache"], "--force"))
    _same(out, work["refs"]["B"], staging=1)  # the held run's staging directory is left alone
    release()
    rc, err = _finish(held)
    assert rc == 0, err
    _same(out, work["refs"]["A"])  # the last commit's whole set
    procs = [_start(work[s], out, work["cache"], "--force") for s in ("A", "B")]  # and released together
    for p in procs:
        rc, err = _finish(p)
        assert rc == 0, err
    got = _result(out)
    assert got in (work["refs"]["A"], work["refs"]["B"]), "a mixed set"


# ------------------------------------------------------------------------------------------------ unusable caches


def _drop_dac_override() -> None:  # pragma: no cover - runs in the child between fork and exec
    """As root: drop the capabilities that let root write into a read-only directory (PR_CAPBSET_DROP)."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _read_only_runner():
    """``preexec_fn`` under which a 0555 directory is read-only for the child (None if not root)."""
    if os.geteuid() != 0:
        return None
    try:
        p = subprocess.run(["true"], preexec_fn=_drop_dac_override, timeout=30)
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"running as root and cannot drop CAP_DAC_OVERRIDE for a child ({exc})")
    if p.returncode != 0:
        pytest.skip("running as root and cannot drop CAP_DAC_OVERRIDE for a child")
    return _drop_dac_override


def _one_warning(err: str, root: Path) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert f"cache {root} is not usable" in lines[0] and "working uncached" in lines[0], lines[0]


@pytest.mark.parametrize("content", [pytest.param("empty", marks=pytest.mark.slow), "warm"])
def test_a_read_only_cache_root(work, tmp_path, content):
    root = tmp_path / "ro-cache"
    if content == "warm":
        shutil.copytree(work["cache"], root)  # every entry the run needs
    else:
        root.mkdir()
    before = sorted(str(p.relative_to(root)) for p in root.rglob("*"))
    for p in [root, *root.rglob("*")]:
        p.chmod(0o555 if p.is_dir() else 0o444)
    try:
        p = _run(work["A"], tmp_path / "out", root, preexec_fn=_read_only_runner())
    finally:
        for q in [root, *root.rglob("*")]:
            q.chmod(0o755 if q.is_dir() else 0o644)
    _ok(p)
    _same(tmp_path / "out", work["refs"]["A"])
    assert sorted(str(q.relative_to(root)) for q in root.rglob("*")) == before  # nothing written into it
    if content == "warm":
        assert p.stderr.strip() == ""  # a read-only cache that holds the entries serves them
    else:
        _one_warning(p.stderr, root)


@pytest.mark.parametrize("where", [pytest.param("is-a-file", marks=pytest.mark.slow), "below-a-file"])
def test_a_cache_root_that_is_not_a_directory(work, tmp_path, where):
    f = tmp_path / "cache-file"
    f.write_text("not a directory")
    root = f if where == "is-a-file" else f / "sub"
    p = _run(work["A"], tmp_path / "out", root)
    _ok(p)
    _same(tmp_path / "out", work["refs"]["A"])
    _one_warning(p.stderr, root)
    assert f.read_text() == "not a directory"


def test_trash_of_a_dead_process_goes_at_once_and_a_live_ones_stays(tmp_path):
    """A swapped-out entry (``.trash-{key}-{host}-{pid}-{ns}``) whose process is gone is removed by the next clean-up."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    from cac_design.io import host_tag

    dead = tmp_path / f".trash-abc-{host_tag()}-{p.pid}-1"
    live = tmp_path / f".trash-abc-{host_tag()}-{os.getpid()}-2"
    for d in (dead, live):
        d.mkdir()
        (d / "lib.so").write_bytes(b"x")
    assert cc.clean_stale(tmp_path) == 1
    assert not dead.exists() and live.exists()

"""One on-disk cache for everything the toolkit generates: robot models, simulator kernels, the engine.

Layout: ``<root>/<kind>/<key>/`` holding the entry's files and ``manifest.json`` (the SHA-256 of
every file, written last).  The root is, in order: the ``cache_dir`` argument, ``$CAC_DESIGN_CACHE``,
or the user cache directory (``$XDG_CACHE_HOME/cac-design`` or ``~/.cache/cac-design``) — never the
package or the working directory.

Keys (:func:`entry_key`) hash the entry's content description together with the source of the
package modules that produce it (:func:`source_hash`), the CasADi version and the compiler, so a
code change never serves a stale entry.  An entry is built in a temporary sibling directory and
renamed into place, so two concurrent runs never see a half-written entry (the loser of a race
discards its copy).  An entry whose manifest is missing, names another entry, or whose files do not
match it in size and SHA-256 (a killed build, a truncated library, a foreign file) is rebuilt and
swapped out; so is one whose files match but do not load (:func:`get_or_load`: e.g. a library built
for another machine).  Files are never rewritten in place (a library mapped by a running process
keeps its pages): a rebuilt entry is a new directory renamed over the old one.

Leftovers of killed builds (``.build-*`` whose owner is gone, ``.trash-*``) are removed when the next
build of that kind starts.  A cache root that cannot be written (read-only, not a directory, below a
file) is reported once per process on the log and the work goes on uncached, in a private
temporary directory.
"""

from __future__ import annotations

import errno
import functools
import hashlib
import json
import logging
import os
import shutil
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

from ..io import source_hash  # noqa: F401  (re-exported: the keys' generating source, cc.source_hash)
from ..progress import (
    HELPER_THREAD_PREFIX,
    NOTICE_AFTER_S,  # noqa: F401  (re-exported)
    ensure_default_handler as _ensure_default_handler,
    notice_after as _notice_after,
)

log = logging.getLogger("cac_design")

MANIFEST = "manifest.json"
# a build that takes longer than NOTICE_AFTER_S says so (what is being built, then how long it took);
# ``$CAC_DESIGN_NOTICE_AFTER`` (seconds) overrides it, e.g. 0 to log every build (see cac_design.progress)


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache root directory (see the module docstring); not created here."""
    if cache_dir is not None and str(cache_dir) != "":
        return Path(cache_dir)
    env = os.environ.get("CAC_DESIGN_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cac-design"


@functools.cache
def _casadi_version() -> str:
    import casadi as ca

    return str(getattr(ca, "__version__", "unknown"))


def entry_key(*parts: object) -> str:
    """Key of a cache entry: SHA-256 of the parts' text (plus the CasADi version), 24 hex digits."""
    h = hashlib.sha256()
    for p in (*parts, "casadi", _casadi_version()):
        h.update(str(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def _file_hash(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


#: files of a build directory that are not part of the entry
_BOOKKEEPING = (MANIFEST, ".owner")


def write_manifest(where: Path, meta: dict | None = None, *, kind: str | None = None, key: str | None = None) -> None:
    """Record the size and SHA-256 of every file in ``where`` and the entry's kind and key (written last: its
    presence marks a complete entry)."""
    entries = [f for f in sorted(where.iterdir()) if f.is_file() and f.name not in _BOOKKEEPING]
    files = {f.name: _file_hash(f) for f in entries}
    sizes = {f.name: f.stat().st_size for f in entries}
    man = {"files": files, "sizes": sizes, "meta": meta or {}, "kind": kind, "key": key}
    (where / MANIFEST).write_text(json.dumps(man, indent=1, sort_keys=True))


def verify(where: Path, *, key: str | None = None) -> bool:
    """True if ``where`` holds a complete entry whose files match its manifest (sizes, then SHA-256) and, when
    ``key`` is given and the manifest records one, whose manifest is that entry's (not a foreign copy)."""
    return entry_problem(where, key=key) is None


def entry_problem(where: Path, *, key: str | None = None) -> str | None:
    """Why ``where`` is not a usable entry (the first check that fails, in the order :func:`verify` applies
    them: ``manifest`` missing or unreadable, ``key`` of another entry, ``size`` of a file, ``hash`` of a
    file), or None for an entry that verifies."""
    try:
        man = json.loads((where / MANIFEST).read_text())
        files = man["files"]
        if not isinstance(files, dict) or not files:
            return "manifest: lists no files"
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return f"manifest: missing or unreadable ({type(exc).__name__})"
    try:
        if key is not None and man.get("key") not in (None, key):
            return f"key: the manifest is that of entry {man.get('key')!r}"
        sizes = man.get("sizes") or {}
        for name, size in sizes.items():
            if (where / name).stat().st_size != size:
                return f"size: {name}"
        for name, digest in files.items():
            if _file_hash(where / name) != digest:
                return f"hash: {name}"
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return f"manifest: names files that cannot be read ({type(exc).__name__})"
    return None


class Notice:
    """Says on the log (stderr in the CLI) what is being built when it takes longer than NOTICE_AFTER_S."""

    def __init__(self, what: str):
        self.what = what
        self.t0 = time.perf_counter()
        self.said = False
        self.after = _notice_after()
        self.timer = threading.Timer(self.after, self._say)
        self.timer.daemon = True
        self.timer.name = HELPER_THREAD_PREFIX + "build-notice"

    def _say(self):
        _ensure_default_handler()
        self.said = True
        log.info("building %s ...", self.what)

    def __enter__(self):
        self.timer.start()
        return self

    def __exit__(self, *exc):
        self.timer.cancel()
        dt = time.perf_counter() - self.t0
        if self.said or dt > self.after:
            if not self.said:
                _ensure_default_handler()
                log.info("building %s ...", self.what)
            log.info("built %s in %.1f s", self.what, dt)
        return False


_WARNED: set[str] = set()
_WARN_LOCK = threading.Lock()


def warn_unusable(root: Path, reason: object) -> None:
    """Say once per process and root that the cache cannot be written and the work goes on uncached."""
    with _WARN_LOCK:
        if str(root) in _WARNED:
            return
        _WARNED.add(str(root))
    log.warning("cache %s is not usable (%s); working uncached", root, reason)


def begin(
    kind: str, key: str, *, cache_dir: str | os.PathLike | None = None, use_cache: bool = True
) -> tuple[Path, bool]:
    """A fresh directory to build entry ``kind/key`` in: ``(path, cached)``.

    ``cached`` is False when the cache is not used (``use_cache=False``) or not usable (a read-only or
    invalid root, with a warning once per process): the entry then lives in a private temporary directory
    until the process exits and :func:`commit` leaves it there.  The build directory holds its owner's lock
    (:func:`cac_design.io.hold_owner_lock`), so that :func:`clean_stale` can tell a killed build from a
    running one.
    """
    if use_cache:
        root = cache_root(cache_dir)
        parent = root / kind
        try:
            if root.exists() and not root.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, "not a directory", str(root))
            parent.mkdir(parents=True, exist_ok=True)
            clean_stale(parent)
            from ..io import current_umask, hold_owner_lock, host_tag

            tmp = Path(tempfile.mkdtemp(prefix=f".build-{key}-{host_tag()}-{os.getpid()}-", dir=parent))
            fd = hold_owner_lock(tmp)
            if fd is not None:
                _OWNER_FDS[str(tmp)] = fd
            os.chmod(tmp, 0o777 & ~current_umask())  # a shared cache stays readable (mkdtemp gives 0700)
            return tmp, True
        except OSError as exc:
            warn_unusable(root, exc.strerror or exc)
    tmp = Path(tempfile.mkdtemp(prefix=f"cac-design-{kind}-"))
    _TEMP_DIRS.append(tmp)
    return tmp, False


#: lock files held by this process's build directories (released when the entry is committed or aborted)
_OWNER_FDS: dict[str, int] = {}


def _release(tmp: Path) -> None:
    # the lock file goes first, then its lock: an unlocked .owner would tell clean_stale (in another process)
    # that this live build's owner is gone; without one, the owner is asked by its PID
    try:
        (tmp / ".owner").unlink()
    except OSError:
        pass
    fd = _OWNER_FDS.pop(str(tmp), None)
    if fd is not None:
        try:
            os.close(fd)
        except OSError:
            pass


def commit(
    tmp: Path,
    kind: str,
    key: str,
    *,
    cached: bool,
    cache_dir: str | os.PathLike | None = None,
    meta: dict | None = None,
    replace: bool = False,
) -> Path:
    """Write the manifest of a built entry and rename it into place (swapping out a corrupt one).

    ``replace``: the entry in place is known to be bad (it verified but did not load): swap it out even
    though its files match its manifest.
    """
    _release(tmp)
    write_manifest(tmp, meta, kind=kind, key=key)
    if not cached:
        return tmp
    final = cache_root(cache_dir) / kind / key
    if final.exists() or final.is_symlink():  # a corrupt or incomplete entry (or a race already won): swap it out
        if not replace and verify(final, key=key):
            shutil.rmtree(tmp, ignore_errors=True)
            return final
        from ..io import host_tag

        # named like a build directory (PREFIX-KEY-HOST-PID-…), so that io.owner_is_dead can ask for its owner
        trash = final.parent / f".trash-{key}-{host_tag()}-{os.getpid()}-{time.monotonic_ns()}"
        try:
            os.rename(final, trash)  # never rewritten in place: a process that mapped its library keeps it
        except OSError:
            pass
        _remove(trash)
    try:
        os.rename(tmp, final)
    except OSError:  # another run won the race; its entry is complete
        shutil.rmtree(tmp, ignore_errors=True)
        if not verify(final, key=key):
            raise
    return final


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except OSError:
            pass


def abort(tmp: Path) -> None:
    _release(tmp)
    shutil.rmtree(tmp, ignore_errors=True)


def get_or_build(
    kind: str,
    key: str,
    build: Callable[[Path], dict | None],
    *,
    what: str,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
) -> tuple[Path, bool]:
    """The directory of cache entry ``kind/key``, built by ``build(tmpdir)`` if missing or corrupt.

    Returns ``(path, built)``.  ``build`` writes the entry's files into the directory it is given and
    may return metadata for the manifest.
    """
    final = cache_root(cache_dir) / kind / key
    if use_cache and verify(final, key=key):
        return final, False
    return _build(kind, key, build, what=what, cache_dir=cache_dir, use_cache=use_cache), True


def _build(
    kind: str,
    key: str,
    build: Callable[[Path], dict | None],
    *,
    what: str,
    cache_dir: str | os.PathLike | None,
    use_cache: bool,
    replace: bool = False,
) -> Path:
    with Notice(what):
        tmp, cached = begin(kind, key, cache_dir=cache_dir, use_cache=use_cache)
        try:
            meta = build(tmp)
            return commit(tmp, kind, key, cached=cached, cache_dir=cache_dir, meta=meta, replace=replace)
        except BaseException:
            abort(tmp)
            raise


T = TypeVar("T")


def get_or_load(
    kind: str,
    key: str,
    build: Callable[[Path], dict | None],
    load: Callable[[Path], T],
    *,
    what: str,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
) -> tuple[T, Path, bool]:
    """:func:`get_or_build`, then ``load(path)``; an entry that verifies but does not load is rebuilt once.

    Returns ``(loaded, path, built)``.  A load that fails again after the rebuild raises
    :class:`~cac_design.errors.CacError` naming the entry.
    """
    path, built = get_or_build(kind, key, build, what=what, cache_dir=cache_dir, use_cache=use_cache)
    try:
        return load(path), path, built
    except Exception as exc:
        if built:
            raise load_error(kind, key, exc) from None
        log.warning(
            "cache entry %s/%s does not load (%s: %s); rebuilding it",
            kind,
            key,
            type(exc).__name__,
            " ".join(str(exc).split())[:200],
        )
    path = _build(kind, key, build, what=what, cache_dir=cache_dir, use_cache=use_cache, replace=True)
    try:
        return load(path), path, True
    except Exception as exc:
        raise load_error(kind, key, exc) from None


def load_error(kind: str, key: str, exc: Exception) -> Exception:
    from ..errors import CacError

    return CacError(
        f"cache entry {kind}/{key} does not load even when freshly built ({type(exc).__name__}: "
        f"{' '.join(str(exc).split())[:200]})"
    )


_TEMP_DIRS: list[Path] = []


def _cleanup_temp_dirs():  # pragma: no cover - at exit
    for d in _TEMP_DIRS:
        shutil.rmtree(d, ignore_errors=True)


import atexit  # noqa: E402

atexit.register(_cleanup_temp_dirs)


def clean_stale(kind_dir: Path, older_than_s: float = 3600.0, prefixes: Iterable[str] = (".build-", ".trash-")) -> int:
    """Remove leftovers of killed builds; returns the count.

    A ``.build-*`` directory goes when its owner is gone (:func:`cac_design.io.owner_is_dead`: its lock is
    free, or its PID is dead on this host) or it is older than ``older_than_s``; a ``.trash-*`` one (an
    entry being swapped out) when it is older than a minute or its owner is gone.
    """
    from ..io import owner_is_dead

    n = 0
    try:
        items = list(kind_dir.iterdir())
    except OSError:
        return 0
    now = time.time()
    for p in items:
        if not any(p.name.startswith(pre) for pre in prefixes):
            continue
        try:
            age = now - p.stat().st_mtime
        except OSError:
            continue
        if p.name.startswith(".build-"):
            stale = age > older_than_s or (age > 1.0 and owner_is_dead(p, ".build-"))
        else:  # its owner is the process that swapped the entry out
            stale = age > min(60.0, older_than_s) or owner_is_dead(p, ".trash-")
        if stale:
            _remove(p)
            n += 1
    return n

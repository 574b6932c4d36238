"""One on-disk cache for everything the toolkit generates: robot models, simulator kernels, the engine.

Layout: ``<root>/<kind>/<key>/`` holding the entry's files and ``manifest.json`` (the SHA-256 of
every file, written last).  The root is, in order: the ``cache_dir`` argument, ``$CAC_DESIGN_CACHE``,
or the user cache directory (``$XDG_CACHE_HOME/cac-design`` or ``~/.cache/cac-design``) — never the
package or the working directory.

Keys (:func:`entry_key`) hash the entry's content description together with the source of the
package modules that produce it (:func:`source_hash`), the CasADi version and the compiler, so a
code change never serves a stale entry.  An entry is built in a temporary sibling directory and
renamed into place, so two concurrent runs never see a half-written entry (the loser of a race
discards its copy).  An entry whose manifest is missing or whose files do not match it (a killed
build, a truncated library, a foreign file) is rebuilt and swapped out.
"""

from __future__ import annotations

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

log = logging.getLogger("cac_design")

MANIFEST = "manifest.json"
#: a build that takes longer than this says so (what is being built, then how long it took);
#: ``$CAC_DESIGN_NOTICE_AFTER`` (seconds) overrides it, e.g. 0 to log every build
NOTICE_AFTER_S = 1.0


def _notice_after() -> float:
    try:
        return float(os.environ.get("CAC_DESIGN_NOTICE_AFTER", NOTICE_AFTER_S))
    except ValueError:
        return NOTICE_AFTER_S

_PKG = Path(__file__).resolve().parent.parent


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache root directory (see the module docstring); not created here."""
    if cache_dir is not None and str(cache_dir) != "":
        return Path(cache_dir)
    env = os.environ.get("CAC_DESIGN_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cac-design"


_SRC_MEMO: dict[tuple[str, ...], str] = {}


def source_hash(*parts: str) -> str:
    """SHA-256 of package source files, given relative to the package (``"sim/controllers.py"``) or as
    directories (``"symbolic"``: every ``.py`` below it); memoised per process."""
    key = tuple(parts)
    if key not in _SRC_MEMO:
        h = hashlib.sha256()
        for part in parts:
            p = _PKG / part
            files = sorted(p.rglob("*.py")) + sorted(p.rglob("*.c")) if p.is_dir() else [p]
            for f in files:
                h.update(str(f.relative_to(_PKG)).encode())
                h.update(b"\0")
                h.update(f.read_bytes())
        _SRC_MEMO[key] = h.hexdigest()
    return _SRC_MEMO[key]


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


def write_manifest(where: Path, meta: dict | None = None) -> None:
    """Record the SHA-256 of every file in ``where`` (written last: its presence marks a complete entry)."""
    files = {f.name: _file_hash(f) for f in sorted(where.iterdir()) if f.is_file() and f.name != MANIFEST}
    (where / MANIFEST).write_text(json.dumps({"files": files, "meta": meta or {}}, indent=1, sort_keys=True))


def verify(where: Path) -> bool:
    """True if ``where`` holds a complete entry whose files match its manifest."""
    try:
        man = json.loads((where / MANIFEST).read_text())
        files = man["files"]
        return bool(files) and all(_file_hash(where / name) == digest for name, digest in files.items())
    except (OSError, ValueError, KeyError, TypeError):
        return False


class Notice:
    """Says on the log (stderr in the CLI) what is being built when it takes longer than NOTICE_AFTER_S."""

    def __init__(self, what: str):
        self.what = what
        self.t0 = time.perf_counter()
        self.said = False
        self.after = _notice_after()
        self.timer = threading.Timer(self.after, self._say)
        self.timer.daemon = True

    def _say(self):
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
                log.info("building %s ...", self.what)
            log.info("built %s in %.1f s", self.what, dt)
        return False


def begin(kind: str, key: str, *, cache_dir: str | os.PathLike | None = None,
          use_cache: bool = True) -> tuple[Path, bool]:
    """A fresh directory to build entry ``kind/key`` in: ``(path, cached)``.

    ``cached`` is False when the cache is not used (``use_cache=False``) or not usable (a read-only or
    invalid root, with a warning): the entry then lives in a private temporary directory until the
    process exits and :func:`commit` leaves it there.
    """
    if use_cache:
        parent = cache_root(cache_dir) / kind
        try:
            parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f".build-{key}-", dir=parent))
            from ..io import current_umask

            os.chmod(tmp, 0o777 & ~current_umask())  # a shared cache stays readable (mkdtemp gives 0700)
            return tmp, True
        except OSError as exc:
            log.warning("cache %s is not usable (%s); working uncached", cache_root(cache_dir), exc.strerror or exc)
    tmp = Path(tempfile.mkdtemp(prefix=f"cac-design-{kind}-"))
    _TEMP_DIRS.append(tmp)
    return tmp, False


def commit(tmp: Path, kind: str, key: str, *, cached: bool, cache_dir: str | os.PathLike | None = None,
           meta: dict | None = None) -> Path:
    """Write the manifest of a built entry and rename it into place (swapping out a corrupt one)."""
    write_manifest(tmp, meta)
    if not cached:
        return tmp
    final = cache_root(cache_dir) / kind / key
    if final.exists():  # a corrupt or incomplete entry (or a race already won): swap it out
        if verify(final):
            shutil.rmtree(tmp, ignore_errors=True)
            return final
        trash = final.parent / f".trash-{key}-{os.getpid()}-{time.monotonic_ns()}"
        try:
            os.rename(final, trash)
        except OSError:
            pass
        shutil.rmtree(trash, ignore_errors=True)
    try:
        os.rename(tmp, final)
    except OSError:  # another run won the race; its entry is complete
        shutil.rmtree(tmp, ignore_errors=True)
        if not verify(final):
            raise
    return final


def abort(tmp: Path) -> None:
    shutil.rmtree(tmp, ignore_errors=True)


def get_or_build(kind: str, key: str, build: Callable[[Path], dict | None], *, what: str,
                 cache_dir: str | os.PathLike | None = None, use_cache: bool = True) -> tuple[Path, bool]:
    """The directory of cache entry ``kind/key``, built by ``build(tmpdir)`` if missing or corrupt.

    Returns ``(path, built)``.  ``build`` writes the entry's files into the directory it is given and
    may return metadata for the manifest.
    """
    final = cache_root(cache_dir) / kind / key
    if use_cache and verify(final):
        return final, False
    with Notice(what):
        tmp, cached = begin(kind, key, cache_dir=cache_dir, use_cache=use_cache)
        try:
            meta = build(tmp)
            return commit(tmp, kind, key, cached=cached, cache_dir=cache_dir, meta=meta), True
        except BaseException:
            abort(tmp)
            raise


_TEMP_DIRS: list[Path] = []


def _cleanup_temp_dirs():  # pragma: no cover - at exit
    for d in _TEMP_DIRS:
        shutil.rmtree(d, ignore_errors=True)


import atexit  # noqa: E402

atexit.register(_cleanup_temp_dirs)


def clean_stale(kind_dir: Path, older_than_s: float = 3600.0, prefixes: Iterable[str] = (".build-", ".trash-")) -> int:
    """Remove leftovers of killed builds (temporary siblings older than ``older_than_s``); returns the count."""
    n = 0
    try:
        items = list(kind_dir.iterdir())
    except OSError:
        return 0
    now = time.time()
    for p in items:
        if any(p.name.startswith(pre) for pre in prefixes):
            try:
                if now - p.stat().st_mtime > older_than_s:
                    shutil.rmtree(p, ignore_errors=True)
                    n += 1
            except OSError:
                pass
    return n

"""Safe input and output: bounded, checked reading of user files; atomic writes; output sets written as a unit.

Reading: :func:`read_text_input` and :func:`load_toml` refuse a missing file, a directory, a file beyond
:data:`~cac_design.limits.MAX_INPUT_BYTES` and bytes that are not UTF-8, each with an
:class:`~cac_design.errors.InputError` naming the field; :func:`read_two_column_csv` bounds rows and fields too.

Writing: :class:`OutputSet` is what every command uses for its results.  It checks the whole set of files
for collisions and the directory for writability *before* the work starts, has the files written into a
private staging directory inside the output directory, and moves them into place under a lock
(``flock`` on the directory), re-checking collisions there, so that two runs into one directory never
silently replace each other.  A run killed before its commit leaves only its staging directory, which the
next command on that directory removes; one killed during its commit is completed (rolled forward) by the
next.  Files and directories get the permissions a plain ``open()`` or ``mkdir()`` would give them (0666
or 0777 less the process umask; an existing file keeps its mode).  Errors name the library field ``out``;
the command line maps it to its ``--out`` flag.
"""

from __future__ import annotations

import csv
import errno
import hashlib
import json
import os
import shutil
import socket
import stat
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from .errors import CacError, InputError
from .limits import MAX_CSV_BYTES, MAX_CSV_FIELD, MAX_CSV_ROWS, MAX_INPUT_BYTES

if TYPE_CHECKING:
    import numpy as np

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux ``/proc``).

    Examples
    --------
    >>> 0 <= current_umask() <= 0o777
    True
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # portable fallback: set and restore (guarded against other threads of this module)
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _file_mode(path: Path) -> int:
    """The mode ``open(path, "w")`` would leave: an existing file's own, else 0666 & ~umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        return 0o666 & ~current_umask()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place.

    The file ends up with the mode a plain ``open(path, "wb")`` would give it (``mkstemp`` alone would leave
    0600); missing parent directories are created with the usual 0777 & ~umask.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = atomic_write_bytes(pathlib.Path(d) / "a" / "x.bin", b"abc")
    ...     p.read_bytes()
    b'abc'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = _file_mode(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}-", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            os.fchmod(fh.fileno(), mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically write UTF-8 text (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Atomically write ``obj`` as indented, key-sorted JSON with a trailing newline."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def check_out_dir(path: str | os.PathLike[str], names: Sequence[str], force: bool) -> Path:
    """Refuse (``InputError`` naming ``out``) if any of ``names`` exists in ``path``; create nothing.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = atomic_write_text(pathlib.Path(d) / "report.md", "# old")
    ...     try:
    ...         check_out_dir(d, ["report.md"], force=False)
    ...     except InputError as e:
    ...         print(e.field, "|", e.reason)
    out | already holds report.md; pass force=True to overwrite
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("out", str(out), "exists and is not a directory")
    if not force:
        clash = sorted(n for n in names if (out / n).exists())
        if clash:
            raise InputError("out", str(out), f"already holds {', '.join(clash)}; pass force=True to overwrite")
    return out


def prepare_out_dir(path: str | os.PathLike[str], names: Sequence[str], force: bool) -> Path:
    """Create the output directory ``path``; refuse if any of ``names`` already exists there.

    Existing results are never silently clobbered: unless ``force`` is true, an
    :class:`InputError` naming ``out`` is raised before anything is written.
    """
    out = check_out_dir(path, names, force)
    out.mkdir(parents=True, exist_ok=True)
    return out


T = TypeVar("T")

#: prefix of an output set's staging directory inside the output directory (``.cac-design-partial-HOST-PID-XXXX``)
STAGING_PREFIX = ".cac-design-partial-"
#: marker file inside a staging directory: its commit has started (the file lists what it moves)
COMMIT_MARKER = ".commit"
#: file inside a staging (or cache build) directory that its owner keeps locked while it lives
OWNER_FILE = ".owner"
#: leftovers whose owner cannot be asked (another host, an old temporary file) are removed after this long
STALE_AFTER_S = 24 * 3600.0


class OutputError(CacError):
    """Results could not be written (e.g. the disk filled up): exit code 1, one line."""


def _try_flock(fd: int, *, blocking: bool) -> bool | None:
    """Lock ``fd`` exclusively: True if locked, False if another process holds it, None if unsupported."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        return True
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            return False
        return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _owner(name: str, prefix: str) -> tuple[str, int] | None:
    """(host, pid) encoded in a staging or build directory's name (``PREFIX…-HOST-PID-RANDOM``), if any."""
    parts = name[len(prefix) :].split("-")  # RANDOM (from mkdtemp) and HOST (sanitised) contain no '-'
    if len(parts) < 3:
        return None
    try:
        return parts[-3], int(parts[-2])
    except ValueError:
        return None


def host_tag() -> str:
    """This machine's name as it appears in staging and build directory names (letters, digits and '_')."""
    return _host()


def _host() -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in socket.gethostname())[:40] or "host"


def owner_is_dead(path: Path, prefix: str) -> bool:
    """True if the process that made ``path`` (a staging or build directory named PREFIX-HOST-PID-…) is gone.

    The owner keeps an ``flock`` on the directory's :data:`OWNER_FILE` while it lives; where locks are
    unsupported (or the file is missing), a dead PID on this host (or, from another host, an age beyond
    :data:`STALE_AFTER_S`) says so.
    """
    try:
        fd = os.open(path / OWNER_FILE, os.O_RDONLY)
    except OSError:
        fd = -1
    if fd < 0:
        got = None
    else:
        try:
            got = _try_flock(fd, blocking=False)
        finally:
            os.close(fd)  # closing releases the probe's lock
    if got is not None:
        return got
    who = _owner(path.name, prefix)
    if who is not None and who[0] == _host():
        return not _pid_alive(who[1])
    try:
        return time.time() - path.stat().st_mtime > STALE_AFTER_S
    except OSError:
        return False


def _stale_tmp(p: Path) -> bool:
    """A ``.NAME.PID-XXXX.tmp`` of :func:`atomic_write_bytes` whose writer is gone (or an old one without PID)."""
    stem = p.name[: -len(".tmp")]
    tag = stem.rsplit(".", 1)[-1]
    pid = tag.split("-", 1)[0]
    if pid.isdigit() and "-" in tag:
        return not _pid_alive(int(pid))
    try:
        return time.time() - p.stat().st_mtime > 3600.0
    except OSError:
        return False


def _move_into(src_root: Path, rel: Sequence[str], dst_root: Path) -> None:
    for name in rel:
        src, dst = src_root / name, dst_root / name
        if not src.exists():  # already moved (a commit that is being completed)
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        try:  # a replaced file keeps its mode, as with a plain open()
            os.chmod(src, stat.S_IMODE(os.stat(dst).st_mode))
        except OSError:
            pass
        os.replace(src, dst)


def hold_owner_lock(directory: Path) -> int | None:
    """Create ``directory/OWNER_FILE`` and lock it for the life of this process (or until closed); its fd."""
    try:
        fd = os.open(directory / OWNER_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        return None
    _try_flock(fd, blocking=False)
    return fd


def _files_below(root: Path) -> list[str]:
    out = []
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            rel = os.path.relpath(os.path.join(dirpath, f), root)
            if rel in (COMMIT_MARKER, OWNER_FILE) or (f.startswith(".") and f.endswith(".tmp")):
                continue
            out.append(rel)
    return sorted(out)


def clean_output_dir(out: Path) -> list[str]:
    """Remove what killed runs left in ``out``: staging directories of dead owners (completing those whose
    commit had started) and stale temporary files; returns what was done (for tests and logs)."""
    done: list[str] = []
    try:
        entries = list(out.iterdir())
    except OSError:
        return done
    for p in entries:
        name = p.name
        if name.startswith(STAGING_PREFIX) and p.is_dir():
            if not owner_is_dead(p, STAGING_PREFIX):
                continue
            marker = p / COMMIT_MARKER
            if marker.is_file():
                try:
                    names = json.loads(marker.read_text(encoding="utf-8"))["files"]
                    _move_into(p, names, out)
                    done.append(f"completed {name}")
                except (OSError, ValueError, KeyError, TypeError):
                    pass
            shutil.rmtree(p, ignore_errors=True)
            done.append(f"removed {name}")
        elif name.startswith(".") and name.endswith(".tmp") and p.is_file() and _stale_tmp(p):
            try:
                p.unlink()
                done.append(f"removed {name}")
            except OSError:
                pass
    return done


def _relocate(result: Any, stage: Path, out: Path) -> Any:
    """Paths (or lists of paths) inside ``stage`` as the same paths inside ``out``; anything else unchanged."""
    if isinstance(result, (list, tuple)):
        return type(result)(_relocate(r, stage, out) for r in result)
    if isinstance(result, Path):
        try:
            return out / result.relative_to(stage)
        except ValueError:
            return result
    return result


def _mkdir_checked(out: Path, field: str) -> list[Path]:
    """Create ``out`` (and parents) or say why not; returns the directories created, outermost first."""
    if out.exists() and not out.is_dir():
        raise InputError(field, str(out), "exists and is not a directory")
    missing = []
    p = out
    while not p.exists():
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    if p.exists() and not p.is_dir():
        raise InputError(field, str(out), f"lies below {p}, which is a file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except NotADirectoryError:
        raise InputError(field, str(out), "lies below a file, not a directory") from None
    except OSError as exc:
        raise InputError(field, str(out), f"cannot be created ({exc.strerror or exc})") from None
    return list(reversed(missing))


class OutputSet:
    """The files of one result: checked before the work, written as a unit.

    Parameters
    ----------
    path
        The output directory (created now if missing, so that it is known to be writable).
    names
        Every file (or directory of files) the command will write, relative to ``path``: each is refused
        if it exists (unless ``force``) before any work starts.
    force
        Replace existing files of the set.
    field
        The library field named in errors (the CLI maps ``out`` to ``--out``).

    Use it as a context manager around the work; :meth:`commit` writes::

        with OutputSet(out, ["summary.json", "trajectory.csv"], force=False) as oset:   # refuses here
            result = compute()                                                            # the work
            oset.commit(lambda d: write_files(result, d))                                 # all or nothing

    The writer writes into a private staging directory ``d`` inside ``path``; :meth:`commit` then takes
    the directory's lock, refuses (unless ``force``) any file another run wrote meanwhile, and moves the
    files into place.  Leaving the block without a commit (an error, or a result not to be written)
    removes the staging directory, and the output directory too if this set created it and it is empty.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with OutputSet(pathlib.Path(d) / "run", ["a.txt", "b.txt"]) as oset:
    ...         _ = oset.commit(lambda s: [atomic_write_text(s / n, n) for n in ("a.txt", "b.txt")])
    ...     sorted(p.name for p in (pathlib.Path(d) / "run").iterdir())
    ['a.txt', 'b.txt']
    """

    def __init__(self, path: str | os.PathLike[str], names: Sequence[str], force: bool = False, *, field: str = "out"):
        self.out = Path(path)
        self.names = tuple(names)
        self.force = bool(force)
        self.field = field
        self.committed = False
        self._stage: Path | None = None
        self._stage_fd: int | None = None
        self._created: list[Path] = []
        self._prepare()

    # -- before the work ---------------------------------------------------------------------
    def _prepare(self) -> None:
        self._created = _mkdir_checked(self.out, self.field)
        try:
            with self._locked():  # cleaning and creating the stage under one lock: no cleaner sees it unowned
                clean_output_dir(self.out)
                self._check_collisions(self.names)
                self._stage = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{_host()}-{os.getpid()}-", dir=self.out))
                self._stage_fd = hold_owner_lock(self._stage)  # held while this process lives: the stage is ours
        except InputError:
            self._remove_created()
            raise
        except OSError as exc:
            self._close_stage()
            self._remove_created()
            raise InputError(self.field, str(self.out), f"is not writable ({exc.strerror or exc})") from None

    def _check_collisions(self, names: Sequence[str], *, during: str = "") -> None:
        if self.force:
            return
        clash = []
        for n in names:
            p = self.out / n
            if p.is_dir():
                try:
                    if any(p.iterdir()):
                        clash.append(n)
                except OSError:
                    clash.append(n)
            elif p.exists() or p.is_symlink():
                clash.append(n)
        if clash:
            shown = ", ".join(sorted(clash)[:20]) + (f" and {len(clash) - 20} more" if len(clash) > 20 else "")
            raise InputError(self.field, str(self.out), f"already holds {shown}{during}; pass force=True to overwrite")

    @contextmanager
    def _locked(self) -> Iterator[None]:
        try:
            fd = os.open(self.out, os.O_RDONLY)
        except OSError:  # pragma: no cover - the directory vanished
            yield
            return
        try:
            _try_flock(fd, blocking=True)
            yield
        finally:
            os.close(fd)

    # -- the write ---------------------------------------------------------------------------
    @property
    def staging(self) -> Path:
        """The private directory the writer writes into."""
        if self._stage is None:
            raise RuntimeError("output set already closed")
        return self._stage

    def commit(self, write: Callable[[Path], T]) -> T:
        """Have ``write(staging_dir)`` write the files, then move them all into the output directory.

        Raises :class:`InputError` (naming the field) if, without ``force``, another run wrote one of the
        files meanwhile (nothing of this set is then written), and :class:`OutputError` if the files cannot
        be written (e.g. no space left).
        """
        stage = self.staging
        try:
            result = _relocate(write(stage), stage, self.out)
        except OSError as exc:
            self.discard()
            raise OutputError(f"{self.field}: cannot write into {self.out} ({exc.strerror or exc})") from None
        files = _files_below(stage)
        try:
            with self._locked():
                clean_output_dir(self.out)
                self._check_collisions(files, during=" (written by another run while this one worked)")
                (stage / COMMIT_MARKER).write_text(json.dumps({"files": files}), encoding="utf-8")
                _move_into(stage, files, self.out)
                self.committed = True
                self._close_stage()
        except OSError as exc:
            self.discard()
            raise OutputError(f"{self.field}: cannot write into {self.out} ({exc.strerror or exc})") from None
        except BaseException:
            self.discard()
            raise
        return result

    # -- the end -----------------------------------------------------------------------------
    def _close_stage(self) -> None:
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
        if self._stage_fd is not None:
            try:
                os.close(self._stage_fd)
            except OSError:
                pass
            self._stage_fd = None

    def _remove_created(self) -> None:
        for d in reversed(self._created):  # innermost first; only if empty
            try:
                d.rmdir()
            except OSError:
                break
        self._created = []

    def discard(self) -> None:
        """Remove the staging directory (and the output directory, if this set created it and it is empty)."""
        self._close_stage()
        if not self.committed:
            self._remove_created()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()


def write_output_set(
    path: str | os.PathLike[str], names: Sequence[str], force: bool, write: Callable[[Path], T], *, field: str = "out"
) -> T:
    """:class:`OutputSet` in one call, for work that is already done: check, write, commit.

    A list of paths that ``write`` returns (inside the staging directory) comes back as the committed paths.
    """
    with OutputSet(path, names, force, field=field) as oset:
        return oset.commit(write)


def read_text_input(
    path: str | os.PathLike[str], field: str, *, what: str = "file", max_bytes: int = MAX_INPUT_BYTES
) -> str:
    r"""The UTF-8 text of a user's file, or an :class:`InputError` naming ``field`` (never an ``OSError``).

    Refused: a missing file, a directory or other non-regular file, more than ``max_bytes`` bytes, bytes
    that are not UTF-8, a file that cannot be read.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = pathlib.Path(d) / "x.toml"
    ...     _ = p.write_bytes(b"a = 1\n\xff")
    ...     try:
    ...         read_text_input(p, "scenario")
    ...     except InputError as e:
    ...         print(e.reason)
    is not UTF-8 text (byte 0xff at offset 6)
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(field, str(path), "file not found") from None
    except OSError as exc:
        raise InputError(field, str(path), f"cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(field, str(path), f"is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(field, str(path), f"is not a regular {what}")
    if st.st_size > max_bytes:
        raise InputError(field, str(path), f"is {st.st_size} bytes (limit {max_bytes})")
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(field, str(path), f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise InputError(field, str(path), f"is more than {max_bytes} bytes (limit)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            field, str(path), f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


def load_toml(path: str | os.PathLike[str], field: str, *, what: str = "file") -> dict[str, Any]:
    """Parse a user's TOML file (read by :func:`read_text_input`); errors name ``field``."""
    import tomllib

    text = read_text_input(path, field, what=what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(field, str(path), f"not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(field, str(path), "not valid TOML: nested too deeply") from None


def read_two_column_csv(path: str | os.PathLike[str], field: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Rows (t, value) of a CSV file; a header line and ``#`` comment lines are skipped.

    Raises :class:`InputError` naming ``field`` for a missing or unreadable file, a directory, bytes that are
    not UTF-8, more than :data:`~cac_design.limits.MAX_CSV_ROWS` rows or
    :data:`~cac_design.limits.MAX_CSV_BYTES` bytes, a field longer than
    :data:`~cac_design.limits.MAX_CSV_FIELD` characters, or a row that is not two numbers.
    """
    text = read_text_input(path, field, what="CSV file", max_bytes=MAX_CSV_BYTES)
    ts: list[float] = []
    vs: list[float] = []
    lines = text.splitlines()
    if len(lines) > MAX_CSV_ROWS + 1:  # one header line
        raise InputError(field, str(path), f"has {len(lines)} lines (limit {MAX_CSV_ROWS} rows)")
    first = True
    for i, line in enumerate(lines):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        header_allowed, first = first, False
        if len(line) > 2 * MAX_CSV_FIELD + 16:
            raise InputError(field, str(path), f"row {i + 1} is longer than {2 * MAX_CSV_FIELD} characters")
        try:
            row = next(csv.reader([line]))
        except csv.Error as exc:
            raise InputError(field, str(path), f"row {i + 1} is not CSV ({exc})") from None
        try:
            if len(row) < 2 or any(len(x) > MAX_CSV_FIELD for x in row[:2]):
                raise ValueError
            t, v = float(row[0]), float(row[1])
        except ValueError:
            if header_allowed:
                continue  # header
            raise InputError(field, str(path), f"row {i + 1} is not two numbers") from None
        ts.append(t)
        vs.append(v)
    return tuple(ts), tuple(vs)


def check_trace(
    times: Any, values: Any, field: str, source: str, what: str = "values"
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a recorded trace (≥ 2 rows, strictly increasing finite times, finite values).

    Returns ``(t, v)`` as float arrays; raises :class:`InputError` naming ``field`` otherwise.
    """
    import numpy as np

    from .limits import MAX_MAGNITUDE

    if len(times) > MAX_CSV_ROWS:
        raise InputError(field, source, f"has {len(times)} rows (limit {MAX_CSV_ROWS})")
    t = np.asarray(times, float)
    v = np.asarray(values, float)
    if t.ndim != 1 or t.size < 2 or t.size != v.size:
        raise InputError(field, source, "needs at least two rows of (t, value)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError(field, source, "times must be finite and strictly increasing")
    if not np.all(np.isfinite(v)):
        raise InputError(field, source, f"{what} must be finite")
    if np.abs(t).max() > MAX_MAGNITUDE or np.abs(v).max() > MAX_MAGNITUDE:
        raise InputError(field, source, f"times and {what} must lie within ±{MAX_MAGNITUDE:g}")
    return t, v


_PKG = Path(__file__).resolve().parent
_SRC_MEMO: dict[tuple[str, ...], str] = {}


def source_hash(*parts: str) -> str:
    """SHA-256 of package source files, given relative to the package (``"sim/controllers.py"``) or as
    directories (``"symbolic"``: every ``.py`` below it); memoised per process.

    What a cache key names as its generating source, and what a Dask worker's package is compared by.
    """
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

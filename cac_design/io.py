"""Safe output: atomic writes and output directories that are not silently clobbered.

Files and directories get the permissions a plain ``open()`` or ``mkdir()`` would give them (0666 or 0777
less the process umask; an existing file keeps its mode), although each file is first written to a private
temporary file and renamed into place.  Errors name the library field ``out``; the command line maps it
to its ``--out`` flag.
"""

from __future__ import annotations

import csv
import json
import os
import stat
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import InputError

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
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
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


def read_two_column_csv(path: str | os.PathLike[str], field: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Rows (t, value) of a CSV file; a header line and ``#`` comment lines are skipped.

    Raises :class:`InputError` naming ``field`` for a missing file or a row that is not two numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(field, str(path), "file not found")
    ts, vs = [], []
    with p.open(newline="") as fh:
        for i, row in enumerate(csv.reader(fh)):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                ts.append(float(row[0]))
                vs.append(float(row[1]))
            except (ValueError, IndexError):
                if i == 0:
                    continue  # header
                raise InputError(field, str(path), f"row {i + 1} is not two numbers") from None
    return tuple(ts), tuple(vs)


def check_trace(times: Any, values: Any, field: str, source: str,
                what: str = "values") -> tuple[np.ndarray, np.ndarray]:
    """Validate a recorded trace (≥ 2 rows, strictly increasing finite times, finite values).

    Returns ``(t, v)`` as float arrays; raises :class:`InputError` naming ``field`` otherwise.
    """
    import numpy as np

    t = np.asarray(times, float)
    v = np.asarray(values, float)
    if t.ndim != 1 or t.size < 2 or t.size != v.size:
        raise InputError(field, source, "needs at least two rows of (t, value)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError(field, source, "times must be finite and strictly increasing")
    if not np.all(np.isfinite(v)):
        raise InputError(field, source, f"{what} must be finite")
    return t, v

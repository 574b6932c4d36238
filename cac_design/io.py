"""Safe output: atomic writes and output directories that are not silently clobbered."""

from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .errors import InputError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomically write UTF-8 text (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomically write ``obj`` as indented, key-sorted JSON with a trailing newline."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def check_out_dir(path: str | os.PathLike, names: list[str] | tuple[str, ...], force: bool) -> Path:
    """Refuse (``InputError`` naming ``--out``) if any of ``names`` exists in ``path``; create nothing."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "exists and is not a directory")
    if not force:
        clash = sorted(n for n in names if (out / n).exists())
        if clash:
            raise InputError("--out", str(out), f"already holds {', '.join(clash)}; pass --force to overwrite")
    return out


def prepare_out_dir(path: str | os.PathLike, names: list[str] | tuple[str, ...], force: bool) -> Path:
    """Create the output directory ``path``; refuse if any of ``names`` already exists there.

    Existing results are never silently clobbered: unless ``force`` is true, an
    :class:`InputError` naming ``--out`` is raised before anything is written.
    """
    out = check_out_dir(path, names, force)
    out.mkdir(parents=True, exist_ok=True)
    return out


def read_two_column_csv(path: str | os.PathLike, field: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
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


def check_trace(times, values, field: str, source: str, what: str = "values") -> tuple:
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

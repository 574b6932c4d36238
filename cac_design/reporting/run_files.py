"""Write a :class:`~cac_design.sim.run.SimResult` to a directory: trajectory.csv/.npz, summary.json, figures."""

from __future__ import annotations

import io
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text, write_output_set

OUTPUT_NAMES = ("trajectory.csv", "trajectory.npz", "summary.json")


def output_names(figures: bool) -> list[str]:
    """Every file :func:`write_outputs` writes (checked for collisions before a run starts)."""
    if not figures:
        return list(OUTPUT_NAMES)
    from .figures import FIGURE_NAMES

    return list(OUTPUT_NAMES) + list(FIGURE_NAMES)


def write_outputs(result, out_dir, force: bool = False, *, figures: bool = True) -> list[Path]:
    """Write the run into ``out_dir`` as one output set (refusing to overwrite existing results unless ``force``).

    Files: ``trajectory.csv`` (DESIGN.md columns, then extras), ``trajectory.npz`` (same data,
    arrays ``t``, ``data``, ``columns``), ``summary.json``, and PNG figures (``figures=True``); see
    :class:`~cac_design.io.OutputSet` for how they are checked and committed.
    """
    return write_output_set(out_dir, output_names(figures), force, lambda d: write_files(result, d, figures=figures))


def write_files(
    result, out: Path, *, figures: bool = True, draw: Callable[[Any, Path], list[Path]] | None = None
) -> list[Path]:
    """Write the run's files into the (staging) directory ``out``, without any collision check.

    ``draw(result, out)`` draws the preview figures (default: ``make_figures(..., quick=True)`` in this
    process; ``cac-design simulate`` passes :meth:`~cac_design.reporting.figure_workers.FigureWorkers.draw`).
    """
    out = Path(out)

    def npz() -> bytes:
        bb = io.BytesIO()
        np.savez_compressed(bb, t=result.t, data=result.data, columns=np.array(result.columns))
        return bb.getvalue()

    with ThreadPoolExecutor(max_workers=1) as pool:  # zlib releases the GIL: compress while the CSV is formatted
        packed = pool.submit(npz)
        buf = io.StringIO()
        buf.write(",".join(result.columns) + "\n")
        np.savetxt(buf, result.data, delimiter=",", fmt="%.10g")
        written = [atomic_write_text(out / "trajectory.csv", buf.getvalue())]
        written.append(atomic_write_bytes(out / "trajectory.npz", packed.result()))
    summ = result.summary
    written.append(atomic_write_json(out / "summary.json", summ.to_dict() if hasattr(summ, "to_dict") else summ))
    if figures:
        if draw is None:
            from .figures import make_figures

            written += make_figures(result, out, quick=True)
        else:
            written += draw(result, out)
    return written

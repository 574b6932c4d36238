"""Joint limits and the certified ranges: a start outside them is refused, a run that leaves them says when.

The inertia and Coriolis bounds of a spatial arm (ρ^m, ρ^M, c) are certified over its joint limits
(:attr:`~cac_design.codegen.ModelFunctions.joint_limits`), so the LMI's verdict holds only while both
robots stay inside them.  Planar presets have no limits (±inf): nothing to check.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError

#: a joint counts as outside its range beyond this margin (rad or m): round-off of a posture written by hand
LIMIT_TOL = 1e-9


class JointRangeWarning(UserWarning):
    """A start posture outside the joint limits (allowed), or a run that left the certified joint ranges."""


def _outside(q: np.ndarray, lim: np.ndarray) -> np.ndarray:
    return (q < lim[:, 0] - LIMIT_TOL) | (q > lim[:, 1] + LIMIT_TOL)


def check_start(key: str, q: tuple[float, ...], mf, *, allow: bool = False) -> None:
    """Raise :class:`~cac_design.errors.InputError` (or warn with ``allow``) when ``q`` lies outside ``mf``'s limits.

    Parameters
    ----------
    key
        The scenario field of the posture (``"scenario.initial.qm"``).
    q
        The start posture.
    mf
        The robot's :class:`~cac_design.codegen.ModelFunctions`.
    allow
        Warn (:class:`JointRangeWarning`) instead of raising.
    """
    lim = np.asarray(mf.joint_limits, float)
    bad = np.flatnonzero(_outside(np.asarray(q, float), lim))
    if bad.size == 0:
        return
    names = mf.joint_names
    k = int(bad[0])
    what = f"joint {k + 1} ({names[k]}) = {q[k]:.6g} lies outside its limits [{lim[k, 0]:.6g}, {lim[k, 1]:.6g}]" + (
        f" ({bad.size} joints outside)" if bad.size > 1 else ""
    )
    if not allow:
        raise InputError(
            key,
            list(q),
            f"{what}; the bounds are certified inside the limits (move the start "
            "posture, or allow it with --allow-outside-limits)",
        )
    warnings.warn(f"{key}: {what}; the certified bounds do not cover it", JointRangeWarning, stacklevel=3)


def excursions(t: np.ndarray, Q: np.ndarray, mf, side: str) -> list[dict]:
    """Where the trajectory ``Q`` (samples × n) of one robot leaves its joint ranges: one record per joint.

    Each record: ``side``, ``joint`` (1-based), ``name``, ``limits``, ``t_first`` (first output time outside),
    ``t_last``, ``worst`` (the farthest value).  Checked on the output grid ``t``.
    """
    lim = np.asarray(mf.joint_limits, float)
    out = []
    for k in range(Q.shape[1]):
        lo, hi = lim[k]
        mask = (Q[:, k] < lo - LIMIT_TOL) | (Q[:, k] > hi + LIMIT_TOL)
        if not mask.any():
            continue
        idx = np.flatnonzero(mask)
        dev = np.where(Q[idx, k] < lo, lo - Q[idx, k], Q[idx, k] - hi)
        out.append(
            {
                "side": side,
                "joint": k + 1,
                "name": mf.joint_names[k],
                "limits": [float(lo), float(hi)],
                "t_first": float(t[idx[0]]),
                "t_last": float(t[idx[-1]]),
                "worst": float(Q[idx[np.argmax(dev)], k]),
            }
        )
    return out


def range_report(t: np.ndarray, Qm: np.ndarray, Qs: np.ndarray, models) -> dict:
    """The summary's ``joint_ranges`` entry; warns (:class:`JointRangeWarning`) once per joint that left its range."""
    left = excursions(t, Qm, models[0], "master") + excursions(t, Qs, models[1], "slave")
    for e in left:
        warnings.warn(
            f"the {e['side']}'s joint {e['joint']} ({e['name']}) leaves its certified range "
            f"[{e['limits'][0]:.6g}, {e['limits'][1]:.6g}] at t = {e['t_first']:.4g} s (farthest "
            f"q = {e['worst']:.6g}); the bounds, and the LMI's verdict, hold only inside it",
            JointRangeWarning,
            stacklevel=3,
        )

    def limits(mf) -> list[list[float | None]]:  # JSON has no inf: None where a joint has no limit
        return [[float(v) if np.isfinite(v) else None for v in row] for row in np.asarray(mf.joint_limits, float)]

    return {
        "checked": "on the output grid",
        "limits": {"master": limits(models[0]), "slave": limits(models[1])},
        "inside": not left,
        "left": left,
    }


__all__ = ["JointRangeWarning", "LIMIT_TOL", "check_start", "excursions", "range_report"]

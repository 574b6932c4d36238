"""Quadrature of piecewise-smooth signals of a run: event location and composite Gauss–Legendre.

The signals are vectorised callables ``f(t) -> (len(t), k)`` (e.g. q_m(t − T_m(t)) read from a dense
history).  Integrals are taken panel by panel: a uniform grid of step ``h`` split at the given
breakpoints (force jumps, located zeros, contact onsets) and, where an integrand is steep, graded
geometrically towards a point.  Panels never straddle a located kink, so the Gauss rule keeps its
order; the error is estimated by halving every panel (:func:`integrate_refined`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

#: a vectorised signal: times (N,) -> values (N, k)
Signal = Callable[[np.ndarray], np.ndarray]

#: Gauss–Legendre nodes per panel (exact for polynomials of degree 7 on each panel)
GAUSS_NODES = 4
#: bisection steps of :func:`locate`: a bracket of one grid step (<= 5 ms) shrinks below 5e-15 s
BISECTION_STEPS = 40
#: geometric grading towards a point: panels h/2, h/4, … h/2**GRADING_LEVELS on each side
GRADING_LEVELS = 30


def gauss_rule(order: int = GAUSS_NODES) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the ``order``-point Gauss–Legendre rule on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(order)
    return 0.5 * (x + 1.0), 0.5 * w


def panels(t0: float, t1: float, h: float, points: Iterable[float] | np.ndarray = ()) -> np.ndarray:
    """Edges of panels of width ≤ ``h`` on [t0, t1], split at every point of ``points`` inside it."""
    n = max(1, int(np.ceil((t1 - t0) / h - 1e-9)))
    base = np.linspace(t0, t1, n + 1)
    pts = np.asarray(list(points), float).ravel()
    pts = pts[(pts > t0) & (pts < t1)]
    edges = np.union1d(base, pts)
    keep = np.r_[True, np.diff(edges) > 1e-15 * max(1.0, abs(t1))]
    return edges[keep]


def graded(
    points: Iterable[float] | np.ndarray, h: float, t0: float, t1: float, levels: int = GRADING_LEVELS
) -> np.ndarray:
    """Breakpoints p ± h·2⁻ʲ (j = 1 … ``levels``) around each point: panels that shrink geometrically
    towards p, so that an integrand like 1/|t − p| is resolved to the last panel."""
    pts = np.asarray(list(points), float).ravel()
    if pts.size == 0:
        return pts
    d = h * 0.5 ** np.arange(1, levels + 1)
    out = np.concatenate([pts[:, None] - d[None, :], pts[:, None] + d[None, :]], axis=1).ravel()
    return out[(out > t0) & (out < t1)]


#: nodes per call of a signal in :func:`integrate`: the signal's intermediates are bounded by the chunk, not by the
#: number of panels (a 20 s run's force measures have 700,000 nodes)
NODE_CHUNK = 65536


def evaluate_chunked(fun: Signal, t: np.ndarray, chunk: int | None = None) -> np.ndarray:
    """``fun(t)`` as (len(t), k), evaluated ``chunk`` (default :data:`NODE_CHUNK`) times at a time (a vectorised
    signal is row by row, so the values are those of one call)."""
    chunk = NODE_CHUNK if chunk is None else chunk
    if t.size <= chunk:
        return np.asarray(fun(t), float).reshape(t.size, -1)
    first = np.asarray(fun(t[:chunk]), float).reshape(chunk, -1)
    out = np.empty((t.size, first.shape[1]))
    out[:chunk] = first
    for a in range(chunk, t.size, chunk):
        out[a : a + chunk] = np.asarray(fun(t[a : a + chunk]), float).reshape(-1, first.shape[1])
    return out


def integrate(fun: Signal, edges: np.ndarray, order: int = GAUSS_NODES) -> np.ndarray:
    """∫ fun dt over the panels ``edges`` (composite Gauss–Legendre); ``fun(t) -> (len(t), k)``."""
    x, w = gauss_rule(order)
    a = edges[:-1]
    L = np.diff(edges)
    nodes = (a[:, None] + L[:, None] * x[None, :]).ravel()
    vals = evaluate_chunked(fun, nodes).reshape(a.size, order, -1)
    return np.einsum("pnk,pn->k", vals, L[:, None] * w[None, :])


@dataclass(frozen=True, kw_only=True)
class Refined:
    """An integral on the panels and on the panels halved: ``value`` (the finer) and ``error`` = |difference|."""

    value: np.ndarray
    error: np.ndarray
    panels: int


def integrate_refined(fun: Signal, edges: np.ndarray, order: int = GAUSS_NODES) -> Refined:
    """:func:`integrate` on ``edges`` and on every panel halved; the difference estimates the error of the coarser
    (the finer, returned, is more accurate still)."""
    coarse = integrate(fun, edges, order)
    mid = 0.5 * (edges[:-1] + edges[1:])
    fine_edges = np.empty(2 * edges.size - 1)
    fine_edges[0::2], fine_edges[1::2] = edges, mid
    fine = integrate(fun, fine_edges, order)
    return Refined(value=fine, error=np.abs(fine - coarse), panels=fine_edges.size - 1)


@dataclass(frozen=True, kw_only=True)
class Root:
    """A located transition of sign(g): ``kind`` is ``"crossing"`` (g changes sign), ``"onset"`` (g leaves an
    identically-zero stretch), ``"offset"`` (g becomes identically zero) or ``"touch"`` (g is zero at one grid
    point and keeps its sign)."""

    t: float
    column: int
    kind: str


def locate(fun: Signal, grid: np.ndarray, *, steps: int = BISECTION_STEPS) -> list[Root]:
    """Every transition of sign(g) between consecutive points of ``grid``, located by bisection to machine precision.

    ``fun(t) -> (len(t), k)``.  A transition is a sign change, or the boundary of a stretch where g is exactly
    zero (e.g. q_m(t − T_m) while t − T_m(t) ≤ 0 and the robot rests at q = 0, or a contact force before
    contact).  Two transitions inside one grid step are not resolved: the grid must be finer than the signal's
    fastest zero spacing.
    """
    grid = np.asarray(grid, float)
    s = np.sign(np.asarray(fun(grid), float))
    i, col = np.nonzero(s[1:] != s[:-1])
    if i.size == 0:
        return []
    a, b = grid[i].copy(), grid[i + 1].copy()
    sa = s[i, col]
    for _ in range(steps):
        m = 0.5 * (a + b)
        sm = np.sign(np.asarray(fun(m), float))[np.arange(m.size), col]
        left = sm == sa
        a = np.where(left, m, a)
        b = np.where(left, b, m)
    sb = s[i + 1, col]
    kind = np.where((sa != 0) & (sb != 0), "crossing", np.where(sa == 0, "onset", "offset"))
    # a crossing's root is the endpoint where g is nearer to zero; an onset's is the last zero point
    t = np.where(kind == "onset", a, np.where(kind == "offset", b, 0.5 * (a + b)))
    roots = sorted(zip(col.tolist(), t.tolist(), kind.tolist(), i.tolist()))
    out: list[Root] = []
    for c, tt, k, gi in roots:
        prev = out[-1] if out else None
        # g exactly zero at one grid point only: an offset then an onset at that point is one crossing (or touch)
        if prev is not None and prev.column == c and prev.kind == "offset" and k == "onset" and tt == prev.t:
            out[-1] = Root(t=tt, column=c, kind="crossing" if s[gi - 1, c] * s[gi + 1, c] < 0 else "touch")
            continue
        out.append(Root(t=float(tt), column=int(c), kind=str(k)))
    return out

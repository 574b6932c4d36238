"""The partition of joint space a branch and bound ends with, in dyadic coordinates, and its check of cover.

A search (:mod:`.spatial_bounds`) starts from a uniform grid of ``pers[k]`` cells on each searched axis k
(:func:`numpy.linspace` edges over the joint range) and only ever bisects a box along one axis at its midpoint
``0.5 * (lo + hi)``.  So every box it meets is fixed by, per axis, its grid cell, its depth (bisections along
that axis) and its index among the ``2**depth`` dyadic parts of the cell — and the box's floating-point edges
follow from those integers by the same bisections (:func:`boxes`), bit for bit, since a bisection along one axis
reads that axis alone.  A certificate can therefore ship its leaves as integers and be tested again on exactly
the boxes that proved it.

:func:`check_cover` proves that a set of leaves tiles the grid (every point in exactly one leaf): a cell is tiled
by its leaves when it is a leaf, or when every leaf inside it is split along some axis below the cell's depth
and both halves are tiled (recursion on the halves).  A leaf left out, or one added, fails it.
"""

from __future__ import annotations

import base64
import itertools
import zlib

import numpy as np

#: columns per axis of a code array (N, d, 3): grid cell, depth, dyadic index
CELL, DEPTH, INDEX = 0, 1, 2


def grid_codes(pers: list[int]) -> np.ndarray:
    """The codes (N, d, 3) of the initial grid, in the order of its boxes (C order, the first axis slowest)."""
    cells = np.array(list(itertools.product(*[range(p) for p in pers])), dtype=np.int64).reshape(-1, len(pers))
    out = np.zeros(cells.shape + (3,), dtype=np.int64)
    out[:, :, CELL] = cells
    return out


def split_codes(codes: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The codes of the children of boxes bisected along ``axis`` (positions among the searched axes, one per box):
    the lower halves first, then the upper ones (as :func:`.spatial_bounds.search.split` orders them)."""
    ar = np.arange(len(axis))
    lo, hi = codes.copy(), codes.copy()
    for c in (lo, hi):
        c[ar, axis, DEPTH] += 1
        c[ar, axis, INDEX] *= 2
    hi[ar, axis, INDEX] += 1
    return np.concatenate([lo, hi])


def boxes(codes: np.ndarray, ranges: np.ndarray, dims: list[int], pers: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The boxes (lo, hi) (N, n) of the codes: the grid's edges, bisected as the search did (bit for bit)."""
    N = codes.shape[0]
    lo = np.tile(ranges[:, 0], (N, 1))
    hi = np.tile(ranges[:, 1], (N, 1))
    for j, (d, per) in enumerate(zip(dims, pers)):
        edges = np.linspace(ranges[d, 0], ranges[d, 1], per + 1)
        c, depth, index = codes[:, j, CELL], codes[:, j, DEPTH], codes[:, j, INDEX]
        a, b = edges[c], edges[c + 1]
        for level in range(1, int(depth.max(initial=0)) + 1):
            on = depth >= level
            mid = 0.5 * (a + b)
            up = on & (((index >> np.maximum(depth - level, 0)) & 1) == 1)
            down = on & ~up
            a = np.where(up, mid, a)
            b = np.where(down, mid, b)
        lo[:, d], hi[:, d] = a, b
    return lo, hi


def check_cover(codes: np.ndarray, pers: list[int]) -> str | None:
    """None when the leaves tile the grid exactly, else what fails (module docstring)."""
    d = len(pers)
    if codes.ndim != 3 or codes.shape[1:] != (d, 3):
        return f"leaf codes of shape {codes.shape}, not (N, {d}, 3)"
    if codes.shape[0] == 0:
        return "no leaves"
    c, depth, index = codes[:, :, CELL], codes[:, :, DEPTH], codes[:, :, INDEX]
    if (
        np.any(c < 0)
        or np.any(c >= np.array(pers)[None])
        or np.any(depth < 0)
        or np.any(depth > 60)
        or np.any(index < 0)
        or np.any(index >= (np.int64(1) << depth))
    ):
        return "a leaf code lies outside the grid"
    flat = np.ravel_multi_index(tuple(c.T), tuple(pers)) if d else np.zeros(len(codes), dtype=np.int64)
    order = np.argsort(flat, kind="stable")
    bounds = np.searchsorted(flat[order], np.arange(int(np.prod(pers)) + 1))
    count = np.diff(bounds)
    whole = np.zeros(len(count), dtype=bool)  # cells that are one leaf, never split
    one = np.flatnonzero(count == 1)
    whole[one] = np.all(depth[order[bounds[one]]] == 0, axis=1)
    for cell in np.flatnonzero(~whole):
        sel = order[bounds[cell] : bounds[cell + 1]]
        msg = _tiles(depth[sel], index[sel], np.zeros(d, dtype=np.int64), np.zeros(d, dtype=np.int64))
        if msg is not None:
            return f"grid cell {[int(i) for i in np.unravel_index(cell, tuple(pers))]}: {msg}"
    return None


def _tiles(depth: np.ndarray, index: np.ndarray, at_depth: np.ndarray, at_index: np.ndarray) -> str | None:
    """Whether the leaves (depth, index) (L, d), all inside the dyadic box (at_depth, at_index), tile it."""
    stack = [(depth, index, at_depth, at_index)]
    while stack:
        dp, ix, ad, ai = stack.pop()
        if len(dp) == 0:
            return f"a part at depths {ad.tolist()}, indices {ai.tolist()} holds no leaf"
        if len(dp) == 1 and np.array_equal(dp[0], ad):
            continue
        deeper = np.all(dp > ad[None], axis=0)
        if not deeper.any():
            return f"leaves overlap in the part at depths {ad.tolist()}, indices {ai.tolist()}"
        k = int(np.argmax(deeper))
        bit = (ix[:, k] >> (dp[:, k] - ad[k] - 1)) & 1
        for half in (0, 1):
            nd, ni = ad.copy(), ai.copy()
            nd[k] += 1
            ni[k] = 2 * ai[k] + half
            m = bit == half
            stack.append((dp[m], ix[m], nd, ni))
    return None


def encode(a: np.ndarray, dtype: str) -> dict:
    """An integer or float array as JSON: its shape, dtype and the base64 of its zlib-compressed bytes."""
    b = np.ascontiguousarray(a, dtype=dtype)
    return {
        "shape": list(b.shape),
        "dtype": dtype,
        "zlib_base64": base64.b64encode(zlib.compress(b.tobytes(), 9)).decode(),
    }


def proof_record(pers: list[int], codes: np.ndarray, **arrays: np.ndarray) -> dict:
    """A partition as JSON: the grid, the leaves' codes and per-leaf (or other) arrays, each :func:`encode` d."""
    out: dict = {"grid": [int(p) for p in pers], "codes": encode(codes, "int64")}
    for name, a in arrays.items():
        a = np.asarray(a)
        out[name] = encode(a, "float64" if a.dtype.kind == "f" else "int64")
    return out


def decode(d: dict) -> np.ndarray:
    """The array of :func:`encode` (a ValueError for a malformed record)."""
    dtype = str(d["dtype"])
    if dtype not in ("int64", "int32", "int16", "int8", "uint8", "float64"):
        raise ValueError(f"dtype {dtype!r} not allowed")
    raw = zlib.decompress(base64.b64decode(d["zlib_base64"]))
    return np.frombuffer(raw, dtype=dtype).reshape([int(s) for s in d["shape"]]).copy()


__all__ = ["boxes", "check_cover", "decode", "encode", "grid_codes", "proof_record", "split_codes"]

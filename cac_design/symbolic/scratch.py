"""Work arrays kept between the calls of a box test: the same shapes every chunk, without a fresh allocation each.

A chunk of boxes is evaluated by a chain of large temporaries (the arc hull's contraction, the triangle vertices of
the local expansion) whose shapes repeat from one chunk to the next.  Allocated afresh, each costs its page faults
(on Linux a large array is fresh memory from the system, zeroed page by page on first touch); kept, it is written in
place.  The values computed are the same either way: the arrays only hold them.
"""

from __future__ import annotations

import math

import numpy as np


class Scratch:
    """Flat float64 arrays by key, each as large as the largest shape asked for under that key; at most ``limit``
    keys (the oldest dropped).  A copy (pickle, deepcopy) starts empty."""

    def __init__(self, limit: int = 32):
        self.limit = limit
        self._arrays: dict[tuple, np.ndarray] = {}

    def get(self, key: tuple, shape: tuple, zero: bool = False) -> np.ndarray:
        """A C-contiguous array of this shape held under ``key`` (its contents what the last caller left), grown
        when too small.  With ``zero`` a grown array is zeros: for callers that ask for the same trailing shape and
        write the same entries of every leading row each time, so that the others stay zero."""
        size = math.prod(shape)
        arr = self._arrays.get(key)
        if arr is None or arr.size < size:
            self._arrays.pop(key, None)
            if len(self._arrays) >= self.limit:
                self._arrays.pop(next(iter(self._arrays)))
            arr = self._arrays[key] = np.zeros(size) if zero else np.empty(size)
        return arr[:size].reshape(shape)

    def __len__(self) -> int:
        return len(self._arrays)

    def nbytes(self) -> int:
        """The bytes held."""
        return sum(a.nbytes for a in self._arrays.values())

    def __getstate__(self) -> dict:
        return {"limit": self.limit, "_arrays": {}}


__all__ = ["Scratch"]

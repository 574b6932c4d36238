"""Work arrays kept between the calls of a box test: the same shapes every chunk, without a fresh allocation each.

A chunk of boxes is evaluated by a chain of large temporaries (the arc hull's contraction, the triangle vertices of
the local expansion) whose shapes repeat from one chunk to the next.  Allocated afresh, each costs its page faults
(on Linux a large array is fresh memory from the system, zeroed page by page on first touch); kept, it is written in
place.  The values computed are the same either way: the arrays only hold them.
"""

from __future__ import annotations

import numpy as np


class Scratch:
    """Arrays by key, made on first use (zeros with ``zero``) and kept while their shape is asked for again; at
    most ``limit`` of them (the oldest dropped).  A copy (pickle, deepcopy) starts empty."""

    def __init__(self, limit: int = 48):
        self.limit = limit
        self._arrays: dict[tuple, np.ndarray] = {}

    def get(self, key: tuple, shape: tuple, zero: bool = False) -> np.ndarray:
        """The array kept for ``key`` with this shape (float64), or a new one.  With ``zero`` a new array is zeros,
        and a kept one holds what its caller left: for callers that write the same entries every time (so that
        the others stay zero)."""
        arr = self._arrays.get(key)
        if arr is None or arr.shape != shape:
            self._arrays.pop(key, None)
            if len(self._arrays) >= self.limit:
                self._arrays.pop(next(iter(self._arrays)))
            arr = self._arrays[key] = np.zeros(shape) if zero else np.empty(shape)
        return arr

    def __len__(self) -> int:
        return len(self._arrays)

    def __getstate__(self) -> dict:
        return {"limit": self.limit, "_arrays": {}}


__all__ = ["Scratch"]

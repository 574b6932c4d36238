"""Block inputs from the delayed channels, the signals and the event modes (the Python twin of the engine's)."""

from __future__ import annotations

import numpy as np

from .system import SLOT_DELAY_RATE, SLOT_DELAYED, SLOT_MODE, SLOT_SIGNAL, DelaySystem


class InputAssembler:
    """u of every block at given times: ``[x_src(t − T_c(t)), Ṫ_c(t), s(t), mode]`` per its slots.

    ``histories`` are the blocks' :class:`~.history.DenseHistory` objects (queried at delayed times).
    """

    def __init__(self, system: DelaySystem, histories):
        self.system = system
        self.hist = histories

    def at(self, b: int, ts: np.ndarray, *, ref=None, modes=None, t0: float | None = None, rates: bool = False):
        """U (len(ts) × nu) of block b; with ``rates`` also du/dt at ts[0]; ``inside``: a delayed time lies after t0.

        ``ref`` selects the force signals' pieces (the step midpoint; None: right-continuous, for grids);
        ``modes`` are the blocks' event modes (a scalar, or an array over ts for grids).
        """
        blk = self.system.blocks[b]
        ts = np.asarray(ts, float)
        U = np.zeros((ts.size, blk.nu))
        ud = np.zeros(blk.nu) if rates else None
        inside = False
        for sl in blk.slots:
            o = sl.offset
            if sl.kind == SLOT_DELAYED:
                ch = self.system.channels[sl.arg]
                T, Td, _ = self.system.signals[ch.delay].eval(ts)
                tau = ts - T
                v, d = self.hist[ch.src].query(tau, ch.comps, deriv=rates)
                U[:, o : o + len(ch.comps)] = v
                if ud is not None:
                    ud[o : o + len(ch.comps)] = d[0] * (1.0 - Td[0])
                if t0 is not None and tau.max() > t0:
                    inside = True
            elif sl.kind == SLOT_DELAY_RATE:
                _, Td, Tdd = self.system.signals[self.system.channels[sl.arg].delay].eval(ts)
                U[:, o] = Td
                if ud is not None:
                    ud[o] = Tdd[0]
            elif sl.kind == SLOT_SIGNAL:
                if sl.arg >= 0:
                    v, d, _ = self.system.signals[sl.arg].eval(ts, ref)
                    U[:, o] = v
                    if ud is not None:
                        ud[o] = d[0]
            elif sl.kind == SLOT_MODE:
                m = None if modes is None else modes[b]
                U[:, o] = 0.0 if m is None else m
        return U, ud, inside

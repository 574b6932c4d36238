"""A delayed system ready to integrate: block instances (kernels + numbers), channels, signals, breakpoints."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..spec.signals import PiecewiseSignal
from .blocks import BlockLibrary

SLOT_DELAYED, SLOT_DELAY_RATE, SLOT_SIGNAL, SLOT_MODE = 0, 1, 2, 3
AUX_KINDS = {"none": 0, "spectral": 1, "frobenius": 2}


@dataclass(frozen=True, kw_only=True, eq=False)
class Slot:
    """One piece of a block's input vector u: ``kind`` (delayed channel values, a channel's delay rate,
    a signal's value, the block's event mode), its argument (channel or signal index; −1: zero signal)
    and its offset in u."""

    kind: int
    arg: int
    offset: int


@dataclass(frozen=True, kw_only=True, eq=False)
class BlockInstance:
    """A block with its numbers: parameter vector, initial (rest) state, inputs, events, μ's norm."""

    name: str
    lib: BlockLibrary
    par: np.ndarray
    x0: np.ndarray
    slots: tuple[Slot, ...]
    events: bool = False
    aux_kind: str = "none"

    @property
    def nx(self) -> int:
        return int(self.lib.meta["nx"])

    @property
    def nu(self) -> int:
        return int(self.lib.meta["nu"])


@dataclass(frozen=True, kw_only=True, eq=False)
class Channel:
    """Block ``src``'s components ``comps``, received with the delay ``signals[delay]``."""

    src: int
    comps: np.ndarray
    delay: int


@dataclass(frozen=True, kw_only=True, eq=False)
class DelaySystem:
    blocks: tuple[BlockInstance, ...]
    channels: tuple[Channel, ...] = ()
    signals: tuple[PiecewiseSignal, ...] = ()
    breakpoints: tuple[float, ...] = ()
    state_names: tuple[str, ...] = field(default=())

    @property
    def nx(self) -> int:
        return sum(b.nx for b in self.blocks)

    def offsets(self) -> list[int]:
        out, off = [], 0
        for b in self.blocks:
            out.append(off)
            off += b.nx
        return out

    def names(self) -> tuple[str, ...]:
        if self.state_names:
            return self.state_names
        return tuple(n for b in self.blocks for n in b.lib.meta["state_names"])

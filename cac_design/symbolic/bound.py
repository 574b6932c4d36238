"""The record of one bound (ρ^m, ρ^M of P1, c of P3): its value and what supports it (no SymPy here)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, kw_only=True)
class Bound:
    """A bound and its provenance: ``method`` says how it was obtained, ``guaranteed`` whether it is proven."""

    value: float
    exact: bool
    method: str
    attained: float | None = None  # best value actually attained at a sampled/grid q
    guaranteed: bool = True  # False: a sampled value only, not a proven bound
    #: the partition that proved a spatial arm's bound (leaves in dyadic coordinates and what each box test took,
    #: :mod:`.spatial_recheck`), or None; not part of the bound's identity
    proof: dict | None = field(default=None, compare=False, repr=False)


__all__ = ["Bound"]

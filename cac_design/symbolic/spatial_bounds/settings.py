"""The tuning of the spatial branch and bound, in one frozen object: effort, targets, and when the arc hull is used.

Every figure the search takes that is not part of the mathematics lives in :class:`BoundSettings`; the search reads
the instance it is given (default :data:`SETTINGS`), so a benchmark can vary one field
(``python tests/bench_bounds.py so101 --setting hull_margin=0.9``) without touching the code, and the defaults are
what the shipped certificates were computed with.  None of these fields can make a bound unsound: each box test is
a proof by itself, so a setting moves only the effort, the tightness and the time.

The effort is a count of boxes, not a time, so that a bound (and everything built on it: the LMI's ρ^m, c) is the
same number on every machine; the default box counts are capped by a work count (boxes × vertices per box × support
size) so that the larger arms stop in minutes.  The measurements behind each value are in the benchmark's
documentation (``docs/explanation/bounds.md``, "Measurements", and ``tests/bench_bounds.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class BoundSettings:
    """The tuning constants of :func:`~.eigen.eigenvalue_bound` and :func:`~.coriolis.coriolis_bound`.

    Each field: its meaning, its unit, and why its value.
    """

    # --- effort: how many boxes a bound may evaluate ---------------------------------------------------------------
    #: boxes evaluated per eigenvalue bound (ρ^m, ρ^M) by default [boxes]; about 0.5 ms a box for the SO-101 and
    #: 1.5 ms for the UR5, so the UR5's bounds take seconds to a minute, once per model build
    eigen_budget: int = 150_000
    #: boxes evaluated for the Coriolis bound c by default [boxes] (each solved multiplier counts as one); a UR5 box
    #: costs about 5 ms, so c takes a few minutes
    coriolis_budget: int = 20_000
    #: work cap of the default eigenvalue budget [boxes × vertices per box × support size]: keeps the Panda (128 × 2295
    #: per box) at 8,500 local boxes while the UR5 (243 × 74) keeps the full 150,000
    eigen_work: float = 2.5e9
    #: a box of M's arc hull counts its vertex-matrix entries as work at this multiple of :attr:`eigen_work` [1]:
    #: they are cheaper than the local expansion's (the Panda's 15,625 × 28 per box: 45,714 boxes)
    hull_work_share: float = 8.0
    #: work cap of the default Coriolis budget [boxes × vertices per box × support size]: the UR5's 243 × 127 keeps
    #: the 20,000, the Panda's split vertices (128 × 6800) 800
    coriolis_work: float = 7.0e8
    #: where the Christoffel hull takes every box (split vertices: the Panda), its vertex-tensor entries count as work
    #: at this multiple of :attr:`coriolis_work` [1] (the Panda's 9,375 × 196 per box: 6,095 boxes, about 0.25 s each)
    c_hull_work_share: float = 16.0
    #: the eigenvalue bounds' retries at lower levels stop once the evaluations would pass this multiple of the
    #: budget [1] (each retry evaluates every open box again; without a cap the Panda's eleven retries took 5.4 ×)
    retry_share: float = 3.0
    #: the goal level's share of the eigenvalue budget [1]: beyond it the open boxes are closed at
    #: :attr:`floor_level` instead (spending the whole budget at the goal first closed nothing on the Panda's ρ^m)
    goal_share: float = 1 / 3

    # --- targets ---------------------------------------------------------------------------------------------------
    #: fractions of the sampled extreme tried as the target of the eigenvalue bounds [1]: the first below the goal
    #: at or below :attr:`floor_level` is the floor, those above it the raises, those below it the retries
    levels: tuple[float, ...] = (0.97, 0.95, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)
    #: the level the open boxes are closed at when the goal is beyond reach [1]: the tightness the bounds promise
    floor_level: float = 0.8
    #: the eigenvalue bounds' goal [1]: the target as a fraction of the sampled extreme (ρ^M: its inverse)
    eigen_goal: float = 0.97
    #: random states sampled for the extreme eigenvalue before local minimisation [states]: 20,000 find the extreme
    #: within a few per cent on every example robot, and the four best are then polished by L-BFGS-B
    eigen_samples: int = 20_000
    #: the seed of those states [1] (fixed, so that the target and with it the bound are reproducible)
    eigen_seed: int = 11
    #: the Coriolis search stops once the bound is within this fraction of the sampled tight constant [1]
    coriolis_goal: float = 0.9
    #: ... or within this factor of the largest figure at a box centre [1], which no splitting can pass
    plateau: float = 1.01
    #: random states sampled for the tight Coriolis constant [states] (a lower bound of it, raised at the end by the
    #: 64 best box centres)
    coriolis_samples: int = 4_000
    #: the seed of those states and of the alternating maximisation [1] (fixed: reproducible)
    coriolis_seed: int = 13

    # --- box layout and search ---------------------------------------------------------------------------------------
    #: about how many boxes the initial uniform grid has [boxes]
    initial_boxes: int = 256
    #: the Coriolis search cuts an axis whose initial half-width would exceed 1.5 times this into boxes of half-width
    #: ≤ this [rad], within half the budget: wider, the triangles and the rest are poor (UR5, bound over its value
    #: at the centre: 4.3 at half-width 0.52, 27 at 0.79, 150 at 1.05)
    c_initial_width: float = np.pi / 6
    #: the Coriolis bound takes the triangle vertices jointly over (s, v) up to this many angles [angles] (3^d
    #: unfolding norms per box), s and v apart beyond
    joint_c_max_dims: int = 5
    #: vertex enumeration over (s, v) jointly when 3^d × (support size) stays below this [vertices × terms]
    #: (UR5: 17,982)
    joint_vertex_work: int = 200_000
    #: array entries per chunk of boxes evaluated at once by the local expansion [entries] (32 MB of floats)
    local_chunk_entries: int = 4_000_000
    #: vertex-matrix entries per chunk of boxes evaluated at once on M's arc hull [entries] (64 MB)
    hull_chunk_entries: int = 8_000_000
    #: the most boxes the Coriolis search splits per round [boxes] (besides a quarter of the open ones and half the
    #: remaining budget)
    c_split_per_round: int = 512
    #: sum-of-squares multipliers (:mod:`..tensor_norm`) solved for at most this many boxes per round [boxes] ...
    sos_per_round: int = 32
    #: ... only where the rest and errors are below this share of the threshold [1] (elsewhere the head is not what
    #: fails)
    sos_rest_share: float = 0.25

    # --- the arc hull ------------------------------------------------------------------------------------------------
    #: the eigenvalue bounds use M's arc hull when its vertex matrices stay within this many entries per box
    #: [entries] (the Panda: 15,625 vertices × 28 entries)
    mass_hull_entries: int = 500_000
    #: vertex matrices per slice of the hull's Cholesky [matrices] (2,048 Panda matrices: 460 kB, in cache)
    pd_chunk: int = 2048
    #: a hull box is split along the axis whose interior control points fail most often beyond its end points, once
    #: that excess is at least this share of the box's failure rate [1] (below it, along the local expansion's choice)
    hull_gap: float = 0.5
    #: the Coriolis bound takes a box's head from the arc hull when its widest half-width passes this [rad] (and the
    #: hull's vertices stay affordable); narrower boxes keep the local expansion, whose remainder is small there
    hull_min_width: float = 0.2
    #: the most vertex tensors per box the Christoffel hull may take [vertices] (the UR5: 1,875; the Panda: 9,375,
    #: one axis reduced)
    hull_max_vertices: int = 10_000
    #: a Bézier axis carrying at most this share of the expansion's coefficients (in absolute value) may take three
    #: points instead of five when the hull would exceed :attr:`hull_max_vertices` [1] (the Panda's q7: 4.3 %; its
    #: next weakest, q5, 46 %)
    hull_weak_share: float = 0.1
    #: vertex-tensor entries per slice of Coriolis hull boxes [entries] (16 MB)
    hull_entries: int = 2_000_000
    #: the hull's second unfolding is computed only for boxes whose first one exceeds the threshold by at most this
    #: factor [1]: beyond it the second rarely brings a box below (at the Panda's largest U, 3.85, V is 3.54)
    hull_v_reach: float = 1.15
    #: hull over local bound of a parent below which its children take the hull's bound alone (and above whose
    #: inverse the local one alone) [1]; in between both are computed and the smaller kept (in a 9,000-box run on the
    #: UR5 the hull's bound was the smaller on 99.6 % of the boxes)
    hull_margin: float = 0.8
    #: the factor a child's inherited hull/local ratio takes per split [1], towards the local expansion (whose
    #: remainder shrinks faster with the width), so that a few splits on both are measured again
    hull_drift: float = 1.2
    #: the hull/local ratio assumed for the initial boxes [1]: the hull's bound alone, both on their children
    hull_prior: float = 0.7

    def replace(self, **changes) -> BoundSettings:
        """A copy with ``changes`` (field name → value); an unknown name is a TypeError."""
        return dataclasses.replace(self, **changes)


#: the defaults: what the shipped certificates and the benchmark's figures were computed with
SETTINGS = BoundSettings()

__all__ = ["SETTINGS", "BoundSettings"]

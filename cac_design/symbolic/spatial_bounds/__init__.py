"""Guaranteed bounds ρ^m ≤ λ(M(q)) ≤ ρ^M (P1) and ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (P3) over the joint ranges.

Method: branch and bound over boxes of q (joint limits; one turn for revolute joints, whose
dynamics are 2π-periodic; q₁ never enters M) on the *exact* expansion of M of
:mod:`.trig_poly` — a trigonometric polynomial of degree ≤ 2 per revolute joint (a polynomial
of degree ≤ 2 per prismatic one) whose fitting error is enclosed by interval arithmetic — with
a test per box that is a proof.  About a box centre c with half-widths w,

    M(c + δ) = Σ_γ B'_γ Π_i g_{γ_i}(δ_i),   g = (1, s, v, sv, v²),  s = sin δ ∈ [−sin w, sin w],
                                             v = 1 − cos δ ∈ [0, 1 − cos w].

Eigenvalue bounds (:func:`.eigen.box_test`).  With X = L⁻¹ for L Lᵀ = M(c) − tI (tI − M(c) for
ρ^M) the congruence X(M(c + δ) − tI)Xᵀ is split into

- the terms built from 1, s and v alone: affine in (s_i, v_i) on each axis (sv is not among
  them), so, with each (s_i, v_i) relaxed to a triangle that contains its arc
  (:meth:`.layout.Layout.triangle`), λ_min over the box is attained at one of the 3^d vertices of the
  product of triangles (λ_min is concave along each axis' pair), and positive definiteness is
  proven there by a floating-point Cholesky with Rump's margin; for a large support the
  s-terms and the v-terms take 2^d vertices each instead (``joint_vertex_work`` of :class:`BoundSettings`);
- the rest (sv, v², …: third order and higher), bounded by Σ_α ‖X B_α Xᵀ‖ times an exact
  majorant of its weights, the low-order terms taken one by one;
- the fitting error and all rounding, bounded entrywise and carried through |X|.

Congruence keeps inertia, so a pass proves M(q) ≻ tI on the box.  Measuring the perturbation
in the metric of M(c) − tI lets a box far from the minimiser pass although M varies a lot in
directions that do not change λ_min — which a Weyl bound Σ L_k w_k cannot see — and the
vertex enumeration keeps the first- and second-order terms exact, so boxes stay wide.  The
target t is a fraction (``levels``) of the extreme found by sampling and local
minimisation; when the budget cannot finish it, the open boxes are retried lower.

Where M's arc hull (:mod:`.arc_hull`) is affordable, a box within its widths is tested on the hull's
vertex matrices instead (:func:`.hull.hull_box_test`): M over the box is a convex combination of them up to
an entrywise error, so λ_min ≥ the smallest at a vertex, with no remainder at all.  That keeps the
wide boxes: on the Panda at half-width 0.2 the local test proves nothing while the hull's is within 0.98
of the box's sampled minimum (0.3: 0.97), and at 0.5 its λ_max is within 0.96 against 0.41.

Coriolis bound (:func:`.coriolis.c_boxes`).  The Christoffel symbols Γ_kij = ½(∂_iM_kj + ∂_jM_ki − ∂_kM_ij)
are a polynomial of the same kind; C(q, x)y = Γ(x, y) and ‖Γ(x, y)‖ ≤ ‖U‖₂‖x‖‖y‖ for the
unfolding U (n × n², rows k) and ≤ ‖V‖₂‖x‖‖y‖ for V (n² × n, columns i).  Both norms are convex,
so over the multi-affine part their maxima are at vertices; the rest is bounded in the
Frobenius norm.  The unfolding norms exceed the tight constant by 10–20 % on the example robots,
which no splitting removes; where that matters (the boxes still above the threshold) the head is
the sum-of-squares bound of :mod:`.tensor_norm` instead, with a multiplier solved for at the box
centre (inherited by the children) — exact at every configuration tried, and convex in Γ for a
fixed multiplier, so again maximal at a vertex.  The local expansion's remainder grows fast with
the width (on the UR5 its bound over the centre value is 4.0 at a half-width of 0.52 against 1.4 at
0.26), so a box wider than ``hull_min_width`` takes its bound from the arc hull of
:mod:`.arc_hull` instead: Γ over the whole box lies in the convex hull of a few vertex tensors
(rational Bézier control points of each angle's harmonics), with no remainder (1.7 at 0.52).  Beyond five
angles (the Panda) the vertices are enumerated for s and v apart, without a sums-of-squares head, and cost more
than the hull, which then takes every box within its widths: its weakest angle on three points and an error box
(``hull_weak_share``), both unfoldings near the threshold, and the split along the angle whose off-curve
control points carry the head (:func:`.hull.c_hull_bound`).  The
sampled value beside it is the largest ‖Γ(x, y)‖ found with unit x, y (alternating maximisation),
a lower bound of the tight constant.

The modules, one concern each:

- :mod:`.settings` — :class:`BoundSettings`, every tuning constant of the search (effort, targets, hull use), and
  :data:`SETTINGS`, the defaults;
- :mod:`.layout` — the local expansion about a box's centre (vertex sets, weight majorants, the congruence);
- :mod:`.hull` — the box tests on the arc hull of M and of the Christoffel symbols;
- :mod:`.search` — the boxes: :class:`BoundResult`, M at points, the initial grid, splitting, chunks, the effort;
- :mod:`.eigen` — ρ^m and ρ^M: the local box test and the level schedule (:func:`eigenvalue_bound`);
- :mod:`.coriolis` — c: the Christoffel tensor's box bounds and the best-first search (:func:`coriolis_bound`).

A package rather than sibling modules of :mod:`cac_design.symbolic`: these six modules serve one subsystem and
import one another, while the siblings they use (:mod:`..arc_hull`, :mod:`..box_pool`, :mod:`..partition`,
:mod:`..trig_poly`, :mod:`..tensor_norm`) are general tools that stand on their own; ``spatial_bounds`` keeps its
name and its public names, so every import of it holds.
"""

from __future__ import annotations

from .coriolis import coriolis_bound
from .eigen import eigenvalue_bound, kinetic_energy_ceiling
from .search import BoundResult
from .settings import SETTINGS, BoundSettings

__all__ = ["SETTINGS", "BoundResult", "BoundSettings", "coriolis_bound", "eigenvalue_bound", "kinetic_energy_ceiling"]

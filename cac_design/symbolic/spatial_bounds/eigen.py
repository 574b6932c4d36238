"""The eigenvalue bounds ρ^m ≤ λ_min(M(q)), λ_max(M(q)) ≤ ρ^M (P1): the local box test and the level schedule.

Branch and bound towards a target: every open box is tested at t = level × the sampled extreme (divided by it
for ρ^M) — by the local expansion (:func:`box_test`) or, within the widths of M's arc hull, at the hull's vertex
matrices (:func:`.hull.hull_box_test`) — and the boxes that fail are bisected.  The levels, the floor, the share
of the budget each stage may spend and the retries are fields of :class:`.BoundSettings`.
"""

from __future__ import annotations

import time

import numpy as np

from .. import partition
from ..box_pool import BoxPool, check_workers
from ..intervals import positive_definite as _positive_definite
from ..trig_poly import TrigPolyM
from .hull import hull_box_test, mass_hull
from .layout import Layout, centre, explicit_saving, sym_norm
from .search import (
    BoundResult,
    Evaluator,
    chunks,
    default_budget,
    fit_widths,
    hull_chunks,
    initial_boxes,
    resolve,
    split,
    stopped_note,
    timed_out,
    within,
)
from .settings import BoundSettings

_EPS = np.finfo(float).eps


def box_test(tp: TrigPolyM, lay: Layout, lo: np.ndarray, hi: np.ndarray, t, side: str):
    """The certificate of :mod:`.spatial_bounds` (the package docstring) of sgn·(M(q) − tI) ≻ 0 on every box: (passes, splitting scores).

    With X = L⁻¹ for L Lᵀ = sgn(M(c) − tI) and K_α = sgn X B_α Xᵀ, the congruence
    X sgn(M(c+δ) − tI) Xᵀ is, in the local basis, a vertex part plus the rest plus X E Xᵀ.
    ``lay.joint``: the vertex part is every term of 1, s and v (affine in (s_i, v_i) per axis),
    proven positive definite at the 3^d triangle vertices by Cholesky.  Otherwise it is F_s(s) +
    G_v(v): the terms of 1 and s (multi-affine in s, smallest eigenvalue at a vertex
    s_i = ±sin w_i) and those of v alone without v² (multi-affine in v, zero at v = 0: vertices
    v_i ∈ {0, 1 − cos w_i}).  The rest (sv, v² and mixed terms: third order and higher) is bounded
    by Σ_α ‖K_α‖ times its weight majorant.  Prismatic axes use δ for s and δ² for v.
    """
    N, n = lo.shape[0], tp.n
    t = np.broadcast_to(np.asarray(t, dtype=float), (N,))
    passes = np.zeros(N, dtype=bool)
    scores = np.zeros((N, len(tp.dims)))
    ce = centre(tp, lay, lo, hi, t, side)
    if ce is None:
        return passes, scores
    idx, mp, gb, X, Kf = ce.idx, ce.mp, ce.gb, ce.X, ce.Kf
    sgn = 1.0 if side == "min" else -1.0
    I = np.eye(n)
    A0i, ti = ce.A0, t[idx]
    XT, Xa = np.swapaxes(X, 1, 2), np.abs(X)
    XXT = sgn * ti[:, None, None] * (X @ XT)

    def combine(wts):  # (M, V, S) → (M, V, n, n)
        return (wts @ Kf).reshape(wts.shape[0], wts.shape[1], n, n)

    tri = lay.triangle(tp, ce.W) if lay.joint else None
    if tri is not None:  # all terms of 1, s, v: affine in (s_i, v_i) per axis, at the 3^d triangle vertices
        Fs = lay.joint_vertices(tp, mp, tri, Kf).reshape(len(idx), -1, n, n) - XXT[:, None]
        worst = None  # proven below by Cholesky at every vertex
    else:
        Fs = combine(tp.weights(mp, lay.vertex_vectors(gb, 1, True))) - XXT[:, None]
        wv = tp.weights(mp, lay.vertex_vectors(gb, 2, False)) - ce.w0[:, None, :]
        worst = np.linalg.eigvalsh(Fs)[:, :, 0].min(axis=1)
        worst += np.minimum(np.linalg.eigvalsh(combine(wv))[:, :, 0].min(axis=1), 0.0)
    _, rest_w, a_mag = lay.rest_weights(tp, mp, gb, tri)
    Knorm = np.sqrt((Kf * Kf).sum(axis=2)) * (1 + 4 * n * _EPS)
    rest = (rest_w * Knorm).sum(axis=1)
    rest = rest - explicit_saving(tp, lay, mp, gb, Kf, Knorm)
    # fitting error of M and the rounding of everything above, in the metric of X
    mag = np.einsum("ns,sab->nab", a_mag, np.abs(tp.Bs))
    Err = tp.error + tp.kappa(2 * len(tp.dims) if lay.joint else 0) * _EPS * (mag + np.abs(ti)[:, None, None] * I)
    slack = sym_norm(Xa @ Err @ np.swapaxes(Xa, 1, 2))
    P = X @ A0i @ XT - I  # X A0 Xᵀ is I up to rounding; its deviation is part of F_s already
    scale = 1.0 + np.abs(Fs).max(axis=(1, 2, 3)) + np.sqrt((P * P).sum(axis=(1, 2)))
    need = rest * (1 + 1e-12) + slack + 32 * n * _EPS * scale + 1e-12
    if worst is None:
        passes[idx] = _positive_definite(Fs, np.broadcast_to(need[:, None], Fs.shape[:2])).all(axis=1)
    else:
        passes[idx] = worst > need
    scores[idx] = lay.axis_scores(tp, mp, gb, Kf)
    return passes, scores


def sample_extreme(
    ev: Evaluator, ranges: np.ndarray, side: str, *, samples: int, seed: int
) -> tuple[float, np.ndarray]:
    """The extreme eigenvalue of M over ``samples`` random states of the ranges (``seed``), each of the four best
    polished by L-BFGS-B: (λ_min or λ_max, where it is attained) — a value attained, not a bound."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    n = ranges.shape[0]
    Q = rng.uniform(ranges[:, 0], ranges[:, 1], (samples, n))
    lam = np.linalg.eigvalsh(ev.point(Q))
    vals = lam[:, 0] if side == "min" else -lam[:, -1]
    order = np.argsort(vals)[:4]
    best, best_q = float(vals[order[0]]), Q[order[0]]

    def f(x):
        l = np.linalg.eigvalsh(ev.point(x[None, :]))[0]
        return float(l[0] if side == "min" else -l[-1])

    for i in order:
        res = minimize(f, Q[i], method="L-BFGS-B", bounds=list(map(tuple, ranges)), options={"maxiter": 60})
        if res.fun < best:
            best, best_q = float(res.fun), res.x
    return (best if side == "min" else -best), best_q


def eigenvalue_bound(
    model,
    side: str,
    *,
    workers: int | None = None,
    budget: int | None = None,
    time_limit: float | None = None,
    goal: float | None = None,
    seed: int | None = None,
    samples: int | None = None,
    use_hull: bool = True,
    settings: BoundSettings | None = None,
) -> BoundResult:
    """Guaranteed min_q λ_min(M(q)) (``side="min"``) or max_q λ_max(M(q)) (``"max"``) over the ranges.

    ``budget`` counts box evaluations (default: ``eigen_budget`` of ``settings``, capped by ``eigen_work``);
    ``goal``, ``seed``, ``samples``: the target level and the sampling of the extreme (default: ``eigen_goal``,
    ``eigen_seed``, ``eigen_samples``); ``settings``: a :class:`.BoundSettings` (default :data:`.SETTINGS`);
    ``workers``: processes that evaluate the boxes (default: serial; the same numbers either way,
    :mod:`..box_pool`); ``time_limit``: a wall-clock cap in seconds (a bound it stopped says so).

    Branch and bound towards a target: every open box is tested at t = level × the sampled
    extreme (divided by it for ``"max"``, :func:`box_test`); boxes that fail are bisected along
    the axis with the largest first- and second-order terms (hull boxes: :func:`.hull.hull_scores`).  The goal
    level has ``goal_share`` of ``budget``; when splitting its open boxes would pass that, they are closed at
    ``floor_level`` within the whole budget, and the part of the partition that passed there only is
    raised through the ``levels`` above the floor up to the goal, one at a time, as long as a
    whole raise closes within the budget (one that does not is dropped: the floor's partition stands).  When the
    floor does not close either, the open boxes are retried at the lower levels (while the evaluations stay
    within ``retry_share`` × ``budget``).  A centre below the target lowers the sampled extreme and with
    it the target; boxes already passed at a higher target stay valid, and the bound is the weakest target
    any box of the final partition passed at.  It is guaranteed when every box of that partition passed.  A box
    within the widths of M's arc hull (:func:`.hull.mass_hull`, the initial boxes split to fit) is tested on its
    vertex matrices (:func:`.hull.hull_box_test`), the others by the local expansion; ``use_hull=False``: the
    local expansion alone, as a second method.
    """
    cfg = resolve(settings)
    with BoxPool(check_workers(workers)) as pool:
        t0 = time.perf_counter()
        ev = Evaluator(model)
        ranges = model.joint_ranges()
        attained, q_at = sample_extreme(
            ev,
            ranges,
            side,
            samples=cfg.eigen_samples if samples is None else samples,
            seed=cfg.eigen_seed if seed is None else seed,
        )
        trivial = _trivial(model, ev, side, attained, q_at, t0)
        if trivial is not None:
            return trivial
        search = _EigenSearch(model, side, pool, cfg, ev, attained, t0, budget, time_limit, use_hull)
        return search.result(*search.schedule(cfg.eigen_goal if goal is None else goal))


def _trivial(model, ev: Evaluator, side: str, attained: float, q_at: np.ndarray, t0: float) -> BoundResult | None:
    """The bound without a search: none when M is singular (ρ^m), exact when M is constant (one joint)."""
    if side == "min":
        top = float(np.linalg.eigvalsh(ev.point(q_at[None, :]))[0, -1])
        if attained <= 1e-12 * top:
            return BoundResult(
                value=float("nan"),
                attained=float(attained),
                guaranteed=False,
                boxes=0,
                seconds=time.perf_counter() - t0,
                method=(
                    f"NOT guaranteed: M is singular (lambda_min = {attained:.3g} at q = "
                    f"{np.round(q_at, 4).tolist()}): a joint moves neither mass offset nor inertia"
                ),
            )
    if model.dof == 1:  # M never depends on q1: a constant, whose eigenvalue is exact up to rounding
        lam = np.linalg.eigvalsh(ev.point(q_at[None, :]))[0]
        value = lam[0] * (1 - 1e-12) if side == "min" else lam[-1] * (1 + 1e-12)
        return BoundResult(
            value=float(value),
            attained=float(attained),
            guaranteed=True,
            boxes=0,
            seconds=time.perf_counter() - t0,
            method=f"exact: M is constant (one joint); {_what(side)} up to rounding",
        )
    return None


def _what(side: str) -> str:
    return "lambda_min" if side == "min" else "lambda_max"


class _EigenSearch:
    """The state of one eigenvalue search: the expansion, its layout and hull, the initial boxes, the sampled
    extreme (lowered by the centres tested) and the counts; :meth:`schedule` runs the levels."""

    def __init__(
        self,
        model,
        side: str,
        pool: BoxPool,
        cfg: BoundSettings,
        ev: Evaluator,
        attained: float,
        t0: float,
        budget: int | None,
        time_limit: float | None,
        use_hull: bool,
    ):
        self.side, self.pool, self.cfg, self.ev, self.attained, self.t0 = side, pool, cfg, ev, attained, t0
        self.time_limit = time_limit
        self.tp = tp = TrigPolyM(model)
        self.lay = lay = Layout(tp, settings=cfg)
        self.dims = dims = tp.dims
        self.hull = hull = mass_hull(tp, cfg) if use_hull and dims else None
        if budget is None:
            budget = default_budget(cfg.eigen_budget, cfg.eigen_work, lay, len(tp.Bs), hull, cfg.hull_work_share)
        self.budget = budget
        lo, hi, cd, self.pers = initial_boxes(model.joint_ranges(), dims, cfg.initial_boxes)
        if hull is not None:
            lo, hi, cd = fit_widths(lo, hi, dims, hull.max_width(), cd)
        self.start = (lo, hi, cd)
        self.weakest = min if side == "min" else max  # of two targets, the one a bound proven at both holds at
        pool.bind({"local": box_test, "hull": hull_box_test}, {"local": (tp, lay), "hull": (tp, lay, hull)})
        self.deadline = None if time_limit is None else t0 + time_limit
        self.evaluated, self.stopped, self.hulled = 0, False, 0

    def join(self, value: float | None, target: float) -> float:
        """The weaker of two targets (``value`` None: none yet)."""
        return target if value is None else self.weakest(value, target)

    def test(self, lo: np.ndarray, hi: np.ndarray, tgt: float) -> tuple[np.ndarray, np.ndarray]:
        """One round's box tests at the target ``tgt``, hull boxes and local ones: (passes, splitting scores)."""
        tp, hull, pool = self.tp, self.hull, self.pool
        passes = np.zeros(lo.shape[0], dtype=bool)
        scores = np.zeros((lo.shape[0], len(self.dims)))
        inside = within(lo, hi, self.dims, hull)
        self.hulled += int(inside.sum())
        for sel, test in ((np.flatnonzero(~inside), None), (np.flatnonzero(inside), hull)):
            spans = pool.spans(
                chunks(tp, self.lay, sel.size)
                if test is None
                else hull_chunks(test, tp.n, sel.size, self.cfg.hull_chunk_entries)
            )
            # past the deadline the rest of the round stays open: the cap holds within a chunk
            res = pool.run(
                "local" if test is None else "hull",
                [(lo[sel[a:b]], hi[sel[a:b]], tgt, self.side) for a, b in spans],
                self.deadline,
            )
            for (a, b), (ok, sc) in zip(spans, res):
                passes[sel[a:b]], scores[sel[a:b]] = ok, sc
        return passes, scores

    def refine(self, lo, hi, cd, level: float, cap: float):
        """Test the boxes at t = level × the sampled extreme and split those that fail, while the evaluations stay
        within ``cap``: the boxes passed (lo, hi, codes, the target each passed at), the boxes still open (lo, hi,
        codes), and the weakest target any box passed at."""
        side, dims = self.side, self.dims
        done, used = [], None
        while lo.shape[0]:
            tgt = level * self.attained if side == "min" else self.attained / level
            passes, scores = self.test(lo, hi, tgt)
            self.evaluated += lo.shape[0]
            lam = np.linalg.eigvalsh(self.ev.point(0.5 * (lo + hi)))
            self.attained = (
                float(min(self.attained, lam[:, 0].min()))
                if side == "min"
                else float(max(self.attained, lam[:, -1].max()))
            )
            if passes.any():
                done.append((lo[passes], hi[passes], cd[passes], np.full(int(passes.sum()), tgt)))
                used = self.join(used, tgt)
            lo, hi, cd, scores = lo[~passes], hi[~passes], cd[~passes], scores[~passes]
            self.stopped = timed_out(self.t0, self.time_limit)
            if not lo.shape[0] or self.stopped or not dims or self.evaluated + 2 * lo.shape[0] > cap:
                break
            k = np.array(dims)[np.argmax(scores + 1e-12 * (hi - lo)[:, dims], axis=1)]
            lo, hi, cd = split(lo, hi, k, cd, dims)
        passed = (
            tuple(np.concatenate([d[i] for d in done]) for i in range(4))
            if done
            else (lo[:0], hi[:0], cd[:0], np.zeros(0))
        )
        return passed, (lo, hi, cd), used

    def schedule(self, goal: float):
        """The goal within its share of the budget, else the floor and its raises, else the retries at lower levels:
        the last level tried, the bound (the weakest target passed), the passed parts and the boxes left open."""
        cfg, budget = self.cfg, self.budget
        below = [lv for lv in cfg.levels if lv < goal]
        floor = next((lv for lv in below if lv <= cfg.floor_level), None) if goal > cfg.floor_level else None
        level = goal
        first, (lo, hi, cd), value = self.refine(
            *self.start, goal, (cfg.goal_share if floor is not None else 1.0) * budget
        )
        parts = [first]  # the passed boxes of the final partition
        if lo.shape[0] and floor is not None and not self.stopped:
            kept, (lo, hi, cd), level, value = self.floor_and_raise(lo, hi, cd, floor, below, goal, value)
            parts.append(kept)
        for lv in [lv for lv in below if lv < level]:  # the budget is spent: retries of the open boxes at lower levels
            if not lo.shape[0] or self.stopped or self.evaluated + lo.shape[0] > cfg.retry_share * budget:
                break
            level = lv
            again, (lo, hi, cd), at_lv = self.refine(lo, hi, cd, lv, -1.0)
            parts.append(again)
            if at_lv is not None:
                value = self.join(value, at_lv)
        return level, value, parts, lo

    def floor_and_raise(self, lo, hi, cd, floor: float, below: list[float], goal: float, value: float | None):
        """The goal is beyond the budget's share: close the open boxes at the floor, then raise the floor's part
        level by level for as long as a whole raise closes (a raise that does not leaves the floor standing)."""
        budget = self.budget
        kept, (lo, hi, cd), at_floor = self.refine(lo, hi, cd, floor, budget)
        level = floor
        if not lo.shape[0]:
            for lv in [lv for lv in below if lv > floor][::-1] + [goal]:
                if self.stopped or self.evaluated + kept[0].shape[0] > budget:  # no room to test the floor's part
                    break
                raised, (rlo, _, _), at_lv = self.refine(kept[0], kept[1], kept[2], lv, budget)
                if rlo.shape[0]:
                    break
                kept, at_floor, level = raised, at_lv, lv
            value = self.join(value, at_floor)
        elif at_floor is not None:
            value = self.join(value, at_floor)
        return kept, (lo, hi, cd), level, value

    def result(self, level: float, value: float | None, parts: list, lo: np.ndarray) -> BoundResult:
        """The bound, guaranteed when no box is left open (``lo``), with its partition."""
        seconds = time.perf_counter() - self.t0
        what, attained, evaluated, stopped = _what(self.side), self.attained, self.evaluated, self.stopped
        if lo.shape[0]:
            return BoundResult(
                value=float("nan"),
                attained=float(attained),
                guaranteed=False,
                boxes=evaluated,
                seconds=seconds,
                method=(
                    f"NOT guaranteed: branch and bound over the joint ranges left {lo.shape[0]} boxes open at "
                    f"{level:g} of the sampled {what}(M) = {attained:.6g} within {evaluated} boxes"
                    f"{stopped_note(stopped)}"
                ),
            )
        leaves = partition.proof_record(
            self.pers,
            np.concatenate([p[2] for p in parts]),
            targets=np.concatenate([p[3] for p in parts]),
            hull=np.array([int(self.hull is not None)]),
        )
        return BoundResult(
            value=float(value),  # type: ignore[arg-type]  # every leaf passed at a target, so there is one
            attained=float(attained),
            guaranteed=True,
            boxes=evaluated,
            seconds=seconds,
            method=(
                "guaranteed: branch and bound over the joint ranges on the exact trigonometric expansion of M "
                + _eigen_tests(self.hulled, evaluated, level)
                + f"; {what} sampled {attained:.6g}{stopped_note(stopped)}"
            ),
            proof=leaves,
        )


def _eigen_tests(hulled: int, evaluated: int, level: float) -> str:
    """How the boxes of an eigenvalue bound were tested, for its method text."""
    hull = "at the vertex matrices of its arc hull (rational Bezier control points; "
    local = "by vertex enumeration and a congruence test ("
    target = f"target {level:g} of the extreme)"
    if hulled >= evaluated:
        return f"{hull}{evaluated} boxes, {target}"
    if hulled:
        return f"{hull}{hulled} of the {evaluated} boxes), the others {local}{target}"
    return f"{local}{evaluated} boxes, {target}"


def kinetic_energy_ceiling(model) -> tuple[float, str]:
    """A configuration-free upper bound of λ_max(M(q)) over the ranges.

    For body k with centre of mass c_k, a revolute joint j ≤ k moves c_k at speed at most
    D_jk |q̇_j|, with D_jk = Σ_{j<i≤k} max|p_i| + |c_k| (triangle inequality along the chain; a
    prismatic joint moves it at |q̇_j|), and turns it at |q̇_j|.  Hence
    q̇ᵀMq̇ ≤ Σ_k m_k(Σ_j D_jk|q̇_j|)² + λ_max(I_ck)(Σ_{rev j≤k}|q̇_j|)² + Σ I_a q̇² = |q̇|ᵀB|q̇| with
    B ≥ 0 entrywise, and λ_max(M) ≤ λ_max(B).
    """
    spec = model.spec
    n = spec.dof
    ranges = model.joint_ranges()
    reach = []
    for i, b in enumerate(spec.bodies):
        p0 = float(np.linalg.norm(b.joint.origin_xyz))
        if b.joint.type == "prismatic":
            p0 += float(np.abs(ranges[i]).max())
        reach.append(p0)
    B = np.zeros((n, n))
    for k, b in enumerate(spec.bodies):
        m = float(b.inertial.mass)
        ck = float(np.linalg.norm(b.inertial.com))
        d = np.zeros(n)
        e = np.zeros(n)
        for j in range(k + 1):
            if spec.bodies[j].joint.type == "prismatic":
                d[j] = 1.0
            else:
                d[j] = sum(reach[j + 1 : k + 1]) + ck
                e[j] = 1.0
        from ...spec.spatial import inertia_matrix

        lam_I = float(np.linalg.eigvalsh(inertia_matrix(b.inertial.inertia))[-1])
        B += m * np.outer(d, d) + lam_I * np.outer(e, e)
        B[k, k] += float(b.joint.armature)
    value = float(np.linalg.eigvalsh(B)[-1]) * (1 + 1e-12)
    return value, (
        "guaranteed, configuration-free: lambda_max(B) with B_jl = sum_k m_k D_jk D_lk + lambda_max(I_ck) "
        "(kinetic-energy ceiling by the triangle inequality along the chain)"
    )


__all__ = ["box_test", "eigenvalue_bound", "kinetic_energy_ceiling", "sample_extreme"]

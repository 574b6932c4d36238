"""Guaranteed bounds ρ^m ≤ λ(M(q)) ≤ ρ^M (P1) and ‖C(q, x)y‖ ≤ c‖x‖‖y‖ (P3) over the joint ranges.

Method: branch and bound over boxes of q (joint limits; one turn for revolute joints, whose
dynamics are 2π-periodic; q₁ never enters M, which the composite-rigid-body algorithm shows
structurally), with a test per box that is a proof:

- the CRBA is evaluated in interval arithmetic with outward rounding
  (:mod:`.intervals`) at the box centre c, and under dual numbers over the whole box, which
  encloses every derivative ∂M/∂q_k on the box in an interval matrix D_k = D̄_k ± R_k;
- by the mean-value theorem M(q) = M(c) + Σ_k δ_k Δ_k with δ = q − c, |δ_k| ≤ w_k and
  Δ_k ∈ D_k, so with X = L⁻¹ for the Cholesky factor L Lᵀ = M̄(c) − tI and G_k = X D̄_k Xᵀ,

      λ_min(X(M(q) − tI)Xᵀ) ≥ min_{δ_k = ±w_k} λ_min(1 + Σ_k δ_k G_k) − ‖X(M̄(c) − tI)Xᵀ − 1‖_F
                              − ‖|X| R_c |X|ᵀ‖₂ − Σ_k w_k ‖|X| R_k |X|ᵀ‖₂ − γ

  (λ_min of an affine matrix function is concave, so the vertices give the minimum of the
  first-order part; R_c is the enclosure radius of M(c); γ covers the rounding of the
  products), and a positive right side proves M(q) − tI ≻ 0 on the box (congruence keeps
  inertia).  The congruence measures the perturbation in the metric of M(c) − tI itself,
  so a box far from the minimiser passes even when M varies a lot in directions that do
  not change λ_min — which a Weyl bound Σ L_k w_k cannot see;
- boxes that fail are bisected along the coordinate with the largest term;  the target t
  starts 2 % below the smallest eigenvalue found by sampling and local minimisation and is
  lowered in steps when the budget runs out; a box whose centre lies below t lowers the
  sampled value and with it t.

ρ^M is the same with tI − M(q).  For c, the Christoffel symbols Γ_kij = ½(∂_iM_kj + ∂_jM_ki −
∂_kM_ij) come out of the same enclosures; C(q, x)y = Γ(x, y) and ‖Γ(x, y)‖ ≤ ‖U‖₂‖x‖‖y‖ for
the unfolding U (n × n², rows k) and ≤ ‖V‖₂‖x‖‖y‖ for V (n² × n, columns i), so the box bound
is min(‖Ū‖ + ‖R_U‖, ‖V̄‖ + ‖R_V‖); the sampled value beside it is the largest ‖Γ(x, y)‖ found
with unit x, y (alternating maximisation), a lower bound of the tight constant.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from . import newton_euler as ne
from .dual import Dual, dual_ops
from .intervals import INTERVAL_OPS, Interval

_EPS = np.finfo(float).eps
_DUAL_INTERVAL = dual_ops(INTERVAL_OPS)
_HYPER = dual_ops(_DUAL_INTERVAL)


def _bb(e):
    """The mixed second-derivative part of a nested dual number (0 where it vanished structurally)."""
    if not isinstance(e, Dual):
        return 0.0
    b = e.b
    return b.b if isinstance(b, Dual) else 0.0


@dataclass(frozen=True, kw_only=True)
class BoundResult:
    """A guaranteed bound and what supports it."""

    value: float  # the certified bound (nan when none could be proven)
    attained: float  # the extreme found by sampling (a value actually taken)
    guaranteed: bool
    boxes: int
    seconds: float
    method: str

    @property
    def tightness(self) -> float:
        """attained/value for lower bounds of a minimum, value/attained… normalised to ≤ 1."""
        if not np.isfinite(self.value) or self.value == 0:
            return 0.0
        r = self.attained / self.value
        return min(r, 1.0 / r) if r > 0 else 0.0


class _Evaluator:
    """Batched M(c) enclosures and derivative enclosures over boxes for one model."""

    def __init__(self, model):
        self.model = model
        self.data, self.vals, self.flags = model.data, model.param_values, model.flags
        self.n = model.dof

    def point(self, Q: np.ndarray) -> np.ndarray:
        kin = ne.kinematics(self.data, list(Q.T), ne.NUMPY_OPS)
        M = ne.mass_matrix(kin, self.vals, self.flags)
        N = Q.shape[0]
        return np.moveaxis(np.array([[np.broadcast_to(np.asarray(e, float), (N,)) for e in r] for r in M]), -1, 0)

    def _grid(self, rows, N):
        lo = np.empty((N, self.n, self.n))
        hi = np.empty((N, self.n, self.n))
        for i, r in enumerate(rows):
            for j, e in enumerate(r):
                if isinstance(e, Interval):
                    lo[:, i, j], hi[:, i, j] = np.broadcast_to(e.lo, (N,)), np.broadcast_to(e.hi, (N,))
                else:
                    lo[:, i, j] = hi[:, i, j] = float(e)
        return lo, hi

    def center(self, C: np.ndarray):
        """Enclosure of M at the points C: (mid, rad) arrays (N, n, n)."""
        N = C.shape[0]
        q = [Interval(C[:, i]) for i in range(self.n)]
        kin = ne.kinematics(self.data, q, INTERVAL_OPS)
        lo, hi = self._grid(ne.mass_matrix(kin, self.vals, self.flags), N)
        mid = 0.5 * (lo + hi)
        return mid, np.nextafter(np.maximum(hi - mid, mid - lo), np.inf)

    def center_derivatives(self, C: np.ndarray):
        """Enclosures of M and ∂M/∂q_k at the points C (degenerate boxes): ((mid, rad), (mids, rads))."""
        return self.center(C), self.derivatives(C, C)

    def hessians(self, lo: np.ndarray, hi: np.ndarray) -> dict:
        """Magnitude bounds of ∂²M/∂q_j∂q_k over the boxes, {(j, k): (N, n, n)} for 1 ≤ j ≤ k < n."""
        N = lo.shape[0]
        qI = [Interval(lo[:, i], hi[:, i]) for i in range(self.n)]
        out = {}
        for j in range(1, self.n):
            for k in range(j, self.n):
                qd = [Dual(Dual(qI[i], 1.0 if i == j else 0.0), 1.0 if i == k else 0.0) for i in range(self.n)]
                kin = ne.kinematics(self.data, qd, _HYPER)
                Md = ne.mass_matrix(kin, self.vals, self.flags)
                rows = [[_bb(e) for e in r] for r in Md]
                l, h = self._grid(rows, N)
                out[(j, k)] = np.nextafter(np.maximum(np.abs(l), np.abs(h)), np.inf)
        return out

    def derivatives(self, lo: np.ndarray, hi: np.ndarray):
        """Enclosures of ∂M/∂q_k over the boxes [lo, hi]: (mid, rad) arrays (n, N, n, n); k = 0 is zero."""
        N = lo.shape[0]
        qI = [Interval(lo[:, i], hi[:, i]) for i in range(self.n)]
        mids = np.zeros((self.n, N, self.n, self.n))
        rads = np.zeros((self.n, N, self.n, self.n))
        for k in range(1, self.n):
            qd = [Dual(qI[i], 1.0 if i == k else 0.0) for i in range(self.n)]
            kin = ne.kinematics(self.data, qd, _DUAL_INTERVAL)
            Md = ne.mass_matrix(kin, self.vals, self.flags)
            l, h = self._grid([[e.b if isinstance(e, Dual) else 0.0 for e in r] for r in Md], N)
            m = 0.5 * (l + h)
            mids[k], rads[k] = m, np.nextafter(np.maximum(h - m, m - l), np.inf)
        return mids, rads


def _sym_norm(A: np.ndarray) -> np.ndarray:
    """Spectral norms of a batch of symmetric matrices, rounded up."""
    ev = np.linalg.eigvalsh(A)
    return np.abs(ev).max(axis=-1) * (1 + 64 * _EPS) + 1e-300


def _box_test(Mm, Rc, Gm, Gr, H, w, t, side: str):
    """The module docstring's certificate for every box: (passes, per-coordinate terms, λ at centre).

    ``Gm, Gr``: enclosure (mid, rad) of ∂M/∂q_k at the centre, (n, N, n, n); ``H``: magnitude
    bounds of ∂²M/∂q_j∂q_k over the box.  The first-order part is exact at the vertices
    (λ_min(1 + Σ_k δ_k G_k) is concave in δ), the second-order remainder ½ Σ δ_j δ_k H_jk and
    all rounding are bounded by norms.
    """
    N, n, _ = Mm.shape
    I = np.eye(n)
    sgn = 1.0 if side == "min" else -1.0
    t = np.broadcast_to(np.asarray(t, dtype=float), (N,))
    A = sgn * (Mm - t[:, None, None] * I)
    ev = np.linalg.eigvalsh(A)
    ok_center = ev[:, 0] > 0
    passes = np.zeros(N, dtype=bool)
    terms = np.full((N, n), np.inf)
    idx = np.flatnonzero(ok_center)
    if idx.size:
        Ai = A[idx]
        X = np.linalg.inv(np.linalg.cholesky(Ai))
        Xa = np.abs(X)
        XT, XaT = np.swapaxes(X, 1, 2), np.swapaxes(Xa, 1, 2)
        P = X @ Ai @ XT - I
        slack = np.sqrt((P * P).sum(axis=(1, 2)))
        slack += 3 * n * _EPS * _sym_norm(Xa @ np.abs(Ai) @ XaT)
        slack += _sym_norm(Xa @ Rc[idx] @ XaT)
        active = [k for k in range(n) if np.any(Gm[k]) or np.any(Gr[k])]
        G = {}
        tk = np.zeros((idx.size, n))
        for k in active:
            G[k] = sgn * (X @ Gm[k][idx] @ XT)
            slack += w[idx, k] * (_sym_norm(Xa @ Gr[k][idx] @ XaT) + 3 * n * _EPS * _sym_norm(Xa @ np.abs(Gm[k][idx]) @ XaT))
            tk[:, k] = w[idx, k] * _sym_norm(G[k])
        for (j, k), Hm in H.items():
            second = (0.5 if j == k else 1.0) * w[idx, j] * w[idx, k] * _sym_norm(Xa @ Hm[idx] @ XaT)
            slack += second
            tk[:, j] += 0.5 * second
            tk[:, k] += 0.5 * second
        scale = 1.0 + tk.sum(axis=1)
        margin = slack + 16 * n * _EPS * scale + 1e-12
        first = np.zeros(idx.size)
        for k in active:
            first += w[idx, k] * _sym_norm(G[k])
        ok = 1.0 - first > margin  # Weyl: enough without looking at the vertices
        todo = np.flatnonzero(~ok)
        if todo.size:
            worst = np.full(todo.size, np.inf)
            for signs in itertools.product((-1.0, 1.0), repeat=len(active)):
                F = np.broadcast_to(I, (todo.size, n, n)).copy()
                for s_, k in zip(signs, active):
                    F += (s_ * w[idx[todo], k])[:, None, None] * G[k][todo]
                worst = np.minimum(worst, np.linalg.eigvalsh(F)[:, 0])
            ok[todo] = worst > margin[todo]
        passes[idx] = ok
        terms[idx] = tk
    lam = np.linalg.eigvalsh(Mm)
    return passes, terms, (lam[:, 0] if side == "min" else lam[:, -1])


def _sample_extreme(ev: _Evaluator, ranges: np.ndarray, side: str, *, samples: int, seed: int) -> tuple[float, np.ndarray]:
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


def _initial_boxes(ranges: np.ndarray, dims: list[int], target: int = 256):
    n = ranges.shape[0]
    per = max(1, int(round(target ** (1 / max(1, len(dims))))))
    edges = [np.linspace(ranges[d, 0], ranges[d, 1], per + 1) for d in dims]
    lo_list, hi_list = [], []
    for cell in itertools.product(range(per), repeat=len(dims)):
        lo, hi = np.zeros(n), np.zeros(n)
        for e, d, c in zip(edges, dims, cell):
            lo[d], hi[d] = e[c], e[c + 1]
        lo_list.append(lo)
        hi_list.append(hi)
    return np.array(lo_list), np.array(hi_list)


def _split(lo, hi, k):
    ar = np.arange(len(k))
    mid = 0.5 * (lo[ar, k] + hi[ar, k])
    lo1, hi1, lo2, hi2 = lo.copy(), hi.copy(), lo.copy(), hi.copy()
    hi1[ar, k] = mid
    lo2[ar, k] = mid
    return np.concatenate([lo1, lo2]), np.concatenate([hi1, hi2])


def _certify_boxes(ev: _Evaluator, lo, hi, side: str, steps: int = 5):
    """Per box: the best certified bound (bisection over the margin) and the splitting scores."""
    c = 0.5 * (lo + hi)
    w = np.nextafter(0.5 * (hi - lo), np.inf)
    (Mm, Rc), (Gm, Gr) = ev.center_derivatives(c)
    H = ev.hessians(lo, hi)
    lam_all = np.linalg.eigvalsh(Mm)
    lam = lam_all[:, 0] if side == "min" else lam_all[:, -1]
    sign = 1.0 if side == "min" else -1.0
    lo_m, hi_m = np.zeros(len(lam)), np.full(len(lam), 0.5)  # margins above 1/2 are not worth certifying
    terms = None
    for _ in range(steps):
        m = 0.5 * (lo_m + hi_m)
        passes, tk, _ = _box_test(Mm, Rc, Gm, Gr, H, w, lam * (1 - sign * m), side)
        if terms is None:
            terms = np.where(np.isfinite(tk), tk, 0.0)
        hi_m = np.where(passes, m, hi_m)
        lo_m = np.where(passes, lo_m, m)
    # the smallest margin that certified, checked last (hi_m): certify it once more to be exact
    passes, _, _ = _box_test(Mm, Rc, Gm, Gr, H, w, lam * (1 - sign * hi_m), side)
    ok = passes
    if side == "min":
        value = np.where(ok, lam * (1 - hi_m), -np.inf)
    else:
        value = np.where(ok, lam * (1 + hi_m), np.inf)
    score = terms + 1e-12 * (hi - lo)
    return value, lam, np.argmax(score, axis=1)


#: Default effort of one bound, in boxes evaluated (about 10 s each for a 6-joint arm on one core).  The
#: effort is counted, not timed, so that a bound (and everything built on it: the LMI's ρ^m, c) is the
#: same number on every machine; a wall-clock ``time_limit`` can be added, and a bound it stopped says so.
#: The result is guaranteed whenever every box of the final partition certified a value.
EIGEN_BUDGET = 6_000
CORIOLIS_BUDGET = 20_000
BUDGET = CORIOLIS_BUDGET  # kept for callers that name one budget


def _timed_out(t0: float, time_limit: float | None) -> bool:
    return time_limit is not None and time.perf_counter() - t0 > time_limit


def _stopped_note(stopped: bool) -> str:
    return "; stopped by the time limit, so the box count depends on the machine" if stopped else ""


def eigenvalue_bound(model, side: str, *, budget: int = EIGEN_BUDGET, time_limit: float | None = None, goal: float = 0.97,
                     seed: int = 11, samples: int = 20_000) -> BoundResult:
    """Guaranteed min_q λ_min(M(q)) (``side="min"``) or max_q λ_max(M(q)) (``"max"``) over the ranges.

    Best-first branch and bound: every box carries the best bound it certifies (a bisection
    over the margin below its centre value); the box with the worst bound is split until the
    global bound reaches ``goal`` times the sampled extreme or ``budget`` boxes were evaluated.
    """
    t0 = time.perf_counter()
    ev = _Evaluator(model)
    ranges = model.joint_ranges()
    n = model.dof
    attained, q_at = _sample_extreme(ev, ranges, side, samples=samples, seed=seed)
    if side == "min":
        top = float(np.linalg.eigvalsh(ev.point(q_at[None, :]))[0, -1])
        if attained <= 1e-12 * top:
            return BoundResult(value=float("nan"), attained=float(attained), guaranteed=False, boxes=0,
                               seconds=time.perf_counter() - t0,
                               method=(f"NOT guaranteed: M is singular (lambda_min = {attained:.3g} at q = "
                                       f"{np.round(q_at, 4).tolist()}): a joint moves neither mass offset nor inertia"))
    dims = list(range(1, n))  # q1 does not enter M
    lo, hi = _initial_boxes(ranges, dims)
    value, lam, split = _certify_boxes(ev, lo, hi, side)
    evaluated = lo.shape[0]
    stopped = False
    while True:
        attained = float(min(attained, lam.min())) if side == "min" else float(max(attained, lam.max()))
        glob = float(value.min()) if side == "min" else float(value.max())
        ratio = (glob / attained) if side == "min" else (attained / glob if glob > 0 else 0.0)
        stopped = _timed_out(t0, time_limit)
        if ratio >= goal or evaluated >= budget or not dims or stopped:
            break
        order = np.argsort(value) if side == "min" else np.argsort(-value)
        take = order[: min(1024, max(1, len(order) // 4), budget - evaluated)]
        if side == "min":
            take = take[value[take] < goal * attained] if np.any(value[take] < goal * attained) else take[:1]
        else:
            take = take[value[take] > attained / goal] if np.any(value[take] > attained / goal) else take[:1]
        keep = np.ones(len(value), dtype=bool)
        keep[take] = False
        clo, chi = _split(lo[take], hi[take], split[take])
        cv, cl, cs = _certify_boxes(ev, clo, chi, side)
        evaluated += clo.shape[0]
        lo, hi = np.concatenate([lo[keep], clo]), np.concatenate([hi[keep], chi])
        value, lam, split = np.concatenate([value[keep], cv]), np.concatenate([lam[keep], cl]), np.concatenate([split[keep], cs])
    seconds = time.perf_counter() - t0
    glob = float(value.min()) if side == "min" else float(value.max())
    guaranteed = bool(np.isfinite(glob)) and (glob > 0 if side == "min" else True)
    what = "lambda_min" if side == "min" else "lambda_max"
    if not guaranteed:
        return BoundResult(value=float("nan"), attained=float(attained), guaranteed=False, boxes=evaluated, seconds=seconds,
                           method=(f"NOT guaranteed: branch and bound over the joint ranges did not certify a positive bound on "
                                   f"{what}(M) within {evaluated} boxes; sampled extreme {attained:.6g}{_stopped_note(stopped)}"))
    return BoundResult(value=glob, attained=float(attained), guaranteed=True, boxes=evaluated, seconds=seconds,
                       method=(f"guaranteed: branch and bound over the joint ranges with interval enclosures of M and dM/dq "
                               f"and a congruence test ({evaluated} boxes); {what} sampled {attained:.6g}{_stopped_note(stopped)}"))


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
                d[j] = sum(reach[j + 1:k + 1]) + ck
                e[j] = 1.0
        from ..spec.spatial import inertia_matrix

        lam_I = float(np.linalg.eigvalsh(inertia_matrix(b.inertial.inertia))[-1])
        B += m * np.outer(d, d) + lam_I * np.outer(e, e)
        B[k, k] += float(b.joint.armature)
    value = float(np.linalg.eigvalsh(B)[-1]) * (1 + 1e-12)
    return value, ("guaranteed, configuration-free: lambda_max(B) with B_jl = sum_k m_k D_jk D_lk + lambda_max(I_ck) "
                   "(kinetic-energy ceiling by the triangle inequality along the chain)")


def _christoffel_from(Dm, Dr):
    """Γ_kij enclosures (mid, rad) from ∂M/∂q enclosures (n, N, n, n) → (N, n, n, n) indexed [k, i, j]."""
    n = Dm.shape[0]
    # D[i][N, a, b] = ∂M_ab/∂q_i
    mid = np.empty((Dm.shape[1], n, n, n))
    rad = np.empty_like(mid)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                mid[:, k, i, j] = 0.5 * (Dm[i][:, k, j] + Dm[j][:, k, i] - Dm[k][:, i, j])
                rad[:, k, i, j] = 0.5 * (Dr[i][:, k, j] + Dr[j][:, k, i] + Dr[k][:, i, j])
    return mid, np.nextafter(rad * (1 + 8 * _EPS), np.inf)


def _unfold_bound(mid, rad):
    N, n = mid.shape[0], mid.shape[1]
    U, RU = mid.reshape(N, n, n * n), rad.reshape(N, n, n * n)
    V = np.transpose(mid, (0, 1, 3, 2)).reshape(N, n * n, n)  # rows (k, j), columns i
    RV = np.transpose(rad, (0, 1, 3, 2)).reshape(N, n * n, n)

    def norm2(A):
        return np.linalg.norm(A, ord=2, axis=(1, 2)) * (1 + 64 * _EPS)

    return np.minimum(norm2(U) + norm2(RU), norm2(V) + norm2(RV))


def _tight_at(G: np.ndarray, rng, iters: int = 40) -> np.ndarray:
    """max ‖Γ(x, y)‖ over unit x, y by alternating maximisation, per point; G (N, k, i, j)."""
    N, n = G.shape[0], G.shape[1]
    best = np.zeros(N)
    for _start in range(3):
        z = rng.normal(size=(N, n))
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        for _ in range(iters):
            S = np.einsum("nk,nkij->nij", z, G)
            w, vecs = np.linalg.eigh(S)
            pick = np.argmax(np.abs(w), axis=1)
            x = vecs[np.arange(N), :, pick]
            g = np.einsum("nkij,ni,nj->nk", G, x, x)
            nz = np.linalg.norm(g, axis=1)
            z = g / np.maximum(nz, 1e-300)[:, None]
        best = np.maximum(best, nz)
    return best


def _c_boxes(ev: _Evaluator, lo, hi, rng):
    """Per box: a guaranteed bound of the unfolding norms, and the tight value sampled at its centre."""
    Dm, Dr = ev.derivatives(lo, hi)
    bound = _unfold_bound(*_christoffel_from(Dm, Dr))
    c = 0.5 * (lo + hi)
    Dc, Dcr = ev.derivatives(c, c)
    tight = _tight_at(_christoffel_from(Dc, Dcr)[0], rng, iters=15)
    return bound, tight


def coriolis_bound(model, *, budget: int = CORIOLIS_BUDGET, time_limit: float | None = None, seed: int = 13,
                   samples: int = 4_000,
                   goal: float = 0.9) -> BoundResult:
    """Guaranteed c of property P3 over the ranges (module docstring), with the sampled tight constant.

    Best-first: the box with the largest bound is split until the global bound is within
    ``goal`` of the sampled tight constant, or the budget ends.
    """
    t0 = time.perf_counter()
    ev = _Evaluator(model)
    ranges = model.joint_ranges()
    n = model.dof
    rng = np.random.default_rng(seed)
    Q = rng.uniform(ranges[:, 0], ranges[:, 1], (samples, n))
    Dm, Dr = ev.derivatives(Q, Q)
    tight = float(_tight_at(_christoffel_from(Dm, Dr)[0], rng).max())
    dims = list(range(1, n))
    lo, hi = _initial_boxes(ranges, dims)
    bound, tb = _c_boxes(ev, lo, hi, rng)
    evaluated = lo.shape[0]
    stopped = False
    while dims:
        tight = max(tight, float(tb.max()))
        glob = float(bound.max())
        stopped = _timed_out(t0, time_limit)
        if tight >= goal * glob or evaluated >= budget or stopped:
            break
        order = np.argsort(-bound)
        take = order[: min(512, max(1, len(order) // 4))]
        take = take[bound[take] > tight / goal]
        keep = np.ones(len(bound), dtype=bool)
        keep[take] = False
        k = np.argmax(hi[take] - lo[take], axis=1)
        clo, chi = _split(lo[take], hi[take], k)
        cb, ct = _c_boxes(ev, clo, chi, rng)
        evaluated += clo.shape[0]
        lo, hi = np.concatenate([lo[keep], clo]), np.concatenate([hi[keep], chi])
        bound, tb = np.concatenate([bound[keep], cb]), np.concatenate([tb[keep], ct])
    seconds = time.perf_counter() - t0
    upper = float(bound.max())
    return BoundResult(value=upper, attained=tight, guaranteed=True, boxes=evaluated, seconds=seconds,
                       method=(f"guaranteed: max over q of the Christoffel tensor's unfolding norms, branch and bound with interval "
                               f"enclosures ({evaluated} boxes); tight constant sampled {tight:.6g}{_stopped_note(stopped)}"))


__all__ = ["BoundResult", "coriolis_bound", "eigenvalue_bound"]

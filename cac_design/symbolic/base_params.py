"""Base (identifiable) parameters of a spatial arm: numerical rank, then exact grouping.

The full regressor Y_full(q, q̇, q̈) (n × P, P = 10 per body plus the modelled joint terms)
has dependent columns: parameters that never act (the mass of a first link turning about a
vertical axis) or act only in fixed combinations (ZZ₁ + m₂ l₁²).  Following Gautier's
numerical method:

1. stack Y_full at random states into W (N·n × P, N·n ≥ 3P rows) and normalise its columns;
2. the rank r comes from a QR decomposition with column pivoting (|R_kk| > 1e-9 |R_11|);
3. the kept columns are chosen in a fixed, interpretable order — body by body from the
   base, inside a body inertia before first moments before mass, then armature, viscous,
   Coulomb — each kept when it is independent of those kept before (so parameters of outer
   bodies are grouped into inner ones, as in Khalil and Kleinfinger's rules); the count
   must equal r;
4. the grouping W_dep = W_kept K is solved by least squares; each entry is replaced by the
   shortest decimal (at most 12 significant digits) within 5e-12 of it (the exact value
   when the kinematic constants are decimals, as in most URDF files: 0.0002608225 = 0.01615²,
   not 0.000260822500000172), a column's snapped entries kept only when they fit fresh states at
   least as well as the floats; the grouping is then verified at fresh states to 1e-9 of the
   column norms.

Then β = π_kept + K π_dep (each base parameter a linear expression in the physical ones),
the map β = T π with T = [1 K] in the kept/dependent split, and the dropped directions
N = [−K; 1] (changes of π that change no torque: Y_full N ≡ 0).  Y_full π = Y_kept β
exactly in π, because the columns of W_dep are the combinations K of the kept ones
identically in the state — which step 4 checks at states not used to find them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..errors import InputError, SolverError

RANK_RTOL = 1e-9
INDEPENDENCE_RTOL = 1e-8
GROUPING_RTOL = 1e-9
SNAP = 1e-11


@dataclass(frozen=True, kw_only=True, eq=False)
class BaseParameterSet:
    """The identifiable combinations β = T π of the full parameter vector π.

    Attributes
    ----------
    names
        Names of π (e.g. ``m1, mx1, …, Izz1, Fv1, m2, …``).
    kept, dependent
        Indices into π of the kept (independent) and dependent columns.
    K
        r × (P − r): W_dep = W_kept K.
    T
        r × P: β = T π.
    null
        P × (P − r): the dropped directions, Y_full · null ≡ 0.
    rank, samples, grouping_residual
        The numerical rank, the number of random states used, and the relative residual of
        the grouping at fresh states.
    """

    names: tuple[str, ...]
    kept: tuple[int, ...]
    dependent: tuple[int, ...]
    K: np.ndarray
    T: np.ndarray
    null: np.ndarray
    rank: int
    samples: int
    grouping_residual: float

    def beta_expressions(self, symbols) -> tuple[sp.Expr, ...]:
        """β as SymPy expressions in the parameter symbols (ordered as :attr:`names`)."""
        out = []
        for r in range(self.T.shape[0]):
            terms = [_coef(self.T[r, c]) * symbols[c] for c in range(self.T.shape[1]) if self.T[r, c] != 0]
            out.append(sp.Add(*terms))
        return tuple(out)

    def beta_names(self) -> tuple[str, ...]:
        """A readable name per base parameter: the kept parameter, with ``R`` when regrouped."""
        out = []
        for r, k in enumerate(self.kept):
            grouped = np.count_nonzero(self.T[r]) > 1
            out.append(self.names[k] + ("R" if grouped else ""))
        return tuple(out)

    def dropped_expressions(self, symbols) -> tuple[sp.Expr, ...]:
        """The dropped directions as linear forms δπ ↦ (change that leaves every torque unchanged)."""
        return tuple(
            sp.Add(*[_coef(self.null[c, d]) * symbols[c] for c in range(self.null.shape[0]) if self.null[c, d] != 0])
            for d in range(self.null.shape[1])
        )


def _coef(x: float):
    """An exact rational when x is a short decimal or simple fraction, else the float."""
    if x == int(x):
        return sp.Integer(int(x))
    fr = sp.Rational(x).limit_denominator(10**6)
    if abs(float(fr) - x) <= 1e-15 * max(1.0, abs(x)):
        return fr
    return sp.Float(x, 15)


def _decimal(x: float, rtol: float = 5e-12, digits: int = 12) -> float:
    """The shortest decimal (≤ ``digits`` significant digits) within ``rtol`` of x, else x."""
    if x == 0 or not np.isfinite(x):
        return x
    for k in range(1, digits + 1):
        y = float(f"{x:.{k}g}")
        if abs(y - x) <= rtol * abs(x):
            return y
    return x


def _preference(names: tuple[str, ...]) -> list[int]:
    """The fixed scan order of step 3: by body; inertia, first moments, mass, then joint terms."""
    rank_in_body = {
        "Ixx": 0,
        "Ixy": 1,
        "Ixz": 2,
        "Iyy": 3,
        "Iyz": 4,
        "Izz": 5,
        "mx": 6,
        "my": 7,
        "mz": 8,
        "m": 9,
        "Ia": 10,
        "Fv": 11,
        "Fc": 12,
    }

    def key(i):
        nm = names[i]
        stem = nm.rstrip("0123456789")
        body = int(nm[len(stem) :])
        return (body, rank_in_body[stem])

    return sorted(range(len(names)), key=key)


def find_base_parameters(sample, names: tuple[str, ...], *, seed: int = 20260101) -> BaseParameterSet:
    """Steps 1–4 of the module docstring.

    Parameters
    ----------
    sample
        ``sample(rng, N) -> W`` with W of shape (N·n, P): Y_full at N random states.
    names
        The names of π, in column order.
    """
    P = len(names)
    rng = np.random.default_rng(seed)
    n_states = max(24, 3 * P)
    W = sample(rng, n_states)
    n_rows = W.shape[0]
    norms = np.linalg.norm(W, axis=0)
    scale = float(norms.max()) if norms.size else 0.0
    if scale == 0:
        raise InputError("robot", names, "the regressor vanishes: nothing in the chain has mass or inertia")
    live = norms > 1e-12 * scale
    Wn = np.where(live, W / np.where(live, norms, 1.0), 0.0)
    import scipy.linalg  # here, not at import: a planar model's first build imports this module and needs no QR

    _q, R, _piv = scipy.linalg.qr(Wn[:, live], mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > RANK_RTOL * d[0])) if d.size else 0
    kept: list[int] = []
    basis = np.zeros((n_rows, 0))
    for j in _preference(names):
        if not live[j]:
            continue
        w = Wn[:, j]
        if basis.shape[1]:
            w = w - basis @ (basis.T @ w)
            w = w - basis @ (basis.T @ w)
        r = float(np.linalg.norm(w))
        if r > INDEPENDENCE_RTOL:
            basis = np.column_stack([basis, w / r])
            kept.append(j)
    if len(kept) != rank:
        raise SolverError(
            f"base parameters: the greedy selection kept {len(kept)} columns but the numerical rank is {rank}"
        )
    kept.sort()
    dependent = [j for j in range(P) if j not in kept]
    Wk = W[:, kept]
    K = np.zeros((len(kept), len(dependent)))
    W2 = sample(np.random.default_rng(seed + 1), max(12, P))
    if dependent:
        K, *_ = np.linalg.lstsq(Wk, W[:, dependent], rcond=None)
        K[np.abs(K) < SNAP * max(1.0, float(np.abs(K).max()))] = 0.0
        W2k = W2[:, kept]
        for c, dcol in enumerate(dependent):
            raw = K[:, c].copy()
            snapped = np.array([_decimal(x) for x in raw])
            r_raw = np.abs(W2[:, dcol] - W2k @ raw).max()
            r_snap = np.abs(W2[:, dcol] - W2k @ snapped).max()
            if r_snap <= max(2.0 * r_raw, 1e-15 * max(1.0, float(np.abs(W2[:, dcol]).max()))):
                K[:, c] = snapped
    T = np.zeros((len(kept), P))
    for r, k in enumerate(kept):
        T[r, k] = 1.0
    for c, dcol in enumerate(dependent):
        T[:, dcol] = K[:, c]
    null = np.zeros((P, len(dependent)))
    for c, dcol in enumerate(dependent):
        null[dcol, c] = 1.0
        for r, k in enumerate(kept):
            null[k, c] = -K[r, c]
    # verification at fresh states: Y_full = Y_kept T, i.e. Y_full · null = 0
    scale2 = np.linalg.norm(W2, axis=0).max()
    resid = float(np.abs(W2 @ null).max() / scale2) if dependent else 0.0
    if resid > GROUPING_RTOL:
        raise SolverError(
            f"base parameters: the grouping does not hold at fresh states (relative residual {resid:.3g})"
        )
    return BaseParameterSet(
        names=tuple(names),
        kept=tuple(kept),
        dependent=tuple(dependent),
        K=K,
        T=T,
        null=null,
        rank=rank,
        samples=n_states,
        grouping_residual=resid,
    )


__all__ = ["BaseParameterSet", "find_base_parameters"]

"""Linear parameterization (property P4): regressors and minimal parameter sets.

Every dynamic quantity E(q, q̇, …; p) of a rigid chain is a sum of terms
f(q, q̇, …) · π(p) with π a monomial of the physical parameters p (masses, lengths, COM
offsets, inertias).  Collecting the terms by monomial gives a *full* regressor
E = Y_full π.  Its columns are not independent (e.g. l₁²m₁ and l₁²m₂ multiply the same
function), so the *base* parameter set is found as in Gautier's numerical method and then
certified symbolically:

1. evaluate the columns of τ = M q̈ + C q̇ + G at random states, scan them in a fixed order
   and keep each column that is not in the span of those kept (numerical rank);
2. express every other column as a rational combination of the kept ones,
   Y_d = Σ_k a_dk Y_k, and **verify the identity symbolically** (exact; no tolerance);
3. the base parameters are β_k = π_k + Σ_d a_dk π_d, and τ = Y_b β with Y_b the kept columns.

A user parameter vector θ(p) (e.g. the paper's) is admissible when β = A θ for a constant
matrix A (solved exactly from the monomial coefficients); then Y_o = Y_b A.  When no such A
exists the dynamics are not spanned by θ; when A is not of full column rank, θ is not a base.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from ..errors import InputError
from .numeric import numpy_function


class DerivationError(InputError):
    """The requested parameterization cannot exist (the reason says why)."""

    def __init__(self, reason: str, value: object = None):
        super().__init__("parameterization", value, reason)


def collect_columns(vec: sp.Matrix, params) -> tuple[list[sp.Expr], list[list[sp.Expr]]]:
    """Split a column vector linear in parameter monomials into (monomials, columns).

    Returns the monomials in first-seen order and, for each, the column (length ``len(vec)``)
    that multiplies it.  A term free of every parameter is an error: the quantity would not
    be linear in the parameters.
    """
    pset = set(params)
    cols: dict[sp.Expr, list[sp.Expr]] = {}
    order: list[sp.Expr] = []
    n = vec.shape[0]
    for row in range(n):
        for term in sp.Add.make_args(sp.expand(vec[row])):
            if term == 0:
                continue
            coeff, mono = term.as_independent(*pset, as_Add=False)
            if mono == 1:
                raise DerivationError(f"term {term} of row {row + 1} has no physical parameter", str(vec[row]))
            if mono not in cols:
                cols[mono] = [sp.Integer(0)] * n
                order.append(mono)
            cols[mono][row] += coeff
    return order, [cols[m] for m in order]


def monomial_key(mono: sp.Expr, params) -> tuple:
    """Order monomials by the spec: outermost link involved, then exponents in spec order."""
    powers = mono.as_powers_dict()
    exps = tuple(int(powers.get(p, 0)) for p in params)
    last = max((i for i, e in enumerate(exps) if e), default=-1)
    return (last, tuple(-e for e in exps))


@dataclass(frozen=True)
class BaseParameters:
    """A certified minimal parameter set of a chain's dynamics."""

    params: tuple[sp.Symbol, ...]
    monomials: tuple[sp.Expr, ...]
    kept: tuple[int, ...]  # indices into monomials of the kept (independent) columns
    combos: tuple[tuple[int, tuple[tuple[int, sp.Rational], ...]], ...]  # (dependent d, ((k, a_dk), ...))
    beta: tuple[sp.Expr, ...]  # base parameters in the physical parameters

    def project(self, vec: sp.Matrix, what: str) -> sp.Matrix:
        """Regressor of ``vec`` with respect to :attr:`beta`: vec ≡ Y β (verified exactly)."""
        order, cols = collect_columns(vec, self.params)
        index = {m: i for i, m in enumerate(self.monomials)}
        n = vec.shape[0]
        full = [[sp.Integer(0)] * n for _ in self.monomials]
        for m, col in zip(order, cols):
            if m not in index:
                raise DerivationError(
                    f"{what} contains the parameter monomial {m}, which the equations of motion do not"
                )
            full[index[m]] = col
        for d, combo in self.combos:
            for row in range(n):
                diff = sp.expand(full[d][row] - sum(a * full[k][row] for k, a in combo))
                if diff != 0:
                    raise DerivationError(
                        f"{what} does not depend on the base parameters only (column {self.monomials[d]})"
                    )
        Y = sp.Matrix(n, len(self.kept), lambda r, c: full[self.kept[c]][r])
        return Y


def _sample_columns(cols, state_syms, fixed: dict, n_points: int, rng) -> np.ndarray:
    """Stack the columns evaluated at random states: (n_points*n) × len(cols)."""
    n = len(cols[0])
    exprs = [c for col in cols for c in col]
    f = numpy_function(state_syms, [sp.sympify(e).subs(fixed) for e in exprs])
    out = np.empty((n_points * n, len(cols)))
    for p in range(n_points):
        x = rng.uniform(-np.pi, np.pi, len(state_syms))
        vals = np.array(f(*x), dtype=float).reshape(len(cols), n)
        out[p * n : (p + 1) * n, :] = vals.T
    return out


def base_parameters(tau: sp.Matrix, params, state_syms, fixed: dict, *, seed: int = 20260101) -> BaseParameters:
    """Find and certify the base parameters of ``tau`` (module docstring, steps 1–3).

    Parameters
    ----------
    tau
        M q̈ + C q̇ + G as a column vector.
    params
        Physical parameter symbols in spec order.
    state_syms
        The state symbols (q, q̇, q̈) the columns depend on.
    fixed
        Values for other symbols that may appear (gravity g).
    """
    order, cols = collect_columns(tau, params)
    perm = sorted(range(len(order)), key=lambda i: monomial_key(order[i], params))
    monos = [order[i] for i in perm]
    cols = [cols[i] for i in perm]
    rng = np.random.default_rng(seed)
    n_points = max(12, 4 * len(cols) // max(1, tau.shape[0]) + 8)
    W = _sample_columns(cols, state_syms, fixed, n_points, rng)
    norms = np.linalg.norm(W, axis=0)
    if np.any(norms == 0):
        raise DerivationError("a regressor column vanishes identically")
    Wn = W / norms
    basis: list[np.ndarray] = []
    kept: list[int] = []
    for j in range(Wn.shape[1]):
        w = Wn[:, j].copy()
        for b in basis:  # modified Gram-Schmidt, twice for stability
            w -= b * (b @ w)
        for b in basis:
            w -= b * (b @ w)
        r = np.linalg.norm(w)
        if r > 1e-8:
            basis.append(w / r)
            kept.append(j)
    combos = []
    Wk = W[:, kept]
    for d in range(len(monos)):
        if d in kept:
            continue
        a, *_ = np.linalg.lstsq(Wk, W[:, d], rcond=None)
        combo = []
        for k, ak in zip(kept, a):
            fr = Fraction(float(ak)).limit_denominator(10_000)
            if abs(float(fr) - ak) > 1e-7 * max(1.0, abs(ak)):
                raise DerivationError(f"column {monos[d]} is a non-rational combination of the base columns")
            if fr != 0:
                combo.append((k, sp.Rational(fr.numerator, fr.denominator)))
        for row in range(tau.shape[0]):  # exact certificate of the dependency
            if sp.expand(cols[d][row] - sum(a_ * cols[k][row] for k, a_ in combo)) != 0:
                raise DerivationError(f"numerical dependency of column {monos[d]} did not verify symbolically")
        combos.append((d, tuple(combo)))
    beta = []
    for k in kept:
        b = monos[k] + sum((a * monos[d] for d, combo in combos for kk, a in combo if kk == k), sp.Integer(0))
        beta.append(sp.factor(b))
    return BaseParameters(
        params=tuple(params), monomials=tuple(monos), kept=tuple(kept), combos=tuple(combos), beta=tuple(beta)
    )


def reparameterization(base: BaseParameters, theta: list[sp.Expr], names: list[str]) -> sp.Matrix:
    """The constant matrix A with β = A θ, solved exactly; raises with the reason otherwise.

    Returns
    -------
    sympy.Matrix
        r × s rational matrix (r base parameters, s = len(theta)); Y_θ = Y_β A.
    """
    params = base.params
    monos: list[sp.Expr] = []
    rows_theta = []
    for name, t in zip(names, theta):
        if not t.free_symbols <= set(params):
            extra = sorted(str(s) for s in t.free_symbols - set(params))
            raise DerivationError(f"{name} uses {', '.join(extra)}, not physical parameters of this robot", str(t))
        try:
            poly = sp.Poly(sp.expand(t), *params)
        except sp.PolynomialError:
            raise DerivationError(f"{name} must be a polynomial in the physical parameters", str(t)) from None
        rows_theta.append(dict(zip([sp.Mul(*[p**e for p, e in zip(params, m)]) for m in poly.monoms()], poly.coeffs())))
        monos += [m for m in rows_theta[-1] if m not in monos]
    rows_beta = []
    for b in base.beta:
        poly = sp.Poly(sp.expand(b), *params)
        rows_beta.append(dict(zip([sp.Mul(*[p**e for p, e in zip(params, m)]) for m in poly.monoms()], poly.coeffs())))
        monos += [m for m in rows_beta[-1] if m not in monos]
    T = sp.Matrix(len(theta), len(monos), lambda i, j: rows_theta[i].get(monos[j], 0))
    B = sp.Matrix(len(base.beta), len(monos), lambda i, j: rows_beta[i].get(monos[j], 0))
    if T.rank() < len(theta):
        raise DerivationError(
            "not a base: the entries of θ are linearly dependent functions of the physical parameters", names
        )
    # Solve A T = B  <=>  T^T A^T = B^T.
    try:
        At, params_free = T.T.gauss_jordan_solve(B.T)
    except ValueError:
        missing = []
        for k, b in enumerate(base.beta):
            try:
                T.T.gauss_jordan_solve(B.T[:, k])
            except ValueError:
                missing.append(str(b))
        raise DerivationError(
            "θ does not span the dynamics: the base parameter(s) " + ", ".join(missing) + " cannot be formed from θ",
            names,
        ) from None
    if params_free.shape[0]:
        raise DerivationError("not a base: θ does not determine the regressor uniquely", names)
    A = At.T
    if A.rank() < len(theta):
        unused = [names[j] for j in range(len(theta)) if all(A[i, j] == 0 for i in range(A.rows))]
        detail = f" ({', '.join(unused)} do(es) not affect the dynamics)" if unused else ""
        raise DerivationError(
            f"not a base: θ has {len(theta)} entries but the dynamics identify only {len(base.beta)} combinations"
            + detail,
            names,
        )
    return A

"""The sum-of-squares bound of a symmetric bilinear map's norm (tensor_norm), against independent values."""

from __future__ import annotations

import numpy as np
import pytest

from cac_design.symbolic.spatial_bounds.coriolis import tight_at, unfold_norms
from cac_design.symbolic.tensor_norm import QuarticNorm


def _random_tensor(rng, n):
    F = rng.normal(size=(n, n, n))
    return 0.5 * (F + np.swapaxes(F, 1, 2))  # symmetric in (i, j), like the Christoffel symbols


def _lower(F, rng, starts=20):
    """max ‖Γ(x, x)‖ over unit x by alternating maximisation from many starts: a value attained."""
    return float(max(tight_at(F[None], rng)[0] for _ in range(starts // 3 + 1)))


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_the_bound_lies_between_an_attained_value_and_the_unfolding_norms(n):
    rng = np.random.default_rng(n)
    qn = QuarticNorm(n)
    for _ in range(6):
        F = _random_tensor(rng, n)
        b = qn.norm(F)
        low = _lower(F, rng)
        u, v = unfold_norms(F)
        assert low <= b <= min(float(u), float(v)) * (1 + 1e-9)
        # t‖x‖⁴ − p(x) ≥ 0 is a nonnegative binary or ternary quartic, a sum of squares (Hilbert): exact there
        assert b <= low * (1 + 1e-6) or n >= 4


def test_the_bound_is_exact_for_a_two_dimensional_map_by_a_dense_search():
    rng = np.random.default_rng(5)
    qn = QuarticNorm(2)
    th = np.linspace(0, np.pi, 200_001)
    X = np.stack([np.cos(th), np.sin(th)], axis=1)
    for _ in range(5):
        F = _random_tensor(rng, 2)
        dense = float(np.sqrt((np.einsum("kij,ni,nj->nk", F, X, X) ** 2).sum(axis=1)).max())
        assert dense <= qn.norm(F) <= dense * (1 + 1e-7)


def test_a_product_map_has_its_closed_form_norm():
    # Γ_k = a_k B: Γ(x, x) = a (xᵀ B x), so ‖Γ‖ = ‖a‖ ‖B‖₂
    rng = np.random.default_rng(7)
    qn = QuarticNorm(5)
    a = rng.normal(size=5)
    B = rng.normal(size=(5, 5))
    B = B + B.T
    F = a[:, None, None] * B[None]
    exact = np.linalg.norm(a) * np.abs(np.linalg.eigvalsh(B)).max()
    assert exact * (1 - 1e-12) <= qn.norm(F) <= exact * (1 + 1e-7)


def test_the_multiplier_space_is_exactly_the_forms_that_vanish():
    rng = np.random.default_rng(9)
    n = 4
    qn = QuarticNorm(n)
    assert len(qn.free) == qn.P * (qn.P + 1) // 2 - len(qn.groups)  # pairs minus quartic monomials
    L = qn.assemble(rng.normal(size=len(qn.free)))
    x = rng.normal(size=(50, n))
    m = x[:, qn.iu[0]] * x[:, qn.iu[1]]
    form = np.einsum("na,ab,nb->n", m, L, m)
    assert np.abs(form).max() <= 1e-12 * np.abs(L).max() * (x**2).sum(axis=1).max() ** 2
    assert qn.residual(L) < 1e-12 * np.abs(L).max()
    assert qn.residual(np.eye(qn.P)) >= 1.0  # a matrix outside the space is seen as such


def test_a_poor_or_wrong_multiplier_costs_tightness_never_soundness():
    rng = np.random.default_rng(11)
    n = 5
    qn = QuarticNorm(n)
    F = _random_tensor(rng, n)
    low2 = _lower(F, rng) ** 2
    Q, dQ = qn.gram(F)
    best = qn.multiplier(Q)
    tries = [
        np.zeros_like(best),
        best,
        best + qn.assemble(rng.normal(size=len(qn.free))),
        best + 1e-3 * rng.normal(size=best.shape),
        -best,
    ]
    for L in tries:
        L = 0.5 * (L + L.T)
        t = float(qn.bound_sq(Q, dQ, L, qn.residual(L)))
        assert t >= low2
    assert float(qn.bound_sq(Q, dQ, best, qn.residual(best))) <= low2 * (1 + 1e-5)


_FORK_AFTER_SOLVE = r"""
import os, signal, sys
import numpy as np
from cac_design.symbolic.tensor_norm import QuarticNorm

qn = QuarticNorm(6)  # the UR5's size: large enough for the LDL factorisation to go parallel when it may
Q = qn.gram(np.random.default_rng(3).standard_normal((6, 6, 6)))[0]
L0 = qn.multiplier(Q)  # the parent solves first, as a serial search or an LMI check does
pid = os.fork()
if pid == 0:
    signal.alarm(60)  # a hung child ends with SIGALRM instead of hanging the test
    os._exit(0 if np.array_equal(qn.multiplier(Q), L0) else 5)
_, status = os.waitpid(pid, 0)
sys.exit(os.waitstatus_to_exitcode(status))
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs os.fork")
def test_a_multiplier_solved_in_a_forked_worker_after_one_in_the_parent_finishes_with_the_same_bits():
    """The box workers are forked; Clarabel's threaded factorisation waited for ever in a child forked after the
    parent had solved one program (rayon's pool is not copied by fork)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _FORK_AFTER_SOLVE], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])


def test_the_single_threaded_multiplier_has_the_bits_of_the_threaded_solve(monkeypatch):
    """One thread is a choice of fork-safety, not of numbers: Clarabel's automatic thread count gives the same
    multipliers, so a search gives the same partition either way (the shipped ones were searched threaded)."""
    from cac_design.symbolic import tensor_norm

    rng = np.random.default_rng(11)
    for n in (5, 6, 7):
        qn = QuarticNorm(n)
        Qs = [qn.gram(rng.standard_normal((n, n, n)))[0] for _ in range(4)]
        single = [qn.multiplier(Q) for Q in Qs]
        monkeypatch.setattr(tensor_norm, "SDP_THREADS", 0)
        threaded = [qn.multiplier(Q) for Q in Qs]
        monkeypatch.setattr(tensor_norm, "SDP_THREADS", 1)
        assert all(np.abs(a).max() > 0 for a in single)  # solved, not the zero of a failed solve
        assert all(np.array_equal(a, b) for a, b in zip(single, threaded))

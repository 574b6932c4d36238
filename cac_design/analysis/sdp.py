"""The margin SDP min t s.t. Π(R) ⪯ tI, R_i ⪰ εI, built once with cvxpy Parameters (DPP) and solved by Clarabel.

Π is affine in R with coefficients h_i and 1/h_i and a constant −α_i I (eq. (LMI_PI)); written with the
parameters h_m, h_s, 1/h_m, 1/h_s, α_m, α_s every product is parameter × variable, so the problem is DPP:
cvxpy canonicalises it once and each new point only re-fills the numeric data.  Π ⪯ tI is imposed on its two
2n×2n diagonal blocks A (q̇_m, L_s) and B (q̇_s, L_m) (Π is a permutation of diag(A, B)), which is the same
constraint with half-size cones.

Normalisation: no upper bound on R is added, because Π ⪯ tI already implies h_i R_i ⪯ (t + α_i) I, so
every sub-level set is bounded; R_i ⪰ εI (ε = :data:`EPS_R`) only makes the infimum attained when the
LMI is infeasible and the optimum would approach R_i → 0.  The margin t is meaningful as is: Π is not
homogeneous in R because of its −I blocks.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from .closed_form import EPS_R
from .lmi_inputs import LmiInputs

#: Clarabel accuracy requested (absolute/relative gap and feasibility).
SOLVER_TOL = 1e-8  # 1e-9 gives optimal_inaccurate near the boundary
#: |t*| below this is not decided by the SDP path (solver accuracy and the ε of R ⪰ εI).
SDP_TOL = 1e-6
SOLVER_NAME = "CLARABEL"
#: Clarabel settings tried in turn until one returns ``optimal`` (each a complete solve, checked by numpy
#: afterwards like any other).  First: the cached solver updated in place (fast re-solve) without chordal
#: decomposition (our PSD blocks are only 2n×2n, and splitting them often stalls at AlmostSolved);
#: then fresh solvers, with chordal decomposition, and without static regularisation.  Measured on grids
#: of 10^4 points, the first setting alone leaves about 1-2 % optimal_inaccurate; the ladder none so far.
SETTINGS_LADDER: tuple[dict, ...] = (
    {"warm_start": True, "chordal_decomposition_enable": False},
    {"warm_start": False, "chordal_decomposition_enable": True},
    {"warm_start": False, "chordal_decomposition_enable": False, "static_regularization_enable": False},
    {"warm_start": False, "chordal_decomposition_enable": False},
)


@dataclass(frozen=True, kw_only=True)
class SdpSolution:
    """Raw outcome of one solve (before any numpy check)."""

    status: str
    t: float | None
    R_m: np.ndarray | None
    R_s: np.ndarray | None
    Z: np.ndarray | None  # dual of Π ⪯ tI in the paper's 4n×4n layout
    solve_time: float
    attempts: int = 1  # solves of SETTINGS_LADDER used (the last one's status counts)


class LmiSdp:
    """The parametric margin SDP for n-DOF robots; build once, :meth:`solve` many times.

    Parameters
    ----------
    dof
        n (R_i are n×n).
    eps
        ε in R_i ⪰ εI.
    """

    def __init__(self, dof: int, eps: float = EPS_R):
        import cvxpy as cp  # heavy: imported only when an SDP is really built

        self.dof = n = int(dof)
        self.eps = eps
        self._p = {
            k: cp.Parameter(name=k, **kw)
            for k, kw in (
                ("h_m", {"pos": True}),
                ("h_s", {"pos": True}),
                ("inv_h_m", {"pos": True}),
                ("inv_h_s", {"pos": True}),
                ("alpha_m", {}),
                ("alpha_s", {}),
            )
        }
        p = self._p
        self.R_m = cp.Variable((n, n), symmetric=True, name="R_m")
        self.R_s = cp.Variable((n, n), symmetric=True, name="R_s")
        self.t = cp.Variable(name="t")
        eye, eye2 = np.eye(n), np.eye(2 * n)
        blk_a = cp.bmat([[p["h_m"] * self.R_m - p["alpha_m"] * eye, -eye], [-eye, -p["inv_h_s"] * self.R_s]])
        blk_b = cp.bmat([[p["h_s"] * self.R_s - p["alpha_s"] * eye, -eye], [-eye, -p["inv_h_m"] * self.R_m]])
        self._con_a = self.t * eye2 - blk_a >> 0
        self._con_b = self.t * eye2 - blk_b >> 0
        cons = [self._con_a, self._con_b, self.R_m >> eps * eye, self.R_s >> eps * eye]
        self.problem = cp.Problem(cp.Minimize(self.t), cons)
        if not self.problem.is_dcp(dpp=True):  # type: ignore[call-arg]  # pragma: no cover - guarded by a test
            raise RuntimeError("margin SDP is not DPP")

    @property
    def is_dpp(self) -> bool:
        return bool(self.problem.is_dcp(dpp=True))  # type: ignore[call-arg]

    def solve(self, inputs: LmiInputs) -> SdpSolution:
        """Solve for ``inputs`` (same dof); never raises on solver trouble, the status says it."""
        import cvxpy as cp

        if inputs.dof != self.dof:
            raise ValueError(f"problem built for dof={self.dof}, inputs have dof={inputs.dof}")
        vals = {
            "h_m": inputs.h_m,
            "h_s": inputs.h_s,
            "inv_h_m": 1.0 / inputs.h_m,
            "inv_h_s": 1.0 / inputs.h_s,
            "alpha_m": inputs.alpha_m,
            "alpha_s": inputs.alpha_s,
        }
        for k, v in vals.items():
            self._p[k].value = v
        t0 = time.perf_counter()
        status, attempts = "not_solved", 0
        for opts in SETTINGS_LADDER:
            attempts += 1
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # cvxpy warns on optimal_inaccurate; the status says it
                    self.problem.solve(
                        solver=SOLVER_NAME,
                        tol_gap_abs=SOLVER_TOL,
                        tol_gap_rel=SOLVER_TOL,
                        tol_feas=SOLVER_TOL,
                        max_iter=200,
                        **opts,
                    )
                status = str(self.problem.status)
            except cp.error.SolverError as exc:
                status = f"solver_error: {exc}".splitlines()[0]
            if status == "optimal":
                break
        dt = time.perf_counter() - t0
        if self.t.value is None or self.R_m.value is None:
            return SdpSolution(status=status, t=None, R_m=None, R_s=None, Z=None, solve_time=dt, attempts=attempts)
        return SdpSolution(
            status=status,
            t=float(self.t.value),
            R_m=np.array(self.R_m.value),
            R_s=np.array(self.R_s.value),
            Z=self._dual_full(),
            solve_time=dt,
            attempts=attempts,
        )

    def _dual_full(self) -> np.ndarray | None:
        za, zb = self._con_a.dual_value, self._con_b.dual_value
        if za is None or zb is None:
            return None
        n = self.dof
        Z = np.zeros((4 * n, 4 * n))
        for zblk, (i, j) in ((np.asarray(za), (0, 3)), (np.asarray(zb), (1, 2))):
            idx = np.r_[i * n : (i + 1) * n, j * n : (j + 1) * n]
            Z[np.ix_(idx, idx)] = zblk
        return Z


_CACHE: dict[tuple[int, float], LmiSdp] = {}


def get_sdp(dof: int, eps: float = EPS_R) -> LmiSdp:
    """The process-wide compiled problem for this dof (built on first use, then re-solved)."""
    key = (int(dof), float(eps))
    if key not in _CACHE:
        _CACHE[key] = LmiSdp(dof, eps)
    return _CACHE[key]

"""Rosenbrock methods as data: the RODAS4 tableau and the step-size controller's constants.

A method in the transformed form of Hairer & Wanner (*Solving ODEs II*, §IV.7, eq. (7.4')) takes,
with J = ∂f/∂x and f_t = ∂f/∂u · u̇ at the step's start,

    (I/(γh) − J) k_i = f(x₀ + Σ_{j<i} A_ij k_j, u(t + c_{node(i)} h)) + D_i h f_t + Σ_{j<i} CC_ij k_j / h,
    x₁ = x₀ + Σ M_i k_i,   error estimate Σ E_i k_i,
    dense output x(t + s h) = x₀(1 − s) + s(x₁ + (1 − s)(c₃ + s c₄)),  c₃ = Σ d3_i k_i, c₄ = Σ d4_i k_i.

Both engines (the compiled one, ``csrc/rosenbrock_engine.c``, and the Python reference,
:mod:`.engine_py`) take the method from here, so there is one definition of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, eq=False)
class RosenbrockTableau:
    """Coefficients of a Rosenbrock method (see the module docstring)."""

    name: str
    order: int
    err_order: int  # order of the embedded solution: the error estimate is O(h^(err_order+1))
    gamma: float
    A: np.ndarray  # stages × stages, strictly lower triangular
    CC: np.ndarray  # stages × stages, strictly lower triangular
    D: np.ndarray  # stages
    c: np.ndarray  # distinct stage-time fractions (nodes)
    node: np.ndarray  # stage -> node index
    M: np.ndarray  # solution weights
    E: np.ndarray  # error-estimate weights
    d3: np.ndarray  # dense-output weights
    d4: np.ndarray

    @property
    def stages(self) -> int:
        return int(self.M.size)


def _rodas4() -> RosenbrockTableau:
    """RODAS4 (Hairer & Wanner §IV.7; coefficients as in Press et al., *Numerical Recipes* 3rd ed. §17.5):
    6 stages, L-stable, stiffly accurate, order 4 with an embedded order-3 estimate and a dense output
    of order 3.  Stages 5 and 6 share the time t + h; x₁ = y₆ + k₆ with y₆ = y₅ + k₅."""
    a = {
        (2, 1): 1.544,
        (3, 1): 0.9466785280815826,
        (3, 2): 0.2557011698983284,
        (4, 1): 3.314825187068521,
        (4, 2): 2.896124015972201,
        (4, 3): 0.9986419139977817,
        (5, 1): 1.221224509226641,
        (5, 2): 6.019134481288629,
        (5, 3): 12.53708332932087,
        (5, 4): -0.6878860361058950,
    }
    cc = {
        (2, 1): -5.6688,
        (3, 1): -2.430093356833875,
        (3, 2): -0.2063599157091915,
        (4, 1): -0.1073529058151375,
        (4, 2): -9.594562251023355,
        (4, 3): -20.47028614809616,
        (5, 1): 7.496443313967647,
        (5, 2): -10.24680431464352,
        (5, 3): -33.99990352819905,
        (5, 4): 11.70890893206160,
        (6, 1): 8.083246795921522,
        (6, 2): -7.981132988064893,
        (6, 3): -31.52159432874371,
        (6, 4): 16.31930543123136,
        (6, 5): -6.058818238834054,
    }
    s = 6
    A = np.zeros((s, s))
    CC = np.zeros((s, s))
    for (i, j), v in a.items():
        A[i - 1, j - 1] = v
    A[5, :4] = A[4, :4]  # y6 = y5 + k5
    A[5, 4] = 1.0
    for (i, j), v in cc.items():
        CC[i - 1, j - 1] = v
    M = np.r_[A[5, :5], 1.0]  # x1 = y6 + k6
    E = np.r_[np.zeros(5), 1.0]
    d3 = np.r_[10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662, 0]
    d4 = np.r_[-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872, 0]
    return RosenbrockTableau(
        name="RODAS4",
        order=4,
        err_order=3,
        gamma=0.25,
        A=A,
        CC=CC,
        D=np.r_[0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0],
        c=np.r_[0.0, 0.386, 0.21, 0.63, 1.0],
        node=np.array([0, 1, 2, 3, 4, 4], np.int32),
        M=M,
        E=E,
        d3=d3,
        d4=d4,
    )


RODAS4 = _rodas4()


@dataclass(frozen=True, kw_only=True)
class StepControl:
    """Constants of the step-size controller and of the step's safeguards (both engines use these).

    Gustafsson's predictive controller (Hairer & Wanner §IV.8, eq. (8.21)) on the embedded error
    ``err`` (RMS over the states of atol + rtol·max(|x₀|, |x₁|)-scaled errors; a step is accepted when
    err ≤ 1): h_new = h / max(fac, fac_pred) with fac = clip(err^(1/(q+1)) / safety, fac_min, fac_max).
    """

    safety: float = 0.9  # Hairer & Wanner's usual safety factor
    fac_min: float = 1.0 / 6.0  # the step grows by at most 6× ...
    fac_max: float = 5.0  # ... and shrinks by at most 5× per step
    err_floor: float = 1e-10  # err below this counts as this (no division by 0 for exact steps)
    errold_floor: float = 0.01  # as RADAU5/RODAS: keeps the predictive factor bounded
    delay_iter_tol: float = 1e-2  # in-step delayed inputs: iterate until the step end moves < 1 % of the tolerance
    max_delay_iters: int = 8  # ... at most this many passes, else the step is halved
    nonfinite_shrink: float = 0.25  # a step with NaN/Inf is retried 4× shorter
    delay_fail_shrink: float = 0.5
    hmin_rel: float = 1e-14  # step-size underflow: h < hmin_rel · max(1, t)
    blowup: float = 1e8  # a state beyond this magnitude ends the run as a divergence
    bp_tol: float = 1e-13  # a breakpoint this close ahead counts as passed
    event_xtol: float = 1e-12  # located events: tolerance in the step fraction s

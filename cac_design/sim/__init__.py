"""The delayed master–slave loop: delays, operator and wall, the two controllers, the RODAS4 engine.

Public API: :func:`simulate` (scenario → :class:`SimResult`), :func:`write_outputs`,
:class:`SimStatus`.  This package never imports SymPy: it consumes
:class:`~cac_design.codegen.ModelFunctions`.
"""

__all__ = ["simulate", "write_outputs", "SimResult", "SimStatus"]


def __getattr__(name):  # lazy: importing a sub-module must not build the whole simulator
    if name in ("simulate", "SimResult"):
        from . import run

        return getattr(run, name)
    if name == "SimStatus":
        from .solver import SimStatus

        return SimStatus
    if name == "write_outputs":
        from .output import write_outputs

        return write_outputs
    raise AttributeError(name)

#: What the paper's controller and measures leave open or get wrong (carried by every report).
ERRATA: tuple[str, ...] = (
    "eq. (updatelaw_z): z(0) = 0 with P(0) = P0 > 0 breaks the design identity z = P theta~: "
    "z - P theta~ = -exp(-int mu) P0 theta~(0). Both are implemented: 'printed' (as in the paper) and 'exact', "
    "which uses the "
    "data part P_d = P - exp(-int mu) P0 in the z-law so that z = P_d theta~ holds exactly (tested along runs).",
    "eq. (update_lambda): the matrix norm in mu = mu0 (1 - kappa0 ||P^-1||) is unspecified; the spectral norm "
    "(1/lambda_min(P)) is used, Frobenius is selectable. P >= kappa0 I and mu >= 0 hold only if lambda_min(P0) "
    ">= kappa0; "
    "other settings are rejected.",
    "Without excitation P has no upper bound (lambda_max(P) reaches ~4e3 in 20 s): the composite term makes the "
    "adaptation stiff.",
    "'No PE needed' is only partly true: convergence of theta~ needs excitation in every parameter direction; where "
    "lambda_min(P) stays at the kappa0 floor (the slave here) the estimates do not converge. lambda_min(P(t)) "
    "is reported.",
    "Delta_p (Section 4): the second branch should read q_m(t - T_m) = 0; the ratio explodes near q_m(t - T_m) "
    "= 0 and is "
    "not integrable across its sign changes, so Delta_J depends on the grid. A robust measure "
    "int |q_m(t - T_m) - q_s| dt / int |q_m(t - T_m)| dt is reported beside it.",
    "Delta_f mixes joint indices and Cartesian forces: joint torques J^T F are used. With both forces acting "
    "on the robots, "
    "perfect force reflection is F_m = -F_s, where the printed Delta_f equals 2; |F_m + F_s| is reported too.",
    "xi_i = alpha_i ||Y_i^T eta_i|| / kappa_i0 is not differentiable at Y_i^T eta_i = 0 (e.g. t = 0); it is "
    "evaluated as "
    "sqrt(x^2 + eps^2) - eps with eps = 1e-10.",
    "The Remark's filter W(s) = alpha/(s + alpha) reuses the symbol alpha of xi_i and writes its convolution "
    "with delta as "
    "the integration variable; a separate filter pole (20 1/s) is used.",
    "The baseline (Sarras, Nuno, Basanez 2014) is not restated in the paper; the law simulated here is a "
    "reconstruction "
    "(it needs the delay derivative through (1 - dT/dt)).",
)

__all__ += ["ERRATA"]

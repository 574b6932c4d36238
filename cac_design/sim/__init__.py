"""The delayed master–slave loop: delays, operator and wall, the two controllers, the RODAS4 engine.

Public API: :func:`simulate` (scenario → :class:`SimResult`), :class:`SimStatus`; a run's files are written by
:func:`cac_design.write_run` (:mod:`cac_design.reporting.run_files`).  This package never imports SymPy: it consumes
:class:`~cac_design.codegen.ModelFunctions`.
"""

from .._lazy import attach as _attach

# lazy: importing a sub-module must not build the whole simulator
__getattr__, __dir__, __all__ = _attach(
    __name__,
    {
        "simulate": ".run",
        "SimResult": ".run",
        "SimStatus": ".solver",
    },
    extra=("ERRATA",),
)
del _attach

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
    "Without excitation P has no upper bound (lambda_max(P) reaches 1e3 or more in 20 s): the composite term makes the "
    "adaptation stiff.",
    "lambda_min(P) is not a measure of excitation: mu = mu0 (1 - kappa0/lambda_min(P)) vanishes when lambda_min(P) "
    "reaches kappa0, so P settles at the kappa0 floor on both sides, the master's (which converges) as well as the "
    "slave's. The excitation is the Gram matrix int Y_o^T Y_o dt (no forgetting; = P_d + int mu P_d dt) and "
    "lambda_min(P_d): both are reported (the reproduction's diagnostics: the slave's excitation is weak, not "
    "missing).",
    "With the law as printed the estimates stop at the bias of the z(0) = 0 erratum: the composite term vanishes at "
    "theta~ = s P^-1 P0 theta~(0), s = exp(-int mu), and s freezes once mu = 0, whatever Gamma. The bias is reported "
    "beside the error (the reproduction's diagnostics give both over Gamma and mu0). With the exact variant the "
    "estimates converge at a rate set by Gamma delta lambda_min(P_d).",
    "The exact variant lies outside the Theorem's hypotheses: its z = P_d theta~ has P_d = P - s P0, which is not "
    "bounded below by kappa0 I (P_d(0) = 0), so the proof's V_dot <= -delta kappa0 |theta~|^2 does not apply; it is "
    "composite learning, which converges under interval excitation (lambda_min(int Y_o^T Y_o) > 0 over an interval). "
    "No implementable law has both z = P theta~ and P >= kappa0 I: z(0) = P0 theta~(0) needs theta.",
    "Delta_p (Section 4): the second branch should read q_m(t - T_m) = 0. Delta_J is not integrable (it is "
    "infinite) wherever q_m(t - T_m) has a zero at which q_s does not vanish: Delta_p ~ 1/|t - t0| at a sign change, "
    "~ 1/(t - t0)^2 where q_m(t - T_m) leaves 0 as the master starts from rest (where t - T_m(t) = 0). A grid then "
    "gives a grid-dependent number. The weighted measure int |q_m(t - T_m) - q_s| dt / int |q_m(t - T_m)| dt (the "
    "|q_m|-weighted mean of Delta_p) is finite and is reported beside it ('integrable' and 'singularities' in the "
    "summary say where Delta_J is infinite).",
    "Delta_f is not integrable either when contact begins while the operator pushes (as the paper's Scenario B "
    "describes): F_s(t - T_s) grows from 0 linearly at the delayed contact time while F_m != 0, a logarithmic "
    "divergence. Its weighted measure is reported beside it.",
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

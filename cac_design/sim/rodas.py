"""One whole RODAS4 step of the delayed loop as a single CasADi Function (compiled to C by :mod:`.compile`).

RODAS4 (Hairer & Wanner, *Solving ODEs II*, §IV.7; coefficients in the form of Press et al.,
*Numerical Recipes* 3rd ed., §17.5): a 6-stage, L-stable, stiffly accurate Rosenbrock method of
order 4 with an embedded order-3 error estimate and a continuous (dense) extension of order 3::

    (I/(γh) − J) k_i = f(x + Σ a_ij k_j, u(t + c_i h)) + d_i h f_t + Σ c_ij k_j / h

with J = ∂f/∂x and f_t = ∂f/∂u · u̇ evaluated exactly (CasADi AD) at the step's start.  The
inputs u at the stage times (delayed remote signals, Ṫ, F_h) are supplied by the engine; the
dense output x(t + s h) = x₀(1−s) + s(x₁ + (1−s)(c₃ + s c₄)) becomes the delay history.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

GAMMA = 0.25
C = np.array([0.0, 0.386, 0.21, 0.63, 1.0])  # distinct stage times (stages 5 and 6 share t + h)
D = (0.25, -0.1043, 0.1035, -0.3620000000000023e-01)
A = {(2, 1): 1.544, (3, 1): 0.9466785280815826, (3, 2): 0.2557011698983284,
     (4, 1): 3.314825187068521, (4, 2): 2.896124015972201, (4, 3): 0.9986419139977817,
     (5, 1): 1.221224509226641, (5, 2): 6.019134481288629, (5, 3): 12.53708332932087,
     (5, 4): -0.6878860361058950}
CC = {(2, 1): -5.6688, (3, 1): -2.430093356833875, (3, 2): -0.2063599157091915,
      (4, 1): -0.1073529058151375, (4, 2): -9.594562251023355, (4, 3): -20.47028614809616,
      (5, 1): 7.496443313967647, (5, 2): -10.24680431464352, (5, 3): -33.99990352819905,
      (5, 4): 11.70890893206160,
      (6, 1): 8.083246795921522, (6, 2): -7.981132988064893, (6, 3): -31.52159432874371,
      (6, 4): 16.31930543123136, (6, 5): -6.058818238834054}
DENSE3 = (10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662)
DENSE4 = (-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872)
ORDER_ERR = 3  # the embedded solution's order: error ∝ h⁴


def dense_eval(x0, x1, c3, c4, s):
    """The step's continuous extension at s ∈ [0, 1] (arrays broadcast over leading axes)."""
    s1 = 1.0 - s
    return x0 * s1 + s * (x1 + s1 * (c3 + s * c4))


def dense_deriv(x0, x1, c3, c4, s, h):
    """d/dt of :func:`dense_eval` (t = t₀ + s h)."""
    return (-x0 + x1 + (1 - 2 * s) * c3 + (2 * s - 3 * s * s) * c4) / h


def _lu_functions(sp: ca.Sparsity):
    """SX Functions ``lu_factor(A) -> LU`` and ``lu_solve(LU, b) -> x`` for matrices of sparsity ``sp``.

    Gaussian elimination without pivoting on the structural nonzeros only (the matrix
    I/(γh) − J is block diagonal, master | slave, and each block is sparse; structural zeros
    never create operations).  No pivoting keeps the code branch-free; a poor pivot shows up
    as a non-finite or inaccurate step that the error control rejects (smaller h makes the
    matrix more diagonally dominant), and the accuracy of the result is tested.
    """
    n = sp.size1()
    Asym = ca.SX.sym("A", sp)
    a = [[None] * n for _ in range(n)]
    rows, cols = sp.get_triplet()
    for k, (r, c) in enumerate(zip(rows, cols)):
        a[r][c] = Asym.nz[k]
    for k in range(n):
        piv = a[k][k]
        if piv is None:
            raise ValueError("structurally zero pivot")
        below = [i for i in range(k + 1, n) if a[i][k] is not None]
        right = [j for j in range(k + 1, n) if a[k][j] is not None]
        for i in below:
            lik = a[i][k] / piv
            a[i][k] = lik
            for j in right:
                a[i][j] = -lik * a[k][j] if a[i][j] is None else a[i][j] - lik * a[k][j]
    tr, tc, vals = [], [], []
    for i in range(n):
        for j in range(n):
            if a[i][j] is not None:
                tr.append(i)
                tc.append(j)
                vals.append(a[i][j])
    lsp = ca.Sparsity.triplet(n, n, tr, tc)
    # nonzeros of a Sparsity are column-major: reorder the values accordingly
    order = sorted(range(len(vals)), key=lambda k: (tc[k], tr[k]))
    LU = ca.SX(lsp, ca.vertcat(*[vals[k] for k in order]))
    fac = ca.Function("lu_factor", [Asym], [LU], ["A"], ["LU"])
    LUs = ca.SX.sym("LU", lsp)
    e = [[None] * n for _ in range(n)]
    r2, c2 = lsp.get_triplet()
    for k, (r, c) in enumerate(zip(r2, c2)):
        e[r][c] = LUs.nz[k]
    b = ca.SX.sym("b", n)
    y = [None] * n
    for i in range(n):
        acc = b[i]
        for j in range(i):
            if e[i][j] is not None:
                acc = acc - e[i][j] * y[j]
        y[i] = acc
    xs = [None] * n
    for i in reversed(range(n)):
        acc = y[i]
        for j in range(i + 1, n):
            if e[i][j] is not None:
                acc = acc - e[i][j] * xs[j]
        xs[i] = acc / e[i][i]
    sol = ca.Function("lu_solve", [LUs, b], [ca.vertcat(*xs)], ["LU", "b"], ["x"])
    return fac, sol


def build_step(x: ca.SX, u: ca.SX, xdot: ca.SX, *, aux: ca.SX | None = None, aux_expr: ca.SX | None = None,
               aux_jac: ca.SX | None = None, extra_out: ca.SX | None = None) -> ca.Function:
    """The RODAS4 step Function (an MX graph calling SX sub-Functions, so each part is generated once).

    ``xdot`` may depend on auxiliary symbols ``aux`` whose values are ``aux_expr(x)`` (here the
    forgetting factors μ of eq. (update_lambda)); the Jacobian is then assembled by the chain
    rule J = ∂f/∂x|_aux + ∂f/∂aux · ∂aux/∂x, with ∂aux/∂x given (``aux_jac``; analytic for
    λ_min) or by reverse-mode AD — far cheaper than differentiating an eigenvalue iteration
    inside every entry.

    Inputs: ``x0`` (nx), ``h``, ``U`` (nu × 5: u at t + C·h), ``udot`` (nu, du/dt at t),
    ``rtol``, ``atol``.  Outputs: ``x1``, ``err`` (RMS of the embedded error scaled by
    atol + rtol·max(|x0|, |x1|); accept when ≤ 1), ``c3``, ``c4`` (dense-output coefficients),
    ``ev`` (``extra_out`` at the step's end, e.g. the wall gap).
    """
    nx, nu = x.numel(), u.numel()
    if aux is None:
        aux = ca.SX.sym("aux", 0)
        aux_expr = ca.SX.sym("aux", 0)
    na = aux.numel()
    fa = ca.Function("aux", [x], [aux_expr])
    fx = ca.Function("fxa", [x, u, aux], [xdot])
    Jd = ca.jacobian(xdot, x)
    Ja = ca.jacobian(xdot, aux)
    Ju = ca.jacobian(xdot, u)
    jparts = ca.Function("jparts", [x, u, aux], [Jd, Ja, Ju])
    if aux_jac is not None:
        Ga = aux_jac
    else:
        Ga = ca.vertcat(*[ca.gradient(aux_expr[i], x).T for i in range(na)]) if na else ca.SX(0, nx)
    ga = ca.Function("gaux", [x], [Ga])
    Jsp = (Jd + (ca.mtimes(Ja, ca.SX.sym("g", Ga.sparsity())) if na else 0)).sparsity()
    Asp = Jsp + ca.Sparsity.diag(nx)
    fac, sol = _lu_functions(Asp)

    x0 = ca.MX.sym("x0", nx)
    h = ca.MX.sym("h")
    U = ca.MX.sym("U", nu, 5)
    udot = ca.MX.sym("udot", nu)
    rtol = ca.MX.sym("rtol")
    atol = ca.MX.sym("atol")

    def f(y, uu):
        return fx(y, uu, fa(y))

    a0 = fa(x0)
    jd, ja, ju = jparts(x0, U[:, 0], a0)
    J = jd + ca.mtimes(ja, ga(x0)) if na else jd
    ft = ca.mtimes(ju, udot)
    Amat = ca.MX.eye(nx) / (GAMMA * h) - J
    Amat = ca.project(Amat, Asp)
    LU = fac(Amat)

    def solve(b):
        return sol(LU, b)

    f0 = fx(x0, U[:, 0], a0)
    k = {1: solve(f0 + h * D[0] * ft)}
    for i, col in ((2, 1), (3, 2), (4, 3)):
        y = x0 + sum(A[(i, j)] * k[j] for j in range(1, i))
        rhs = f(y, U[:, col]) + h * D[i - 1] * ft + sum(CC[(i, j)] * k[j] for j in range(1, i)) / h
        k[i] = solve(rhs)
    y5 = x0 + sum(A[(5, j)] * k[j] for j in range(1, 5))
    k[5] = solve(f(y5, U[:, 4]) + sum(CC[(5, j)] * k[j] for j in range(1, 5)) / h)
    y6 = y5 + k[5]
    yerr = solve(f(y6, U[:, 4]) + sum(CC[(6, j)] * k[j] for j in range(1, 6)) / h)
    x1 = y6 + yerr
    sc = atol + rtol * ca.fmax(ca.fabs(x0), ca.fabs(x1))
    err = ca.sqrt(ca.sumsqr(yerr / sc) / nx)
    c3 = sum(DENSE3[j - 1] * k[j] for j in range(1, 6))
    c4 = sum(DENSE4[j - 1] * k[j] for j in range(1, 6))
    outs = [x1, err, c3, c4]
    names = ["x1", "err", "c3", "c4"]
    if extra_out is not None:
        outs.append(ca.Function("g", [x, u], [extra_out])(x1, U[:, 4]))
        names.append("ev")
    return ca.Function("rodas4_step", [x0, h, U, udot, rtol, atol], outs,
                       ["x0", "h", "U", "udot", "rtol", "atol"], names)

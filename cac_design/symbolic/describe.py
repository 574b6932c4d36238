"""A spatial arm's derivation as plain data: structure, parameters, base set, θ, bounds, certificates.

This is what ``cac-design derive ROBOT --json`` prints for URDF and DH robots and what their
documents are written from.  Expressions of M, C, G, J, Y_o… grow quickly with the number of
joints, so they are included only on request (``expressions=True``), as SymPy-parseable
strings in the symbols ``q1…``, ``dq1…``, ``ddq1…``, ``a1…``, ``b1…`` with the robot's numbers
substituted (the contract of the planar payload).
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.printing.latex import LatexPrinter
from sympy.printing.str import StrPrinter

EXPRESSION_KEYS = ("M", "C", "G", "J", "fk", "J6", "fk_links", "Yo", "Y", "Y_Mdq", "Y_CtG")


#: coefficients of the numerical grouping: the QR at random states leaves noise of up to ~1e-9 in a coefficient
#: (1.4e-11*Iyy3, 1.3e-9*mz5, 0.0303992000015281, 0.999999999998289).  A coefficient below COEF_DROP is dropped;
#: every other is snapped to the shortest decimal within max(COEF_REL |c|, COEF_ABS) of it - so the data's own
#: decimals survive (0.0184552225 stays 0.0184552225) while noise digits go (0.0303992000015281 -> 0.0303992,
#: 3.6732209e-6 and 3.6732223e-6 -> 3.67322e-6).  :func:`snap_check` verifies the snapped θ on the regressor
#: identity at random states (a numerical check, not a certificate).
COEF_DROP = 1e-8
COEF_REL = 1e-8
COEF_ABS = 1e-11


def _shortest(v: float, tol: float) -> tuple[float, int]:
    """The decimal with the fewest significant digits within ``tol`` of ``v``, and its digit count."""
    for k in range(1, 18):
        r = float(f"{v:.{k}g}")
        if abs(r - v) <= tol:
            return r, k
    return v, 17


def at_precision(expr, drop: float = COEF_DROP, rel: float = COEF_REL, tol: float = COEF_ABS):
    """``expr`` with coefficients below ``drop`` dropped and every other snapped to the shortest decimal within
    max(``rel`` |c|, ``tol``) of it.

    Examples
    --------
    >>> m, I = sp.symbols("m I")
    >>> coef_str(at_precision(9.6039999999e-5 * m + 2.5e-11 * I + 0.999999999998289 * I))
    'I + 9.604e-5*m'
    >>> coef_str(at_precision(0.0184552225 * m + 3.6732209e-6 * I))
    '3.67322e-6*I + 0.0184552225*m'
    """
    reps = {}
    for f in expr.atoms(sp.Float):
        v = float(f)
        r, k = _shortest(v, max(rel * abs(v), tol))
        reps[f] = sp.Integer(0) if abs(v) < drop else sp.Integer(int(r)) if r == int(r) else sp.Float(r, 17)
    return expr.xreplace(reps) if reps else expr


def _short_float(v: float) -> tuple[str, str | None]:
    """The shortest repr of ``v`` as (mantissa, exponent or None): 0.0182778 -> ('0.0182778', None)."""
    s = repr(float(v))
    if "e" in s:
        m, e = s.split("e")
        return m, str(int(e))
    return s, None


class _ShortStr(StrPrinter):
    def _print_Float(self, expr):
        m, e = _short_float(float(expr))
        return m if e is None else f"{m}e{e}"


class _ShortLatex(LatexPrinter):
    def _print_Float(self, expr):
        m, e = _short_float(float(expr))
        return m if e is None else rf"{m} \cdot 10^{{{e}}}"


def coef_str(expr) -> str:
    """``expr`` as a SymPy-parseable string, each float coefficient in its shortest decimal (no padding digits).

    >>> m = sp.Symbol("m")
    >>> coef_str(at_precision(0.0303992000015281 * m))
    '0.0303992*m'
    """
    return _ShortStr().doprint(expr)


#: random states of the snapped θ's check, and the relative residual it must stay below
SNAP_STATES = 200
SNAP_RTOL = 1e-9


def snap_check(model, snapped, *, states: int = SNAP_STATES, seed: int = 11) -> dict:
    """The snapped θ expressions ``snapped`` evaluated at the robot's parameters, and the regressor identity
    Y_o θ = M q̈ + C q̇ + G + D at ``states`` random states with them: its largest relative residual and the largest
    relative change of a θ value (a numerical check, not a certificate)."""
    subs = dict(zip(model.params, model.param_values))
    th = np.array([float(e.xreplace(subs)) for e in snapped])
    ref = np.asarray(model.theta_vector, float)
    rng = np.random.default_rng(seed)
    R = model.joint_ranges()
    n = model.dof
    Q = rng.uniform(R[:, 0], R[:, 1], (states, n))
    DQ, DDQ = rng.normal(size=(states, n)), rng.normal(size=(states, n))
    bt = model.batch(Q, DQ, DDQ)
    C = model.coriolis_batch(Q, DQ)
    tau = np.einsum("nij,nj->ni", bt["M"], DDQ) + np.einsum("nij,nj->ni", C, DQ) + bt["G"] + model.friction_batch(DQ)
    res = float(np.abs(bt["Yo"] @ th - tau).max() / max(np.abs(tau).max(), 1e-300))
    scale = max(float(np.abs(ref).max()), 1e-300)
    return {
        "identity_residual": res,
        "theta_abs_change": float(np.abs(th - ref).max()),
        "theta_rel_change_of_largest": float(np.abs(th - ref).max() / scale),
        "states": states,
        "rtol": SNAP_RTOL,
        "holds": res <= SNAP_RTOL,
        "method": f"numerical check at {states} random states (not a certificate): Y_o theta_snapped against "
        "CRBA M, Newton-Euler C q_dot and G, friction",
    }


def _latex_name(name: str) -> str:
    """θ's and the physical parameters' names as LaTeX (theta3 -> θ_3, Iyy2 -> I_{yy,2}, mx1 -> m x_1 ...)."""
    import re

    m = re.fullmatch(r"([A-Za-z]+?)(\d+)", name)
    if not m:
        return name
    head, k = m.groups()
    table = {
        "theta": r"\theta",
        "m": "m",
        "mx": r"m_{x",
        "my": r"m_{y",
        "mz": r"m_{z",
        "Fv": r"F_{v",
        "Fc": r"F_{c",
        "Ia": r"I_{a",
    }
    if head.startswith("I") and len(head) == 3:
        return rf"I_{{{head[1:]},{k}}}"
    if head in ("mx", "my", "mz", "Fv", "Fc", "Ia"):
        return rf"{table[head]},{k}}}"
    if head in table:
        return rf"{table[head]}_{{{k}}}"
    return rf"\mathrm{{{head}}}_{{{k}}}"


def expression_latex(expr) -> str:
    """A θ or base-parameter expression as LaTeX, the physical parameters named as in the Parameters table."""
    names = {x: _latex_name(x.name) for x in expr.free_symbols}
    return _ShortLatex({"symbol_names": names}).doprint(expr)


def _rows(m: sp.Matrix) -> list:
    if m.cols == 1:
        return [str(e) for e in m]
    return [[str(m[i, j]) for j in range(m.cols)] for i in range(m.rows)]


def _bound(b) -> dict:
    d = {"value": b.value, "guaranteed": b.guaranteed, "exact": b.exact, "attained": b.attained, "method": b.method}
    if b.guaranteed and b.attained not in (None, 0) and b.value:
        r = b.attained / b.value
        d["tightness"] = float(min(r, 1 / r)) if r > 0 else 0.0
    return d


def _exact_values(model) -> dict:
    """Physical parameters and g as exact rationals (so strings are exact and parseable)."""
    return {s: sp.nsimplify(v, rational=True) for s, v in model.values.items()}


def _num(model, expr):
    vals = _exact_values(model)
    return (
        sp.expand(sp.sympify(expr).subs(vals))
        if not isinstance(expr, sp.MatrixBase)
        else expr.subs(vals).applyfunc(sp.expand)
    )


def planar_payload(model, cert, errata, bounds_mode: str = "guaranteed") -> dict:
    """The ``cac-design derive --json`` object of a planar robot (DESIGN.md contract, plus extra fields).

    ``model``: the :class:`~cac_design.symbolic.model.DerivedModel`; ``cert``: its
    :class:`~cac_design.symbolic.certify.Certification`; ``errata``: the paper's :class:`~.paper.Erratum` s;
    ``bounds_mode``: how the bounds were asked for (``derive --bounds``).
    Every expression with the physical parameters at their values, as exact SymPy strings.
    """

    def rows(mat):
        m = _num(model, mat)
        return [[str(m[i, j]) for j in range(m.cols)] for i in range(m.rows)]

    def vec(mat):
        m = _num(model, mat)
        return [str(e) for e in m]

    return {
        "robot": model.spec.name,
        "dof": model.dof,
        "symbols": {
            "q": [str(s) for s in model.q],
            "dq": [str(s) for s in model.dq],
            "ddq": [str(s) for s in model.ddq],
            "a": [str(s) for s in model.a],
            "b": [str(s) for s in model.b],
        },
        "M": rows(model.M),
        "C": rows(model.C),
        "G": vec(model.G),
        "J": rows(model.J),
        "fk": vec(model.fk),
        "Yo": rows(model.Yo),
        "Y": rows(model.Y),
        "Y_Mdq": rows(model.Y_Mdq),
        "Y_CtG": rows(model.Y_CtG),
        "theta": {
            "names": list(model.theta_names),
            "expressions": [str(t) for t in model.theta],
            "values": model.theta_values,
            "parameterization": model.parameterization,
        },
        "physical_parameters": {
            str(s): {"value": float(model.values[s]), "meaning": model.meaning[str(s)]} for s in model.params
        },
        "gravity": float(model.values[model.g]),
        "bounds": {
            "rho_min": cert.rho_min.value,
            "rho_max": cert.rho_max.value,
            "c": cert.c.value,
            "methods": {"rho_min": cert.rho_min.method, "rho_max": cert.rho_max.method, "c": cert.c.method},
            "exact": {"rho_min": cert.rho_min.exact, "rho_max": cert.rho_max.exact, "c": cert.c.exact},
            "guaranteed": {
                "rho_min": cert.rho_min.guaranteed,
                "rho_max": cert.rho_max.guaranteed,
                "c": cert.c.guaranteed,
            },
            "mode": bounds_mode,
        },
        "certificates": [
            {"name": c.name, "holds": c.holds, "method": c.method, "detail": c.detail} for c in cert.certificates
        ],
        "errata": [e.as_dict() for e in errata],
        "all_hold": cert.all_hold,
    }


def _joints(spec) -> list[dict]:
    """The joints of a spatial arm's spec (origin, axis, limits, armature, friction)."""
    joints = []
    for b in spec.bodies:
        j = b.joint
        joints.append(
            {
                "name": j.name,
                "type": j.type,
                "parent_frame_to_joint": {"xyz": list(j.origin_xyz), "rotation": list(j.origin_rotation)},
                "axis": list(j.axis),
                "lower": j.lower,
                "upper": j.upper,
                "velocity": j.velocity,
                "effort": j.effort,
                "armature": j.armature,
                "viscous": j.viscous,
                "coulomb": j.coulomb,
            }
        )
    return joints


def _bodies(spec) -> list[dict]:
    """The bodies of a spatial arm's spec (mass, centre of mass, inertia, the links merged into each)."""
    return [
        {
            "name": b.name,
            "mass": b.inertial.mass,
            "com": list(b.inertial.com),
            "inertia_about_com": list(b.inertial.inertia),
            "merged_links": list(b.merged),
        }
        for b in spec.bodies
    ]


def _base_parameters(model) -> dict:
    """The base parameters of a spatial arm: how they were found, their expressions, kept and dropped columns."""
    syms = tuple(model.params)
    base = model.base
    return {
        "method": "QR with column pivoting of the regressor at random states (rank), kept columns in a fixed order, "
        "grouping verified at fresh states",
        "names": list(base.beta_names()),
        "expressions": [coef_str(at_precision(e)) for e in base.beta_expressions(syms)],
        "coefficient_rule": {"drop": COEF_DROP, "rel": COEF_REL, "abs": COEF_ABS},
        "kept": [model.param_names[k] for k in base.kept],
        "dropped": [model.param_names[k] for k in base.dependent],
        "dropped_directions": [str(e) for e in base.dropped_expressions(syms)],
        "grouping_residual": base.grouping_residual,
    }


def _theta(model) -> dict:
    """θ of a spatial arm: names, snapped expressions (string, LaTeX) with the snap check, values."""
    theta_snapped = [at_precision(t) for t in model.theta]
    return {
        "names": list(model.theta_names),
        "expressions": [coef_str(t) for t in theta_snapped],
        "expressions_latex": [expression_latex(t) for t in theta_snapped],
        "names_latex": [_latex_name(nm) for nm in model.theta_names],
        "snap": {
            "drop": COEF_DROP,
            "rel": COEF_REL,
            "abs": COEF_ABS,
            "rule": f"coefficients below {COEF_DROP:g} dropped, every other snapped to the shortest "
            f"decimal within max({COEF_REL:g} |c|, {COEF_ABS:g}) of it",
            "unsnapped": snap_check(model, list(model.theta)),
            **snap_check(model, theta_snapped),
        },
        "values": model.theta_values,
        "parameterization": model.parameterization,
        "beta_from_theta": np.asarray(model.A).tolist() if model.parameterization == "user" else None,
    }


def _bounds(model, cert) -> dict:
    """The bounds ρ^m, ρ^M, c of a spatial arm with how each was obtained, and the joint ranges."""
    return {
        "rho_min": cert.rho_min.value,
        "rho_max": cert.rho_max.value,
        "c": cert.c.value,
        "detail": {"rho_min": _bound(cert.rho_min), "rho_max": _bound(cert.rho_max), "c": _bound(cert.c)},
        "methods": {"rho_min": cert.rho_min.method, "rho_max": cert.rho_max.method, "c": cert.c.method},
        "guaranteed": {
            "rho_min": cert.rho_min.guaranteed,
            "rho_max": cert.rho_max.guaranteed,
            "c": cert.c.guaranteed,
        },
        "ranges": model.joint_ranges().tolist(),
    }


def spatial_payload(model, cert, *, expressions: bool = False) -> dict:
    """The JSON object of one spatial arm (module docstring)."""
    spec = model.spec
    n = model.dof
    out = {
        "robot": spec.name,
        "dof": n,
        "kind": spec.kind,
        "source": spec.source,
        "chain": {
            "base": spec.base_link,
            "tip": spec.tip_link,
            "locked_joints": [list(x) for x in spec.locked],
            "tip_in_last_body": {"xyz": list(spec.tip_xyz), "rotation": list(spec.tip_rotation)},
        },
        "dh": None
        if spec.dh is None
        else [{"joint": r.joint, "a": r.a, "alpha": r.alpha, "d": r.d, "theta": r.theta} for r in spec.dh],
        "symbols": {
            "q": [str(s) for s in model.q],
            "dq": [str(s) for s in model.dq],
            "ddq": [str(s) for s in model.ddq],
            "a": [str(s) for s in model.a],
            "b": [str(s) for s in model.b],
        },
        "joints": _joints(spec),
        "bodies": _bodies(spec),
        "gravity": list(spec.gravity),
        "friction": {
            "model": "D_k(dq) = Fv_k*dq_k + Fc_k*tanh(dq_k/eps)",
            "eps": spec.friction_width,
            "note": "a friction or armature term is part of the model when its coefficient is nonzero",
        },
        "physical_parameters": {
            nm: {"value": float(v), "meaning": model.meaning[nm]}
            for nm, v in zip(model.param_names, model.param_values)
        },
        "base_parameters": _base_parameters(model),
        "theta": _theta(model),
        "bounds": _bounds(model, cert),
        "certificates": [
            {"name": c.name, "holds": c.holds, "method": c.method, "detail": c.detail} for c in cert.certificates
        ],
        "all_hold": cert.all_hold,
        "errata": [],
        "expressions_included": bool(expressions),
    }
    if expressions:
        for key in EXPRESSION_KEYS:
            out[key] = _rows(model.expression(key))
    return out


__all__ = [
    "COEF_ABS",
    "COEF_DROP",
    "COEF_REL",
    "EXPRESSION_KEYS",
    "at_precision",
    "planar_payload",
    "coef_str",
    "expression_latex",
    "snap_check",
    "spatial_payload",
]

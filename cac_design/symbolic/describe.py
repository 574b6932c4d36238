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

EXPRESSION_KEYS = ("M", "C", "G", "J", "fk", "J6", "fk_links", "Yo", "Y", "Y_Mdq", "Y_CtG")


#: coefficients of the numerical grouping are printed to this relative precision (≈ √ε: the QR's noise,
#: e.g. 0.999999999998289 or 2.5e-11·Iyy2, lies below it); smaller coefficients are dropped
COEF_REL = 1e-8


def at_precision(expr, rel: float = COEF_REL):
    """``expr`` with each float coefficient rounded to the digits ``rel`` supports, those below ``rel`` dropped.

    Examples
    --------
    >>> m, I = sp.symbols("m I")
    >>> at_precision(9.6039999999e-5 * m + 2.5e-11 * I + 0.999999999998289 * I)
    I + 9.604e-5*m
    """
    digits = max(1, int(round(-np.log10(rel))))
    reps = {}
    for f in expr.atoms(sp.Float):
        v = float(f)
        r = float(f"{v:.{digits}g}")
        reps[f] = sp.Integer(0) if abs(v) < rel else sp.Integer(int(r)) if r == int(r) else sp.Float(r, digits)
    return expr.xreplace(reps) if reps else expr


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


def spatial_payload(model, cert, *, expressions: bool = False) -> dict:
    """The JSON object of one spatial arm (module docstring)."""
    spec = model.spec
    n = model.dof
    syms = tuple(model.params)
    base = model.base
    joints = []
    for b in spec.bodies:
        j = b.joint
        joints.append({"name": j.name, "type": j.type, "parent_frame_to_joint": {"xyz": list(j.origin_xyz),
                       "rotation": list(j.origin_rotation)}, "axis": list(j.axis), "lower": j.lower, "upper": j.upper,
                       "velocity": j.velocity, "effort": j.effort, "armature": j.armature, "viscous": j.viscous,
                       "coulomb": j.coulomb})
    bodies = [{"name": b.name, "mass": b.inertial.mass, "com": list(b.inertial.com), "inertia_about_com": list(b.inertial.inertia),
               "merged_links": list(b.merged)} for b in spec.bodies]
    out = {
        "robot": spec.name,
        "dof": n,
        "kind": spec.kind,
        "source": spec.source,
        "chain": {"base": spec.base_link, "tip": spec.tip_link, "locked_joints": [list(x) for x in spec.locked],
                  "tip_in_last_body": {"xyz": list(spec.tip_xyz), "rotation": list(spec.tip_rotation)}},
        "dh": None if spec.dh is None else [{"joint": r.joint, "a": r.a, "alpha": r.alpha, "d": r.d, "theta": r.theta} for r in spec.dh],
        "symbols": {"q": [str(s) for s in model.q], "dq": [str(s) for s in model.dq], "ddq": [str(s) for s in model.ddq],
                    "a": [str(s) for s in model.a], "b": [str(s) for s in model.b]},
        "joints": joints,
        "bodies": bodies,
        "gravity": list(spec.gravity),
        "friction": {"model": "D_k(dq) = Fv_k*dq_k + Fc_k*tanh(dq_k/eps)", "eps": spec.friction_width,
                     "note": "a friction or armature term is part of the model when its coefficient is nonzero"},
        "physical_parameters": {nm: {"value": float(v), "meaning": model.meaning[nm]} for nm, v in zip(model.param_names, model.param_values)},
        "base_parameters": {
            "method": "QR with column pivoting of the regressor at random states (rank), kept columns in a fixed order, "
                      "grouping verified at fresh states",
            "names": list(base.beta_names()),
            "expressions": [str(at_precision(e)) for e in base.beta_expressions(syms)],
            "coefficient_precision": COEF_REL,
            "kept": [model.param_names[k] for k in base.kept],
            "dropped": [model.param_names[k] for k in base.dependent],
            "dropped_directions": [str(e) for e in base.dropped_expressions(syms)],
            "grouping_residual": base.grouping_residual,
        },
        "theta": {"names": list(model.theta_names), "expressions": [str(at_precision(t)) for t in model.theta],
                  "values": model.theta_values, "parameterization": model.parameterization,
                  "beta_from_theta": np.asarray(model.A).tolist() if model.parameterization == "user" else None},
        "bounds": {"rho_min": cert.rho_min.value, "rho_max": cert.rho_max.value, "c": cert.c.value,
                   "detail": {"rho_min": _bound(cert.rho_min), "rho_max": _bound(cert.rho_max), "c": _bound(cert.c)},
                   "methods": {"rho_min": cert.rho_min.method, "rho_max": cert.rho_max.method, "c": cert.c.method},
                   "guaranteed": {"rho_min": cert.rho_min.guaranteed, "rho_max": cert.rho_max.guaranteed, "c": cert.c.guaranteed},
                   "ranges": model.joint_ranges().tolist()},
        "certificates": [{"name": c.name, "holds": c.holds, "method": c.method, "detail": c.detail} for c in cert.certificates],
        "all_hold": cert.all_hold,
        "errata": [],
        "expressions_included": bool(expressions),
    }
    if expressions:
        for key in EXPRESSION_KEYS:
            out[key] = _rows(model.expression(key))
    return out


__all__ = ["COEF_REL", "EXPRESSION_KEYS", "at_precision", "spatial_payload"]

"""CasADi Functions from a :class:`~cac_design.symbolic.model.DerivedModel`, and compiled C."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..errors import CacError
from .translate import Translator

_OUT_NAMES = {"fk": "p", "Y_Mdq": "Y", "Y_CtG": "Y", "fk_links": "p", "J6": "J", "ID": "tau"}
_IN_NAMES = {
    "M": ("q",),
    "C": ("q", "dq"),
    "G": ("q",),
    "fk": ("q",),
    "J": ("q",),
    "Yo": ("q", "dq", "ddq"),
    "Y": ("q", "dq", "a", "b"),
    "Y_Mdq": ("q", "dq"),
    "Y_CtG": ("q", "dq"),
    "J6": ("q",),
    "fk_links": ("q",),
    "ID": ("q", "dq", "ddq"),
}


def casadi_functions(model) -> dict[str, ca.Function]:
    """One CasADi Function per derived quantity, with named inputs and outputs.

    The physical parameters and g are replaced by the spec's numbers in ``M``, ``C``,
    ``G`` and ``ID``; θ stays outside the regressors (parameter-free, as eq. (regeressor)
    needs).  Planar models are translated from their SymPy expressions; spatial models
    (:class:`~cac_design.symbolic.spatial_model.SpatialModel`) are built by running the
    recursive Newton–Euler algorithm on CasADi SX directly (:func:`spatial_functions`).
    """
    from ..symbolic.spatial_model import SpatialModel

    if isinstance(model, SpatialModel):
        return spatial_functions(model)
    n = model.dof
    q, dq, ddq, a, b = (ca.SX.sym(name, n) for name in ("q", "dq", "ddq", "a", "b"))
    table: dict[Any, Any] = {float_sym: float(val) for float_sym, val in model.values.items()}
    for syms, vec in ((model.q, q), (model.dq, dq), (model.ddq, ddq), (model.a, a), (model.b, b)):
        for k, s in enumerate(syms):
            table[s] = vec[k]
    tr = Translator(table)
    spec = {
        "M": ([q], ["q"], model.M),
        "C": ([q, dq], ["q", "dq"], model.C),
        "G": ([q], ["q"], model.G),
        "fk": ([q], ["q"], model.fk),
        "J": ([q], ["q"], model.J),
        "Yo": ([q, dq, ddq], ["q", "dq", "ddq"], model.Yo),
        "Y": ([q, dq, a, b], ["q", "dq", "a", "b"], model.Y),
        "Y_Mdq": ([q, dq], ["q", "dq"], model.Y_Mdq),
        "Y_CtG": ([q, dq], ["q", "dq"], model.Y_CtG),
    }
    out = {}
    for name, (args, names, expr) in spec.items():
        out[name] = ca.Function(name, args, [tr(expr)], names, [_OUT_NAMES.get(name, name)])
    # extras from the numbers of the chain: joint origins, geometric Jacobian, inverse dynamics
    vals = {str(k): float(v) for k, v in model.values.items()}
    lengths = [vals[f"l{k + 1}"] for k in range(n)]
    phi: float | ca.SX = 0.0
    pts = [ca.SX.zeros(2, 1)]
    for k in range(n):
        phi = phi + q[k]
        pts.append(pts[-1] + lengths[k] * ca.vertcat(ca.cos(phi), ca.sin(phi)))
    J = tr(model.J)
    J6 = ca.vertcat(J, ca.SX.zeros(3, n), ca.SX.ones(1, n))  # plane x-y: v_z = ω_x = ω_y = 0, ω_z = Σ dq
    tau = tr(model.M) @ ddq + tr(model.C) @ dq + tr(model.G)
    out["J6"] = ca.Function("J6", [q], [J6], ["q"], ["J"])
    out["fk_links"] = ca.Function("fk_links", [q], [ca.horzcat(*pts)], ["q"], ["p"])
    out["ID"] = ca.Function("ID", [q, dq, ddq], [tau], ["q", "dq", "ddq"], ["tau"])
    return out


def _mat(rows) -> ca.SX:
    return ca.vertcat(*[ca.horzcat(*[ca.SX(e) if isinstance(e, (int, float)) else e for e in row]) for row in rows])


def _vec(items) -> ca.SX:
    return ca.vertcat(*[ca.SX(e) if isinstance(e, (int, float)) else e for e in items])


def spatial_functions(model) -> dict[str, ca.Function]:
    """The Functions of a spatial arm from the recursions of :mod:`cac_design.symbolic.newton_euler` on SX.

    ``C = ½ ∂(C q̇)/∂q̇`` (the Christoffel matrix, see
    :mod:`cac_design.symbolic.spatial_model`), ``Y``'s C(q, q̇) b part by a directional
    derivative of the velocity-product regressor, ``Y_CtG`` from the kinetic-energy
    regressor (Cᵀ q̇ = ∂T/∂q); the regressors are ``Y_full S`` with S the base selection
    (and θ's map A).  Common subexpressions are merged before the Functions are formed.
    """
    from ..symbolic import newton_euler as ne

    n = model.dof
    q, dq, ddq, a, b = (ca.SX.sym(name, n) for name in ("q", "dq", "ddq", "a", "b"))
    ops = ne.Ops(ca.sin, ca.cos, ca.tanh)
    qs, dqs, ddqs, as_, bs = ([v[k] for k in range(n)] for v in (q, dq, ddq, a, b))
    zero = [0.0] * n
    kin = ne.kinematics(model.data, qs, ops)
    vals, fl = model.param_values, model.flags
    M = _mat(ne.mass_matrix(kin, vals, fl))
    h = _vec(ne.inverse_dynamics(kin, dqs, zero, vals, fl, ops, gravity=False, friction=False))
    C = 0.5 * ca.jacobian(h, dq)
    G = _vec(ne.inverse_dynamics(kin, zero, zero, vals, fl, ops, friction=False))
    tau = _vec(ne.inverse_dynamics(kin, dqs, ddqs, vals, fl, ops))
    J6 = _mat(ne.geometric_jacobian(kin))
    fk = _vec(ne.tip_position(kin))
    links = _mat(ne.link_points(kin))
    S = model.S
    Sd = ca.DM(S)
    selection = np.count_nonzero(S) == S.shape[1] and np.all(np.isin(S, (0.0, 1.0)))
    cols = [int(np.flatnonzero(S[:, j])[0]) for j in range(S.shape[1])] if selection else None

    def proj(Y):
        return Y[:, cols] if selection else ca.mtimes(Y, Sd)

    def reg(v, acc, gravity, friction=False):
        return _mat(ne.regressor(kin, v, acc, fl, ops, gravity=gravity, friction=friction))

    Yfull = reg(dqs, ddqs, True, True)
    Yh = reg(dqs, zero, False)
    P = Yh.shape[1]
    YCb = 0.5 * ca.reshape(ca.jtimes(ca.reshape(Yh, n * P, 1), dq, b), n, P)
    YG = reg(zero, zero, True)
    YD = reg(dqs, zero, False, True) - Yh
    eT = _vec(ne.kinetic_energy_row(kin, dqs, fl))
    dT = ca.jacobian(eT, q).T
    exprs = {
        "M": ([q], M),
        "C": ([q, dq], C),
        "G": ([q], G),
        "fk": ([q], fk),
        "J": ([q], J6[:3, :]),
        "Yo": ([q, dq, ddq], proj(Yfull)),
        "Y": ([q, dq, a, b], proj(reg(zero, as_, False) + YCb - YG - YD)),
        "Y_Mdq": ([q, dq], proj(reg(zero, dqs, False))),
        "Y_CtG": ([q, dq], proj(dT - YG - YD)),
        "J6": ([q], J6),
        "fk_links": ([q], links),
        "ID": ([q, dq, ddq], tau),
    }
    out = {}
    for name, (args, expr) in exprs.items():
        expr = ca.cse(expr)
        out[name] = ca.Function(name, args, [expr], list(_IN_NAMES[name]), [_OUT_NAMES.get(name, name)])
    return out


from .compiler import compiler  # noqa: E402,F401  (one compiler search for the whole toolkit; re-exported)


def compile_library(funcs: dict[str, ca.Function], where: Path, libname: str) -> Path:
    """Generate one C file for all ``funcs`` and compile it into ``where/libname.so``."""
    from . import compiler as cc_mod

    if cc_mod.compiler() is None:
        raise CacError("no C compiler found (set CC or install gcc) for the compiled backend")
    cg = ca.CodeGenerator(f"{libname}.c", {"with_header": False})
    for f in funcs.values():
        cg.add(f)
    cg.generate(str(where) + os.sep)
    src = where / f"{libname}.c"
    text = src.read_text(encoding="utf-8")
    src.write_text("/* Generated by cac-design from a symbolic derivation; do not edit. */\n" + text, encoding="utf-8")
    so = where / f"{libname}.so"
    cc_mod.compile_shared([([src], so, cc_mod.OPT_GENERATED)])  # the toolkit's one flag set
    return so

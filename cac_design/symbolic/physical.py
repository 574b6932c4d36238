"""θ as a function of the physical parameters of a planar robot, as plain data the numeric layers evaluate.

A spatial model carries its physical-to-θ map as matrices (``meta['base_parameters']['T']``,
``meta['theta_map']``); a planar one's θ is a polynomial in the link data (``l1**2*(m1 + m2) + l2**2*m2`` …).
:func:`physical_parameter_map` writes that polynomial, at derivation/build time, as an expression tree of
plain lists (JSON-ready) that the numeric layers evaluate with float arithmetic alone, so that the study
layer perturbs the physical parameters of a planar robot from its :class:`~cac_design.codegen.ModelFunctions`
(``meta['physical_parameters']``, written by the model build) without SymPy.

The tree is the one of the Python code :func:`sympy.lambdify` generates for θ (the same printer and settings),
read with :mod:`ast` (never evaluated as code); ``cac_design.study.plan.evaluate_tree`` performs the same float operations in the
same order, so its values equal the lambdified function's bit for bit.  Nodes: a parameter name (``str``), a
number (``int`` or ``float``), ``["neg", x]``, or ``[op, a, b]`` with ``op`` one of ``+ - * / **``.
"""

from __future__ import annotations

import ast
from typing import Any

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

#: binary operators of the tree
_OPS = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
}


def _tree(node: ast.AST) -> Any:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return ["neg", _tree(node.operand)]
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return [_OPS[type(node.op)], _tree(node.left), _tree(node.right)]
    raise ValueError(f"not a polynomial expression: {ast.dump(node)}")


def expression_tree(expr: Any) -> Any:
    """The plain tree of ``expr`` as :func:`sympy.lambdify` (module ``math``) prints it; ``ValueError`` if it
    uses anything but parameters, numbers and ``+ - * / **`` (a function call, say)."""
    printer = PythonCodePrinter(
        {"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True, "user_functions": {}}
    )
    code = printer.doprint(expr)
    return _tree(ast.parse(code, mode="eval").body)


def names_of(tree: Any) -> set[str]:
    """The parameter names a tree refers to."""
    if isinstance(tree, str):
        return {tree}
    if isinstance(tree, list):
        return set().union(*map(names_of, tree[1:]))
    return set()


def physical_parameter_map(model: Any) -> dict[str, Any] | None:
    """The physical parameters of a planar :class:`~cac_design.symbolic.model.DerivedModel` and θ in them.

    Returns ``{"names", "values", "kinematic", "theta"}``: the parameters in the model's order, their nominal
    values, those that enter the kinematics (p_ee, J: compiled into the simulator, so never perturbed), and θ
    (g at its value) as trees of :func:`expression_tree`; ``None`` when θ is not such a polynomial.
    """
    kin = set().union(*(e.free_symbols for e in (model.fk, model.J)))
    params = list(model.params)
    try:
        theta = [expression_tree(sp.sympify(t).subs(model.g, model.values[model.g])) for t in model.theta]
    except ValueError:
        return None
    if not set().union(*map(names_of, theta)) <= {p.name for p in params}:
        return None
    return {
        "names": [p.name for p in params],
        "values": [float(model.values[p]) for p in params],
        "kinematic": [p.name for p in params if p in kin],
        "theta": theta,
    }


__all__ = ["expression_tree", "names_of", "physical_parameter_map"]

"""Derivation documents (Markdown, LaTeX) and the ``derive --json`` payload of one robot.

The documents give the robot, the equations of motion (eq. (master)), θ with its units, the
regressors Y_o (eq. (regeressor)), Y (eq. (linearparametrization)) and the Remark's
acceleration-free pieces, the certificates, the bounds ρ^m, ρ^M, c (P1, P3) and the paper's errata,
in the paper's notation (q̇, q̈, θ_k).  Matrices print whole when they fit the page and entry by
entry, broken across lines, when they do not (:mod:`.mathlayout`).  For large robots the
expressions are left out unless asked for (``expressions=True``): the document then gives the
structure (sizes and sparsity), the parameters and the bounds, and the JSON file carries every
expression.
"""

from __future__ import annotations

import ast
import re
from importlib import metadata

import sympy as sp

from .._version import __version__
from ..symbolic.certify import Certification
from ..symbolic.model import DerivedModel
from ..symbolic.paper import Erratum
from .doc import Doc
from .mathlayout import equation_display, matrix_display, width
from .notation import symbol_latex, sympy_symbol_names
from .prose import to_latex, to_unicode

#: LaTeX characters of M, C, G, p_ee, J and the four regressors beyond which ``expressions=None``
#: leaves the expressions out (≈ 12 pages of display mathematics; a planar 4-link arm with
#: distributed links has 34,000, a 6-link one 227,000)
EXPRESSION_LIMIT = 30_000

_QUANTITIES = ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")


def _exact_values(model: DerivedModel) -> dict:
    """Physical parameters and g as exact rationals (so strings are exact and parseable)."""
    return {s: sp.nsimplify(v, rational=True) for s, v in model.values.items()}


def _num(model: DerivedModel, expr):
    vals = _exact_values(model)
    return (
        sp.expand(sp.sympify(expr).subs(vals))
        if not isinstance(expr, sp.MatrixBase)
        else expr.subs(vals).applyfunc(sp.expand)
    )


def json_payload(model: DerivedModel, cert: Certification, errata: list[Erratum]) -> dict:
    """The ``cac-design derive --json`` object (DESIGN.md contract, plus extra fields)."""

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
        },
        "certificates": [
            {"name": c.name, "holds": c.holds, "method": c.method, "detail": c.detail} for c in cert.certificates
        ],
        "errata": [e.as_dict() for e in errata],
    }


def _provenance() -> str:
    try:
        sv = metadata.version("sympy")
    except metadata.PackageNotFoundError:  # pragma: no cover
        sv = "unknown"
    return f"cac-design {__version__}, SymPy {sv}"


# ----------------------------------------------------------------------------- helpers


def _names(model: DerivedModel) -> dict:
    return sympy_symbol_names(
        tuple(model.q)
        + tuple(model.dq)
        + tuple(model.ddq)
        + tuple(model.a)
        + tuple(model.b)
        + tuple(model.params)
        + (model.g,)
    )


def expression_size(model: DerivedModel) -> int:
    """LaTeX characters of M, C, G, p_ee, J and the regressors (what :data:`EXPRESSION_LIMIT` bounds)."""
    return sum(len(sp.latex(e)) for k in _QUANTITIES for e in getattr(model, k))


def _show(model: DerivedModel, expressions: bool | None) -> bool:
    return expression_size(model) <= EXPRESSION_LIMIT if expressions is None else bool(expressions)


_UNIT_OF = {"kg": (1, 0), "m": (0, 1), "kg m^2": (1, 2), "m/s^2": None}


def _dims(model: DerivedModel) -> dict:
    out = {}
    for p in model.params:
        m = re.search(r"\[([^\]]+)\]\s*$", model.meaning.get(str(p), ""))
        if m and _UNIT_OF.get(m.group(1)):
            out[p] = _UNIT_OF[m.group(1)]
    return out


def theta_unit(model: DerivedModel, expr) -> str:
    """The SI unit of one θ entry (``"kg m²"``), from the units of the physical parameters.

    ``"mixed"`` if ``expr`` is not dimensionally homogeneous (or has a parameter of unknown unit).
    """
    dims = _dims(model)
    expr = sp.expand(sp.sympify(expr))
    syms = list(expr.free_symbols)
    if any(s not in dims for s in syms):
        return "mixed"
    if not syms:
        return ""
    poly = sp.Poly(expr, *syms)
    seen = set()
    for mono in poly.monoms():
        seen.add(tuple(sum(e * dims[s][k] for e, s in zip(mono, syms)) for k in (0, 1)))
    if len(seen) != 1:
        return "mixed"
    a, b = seen.pop()
    parts = []
    for sym, e in (("kg", a), ("m", b)):
        if e:
            parts.append(sym + ({1: "", 2: "²", 3: "³"}.get(e, f"^{e}")))
    return " ".join(parts)


def _param_unit(meaning: str) -> tuple[str, str]:
    m = re.search(r"\s*\[([^\]]+)\]\s*$", meaning)
    if not m:
        return meaning, ""
    return meaning[: m.start()], m.group(1).replace("^2", "²")


def _pattern(mat) -> list[str]:
    """Sparsity pattern rows of ``mat``: ``×`` non-zero, ``·`` zero."""
    return ["".join("×" if mat[i, j] != 0 else "·" for j in range(mat.cols)) for i in range(mat.rows)]


def _erratum_expr(text: str, model: DerivedModel):
    """A printed/corrected string of an erratum as SymPy (expression, list or matrix), else None."""
    local = {
        s.name: s
        for s in tuple(model.q)
        + tuple(model.dq)
        + tuple(model.ddq)
        + tuple(model.a)
        + tuple(model.b)
        + tuple(model.params)
        + (model.g,)
    }
    try:
        if text.strip().startswith("["):
            data = ast.literal_eval(text.strip())
            return (
                sp.Matrix([[sp.sympify(c, locals=local) for c in row] for row in data])
                if isinstance(data[0], list)
                else sp.Matrix([sp.sympify(c, locals=local) for c in data])
            )
        return sp.sympify(text, locals=local)
    except (SyntaxError, TypeError, ValueError, sp.SympifyError, IndexError, AttributeError):
        return None


# ----------------------------------------------------------------------------- the document


def _document(
    model: DerivedModel, cert: Certification, errata: list[Erratum], command: str, expressions: bool | None
) -> Doc:
    s = model.spec
    names = _names(model)
    show = _show(model, expressions)
    doc = Doc(title=f"Derivation: `{s.name}`")
    doc.text(
        f"Generated by `{command}` ({_provenance()}); do not edit by hand. Symbols and equation labels are "
        "the paper's (Li, Yin, Zhang, Dong, Johansson, Composite adaptive control for bilateral teleoperation "
        "systems without persistency of excitation)."
    )
    if s.description:
        doc.text(s.description + ".")

    # --- robot
    doc.section("Robot")
    rows = []
    for k, link in enumerate(s.links, 1):
        com = "at the link end (point mass)" if link.com is None else link.com
        rows.append([f"{k}", link.length, link.mass, com, link.inertia])
    doc.table(
        ["link k", "length l_k (m)", "mass m_k (kg)", "centre of mass c_k (m)", "inertia I_k (kg m²)"],
        rows,
        caption=f"Links of {s.name}: a planar chain of revolute joints.",
        align="lrrL{4.2cm}r",
    )
    doc.text(
        f"Gravity g = {s.gravity} m/s² along [{', '.join(f'{v:g}' for v in s.gravity_direction)}]; joint angles "
        "from the x axis, each relative to the previous link; the end effector p_ee is the tip of the last link."
    )

    # --- equations of motion
    doc.section("Equations of motion")
    eom = r"M(q)\ddot{q} + C(q, \dot{q})\dot{q} + G(q) = \tau + F"
    doc.raw(rf"\[ {eom} \]" + "\n", f"$$ {eom} $$\n")
    doc.text(
        "as in the paper's eq. (master) and eq. (slave), with F = J_mᵀF_h on the master and F = J_sᵀF_e on the "
        "slave: M from the kinetic energy, C by Christoffel symbols of the first kind (so that Ṁ − 2C is "
        "skew-symmetric, property P2), G = ∂V/∂q."
    )
    if show:
        doc.math(matrix_display("M(q)", model.M, names, entry="M", symmetric=True))
        doc.math(matrix_display(r"C(q, \dot{q})", model.C, names, entry="C"))
        doc.math(matrix_display("G(q)", model.G, names, entry="G", vector=True))
        doc.math(matrix_display(r"p_{\mathrm{ee}}(q)", model.fk, names, entry=r"p_{\mathrm{ee}}", vector=True))
        doc.math(matrix_display("J(q)", model.J, names, entry="J"))
    else:
        _structure(doc, model, expressions)

    # --- parameters
    doc.section("Parameters")
    how = (
        "given by the robot description; the regressors are derived for it"
        if model.parameterization == "user"
        else "a base set found by numerical rank and certified symbolically"
    )
    doc.text(
        f"θ has {len(model.theta)} entries, {model.parameterization} parameterization ({how}); Y_o θ is linear in θ, "
        "eq. (regeressor)."
    )
    trows = []
    for name, expr, val in zip(model.theta_names, model.theta, model.theta_values):
        trows.append(
            [
                _raw_math(symbol_latex(name), _uni_name(name)),
                _raw_math(sp.latex(expr, symbol_names=names), to_unicode(str(expr).replace("**", "^"))),
                val,
                _unit_cell(theta_unit(model, expr)),
            ]
        )
    doc.table(
        ["", "expression", "value", "unit"],
        trows,
        caption=f"The parameters θ of {s.name} (values from the link data).",
        align="lL{8.5cm}rl",
        long=len(trows) > 20,
    )
    prow = []
    for p in model.params:
        meaning, unit = _param_unit(model.meaning[str(p)])
        prow.append(
            [_raw_math(symbol_latex(p.name), to_unicode(p.name)), float(model.values[p]), _unit_cell(unit), meaning]
        )
    doc.table(
        ["symbol", "value", "unit", "meaning"],
        prow,
        caption="Physical parameters.",
        align="lrlL{8cm}",
        long=len(prow) > 24,
    )

    # --- regressors
    doc.section("Regressors")
    doc.text("Eq. (regeressor), property P4: Y_o(q, dq, ddq) θ ≡ M ddq + C dq + G.")
    if show:
        doc.math(matrix_display("Y_o", model.Yo, names, entry="Y_{o}"))
    doc.text(
        "Eq. (linearparametrization), with a = λ e_v and b = λ e: Y(q, dq, a, b) θ ≡ M a + C(q, dq) b − G "
        "(the paper never prints Y)."
    )
    if show:
        doc.math(matrix_display("Y", model.Y, names, entry="Y"))
    doc.text(
        "Acceleration-free pieces for the filtered prediction error of the Remark: Y_Mdq θ ≡ M dq and "
        "Y_CtG θ ≡ C^T dq − G, so that with W(s) = α/(s + α) the filtered torque is "
        "W[τ + F] = (α Y_Mdq − α W[Y_Mdq] − W[Y_CtG]) θ (zero initial velocity)."
    )
    if show:
        doc.math(matrix_display(r"Y_{M\dot{q}}", model.Y_Mdq, names, entry=r"Y_{M\dot{q}}"))
        doc.math(matrix_display(r"Y_{C^{T}G}", model.Y_CtG, names, entry=r"Y_{C^{T}G}"))
    else:
        doc.text(
            f"Expressions of Y_o, Y, Y_Mdq and Y_CtG: in {s.name}.json (SymPy strings), or in this document "
            "when it is written with its expressions (derive --expressions)."
        )

    # --- certificates and bounds
    doc.section("Certificates")
    crow = [
        [c.name, "yes" if c.holds else "NO", c.method + (f" ({c.detail})" if c.detail else "")]
        for c in cert.certificates
    ]
    doc.table(
        ["property", "holds", "how it was established"],
        crow,
        caption="Structural properties, each established as stated (exact: symbolic identity).",
        align="L{5.2cm}lL{8.6cm}",
    )
    doc.section("Bounds")
    brow = []
    for label, b in (
        ("ρ^m (P1): λ_min(M(q)) ≥ ρ^m", cert.rho_min),
        ("ρ^M (P1): λ_max(M(q)) ≤ ρ^M", cert.rho_max),
        ("c (P3): ||C(q, x) y|| ≤ c ||x|| ||y||", cert.c),
    ):
        brow.append(
            [
                label,
                f"{b.value:.8g}",
                _unit_cell("kg m²"),
                f"{'yes' if b.exact else 'no'} / {'yes' if b.guaranteed else 'NO'}",
                b.method,
            ]
        )
    doc.table(
        ["bound", "value", "unit", "exact / guaranteed", "how it was obtained"],
        brow,
        caption="Inertia and Coriolis bounds of properties P1 and P3 (the LMI uses ρ^M).",
        align="L{3.3cm}rlL{1.5cm}L{6.0cm}",
    )

    # --- errata
    doc.section("Errata: the paper's printed model against this derivation")
    if not errata:
        doc.text("None: this robot is not the paper's model, or it agrees with it.")
    for k, e in enumerate(errata, 1):
        _erratum(doc, k, e, model, names)
    return doc


def _uni_name(name: str) -> str:
    from .notation import symbol_unicode

    return symbol_unicode(name)


def _raw_math(latex: str, uni: str) -> tuple[str, str]:
    return (f"${latex}$", uni)


def _unit_cell(unit: str) -> tuple[str, str]:
    from .prose import unit_latex

    return (unit_latex(unit), unit) if unit and unit != "mixed" else (unit or "–", unit or "–")


def _structure(doc: Doc, model: DerivedModel, expressions: bool | None) -> None:
    size = expression_size(model)
    why = (
        "by request (written without expressions)"
        if expressions is False
        else f"because they are large ({size:,} LaTeX characters, more than the {EXPRESSION_LIMIT:,} that a document "
        "shows unless asked for them)"
    )
    doc.text(
        f"The expressions of M, C, G, p_ee, J and the regressors are left out {why}; {model.spec.name}.json carries "
        "all of them as SymPy strings. Their structure:"
    )
    rows = []
    for key, label in (
        ("M", "M(q)"),
        ("C", "C(q, dq)"),
        ("G", "G(q)"),
        ("fk", "p_ee(q)"),
        ("J", "J(q)"),
        ("Yo", "Y_o"),
        ("Y", "Y"),
        ("Y_Mdq", "Y_Mdq"),
        ("Y_CtG", "Y_CtG"),
    ):
        mat = sp.Matrix(getattr(model, key))
        nz = sum(1 for e in mat if e != 0)
        chars = sum(len(sp.latex(e)) for e in mat)
        rows.append([label, f"{mat.rows} × {mat.cols}", nz, f"{chars:,}"])
    doc.table(
        ["quantity", "size", "non-zero entries", "LaTeX characters"],
        rows,
        caption="Size and sparsity of the derived quantities.",
        align="llrr",
    )
    pat = _pattern(model.Yo)
    chunk = 40
    lines_tex, lines_md = [], []
    for start in range(0, model.Yo.cols, chunk):
        stop = min(start + chunk, model.Yo.cols)
        lines_tex.append(rf"\par\noindent columns {start + 1}--{stop}:\\")
        lines_md.append(f"columns {start + 1}–{stop}:\n\n```")
        for i, row in enumerate(pat):
            seg = row[start:stop].replace("×", "x").replace("·", ".")
            lines_tex.append(rf"\texttt{{{i + 1:>2} {seg}}}\\".replace(" ", "~", 1))
            lines_md.append(f"{i + 1:>2} {row[start:stop]}")
        lines_md.append("```")
    doc.both(
        r"\noindent Sparsity of $Y_o$ (rows: joints; columns: $\theta_k$; x non-zero):" + "\n" + "\n".join(lines_tex),
        "Sparsity of Yₒ (rows: joints; columns: θₖ; × non-zero):\n\n" + "\n".join(lines_md),
    )


def _erratum(doc: Doc, k: int, e: Erratum, model: DerivedModel, names: dict) -> None:
    item = e.item
    doc.raw(
        rf"\paragraph{{{k}. {to_latex(item)}.}}" + " " + to_latex(e.note[:1].upper() + e.note[1:]) + ".\n",
        f"**{k}. {to_unicode(item, markdown=True)}.** {to_unicode(e.note[:1].upper() + e.note[1:], markdown=True)}.\n",
    )
    for tag, text in (("printed", e.printed), ("derived", e.corrected)):
        _erratum_side(doc, tag, text, model, names)


def _erratum_side(doc: Doc, tag: str, text: str, model: DerivedModel, names: dict) -> None:
    m = re.fullmatch(r"residual (\[.*\])", text, flags=re.S)
    if m:
        val = _erratum_expr(m.group(1), model)
        if val is not None:
            doc.text(f"{tag.capitalize()}: the residual Y_o θ − (M ddq + C dq + G) with the printed θ is")
            doc.math(matrix_display(r"r", val, names, entry="r", vector=True))
            return
    m = re.fullmatch(r"(\w+) = (\[.*\])( with .*)?", text, flags=re.S)
    if m:
        val = _erratum_expr(m.group(2), model)
        if val is not None:
            doc.text(f"{tag.capitalize()}" + (f" ({m.group(3).strip()})" if m.group(3) else "") + ":")
            lhs = to_latex_math_name(m.group(1))
            doc.math(matrix_display(lhs, val, names, entry=lhs))
            return
    val = _erratum_expr(text, model) if re.search(r"[*()]|\b[a-z]\d", text) and "=" not in text else None
    if val is not None and not isinstance(val, sp.MatrixBase):
        doc.both(rf"\noindent {tag.capitalize()}:", f"{tag.capitalize()}:")
        tex = sp.latex(val, symbol_names=names, fold_func_brackets=True)
        if width(tex) > 60:
            doc.math(equation_display("", val, names))
        else:
            doc.raw(rf"\[ {tex} \]" + "\n", f"$$ {tex} $$\n")
        return
    doc.text(f"{tag.capitalize()}: {text}.")


def to_latex_math_name(name: str) -> str:
    from .prose import to_latex_math

    return to_latex_math(name)


def markdown(
    model: DerivedModel, cert: Certification, errata: list[Erratum], command: str, *, expressions: bool | None = None
) -> str:
    """The derivation document in Markdown (display math in ``$$`` blocks, Unicode in the text).

    ``expressions``: print M, C, G, J and the regressors (True), leave them out (False), or decide by
    size (None: shown up to :data:`EXPRESSION_LIMIT` LaTeX characters).
    """
    return _document(model, cert, errata, command, expressions).render_markdown()


def latex(
    model: DerivedModel, cert: Certification, errata: list[Erratum], command: str, *, expressions: bool | None = None
) -> str:
    """The derivation document as a standalone LaTeX file (A4 portrait, amsmath, booktabs).

    ``expressions`` as in :func:`markdown`.
    """
    doc = _document(model, cert, errata, command, expressions)
    return doc.render_latex(preamble_title=rf"Derivation of the robot model \texttt{{{_tt(model.spec.name)}}}")


def _tt(s: str) -> str:
    return (
        s.replace("\\", r"\textbackslash{}")
        .replace("_", r"\_")
        .replace("&", r"\&")
        .replace("%", r"\%")
        .replace("#", r"\#")
    )

"""Blocks of a delayed system: their symbolic form, the kernels generated from it, and the compiled library.

A *block* is one part of the closed loop that is coupled to the others only through delayed
signals (for teleoperation: the master side and the slave side).  Its state x is split into a core
y = x[:ny] and a tail w = x[ny:] such that

- ∂ẇ/∂w is diagonal when the auxiliary value μ is held (here: P_d and s of eqs. (update_P), whose
  rates are −μ P_d + Y_oᵀY_o and −μ s);
- ẇ depends on y only through the packed Gram matrix GᵀG of a generated n×p matrix G(y) (here Y_o);
- μ = μ₀(1 − κ₀‖P⁻¹‖) (eq. (update_lambda)) is computed by the engine from the tail and enters the
  kernels as an input.

:class:`BlockStructure` holds the symbolic form (CasADi SX); every number of the block (gains,
inertial parameters, the wall, the force direction) is an entry of the parameter vector ``p``, so
the generated code depends on the structure only.  :func:`kernels` generates the Functions the
engines call and :func:`build_library` compiles them once per structure into the code cache.
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..codegen import cache as cc, compiler

log = logging.getLogger("cac_design")

#: kernels are generated with this integer type; the engine's ``cint`` must match
CASADI_INT = "long long int"


@dataclass(frozen=True, kw_only=True)
class ParamLayout:
    """Named slices of a block's parameter vector (in the order they were declared)."""

    names: tuple[str, ...]
    sizes: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(sum(self.sizes))

    def slice(self, name: str) -> slice:
        off = 0
        for n, s in zip(self.names, self.sizes):
            if n == name:
                return slice(off, off + s)
            off += s
        raise KeyError(name)

    def index(self, name: str) -> int:
        return self.slice(name).start

    def pack(self, values: dict) -> np.ndarray:
        """The parameter vector from ``{name: value}`` (scalars broadcast over their slice)."""
        out = np.empty(self.size)
        missing = set(self.names) - set(values)
        if missing:
            raise KeyError(f"parameters without a value: {sorted(missing)}")
        for n, s in zip(self.names, self.sizes):
            out[self.slice(n)] = np.broadcast_to(np.asarray(values[n], float).ravel(), (s,))
        return out


class ParamBuilder:
    """Collects named parameter symbols of a block: ``K = pb.add("K", n)``."""

    def __init__(self, tag: str):
        self.tag = tag
        self._items: list[tuple[str, int, ca.SX]] = []

    def add(self, name: str, size: int = 1) -> ca.SX:
        s = ca.SX.sym(f"{name}_{self.tag}", size)
        self._items.append((name, size, s))
        return s

    def vector(self) -> ca.SX:
        return ca.vertcat(*[s for _, _, s in self._items]) if self._items else ca.SX(0, 1)

    def layout(self) -> ParamLayout:
        return ParamLayout(names=tuple(n for n, _, _ in self._items), sizes=tuple(m for _, m, _ in self._items))


@dataclass(frozen=True, kw_only=True)
class AuxLayout:
    """Where the engine finds P = unpack(P_d) + s·diag(P₀), μ₀ and κ₀ of eq. (update_lambda)."""

    p: int
    pd_offset: int  # first packed entry of P_d in the block state (row-major upper triangle)
    s_index: int
    par_mu0: int
    par_kappa0: int
    par_P0: int  # first of p entries


@dataclass(frozen=True, kw_only=True, eq=False)
class BlockStructure:
    """Symbolic form of a block (see the module docstring).

    ``xdot``, ``gram`` and ``outputs`` are expressions in ``x``, ``u``, ``p`` and ``aux`` (μ, empty when
    the block has none); ``event`` is an expression in ``x`` and ``p`` whose sign changes the engine
    locates (the wall gap).  ``gram_pairs[j]`` is the Gram entry (a, b), a ≤ b, that forces tail state
    j (or (−1, −1)).
    """

    key: tuple  # what determines the generated code (hashable, printable)
    x: ca.SX
    u: ca.SX
    p: ca.SX
    aux: ca.SX
    xdot: ca.SX
    ny: int
    gram: ca.SX | None = None
    gram_pairs: tuple[tuple[int, int], ...] = ()
    aux_layout: AuxLayout | None = None
    event: ca.SX | None = None
    outputs: ca.SX | None = None
    output_names: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()
    slices: dict = field(default_factory=dict)
    params: ParamLayout = field(default_factory=lambda: ParamLayout(names=(), sizes=()))
    u_names: tuple[str, ...] = ()
    #: ``kin(q) → (fk, J)`` of the block's robot, dense (the measures evaluate it at many samples, compiled)
    kin: ca.Function | None = None

    @property
    def nx(self) -> int:
        return int(self.x.numel())

    @property
    def nu(self) -> int:
        return int(self.u.numel())

    @property
    def naux(self) -> int:
        return int(self.aux.numel())


def _nz_vector(m: ca.SX) -> ca.SX:
    """The structural nonzeros of a sparse SX matrix, column-major (what a generated output holds)."""
    return m.nz[:] if m.nnz() else ca.SX(0, 1)


def kernels(bs: BlockStructure) -> tuple[dict[str, ca.Function], dict]:
    """The engine's Functions of a block and the sparsity data the engine needs.

    ``rhs(x, u, p, aux) → xdot``; ``jac(x, u, p, aux, udot) → (f, f_t, J_yy, J_yw, d_w, J_a, G, dG)``
    with J_yy = ∂ẏ/∂y and J_yw = ∂ẏ/∂w as nonzero vectors of the sparsities in the returned meta,
    d_w the diagonal of ∂ẇ/∂w, J_a = ∂ẋ/∂μ, G the Gram factor and dG = ∂vec(G)/∂y; all at held μ.
    ``event(x, p) → g``; ``out(x, u, p, aux) → outputs``.
    """
    x, u, p, aux, f = bs.x, bs.u, bs.p, bs.aux, bs.xdot
    ny, nx = bs.ny, bs.nx
    nw = nx - ny
    y, w = x[:ny], x[ny:]
    fy, fw = f[:ny], f[ny:]
    udot = ca.SX.sym("udot", bs.nu)
    Jyy = ca.jacobian(fy, y)
    Jyw = ca.jacobian(fy, w) if nw else ca.SX(ny, 0)
    Jww = ca.jacobian(fw, w) if nw else ca.SX(0, 0)
    if nw:
        r, c = Jww.sparsity().get_triplet()
        if any(i != j for i, j in zip(r, c)):
            raise ValueError(f"block {bs.key}: the tail's Jacobian ∂ẇ/∂w is not diagonal")
    dw = ca.diag(ca.densify(Jww)) if nw else ca.SX(0, 1)
    Ja = ca.densify(ca.jacobian(f, aux)) if bs.naux else ca.SX(nx, 0)
    if bs.gram is not None:
        G = bs.gram
        dG = ca.jacobian(ca.vec(G), y)
        if nw and ca.depends_on(ca.vec(G), w):
            raise ValueError(f"block {bs.key}: the Gram factor G must not depend on the tail")
    else:
        G = ca.SX(0, 0)
        dG = ca.SX(0, ny)
    ft = ca.jtimes(f, u, udot)
    ins, names = [x, u, p, aux], ["x", "u", "p", "aux"]
    funs = {
        "rhs": ca.Function("rhs", ins, [f], names, ["xdot"]),
        "jac": ca.Function(
            "jacobian_parts",
            ins + [udot],
            [f, ft, _nz_vector(Jyy), _nz_vector(Jyw), dw, ca.vec(Ja), ca.vec(ca.densify(G)), _nz_vector(dG)],
            names + ["udot"],
            ["f", "ft", "Jyy", "Jyw", "dw", "Ja", "G", "dG"],
        ),
        "event": ca.Function("event", [x, p], [bs.event if bs.event is not None else ca.SX(0)], ["x", "p"], ["g"]),
        "out": ca.Function("out", ins, [bs.outputs if bs.outputs is not None else ca.SX(0, 1)], names, ["y"]),
    }
    if bs.kin is not None:
        funs["kin"] = bs.kin

    def ccs(m: ca.SX):
        col, row = m.sparsity().get_ccs()
        return [int(v) for v in col], [int(v) for v in row]

    meta = {
        "nx": nx,
        "ny": ny,
        "nu": bs.nu,
        "np": int(p.numel()),
        "naux": bs.naux,
        "jyy": ccs(Jyy),
        "jyw": ccs(Jyw),
        "dg": ccs(dG),
        "ng": int(G.size1()),
        "pg": int(G.size2()),
        "gram_pairs": [list(pq) for pq in bs.gram_pairs] if bs.gram is not None else [[-1, -1]] * nw,
        "aux_layout": None if bs.aux_layout is None else vars(bs.aux_layout),
        "has_event": bs.event is not None,
        "output_names": list(bs.output_names),
        "state_names": list(bs.state_names),
        "slices": {k: [v.start, v.stop] for k, v in bs.slices.items()},
        "params": {"names": list(bs.params.names), "sizes": list(bs.params.sizes)},
        "u_names": list(bs.u_names),
        "has_kin": bs.kin is not None,
    }
    return funs, meta


def full_jacobian(bs: BlockStructure) -> ca.Function:
    """``jfull(x, u, p, aux, udot) → (f, f_t, ∂ẋ/∂x at held μ (dense), ∂ẋ/∂μ)``: the Python engine's
    Jacobian, by automatic differentiation of the whole right-hand side (independent of the structured
    assembly the compiled engine does)."""
    udot = ca.SX.sym("udot", bs.nu)
    f = bs.xdot
    return ca.Function(
        "jfull",
        [bs.x, bs.u, bs.p, bs.aux, udot],
        [
            f,
            ca.jtimes(f, bs.u, udot),
            ca.densify(ca.jacobian(f, bs.x)),
            ca.densify(ca.jacobian(f, bs.aux)) if bs.naux else ca.SX(bs.nx, 0),
        ],
        ["x", "u", "p", "aux", "udot"],
        ["f", "ft", "J", "Ja"],
    )


# ------------------------------------------------------------------------------------------------
# compiled kernels in the code cache

#: package sources the generated kernels depend on (part of every kernel cache key)
KERNEL_SOURCES = ("sim/blocks.py", "sim/controllers.py", "codegen/compiler.py")


@dataclass(frozen=True, kw_only=True, eq=False)
class BlockLibrary:
    """A block's kernels: compiled (``lib`` is a loaded shared library) or CasADi SX (``lib`` None)."""

    key: str
    meta: dict
    functions: dict  # name -> ca.Function (external or SX), for Python-side evaluation
    lib: ctypes.CDLL | None = None
    path: Path | None = None
    structure: BlockStructure | None = None  # present when built in this process

    @property
    def compiled(self) -> bool:
        return self.lib is not None

    def symbol(self, name: str) -> int:
        """Address of a generated C function (for the engine)."""
        address = ctypes.cast(getattr(self.lib, name), ctypes.c_void_p).value
        if address is None:  # pragma: no cover - a loaded library's symbol has an address
            raise RuntimeError(f"{self.path}: symbol {name} has no address")
        return address


def library_key(structure_key: tuple, compiled: bool) -> str:
    parts = [repr(structure_key), cc.source_hash(*KERNEL_SOURCES), CASADI_INT]
    if compiled:
        parts.append(compiler.compiler_id())
    return cc.entry_key("block", compiled, *parts)


#: the compiler's cost of a generated instruction at OPT_GENERATED against OPT_JACOBIAN (measured: the UR5's
#: right-hand side, events and outputs, 19,500 instructions, compile in 3.4 s at -O1; its Jacobian, 240,000, in
#: 12.9 s at -O0), to balance the translation units over two cores
OPT_COST_RATIO = 3.2


def _split_jacobian(jac: ca.Function, weight_other: float) -> tuple[list[ca.Function], list[int]]:
    """The Jacobian kernel as two Functions of its inputs whose outputs, concatenated, are the nonzeros of all its
    outputs in order (``offsets``: where each output starts), cut so that the first part costs the compiler as much
    as the second part and ``weight_other`` (instructions at OPT_JACOBIAN's cost) together.

    Each part evaluates the same expressions as the whole, so the values are the same; shared subexpressions on
    both sides of the cut are computed twice (a few per cent more code in all).
    """
    ins = jac.sx_in()
    outs = jac.call(ins)
    vec = ca.vertcat(*[o.nz[:] if o.nnz() else ca.SX(0, 1) for o in outs])
    offsets = [0]
    for o in outs:
        offsets.append(offsets[-1] + int(o.nnz()))
    n = offsets[-1]

    def parts(c):
        return ca.Function("jacobian_part0", ins, [vec[:c]]), ca.Function("jacobian_part1", ins, [vec[c:]])

    lo, hi = 1, max(1, n - 1)
    while hi - lo > 16:  # bisection on the cut: the first part's instructions against the rest's
        mid = (lo + hi) // 2
        a, b = parts(mid)
        if a.n_instructions() < b.n_instructions() + weight_other:
            lo = mid
        else:
            hi = mid
    return list(parts(lo)), offsets


def _jacobian_wrapper(offsets: list[int]) -> str:
    """C of ``jacobian_parts`` (and its work sizes) from the two parts: each part writes its slice of the
    concatenated nonzeros into the work vector, then they are copied to the outputs."""
    n_out = len(offsets) - 1
    offs = ", ".join(str(v) for v in offsets)
    return f"""
/* jacobian_parts assembled from its two parts (kernels_jac0.c, kernels_jac1.c, compiled in parallel) */
int jacobian_part0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int jacobian_part1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int jacobian_part0_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w);
int jacobian_part1_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w);
static const casadi_int jac_offsets[{n_out + 1}] = {{{offs}}};

static casadi_int jac_part_w(void) {{
  casadi_int a, r, i, w0, w1;
  jacobian_part0_work(&a, &r, &i, &w0);
  jacobian_part1_work(&a, &r, &i, &w1);
  return w0 > w1 ? w0 : w1;
}}

int jacobian_parts_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {{
  casadi_int a[2], r[2], i[2], w[2];
  jacobian_part0_work(a, r, i, w);
  jacobian_part1_work(a + 1, r + 1, i + 1, w + 1);
  *sz_arg = a[0] > a[1] ? a[0] : a[1];
  *sz_res = {n_out};
  *sz_iw = i[0] > i[1] ? i[0] : i[1];
  *sz_w = (w[0] > w[1] ? w[0] : w[1]) + jac_offsets[{n_out}];
  return 0;
}}

int jacobian_parts(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  casadi_real *v = w + jac_part_w(), *r[8] = {{0}}; /* a part has one output (an SX Function: sz_res 1) */
  r[0] = v;
  if (jacobian_part0(arg, r, iw, w, mem)) return 1;
  r[0] = v + JAC_CUT;
  if (jacobian_part1(arg, r, iw, w, mem)) return 1;
  for (int k = 0; k < {n_out}; ++k)
    if (res[k]) for (casadi_int j = jac_offsets[k]; j < jac_offsets[k + 1]; ++j) res[k][j - jac_offsets[k]] = v[j];
  return 0;
}}
"""


def _generate_c(funs: dict[str, ca.Function], where: Path) -> list:
    """Three translation units, compiled in parallel and linked into one library: the right-hand side, events,
    outputs, the robot's kinematics and the assembly of the Jacobian (``kernels.c``, at
    :data:`~cac_design.codegen.compiler.OPT_GENERATED`), and the Jacobian (nine tenths of the code) in two parts
    (``kernels_jac0.c``, ``kernels_jac1.c``, at :data:`~cac_design.codegen.compiler.OPT_JACOBIAN`), cut so that
    on two cores the compilations end together.  Listed largest first (the compiler runs them in that order)."""
    names = tuple(k for k in ("rhs", "event", "out", "kin") if k in funs)
    other = OPT_COST_RATIO * sum(funs[k].n_instructions() for k in names)
    parts, offsets = _split_jacobian(funs["jac"], other)
    cut = int(parts[0].nnz_out(0))
    if any(p.sz_res() > 8 for p in parts):  # pragma: no cover - SX Functions use one result pointer per output
        raise ValueError("a Jacobian part needs more result pointers than the assembly gives it")
    units = [(f"kernels_jac{k}.c", [part], compiler.OPT_JACOBIAN, "") for k, part in enumerate(parts)]
    units.insert(
        1,
        (
            "kernels.c",
            [funs[k] for k in names],
            compiler.OPT_GENERATED,
            f"#define JAC_CUT {cut}\n" + _jacobian_wrapper(offsets),
        ),
    )
    out = []
    for file, fs, opt, tail in units:
        cg = ca.CodeGenerator(file, {"with_header": False, "casadi_int": CASADI_INT, "casadi_real": "double"})
        for f in fs:
            cg.add(f)  # C symbols: rhs, event, out, kin; jacobian_part0, jacobian_part1
        cg.generate(str(where) + "/")
        src = where / file
        src.write_text(
            "/* Generated by cac-design from a CasADi Function graph; do not edit. */\n" + src.read_text() + tail
        )
        out.append((src, opt))
    return out


def build_libraries(
    items: list[tuple[tuple, Callable[..., Any], str]], *, compiled: bool, cache_dir=None, use_cache: bool = True
) -> list[BlockLibrary]:
    """Load or build the kernels of several block structures; their compilations run in parallel.

    ``items``: ``(structure key, make_structure, description)``; ``make_structure()`` (building the
    symbolic block) is called only for structures that are not in the cache.  Identical structures
    (e.g. a master and a slave of the same kinematics) share one library.
    """
    keys = [library_key(skey, compiled) for skey, _, _ in items]
    root = cc.cache_root(cache_dir) / "blocks"
    libs: dict[str, BlockLibrary] = {}
    todo: dict[str, tuple] = {}
    bad: set[str] = set()  # entries that verify but do not load (e.g. built elsewhere): rebuilt and swapped out
    for key, (_skey, make, what) in zip(keys, items):
        if key in libs or key in todo:
            continue
        memo = (key, str(root))
        if use_cache and memo in _LOADED:
            libs[key] = _LOADED[memo]
        elif use_cache and cc.verify(root / key, key=key):
            try:
                libs[key] = _LOADED[memo] = _load(root / key, key, compiled)
            except Exception as exc:
                cc.log.warning(
                    "cache entry blocks/%s does not load (%s: %s); rebuilding it",
                    key,
                    type(exc).__name__,
                    " ".join(str(exc).split())[:200],
                )
                todo[key] = (make, what)
                bad.add(key)
        else:
            todo[key] = (make, what)
    if todo:
        what_all = "; ".join(sorted({w for _, w in todo.values()}))
        with cc.Notice(f"simulator kernels ({what_all})"):
            staged, jobs, structures = {}, [], {}
            try:
                for key, (make, _) in todo.items():
                    bs = make()
                    structures[key] = bs
                    funs, meta = kernels(bs)
                    tmp, cached = cc.begin("blocks", key, cache_dir=cache_dir, use_cache=use_cache)
                    staged[key] = (tmp, cached)
                    # a fresh file name per build: a rebuilt entry is never confused with a library already
                    # mapped into this process under the same name (the dynamic loader matches by name)
                    meta = {**meta, "library": f"kernels-{os.urandom(6).hex()}.so"}
                    if not compiled:  # the Python engine's Jacobian (AD of the whole right-hand side)
                        funs = {**funs, "jfull": full_jacobian(bs)}
                    for name, f in funs.items():
                        if not (compiled and name == "jac"):  # the compiled engine calls its C (20 MB serialised)
                            f.save(str(tmp / f"{name}.casadi"))
                    (tmp / "block.json").write_text(json.dumps(meta, sort_keys=True))
                    if compiled:
                        jobs.append((_generate_c(funs, tmp), tmp / meta["library"], compiler.OPT_GENERATED))
                compiler.compile_shared(jobs)
            except BaseException:
                for tmp, _ in staged.values():
                    cc.abort(tmp)
                raise
            for key, (tmp, cached) in staged.items():
                path = cc.commit(
                    tmp,
                    "blocks",
                    key,
                    cached=cached,
                    cache_dir=cache_dir,
                    meta={"structure": repr(structures[key].key)},
                    replace=key in bad,
                )
                try:
                    lib = _load(path, key, compiled)
                except Exception as exc:
                    raise cc.load_error("blocks", key, exc) from None
                libs[key] = BlockLibrary(
                    key=key, meta=lib.meta, functions=lib.functions, lib=lib.lib, path=path, structure=structures[key]
                )
                if cached:
                    _LOADED[(key, str(root))] = libs[key]
    return [libs[k] for k in keys]


#: libraries loaded in this process (verified once, then reused): (key, cache root) -> BlockLibrary
_LOADED: dict[tuple[str, str], BlockLibrary] = {}


def _python_side(meta: dict) -> tuple[str, ...]:
    """The kernels evaluated from Python (the engine calls the others through their C symbols)."""
    return ("rhs", "event", "out") + (("kin",) if meta.get("has_kin") else ())


def _load(path: Path, key: str, compiled: bool) -> BlockLibrary:
    meta = json.loads((path / "block.json").read_text())
    if compiled:
        so = path / meta["library"]
        lib = ctypes.CDLL(str(so))
        funs = {name: ca.external(name, str(so)) for name in _python_side(meta)}
        return BlockLibrary(key=key, meta=meta, functions=funs, lib=lib, path=path)
    funs = {name: ca.Function.load(str(path / f"{name}.casadi")) for name in ("jac", "jfull", *_python_side(meta))}
    return BlockLibrary(key=key, meta=meta, functions=funs, path=path)

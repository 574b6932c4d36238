"""The compiled engine (``csrc/rosenbrock_engine.c``): built once per machine into the code cache, driven by ctypes.

The engine library links nothing but libm (its few dense factorisations are written out in the C file).
"""

from __future__ import annotations

import ctypes as C
from pathlib import Path

import numpy as np

from ..codegen import cache as cc, compiler
from ..progress import HELPER_THREAD_PREFIX
from .system import AUX_KINDS, DelaySystem
from .tableau import RosenbrockTableau, StepControl

SOURCE = Path(__file__).parent / "csrc" / "rosenbrock_engine.c"
ABI = 4

_dp = C.POINTER(C.c_double)
_ip = C.POINTER(C.c_int)
_cp = C.POINTER(C.c_longlong)


class SigDesc(C.Structure):
    _fields_ = [
        ("npieces", C.c_int),
        ("use_ref", C.c_int),
        ("breaks", _dp),
        ("tref", _dp),
        ("poly", _dp),
        ("soff", _ip),
        ("sa", _dp),
        ("sw", _dp),
        ("sp", _dp),
    ]


class ChanDesc(C.Structure):
    _fields_ = [("src_block", C.c_int), ("ncomp", C.c_int), ("delay_signal", C.c_int), ("comps", _ip)]


class BlockDesc(C.Structure):
    _fields_ = [
        ("nx", C.c_int),
        ("ny", C.c_int),
        ("nu", C.c_int),
        ("npar", C.c_int),
        ("aux_kind", C.c_int),
        ("rhs", C.c_void_p),
        ("jac", C.c_void_p),
        ("event", C.c_void_p),
        ("rhs_work", C.c_void_p),
        ("jac_work", C.c_void_p),
        ("event_work", C.c_void_p),
        ("par", _dp),
        ("x0", _dp),
        ("jyy_col", _cp),
        ("jyy_row", _cp),
        ("jyw_col", _cp),
        ("jyw_row", _cp),
        ("ng", C.c_int),
        ("pg", C.c_int),
        ("dg_col", _cp),
        ("dg_row", _cp),
        ("gram_a", _ip),
        ("gram_b", _ip),
        ("aux_p", C.c_int),
        ("pd_off", C.c_int),
        ("s_idx", C.c_int),
        ("par_mu0", C.c_int),
        ("par_kappa0", C.c_int),
        ("par_P0", C.c_int),
        ("nslots", C.c_int),
        ("slot_kind", _ip),
        ("slot_arg", _ip),
        ("slot_off", _ip),
        ("events", C.c_int),
    ]


class Tableau(C.Structure):
    _fields_ = [
        ("stages", C.c_int),
        ("nodes", C.c_int),
        ("A", _dp),
        ("CC", _dp),
        ("D", _dp),
        ("node", _ip),
        ("c", _dp),
        ("M", _dp),
        ("E", _dp),
        ("d3", _dp),
        ("d4", _dp),
        ("gamma", C.c_double),
        ("err_order", C.c_int),
    ]


class Options(C.Structure):
    _fields_ = [
        ("rtol", C.c_double),
        ("atol", C.c_double),
        ("h0", C.c_double),
        ("hmax", C.c_double),
        ("t_end", C.c_double),
        ("max_steps", C.c_int),
        ("fixed_step", C.c_int),
        ("safety", C.c_double),
        ("fac_min", C.c_double),
        ("fac_max", C.c_double),
        ("err_floor", C.c_double),
        ("errold_floor", C.c_double),
        ("delay_iter_tol", C.c_double),
        ("nonfinite_shrink", C.c_double),
        ("delay_fail_shrink", C.c_double),
        ("hmin_rel", C.c_double),
        ("blowup", C.c_double),
        ("bp_tol", C.c_double),
        ("event_xtol", C.c_double),
        ("max_delay_iters", C.c_int),
    ]


class Report(C.Structure):
    _fields_ = [
        ("t", C.c_double),
        ("h", C.c_double),
        ("fail_t", C.c_double),
        ("fail_h", C.c_double),
        ("steps", C.c_long),
        ("rejected", C.c_long),
        ("step_calls", C.c_long),
        ("delay_iterations", C.c_long),
        ("nonfinite_rejections", C.c_long),
        ("aux_failures", C.c_long),
        ("status", C.c_int),
        ("fail_index", C.c_int),
        ("nev", C.c_int),
    ]


STATUS = {
    0: "running",
    1: "done",
    2: "max_steps",
    3: "delay_iteration",
    4: "nonfinite",
    5: "underflow",
    6: "blowup",
    7: "kernel",
    8: "memory",
}

_LIB: C.CDLL | None = None
_BUILDING: dict = {}


def prebuild(cache_dir=None) -> None:
    """Start building the engine in the background (e.g. while kernels compile); :func:`engine_library` waits."""
    import threading

    if _LIB is not None or "thread" in _BUILDING:
        return

    def work():
        try:
            _engine_path(cache_dir)
        except Exception as exc:  # reported by engine_library
            _BUILDING["error"] = exc

    t = threading.Thread(target=work, daemon=True, name=HELPER_THREAD_PREFIX + "engine-build")
    _BUILDING["thread"] = t
    t.start()


def _engine_key() -> str:
    return cc.entry_key("engine", ABI, cc.source_hash("sim/csrc/rosenbrock_engine.c"), compiler.compiler_id())


def _build_engine(tmp: Path):
    import os

    name = f"engine-{os.urandom(6).hex()}.so"  # a fresh name per build (see blocks.build_libraries)
    compiler.compile_shared([([SOURCE], tmp / name, compiler.OPT_HANDWRITTEN)])
    (tmp / "engine.json").write_text(f'{{"abi": {ABI}, "library": "{name}"}}')
    return {"abi": ABI}


def _engine_path(cache_dir=None) -> Path:
    path, _ = cc.get_or_build(
        "engine", _engine_key(), _build_engine, what="the integration engine", cache_dir=cache_dir
    )
    return path


def _load_engine(path: Path) -> C.CDLL:
    """Load the engine library of a cache entry and check its ABI (a foreign or damaged library fails here)."""
    import json

    lib = C.CDLL(str(path / json.loads((path / "engine.json").read_text())["library"]))
    if lib.cac_engine_abi() != ABI:
        raise RuntimeError("engine library ABI mismatch")
    return lib


def engine_library(cache_dir=None) -> C.CDLL:
    """The compiled engine, built into the cache on first use (once per source and compiler)."""
    global _LIB
    if _LIB is not None:
        return _LIB
    th = _BUILDING.pop("thread", None)
    if th is not None:
        th.join()
    _BUILDING.pop("error", None)  # a failed background build is retried (and raises) here
    lib, _, _ = cc.get_or_load(
        "engine", _engine_key(), _build_engine, _load_engine, what="the integration engine", cache_dir=cache_dir
    )
    lib.cac_engine_new.restype = C.c_void_p
    lib.cac_engine_new.argtypes = [
        C.c_int,
        C.POINTER(BlockDesc),
        C.c_int,
        C.POINTER(ChanDesc),
        C.c_int,
        C.POINTER(SigDesc),
        C.c_int,
        _dp,
        C.POINTER(Tableau),
        C.POINTER(Options),
    ]
    lib.cac_engine_free.argtypes = [C.c_void_p]
    lib.cac_engine_run.restype = C.c_int
    lib.cac_engine_run.argtypes = [C.c_void_p, C.c_double]
    lib.cac_engine_report.argtypes = [C.c_void_p, C.POINTER(Report)]
    lib.cac_engine_history.restype = C.c_int
    lib.cac_engine_history.argtypes = [C.c_void_p, C.c_int, C.POINTER(_dp), C.POINTER(_dp), C.POINTER(_dp)]
    lib.cac_engine_events.argtypes = [C.c_void_p, _dp, _ip, _ip]
    lib.cac_engine_state.argtypes = [C.c_void_p, _dp]
    lib.cac_engine_aux.restype = C.c_int
    lib.cac_engine_aux.argtypes = [C.c_void_p, C.c_int, _dp, _dp, _dp]
    _LIB = lib
    return lib


class _Keep:
    """Holds the numpy arrays behind ctypes pointers until the engine has copied them."""

    def __init__(self):
        self.items = []

    def _keep(self, a, dtype, ptr):
        a = np.ascontiguousarray(np.asarray(a, dtype).ravel())
        if a.size == 0:  # a valid pointer for empty arrays
            a = np.zeros(1, dtype)
        self.items.append(a)
        return a.ctypes.data_as(ptr)

    def d(self, a):
        return self._keep(a, np.float64, _dp)

    def i(self, a):
        return self._keep(a, np.int32, _ip)

    def c(self, a):
        return self._keep(a, np.int64, _cp)


class CEngine:
    """One integration of a :class:`~.system.DelaySystem` by the compiled engine."""

    def __init__(
        self,
        system: DelaySystem,
        tab: RosenbrockTableau,
        ctl: StepControl,
        *,
        rtol: float,
        atol: float,
        h0: float,
        hmax: float,
        t_end: float,
        max_steps: int,
        fixed_step: bool = False,
        cache_dir=None,
    ):
        self.lib = engine_library(cache_dir)
        self.system = system
        k = _Keep()
        nb, nc, ns = len(system.blocks), len(system.channels), len(system.signals)
        bd, cd, sd = _block_descs(system, k), _channel_descs(system, k), _signal_descs(system, k)
        bps = sorted(b for b in system.breakpoints if 0 < b < t_end) + [t_end]
        tb = _tableau(tab, k)
        op = _options(
            ctl, rtol=rtol, atol=atol, h0=h0, hmax=hmax, t_end=t_end, max_steps=max_steps, fixed_step=fixed_step
        )
        self.ptr = self.lib.cac_engine_new(nb, bd, nc, cd, ns, sd, len(bps), k.d(bps), C.byref(tb), C.byref(op))
        if not self.ptr:
            raise MemoryError("the integration engine could not be set up (kernel work sizes or memory)")
        self.nx = system.nx

    def run(self, t_stop: float) -> int:
        return int(self.lib.cac_engine_run(self.ptr, float(t_stop)))

    def report(self) -> Report:
        r = Report()
        self.lib.cac_engine_report(self.ptr, C.byref(r))
        return r

    def history(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of block i's accepted steps: t (n), h (n), coefficients (n, 4, nx)."""
        t, h, c = _dp(), _dp(), _dp()
        n = self.lib.cac_engine_history(self.ptr, i, C.byref(t), C.byref(h), C.byref(c))
        nx = self.system.blocks[i].nx
        if n == 0:
            return np.zeros(0), np.zeros(0), np.zeros((0, 4, nx))
        return (
            np.ctypeslib.as_array(t, (n,)).copy(),
            np.ctypeslib.as_array(h, (n,)).copy(),
            np.ctypeslib.as_array(c, (n * 4 * nx,)).reshape(n, 4, nx).copy(),
        )

    def events(self, n: int):
        t = np.zeros(max(n, 1))
        b = np.zeros(max(n, 1), np.int32)
        m = np.zeros(max(n, 1), np.int32)
        self.lib.cac_engine_events(self.ptr, t.ctypes.data_as(_dp), b.ctypes.data_as(_ip), m.ctypes.data_as(_ip))
        return [(float(t[i]), int(b[i]), int(m[i])) for i in range(n)]

    def state(self) -> np.ndarray:
        x = np.zeros(self.nx)
        self.lib.cac_engine_state(self.ptr, x.ctypes.data_as(_dp))
        return x

    def aux(self, i: int, x: np.ndarray) -> tuple[float, np.ndarray]:
        """μ and ∂μ/∂x of block i at x (the engine's own evaluation; for tests)."""
        x = np.ascontiguousarray(x, float)
        mu = np.zeros(1)
        g = np.zeros(x.size)
        rc = self.lib.cac_engine_aux(self.ptr, i, x.ctypes.data_as(_dp), mu.ctypes.data_as(_dp), g.ctypes.data_as(_dp))
        if rc:
            raise ArithmeticError("mu could not be evaluated (P not positive definite)")
        return float(mu[0]), g

    def close(self):
        if getattr(self, "ptr", None):
            self.lib.cac_engine_free(self.ptr)
            self.ptr = None

    def __del__(self):
        self.close()


def _block_descs(system: DelaySystem, k: _Keep) -> C.Array[BlockDesc]:
    """The engine's description of each block: sizes, kernel addresses, numbers, sparsity and input slots."""
    nb = len(system.blocks)
    if nb > 64:
        raise ValueError("at most 64 blocks")
    bd = (BlockDesc * nb)()
    for i, b in enumerate(system.blocks):
        m, lib = b.lib.meta, b.lib
        if not lib.compiled:
            raise ValueError("the compiled engine needs compiled kernels")
        d = bd[i]
        d.nx, d.ny, d.nu, d.npar = m["nx"], m["ny"], m["nu"], m["np"]
        d.aux_kind = AUX_KINDS[b.aux_kind] if m["naux"] else 0
        d.rhs, d.jac, d.event = lib.symbol("rhs"), lib.symbol("jacobian_parts"), lib.symbol("event")
        d.rhs_work, d.jac_work = lib.symbol("rhs_work"), lib.symbol("jacobian_parts_work")
        d.event_work = lib.symbol("event_work")
        d.par, d.x0 = k.d(b.par), k.d(b.x0)
        d.jyy_col, d.jyy_row = k.c(m["jyy"][0]), k.c(m["jyy"][1])
        d.jyw_col, d.jyw_row = k.c(m["jyw"][0]), k.c(m["jyw"][1])
        d.ng, d.pg = m["ng"], m["pg"]
        d.dg_col, d.dg_row = k.c(m["dg"][0]), k.c(m["dg"][1])
        gp = np.array(m["gram_pairs"], np.int32).reshape(-1, 2)
        d.gram_a, d.gram_b = k.i(gp[:, 0]), k.i(gp[:, 1])
        al = m["aux_layout"]
        if al and d.aux_kind:
            d.aux_p, d.pd_off, d.s_idx = al["p"], al["pd_offset"], al["s_index"]
            d.par_mu0, d.par_kappa0, d.par_P0 = al["par_mu0"], al["par_kappa0"], al["par_P0"]
        d.nslots = len(b.slots)
        d.slot_kind = k.i([s.kind for s in b.slots])
        d.slot_arg = k.i([s.arg for s in b.slots])
        d.slot_off = k.i([s.offset for s in b.slots])
        d.events = int(b.events and m["has_event"])
    return bd


def _channel_descs(system: DelaySystem, k: _Keep) -> C.Array[ChanDesc]:
    """The engine's description of each delayed channel (at least one entry, for a valid pointer)."""
    nc = len(system.channels)
    cd = (ChanDesc * max(nc, 1))()
    for i, ch in enumerate(system.channels):
        cd[i].src_block, cd[i].ncomp, cd[i].delay_signal = ch.src, len(ch.comps), ch.delay
        cd[i].comps = k.i(ch.comps)
    return cd


def _signal_descs(system: DelaySystem, k: _Keep) -> C.Array[SigDesc]:
    """The engine's description of each piecewise signal (at least one entry, for a valid pointer)."""
    ns = len(system.signals)
    sd = (SigDesc * max(ns, 1))()
    for i, s in enumerate(system.signals):
        sd[i].npieces, sd[i].use_ref = s.tref.size, int(s.use_ref)
        sd[i].breaks, sd[i].tref, sd[i].poly = k.d(s.breaks), k.d(s.tref), k.d(s.poly)
        sd[i].soff, sd[i].sa, sd[i].sw, sd[i].sp = k.i(s.soff), k.d(s.sa), k.d(s.sw), k.d(s.sp)
    return sd


def _tableau(tab: RosenbrockTableau, k: _Keep) -> Tableau:
    """The Rosenbrock method's coefficients as the engine's struct."""
    return Tableau(
        stages=tab.stages,
        nodes=tab.c.size,
        A=k.d(tab.A),
        CC=k.d(tab.CC),
        D=k.d(tab.D),
        node=k.i(tab.node),
        c=k.d(tab.c),
        M=k.d(tab.M),
        E=k.d(tab.E),
        d3=k.d(tab.d3),
        d4=k.d(tab.d4),
        gamma=tab.gamma,
        err_order=tab.err_order,
    )


def _options(
    ctl: StepControl,
    *,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    t_end: float,
    max_steps: int,
    fixed_step: bool,
) -> Options:
    """The tolerances, limits and step-size control as the engine's struct."""
    return Options(
        rtol=rtol,
        atol=atol,
        h0=h0,
        hmax=hmax,
        t_end=t_end,
        max_steps=max_steps,
        fixed_step=int(fixed_step),
        safety=ctl.safety,
        fac_min=ctl.fac_min,
        fac_max=ctl.fac_max,
        err_floor=ctl.err_floor,
        errold_floor=ctl.errold_floor,
        delay_iter_tol=ctl.delay_iter_tol,
        nonfinite_shrink=ctl.nonfinite_shrink,
        delay_fail_shrink=ctl.delay_fail_shrink,
        hmin_rel=ctl.hmin_rel,
        blowup=ctl.blowup,
        bp_tol=ctl.bp_tol,
        event_xtol=ctl.event_xtol,
        max_delay_iters=ctl.max_delay_iters,
    )

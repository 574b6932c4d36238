"""The ctypes binding of an exported side: ``load(DIR) -> Controller``, for tests and Python robot loops."""

from __future__ import annotations

import ctypes as C
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

_DIAG_FIELDS = ("mu", "lambda_min_P", "delay", "delay_rate", "xi", "s", "status", "fallback", "full_eig_count")


class Controller:
    """One exported side, stepped from Python (see ``<prefix>.h`` for the law and the guard).

    Attributes
    ----------
    n, p
        Joints and parameters.
    NO_PACKET, DELAY_HIGH, RATE_HIGH, FALLBACK, TORQUE_LIMIT, TIMING, NONFINITE, P_FLOOR
        The status bits (ints).

    Examples
    --------
    A loop calls ``tau, status = ctl.step(t, q, dq, packet)`` once per period with ``packet`` the newest
    ``(t_send, q_remote, dq_remote)`` received from the other side (or ``None``).
    """

    def __init__(self, directory: str | os.PathLike):
        d = Path(directory)
        metas = sorted(d.glob("cac_*.json"))
        if len(metas) != 1:
            raise InputError("directory", str(d), "holds no exported side (one cac_<side>.json expected)")
        self.meta = json.loads(metas[0].read_text())
        self.directory = d
        self.prefix = self.meta["prefix"]
        self.n, self.p = int(self.meta["n"]), int(self.meta["p"])
        self._lib = C.CDLL(str(d / self.meta["library"]))
        self._fn = {}
        vp = C.c_void_p
        for name, args, res in (
            ("step", [vp, C.c_double, vp, vp, vp, vp, vp, vp], C.c_int),
            ("init", [vp, vp], C.c_int),
            ("set_params", [vp, vp], C.c_int),
            ("reset", [vp], None),
            ("default_params", [vp], None),
            ("estimates", [vp, vp, vp, vp], None),
            ("get_diagnostics", [vp, vp], None),
            ("sizes", [C.POINTER(C.c_int)] * 4, C.c_int),
        ):
            f = getattr(self._lib, f"{self.prefix}_{name}")
            f.argtypes, f.restype = args, res
            self._fn[name] = f
        sz = [C.c_int() for _ in range(4)]
        self._fn["sizes"](*[C.byref(s) for s in sz])
        n, p, npar, nbytes = (s.value for s in sz)
        self._layout = [(str(k), int(m)) for k, m in self.meta["params"]]
        if (n, p, npar) != (self.n, self.p, sum(m for _, m in self._layout)):
            raise InputError("directory", str(d), "its library does not match its description (re-export it)")
        self._state = np.zeros(nbytes // 8 + 2, np.float64)  # 8-byte aligned, caller-owned
        self._par = np.zeros(npar)
        self._fn["default_params"](self._par.ctypes.data)
        rc = self._fn["init"](self._state.ctypes.data, self._par.ctypes.data)
        if rc:
            raise InputError("params", self.prefix, f"the exported defaults are rejected (code {rc})")
        self._pkt = np.zeros(1 + 2 * self.n)
        self._tau = np.zeros(self.n)
        self._diag = np.zeros(len(_DIAG_FIELDS))
        self._q, self._dq, self._fe, self._dd = (np.zeros(self.n) for _ in range(4))
        self._addr = {
            k: getattr(self, k).ctypes.data for k in ("_state", "_pkt", "_tau", "_diag", "_q", "_dq", "_fe", "_dd")
        }
        self._step = self._fn["step"]
        for k, v in self.meta["status_bits"].items():
            setattr(self, k, int(v))

    # -- the loop ------------------------------------------------------------------------------
    def step(
        self,
        t: float,
        q: ArrayLike,
        dq: ArrayLike,
        packet: tuple[float, ArrayLike, ArrayLike] | None = None,
        f_ext: ArrayLike | None = None,
        ddq: ArrayLike | None = None,
        *,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, int]:
        """One control step at time ``t``: ``(tau, status)``.

        ``packet``: ``None`` (nothing new) or ``(t_send, q_remote, dq_remote)``; ``f_ext``: the measured external
        joint torque (default zero); ``ddq``: a measured acceleration for the ``ideal`` prediction error (default:
        a backward difference of ``dq``); ``out``: an array of n doubles to receive τ (returned; default a new
        array).  The inputs are copied into buffers allocated once, whose addresses the library receives (no
        allocation and no ctypes object per call but the returned τ).
        """
        a = self._addr
        self._q[:] = q
        self._dq[:] = dq
        pk: int | None = None  # the buffers' addresses handed to the library (None: NULL)
        fe: int | None = None
        dd: int | None = None
        if packet is not None:
            n = self.n
            buf = self._pkt
            buf[0] = packet[0]
            buf[1 : 1 + n] = packet[1]
            buf[1 + n :] = packet[2]
            pk = a["_pkt"]
        if f_ext is not None:
            self._fe[:] = f_ext
            fe = a["_fe"]
        if ddq is not None:
            self._dd[:] = ddq
            dd = a["_dd"]
        st = self._step(a["_state"], t, a["_q"], a["_dq"], pk, fe, dd, a["_tau"])
        if out is None:
            return self._tau.copy(), st
        out[:] = self._tau
        return out, st

    def reset(self) -> None:
        """Estimates, P, z, the filters, the held packet and the guard back to their initial values."""
        self._fn["reset"](self._addr["_state"])

    # -- parameters ----------------------------------------------------------------------------
    def params(self) -> dict:
        """The current parameters by name (arrays for vector fields)."""
        out, off = {}, 0
        for name, m in self._layout:
            v = self._par[off : off + m].copy()
            out[name] = v if m > 1 or name in ("K", "Gamma", "P0", "theta_hat0", "effort") else float(v[0])
            off += m
        return out

    def set_params(self, **values: float | Sequence[float] | np.ndarray) -> None:
        """Change parameters at run time (the state is kept; ``reset()`` applies a new ``theta_hat0``)."""
        par = self._par.copy()
        sizes = dict(self._layout)
        for name, v in values.items():
            if name not in sizes:
                raise InputError(name, v, f"is not a parameter (known: {', '.join(sizes)})")
            a = np.asarray(v, float).ravel()
            if a.size not in (1, sizes[name]):
                raise InputError(name, list(a), f"needs 1 or {sizes[name]} entries")
            off = sum(m for k, m in self._layout[: [k for k, _ in self._layout].index(name)])
            par[off : off + sizes[name]] = np.broadcast_to(a, (sizes[name],))
        rc = self._fn["set_params"](self._addr["_state"], par.ctypes.data)
        if rc:
            bad = ", ".join(f"{k}={v}" for k, v in values.items())
            raise InputError(
                "params",
                bad,
                "rejected by the controller (a gain <= 0, lambda_min(P0) < kappa0, a non-finite value, ...)",
            )
        self._par[:] = par

    # -- reading -------------------------------------------------------------------------------
    def estimates(self) -> dict:
        """``theta_hat`` (p), ``z`` (p) and ``P`` (p × p)."""
        th, z, P = np.zeros(self.p), np.zeros(self.p), np.zeros((self.p, self.p))
        self._fn["estimates"](self._addr["_state"], th.ctypes.data, z.ctypes.data, P.ctypes.data)
        return {"theta_hat": th, "z": z, "P": P.T.copy()}

    def diagnostics(self) -> dict:
        """μ, λ_min(P), the measured delay and its filtered rate, ξ, s, the status bits (and their names)."""
        self._fn["get_diagnostics"](self._addr["_state"], self._addr["_diag"])
        out: dict = dict(zip(_DIAG_FIELDS, (float(v) for v in self._diag)))
        status = int(out["status"])
        out.update(status=status, fallback=bool(out["fallback"]), flags=self.flags(status))
        return out

    def flags(self, status: int) -> list[str]:
        """The names of the bits set in ``status``."""
        return [k for k, v in self.meta["status_bits"].items() if status & int(v)]


def load(directory: str | os.PathLike) -> Controller:
    """Load an exported side (``DIR/master`` or ``DIR/slave`` of :func:`~.export.export_controller`)."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError("directory", str(d), "is not a directory")
    return Controller(d)


__all__ = ["Controller", "load"]

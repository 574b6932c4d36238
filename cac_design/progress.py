"""Progress of long work on the log (stderr in the command line): quiet for quick work, stage by stage for slow.

:class:`Stages` says nothing while a computation is quick; once it has run for longer than
:func:`notice_after` seconds (1 s by default, ``$CAC_DESIGN_NOTICE_AFTER`` overrides it) it says which
stage it is in, and then every later stage as it starts, with the time so far; at the end it says
"done", or "interrupted" (Ctrl-C) or "failed" (an exception) with the stage it was in.  A derivation of a
12-joint robot (minutes) thus shows where it is, while one of the paper's robots (a second) stays silent.

Examples
--------
>>> with Stages("deriving arm") as st:
...     st.stage("dynamics")
...     st.stage("base parameters")
"""

from __future__ import annotations

import logging
import os
import threading
import time

log = logging.getLogger("cac_design")


def ensure_default_handler() -> None:
    """Long work is seen in a plain Python session too: unless logging is configured (a handler on the
    ``cac_design`` logger or on the root logger, as the command line and most applications install), the first
    notice adds one that writes ``cac_design: ...`` lines to stderr at INFO.  ``$CAC_DESIGN_LOG=off`` (or any level
    set on the logger) keeps it quiet."""
    if log.handlers or logging.getLogger().handlers or os.environ.get("CAC_DESIGN_LOG", "").lower() == "off":
        return
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("cac_design: %(message)s"))
    log.addHandler(handler)
    if log.level == logging.NOTSET:
        log.setLevel(logging.INFO)


#: work that takes longer than this (seconds) says so; ``$CAC_DESIGN_NOTICE_AFTER`` overrides it
NOTICE_AFTER_S = 1.0
#: the name prefix of the package's own helper threads (notice timers, the engine's background build): they hold no
#: lock a forked child could need, so a fork may leave them behind (:class:`cac_design.sim.measure.Forked`)
HELPER_THREAD_PREFIX = "cac-design-"


def notice_after() -> float:
    """Seconds after which long work reports progress (``$CAC_DESIGN_NOTICE_AFTER``; nan, inf, < 0: the default)."""
    try:
        v = float(os.environ.get("CAC_DESIGN_NOTICE_AFTER", NOTICE_AFTER_S))
    except ValueError:
        return NOTICE_AFTER_S
    return v if 0.0 <= v <= 1e6 else NOTICE_AFTER_S


class Stages:
    """Report the stages of ``what`` on the log once it has taken longer than :func:`notice_after`."""

    def __init__(self, what: str):
        self.what = what
        self.t0 = time.perf_counter()
        self.after = notice_after()
        self.current = ""
        self.loud = False
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    def _say(self, name: str) -> None:
        with self._lock:
            if name != self.current:
                return
            self.loud = True
        ensure_default_handler()
        log.info("%s: %s ... (%.0f s so far)", self.what, name, time.perf_counter() - self.t0)

    def stage(self, name: str) -> None:
        """Enter stage ``name``: said now if the work is already slow, else when (and if) it becomes slow."""
        self._cancel()
        with self._lock:
            self.current = name
        elapsed = time.perf_counter() - self.t0
        if self.loud or elapsed >= self.after:
            self._say(name)
        else:
            self._timer = threading.Timer(self.after - elapsed, self._say, args=(name,))
            self._timer.daemon = True
            self._timer.name = HELPER_THREAD_PREFIX + "notice"
            self._timer.start()

    def _cancel(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def done(self, outcome: str = "done") -> None:
        """Stop reporting; a slow computation says how it ended (``outcome``: done, interrupted, failed) and when."""
        self._cancel()
        with self._lock:
            stage, self.current = self.current, ""
        if not self.loud:
            return
        dt = time.perf_counter() - self.t0
        if outcome == "done":
            log.info("%s: done in %.1f s", self.what, dt)
        else:
            log.info("%s: %s after %.1f s%s", self.what, outcome, dt, f" (during {stage})" if stage else "")

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        if exc_type is None:
            self.done()
        elif issubclass(exc_type, KeyboardInterrupt):
            self.done("interrupted")
        else:
            self.done("failed")


__all__ = ["NOTICE_AFTER_S", "Stages", "notice_after"]

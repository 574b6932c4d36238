"""The C compiler: one search, one set of flags, parallel builds of shared libraries."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
from pathlib import Path

from ..errors import CacError

#: flags of every shared library the toolkit builds; generated straight-line code compiles much faster at
#: -O1 and runs within ~20 % of -O3 (measured on the simulator kernels), hand-written loops get -O2
COMMON_FLAGS = ("-fPIC", "-shared", "-fno-math-errno")
OPT_GENERATED = "-O1"
OPT_HANDWRITTEN = "-O2"
#: the simulator's Jacobian kernel (nine tenths of its generated code, evaluated once per Jacobian update, not per
#: step): the SO-101's compiles in 33 s at -O0 against 85 s at -O1
OPT_JACOBIAN = "-O0"


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` or the first of cc, gcc, clang on PATH (None if there is none)."""
    cand = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for c in cand:
        path = shutil.which(c)
        if path:
            return path
    return None


def have_compiler() -> bool:
    return compiler() is not None


def extra_flags() -> tuple[str, ...]:
    """Additional flags from ``$CAC_DESIGN_CFLAGS`` (e.g. ``-g -O0`` to debug generated code)."""
    return tuple(os.environ.get("CAC_DESIGN_CFLAGS", "").split())


def compiler_id() -> str:
    """What identifies the compiler in cache keys (path and version line); one ``--version`` call per process."""
    return _compiler_id(os.environ.get("CC", ""), os.environ.get("PATH", ""), extra_flags())


@functools.lru_cache(maxsize=8)
def _compiler_id(_cc_env: str, _path: str, _extra: tuple[str, ...]) -> str:
    cc = compiler()
    if cc is None:
        return "none"
    try:
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        ver = "?"
    flags = " ".join((*COMMON_FLAGS, OPT_GENERATED, OPT_HANDWRITTEN, OPT_JACOBIAN, *extra_flags()))
    return f"{os.path.basename(cc)}|{ver}|{flags}"


Source = Path | tuple[Path, str]  # a source file, or a source file with its own optimisation flag


def compile_shared(jobs: list[tuple[list[Source], Path, str]]) -> None:
    """Compile each job ``(sources, output .so, optimisation flag)``, up to ``os.cpu_count()`` compilers at once.

    A source given as ``(path, flag)`` is compiled with its own flag.  A job of several sources compiles each to
    an object file (all of them in parallel, over every job) and links them, so that one large library of
    generated code is built on every core.

    Raises
    ------
    CacError
        if there is no compiler or a compilation fails (the message carries the compiler's first lines).
    """
    cc = compiler()
    if cc is None:
        raise CacError("no C compiler found (set CC or install gcc)")
    compile_cmds: list[tuple[list[str], Path]] = []
    links: list[tuple[list[str], Path]] = []
    for sources, out, opt in jobs:
        items = [s if isinstance(s, tuple) else (s, opt) for s in sources]
        if len(items) == 1:
            src, flag = items[0]
            compile_cmds.append(([cc, flag, *COMMON_FLAGS, *extra_flags(), str(src), "-o", str(out), "-lm"], out))
            continue
        objs = []
        for src, flag in items:
            obj = Path(src).with_suffix(".o")
            objs.append(str(obj))
            compile_cmds.append(
                (
                    [
                        cc,
                        flag,
                        "-c",
                        *[f for f in COMMON_FLAGS if f != "-shared"],
                        *extra_flags(),
                        str(src),
                        "-o",
                        str(obj),
                    ],
                    obj,
                )
            )
        links.append(([cc, *COMMON_FLAGS, *extra_flags(), *objs, "-o", str(out), "-lm"], out))
    _run_parallel(compile_cmds)
    _run_parallel(links)
    for cmd, _ in links:  # the object files were only a step
        for arg in cmd:
            if arg.endswith(".o"):
                Path(arg).unlink(missing_ok=True)


def _run_parallel(cmds: list[tuple[list[str], Path]]) -> None:
    limit = max(1, os.cpu_count() or 1)
    running: list[tuple[subprocess.Popen, Path]] = []
    errors: list[str] = []

    def reap(p, out):
        _, err = p.communicate()
        if p.returncode != 0:
            errors.append(f"{out.name}: {err.strip()[:800]}")

    for cmd, out in cmds:
        while len(running) >= limit:
            p, o = running.pop(0)
            reap(p, o)
        running.append((subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), out))
    for p, o in running:
        reap(p, o)
    if errors:
        raise CacError("C compilation failed: " + "; ".join(errors))

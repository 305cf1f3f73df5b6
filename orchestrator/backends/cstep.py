"""The fmi backend's C step helper (``cstep.c``): an FMI 2.0 instance step (fmi2SetReal,
fmi2DoStep, fmi2GetReal, the statuses, the outputs' finiteness) and a zero-delay link's input
copies in one C call instead of three ctypes calls and Python copies.

Generic: it calls any FMI 2.0 FMU's own functions through their pointers (no extension
symbol), knows no model.  Compiled on first use with the machine's C compiler (``$CC`` or
``cc``), cached by the hash of its source, the compiler and the flags in
``$ORCHESTRATOR_CACHE`` (default ``$XDG_CACHE_HOME/orchestrator`` or ``~/.cache/orchestrator``),
loaded with ctypes.  With no compiler, or a build or load that fails, :func:`library` returns
None, one line on stderr says why, and the Python path runs (the same calls, the same results).

``ENABLED = False`` (or ``ORCHESTRATOR_CSTEP=0`` in the environment) turns it off (the reference path: ``fmi2.py``'s three calls per step and
``lean.py``'s Python reads); ``tests/orchestrator/test_fast_paths.py`` and ``tests/orchestrator/test_lean_loop.py``
compare the two.  The helper is called through a CFUNCTYPE prototype (ctypes releases the GIL:
a C FMU does not block the host's other threads) or, for an FMU whose binary needs the GIL held
(pythonfmu's, ``pythonfmu_fixes.keep_gil``), through a PYFUNCTYPE one.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ENABLED = os.environ.get("ORCHESTRATOR_CSTEP", "1") != "0"

SOURCE = Path(__file__).with_name("cstep.c")
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC"]

# what stopped qs_run (res[0]); the calls' names are those of fmi2.py's messages
SET, DO, GET, NONFINITE = 1, 2, 3, 4
CALLS = {SET: "fmi2SetReal", DO: "fmi2DoStep", GET: "fmi2GetReal"}

_c_double_p = ctypes.POINTER(ctypes.c_double)


class Op(ctypes.Structure):
    """``qs_op`` of cstep.c: one instance step with the input copies before it."""
    _fields_ = [("c", ctypes.c_void_p), ("set", ctypes.c_void_p), ("dostep", ctypes.c_void_p),
                ("get", ctypes.c_void_p),
                ("in_vr", ctypes.c_void_p), ("n_in", ctypes.c_size_t), ("in_buf", ctypes.c_void_p),
                ("out_vr", ctypes.c_void_p), ("n_out", ctypes.c_size_t), ("out_buf", ctypes.c_void_p),
                ("h", ctypes.c_double),
                ("n_copy", ctypes.c_size_t), ("copy_dst", ctypes.c_void_p), ("copy_src", ctypes.c_void_p),
                ("do_step", ctypes.c_int), ("pad", ctypes.c_int)]


_LIB: list = []          # [library or None] once tried
NOTE: list[str] = []      # why the helper is not used (one line), once tried


def cache_dir() -> Path:
    d = os.environ.get("ORCHESTRATOR_CACHE")
    if d:
        return Path(d)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "orchestrator"


def _compiler() -> str:
    return os.environ.get("CC", "cc")


def _build() -> Path:
    src = SOURCE.read_bytes()
    cc = _compiler()
    h = hashlib.sha256(src + "\0".join([cc, *CFLAGS, sys.platform]).encode()).hexdigest()[:16]
    d = cache_dir()
    lib = d / f"cstep-{h}{'.dll' if sys.platform == 'win32' else '.so'}"
    if lib.exists():
        return lib
    d.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=lib.stem + "-", suffix=lib.suffix, dir=d)
    os.close(fd)
    try:
        p = subprocess.run([cc, *CFLAGS, "-o", tmp, str(SOURCE)], capture_output=True, text=True,
                           timeout=120)
        if p.returncode != 0:
            raise RuntimeError(f"{cc} exited {p.returncode}: {(p.stderr or p.stdout).strip()[-300:]}")
        os.replace(tmp, lib)        # atomic: a concurrent process finds a whole library or none
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


def library():
    """The loaded helper, or None (``ENABLED`` False, or it could not be built: ``NOTE``)."""
    if not ENABLED:
        return None
    if not _LIB:
        try:
            lib = ctypes.CDLL(str(_build()))
            lib.qs_run.restype = ctypes.c_int
            lib.qs_step.restype = ctypes.c_int
            _LIB.append(lib)
        except (OSError, RuntimeError, subprocess.SubprocessError) as e:
            _LIB.append(None)
            NOTE.append(f"the C step helper is not used ({e}); the Python path runs (same results)")
            print(f"orchestrator: {NOTE[0]}", file=sys.stderr, flush=True)
    return _LIB[0]


def address(f) -> int:
    return ctypes.cast(f, ctypes.c_void_p).value


def prototypes(lib, keep_gil: bool):
    """(qs_run, qs_step) as prototypes without argtypes (arguments: ctypes objects built once);
    PYFUNCTYPE when the FMUs need the GIL held, else CFUNCTYPE (the GIL released)."""
    kind = ctypes.PYFUNCTYPE if keep_gil else ctypes.CFUNCTYPE
    return (kind(ctypes.c_int)(address(lib.qs_run)), kind(ctypes.c_int)(address(lib.qs_step)))


def make_op(b, h: float = 0.0) -> Op:
    """An op stepping fmi2 instance ``b`` (a copy of its ``b._cop``) with step size ``h``, no copies."""
    op = Op()
    ctypes.memmove(ctypes.addressof(op), ctypes.addressof(b._cop), ctypes.sizeof(Op))
    op.h = h
    op.do_step = 1
    return op


class Plan:
    """A run of ops for qs_run, with the objects they point into kept alive."""

    __slots__ = ("ops", "n", "keep", "res")

    def __init__(self, ops: list[Op], keep: list):
        self.n = len(ops)
        self.ops = (Op * max(1, self.n))(*ops)
        self.keep = keep
        self.res = (ctypes.c_int * 2)()


def copies(op: Op, pairs: list[tuple[int, object, int]], keep: list) -> None:
    """Set ``op``'s input copies: (destination index in in_buf, producer fmi2 instance, index
    in its out_buf) each."""
    n = len(pairs)
    dst = (ctypes.c_size_t * max(1, n))(*(j for j, _, _ in pairs))
    src = (_c_double_p * max(1, n))()
    for m, (_, B, i) in enumerate(pairs):
        src[m] = ctypes.cast(ctypes.addressof(B._out_buf) + 8 * i, _c_double_p)
    keep += [dst, src]
    op.n_copy = n
    op.copy_dst = ctypes.addressof(dst)
    op.copy_src = ctypes.addressof(src)

"""The fmi backend's C step helper (``cstep.c``): an FMI 2.0 instance step (fmi2SetReal,
fmi2DoStep, fmi2GetReal, the statuses, the outputs' finiteness) and a zero-delay link's input
copies in one C call instead of three ctypes calls and Python copies.

Generic: it calls any FMI 2.0 FMU's own functions through their pointers (no extension
symbol), knows no model.  Compiled on first use (``orchestrator/cbuild.py``: ``$CC``, cached in
``$ORCHESTRATOR_CACHE``).  With no compiler, or a build or load that fails, :func:`library`
returns None, one line on stderr says why, and the Python path runs (the same calls, the same
results).

``RunOptions(c_step=False)`` (default when ``ORCHESTRATOR_CSTEP=0`` is in the environment) does
without it (the reference path: ``fmi2.py``'s three calls per step and
``lean.py``'s Python reads); ``tests/test_fast_paths.py`` and ``tests/test_lean_loop.py``
compare the two.  The helper is called through a CFUNCTYPE prototype (ctypes releases the GIL:
a C FMU does not block the host's other threads) or, for an FMU whose binary needs the GIL held
(pythonfmu's, ``pythonfmu_fixes.keep_gil``), through a PYFUNCTYPE one.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from .. import cbuild

SOURCE = Path(__file__).with_name("cstep.c")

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


def library():
    """The loaded helper, or None (it could not be built: ``cbuild.NOTES["cstep"]``)."""
    lib = cbuild.load("cstep", "the C step helper", [SOURCE])
    if lib is not None and lib.qs_run.restype is not ctypes.c_int:
        lib.qs_run.restype = ctypes.c_int
        lib.qs_step.restype = ctypes.c_int
    return lib


def address(f) -> int:
    return ctypes.cast(f, ctypes.c_void_p).value


def prototypes(lib, keep_gil: bool):
    """(qs_run, qs_step) as prototypes without argtypes (arguments: ctypes objects built once);
    PYFUNCTYPE when the FMUs need the GIL held, else CFUNCTYPE (the GIL released)."""
    kind = ctypes.PYFUNCTYPE if keep_gil else ctypes.CFUNCTYPE
    return (kind(ctypes.c_int)(address(lib.qs_run)), kind(ctypes.c_int)(address(lib.qs_step)))


def make_op(b, h: float = 0.0) -> Op:
    """An op stepping fmi2 instance ``b`` (a copy of its ``b.step_op()``) with step size ``h``, no copies."""
    op = Op()
    ctypes.memmove(ctypes.addressof(op), ctypes.addressof(b.step_op()), ctypes.sizeof(Op))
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
        src[m] = ctypes.cast(ctypes.addressof(B.out_buf) + 8 * i, _c_double_p)
    keep += [dst, src]
    op.n_copy = n
    op.copy_dst = ctypes.addressof(dst)
    op.copy_src = ctypes.addressof(src)

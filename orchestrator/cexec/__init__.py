"""The C executor of the orchestrator's schedule: the ctypes binding of ``cexec.h``.

``SOURCES`` (``cexec.c``; a C twin the executor calls is added there when it is wired in) are
compiled on first use (``orchestrator/cbuild.py``:
``$CC``, the FMI headers of fmpy's ``c-code``, cached) and loaded with ctypes; the structures
below mirror the header's.  ``planner.py`` turns a run into a plan (or says why it cannot),
``engine.py`` runs it in batches between which the loop's signals and observers are served.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from .. import cbuild

HERE = Path(__file__).resolve().parent
SOURCES = ("cexec.c", "linkmodel.c")
ABI = 4

# cx_run's results (cexec.h)
DONE, PAUSED, ROWS_FULL, FAILED, NONFINITE, STOP, DEFER, TERMINATE, ERROR = 0, 1, 2, 3, 4, 5, 6, 7, -1
OP_COPY, OP_RING, OP_STEP, OP_AGE = 1, 2, 3, 4

_i32, _i64, _dbl, _vp, _sz = ctypes.c_int32, ctypes.c_int64, ctypes.c_double, ctypes.c_void_p, ctypes.c_size_t


class Functions(ctypes.Structure):
    _fields_ = [(n, _vp) for n in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal",
                                   "fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")]


class Instance(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("fmi", _i32), ("pad0", _i32), ("component", _vp),
                ("f", Functions), ("n_in", _sz), ("n_out", _sz), ("in_vr", _vp), ("out_vr", _vp),
                ("in_buf", _vp), ("out_buf", _vp), ("n_rec", _sz), ("rows", _vp), ("row_cap", _sz),
                ("n_rows", _sz), ("steps", _i64), ("first_pub", _i32), ("n_pub", _i32),
                ("first_cond", _i32), ("n_cond", _i32)]


class Op(ctypes.Structure):
    _fields_ = [("kind", _i32), ("inst", _i32), ("a", _i64), ("b", _i64), ("c", _i64), ("h", _dbl)]


class Point(ctypes.Structure):
    _fields_ = [("tick", _i64), ("first_op", _i32), ("n_ops", _i32), ("reach", _i64), ("steps", _i32),
                ("pad0", _i32)]


class Pub(ctypes.Structure):
    _fields_ = [("ring", _i32), ("out", _i32)]


class LinkParams(ctypes.Structure):
    """``lm_params`` of linkmodel.h (the fields of ``linkmodel.c_fields``)."""
    _fields_ = [("delay_ticks", _i64), ("jitter_ticks", _dbl), ("ticks_per_second", _dbl),
                ("random", ctypes.c_int), ("loss_model", ctypes.c_int), ("loss", _dbl),
                ("p_gb", _dbl), ("p_bg", _dbl), ("loss_good", _dbl), ("loss_bad", _dbl),
                ("dist", ctypes.c_int), ("delay_mean", _dbl), ("delay_std", _dbl),
                ("delay_median", _dbl), ("delay_sigma", _dbl),
                ("trace", ctypes.POINTER(_dbl)), ("trace_n", _i64),
                ("spike_p", _dbl), ("spike_delay", _dbl), ("spike_len", _dbl), ("order", ctypes.c_int)]


class Pcg64(ctypes.Structure):
    _fields_ = [(n, ctypes.c_uint64) for n in ("s_hi", "s_lo", "i_hi", "i_lo")]


class RingPlan(ctypes.Structure):
    _fields_ = [("p", LinkParams), ("g", Pcg64), ("tpos", _i64), ("spike_left", _i64), ("bad", _i32),
                ("pad0", _i32), ("last", _dbl)]


class ExprOp(ctypes.Structure):
    _fields_ = [("op", _i32), ("inst", _i32), ("idx", _i32), ("pad0", _i32), ("value", _dbl)]


class Cond(ctypes.Structure):
    _fields_ = [("after", _i64), ("first", _i32), ("n", _i32)]


def _arr(name):
    return [(name, _vp), (f"n_{name}", _i32), (f"pad_{name}", _i32)]


class Plan(ctypes.Structure):
    _fields_ = [("abi", _i32), ("n_inst", _i32), ("base", _i64), ("start", _i64), ("stop", _i64),
                *_arr("head"), *_arr("cycle"), ("T", _i64), ("L", _i64), ("cycles", _i64), *_arr("tail"),
                *_arr("ops"), *_arr("pubs"), *_arr("rings"), *_arr("conds"), *_arr("cond_list"),
                *_arr("expr")]


class Event(ctypes.Structure):
    _fields_ = [("result", _i32), ("inst", _i32), ("name", ctypes.c_char_p), ("call", ctypes.c_char_p),
                ("status", _i32), ("cond", _i32), ("tick", _i64), ("tv", _i64), ("h", _dbl),
                ("t_end", _dbl), ("message", ctypes.c_char * 256)]


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def library():
    """The loaded executor, or None (it could not be built: ``cbuild.NOTES["cexec"]``)."""
    lib = cbuild.load("cexec", "the C executor", [HERE / n for n in SOURCES], [HERE, fmi_headers()], ["m"])
    if lib is not None and not getattr(lib, "_cx_typed", False):
        lib.cx_new.restype = _vp
        lib.cx_new.argtypes = [_vp, _vp, ctypes.c_char_p, _sz]
        lib.cx_run.restype = ctypes.c_int
        lib.cx_run.argtypes = [_vp, _i64, _i64]
        lib.cx_accept.argtypes = [_vp, ctypes.c_int]
        lib.cx_ring_push.argtypes = [_vp, _i32, _dbl, _i64, _dbl]
        lib.cx_last_event.restype = ctypes.POINTER(Event)
        lib.cx_last_event.argtypes = [_vp]
        for f in ("cx_next_tick", "cx_t_reached", "cx_points", "cx_last_tick"):
            getattr(lib, f).restype = _i64
            getattr(lib, f).argtypes = [_vp]
        lib.cx_condition.argtypes = [_vp, _i32]
        lib.cx_free.argtypes = [_vp]
        lib.cx_free.restype = None
        if lib.cx_abi_version() != ABI:
            raise RuntimeError(f"cexec ABI {lib.cx_abi_version()}, binding {ABI}")
        lib._cx_typed = True
    return lib

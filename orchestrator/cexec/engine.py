"""A run's points through the C executor, in batches (``loop.master_loop`` calls :func:`run`).

Between two batches (``BATCH`` points, the reference loop's observer cadence) the rows the
executor wrote go to the recorder's row sinks (``RowStore.append_block``), a SIGINT / SIGTERM
flag ends the run after the last point done, and the observers' ``periodic`` hook runs.  Every
event the executor hands back is answered by the reference loop's own handlers (``names``:
``fail_step``, ``fail_nonfinite``, ``condition`` of ``loop.py``, and the backend's
``call_failed``), with the instances' counts and outputs first brought up to date: the same
statuses, messages, rows and run.json as the reference loop.
"""
from __future__ import annotations

import ctypes

from . import DEFER, DONE, ERROR, FAILED, NONFINITE, PAUSED, ROWS_FULL, STOP, TERMINATE, library
from .planner import make_plan

BATCH = 256


def prepare(run, algorithm):
    """(plan, None) when the executor can run ``run``, else (None, the reason)."""
    lib = library()
    if lib is None:
        from .. import cbuild

        return None, cbuild.NOTES.get("cexec", "the C executor could not be built")
    plan = make_plan(run, algorithm)
    if isinstance(plan, str):
        return None, plan
    return plan, None


def run(run, cp, periodic: list, names: dict) -> None:
    """Every point of ``run`` through the executor (``cp``: the planner's plan)."""
    lib = library()
    err = ctypes.create_string_buffer(256)
    x = lib.cx_new(ctypes.addressof(cp.plan), ctypes.addressof(cp.cinsts), err, 256)
    if not x:
        raise RuntimeError(f"the C executor refused the plan: {err.value.decode()}")
    insts, cinsts, base = cp.insts, cp.cinsts, run.base
    # pythonfmu FMUs' binaries take the GIL in every call: then the executor keeps it held
    # (a PYFUNCTYPE prototype, as the fmi backend calls them), else ctypes releases it
    proto = (ctypes.PYFUNCTYPE if cp.needs_gil else ctypes.CFUNCTYPE)(ctypes.c_int, ctypes.c_void_p,
                                                                      ctypes.c_int64, ctypes.c_int64)
    cx_run = proto(ctypes.cast(lib.cx_run, ctypes.c_void_p).value)
    recorded = [(k, I.sink, rows) for k, (I, rows) in enumerate(zip(insts, cp.rows)) if rows is not None]
    signals = run.signals

    def flush():
        for k, sink, rows in recorded:
            ci = cinsts[k]
            n = ci.n_rows
            if n:
                sink.append_block(rows[:n])
                ci.n_rows = 0

    def sync():
        for k, I in enumerate(insts):
            I.steps = cinsts[k].steps
            I.b.vals = I.b.out_buf[:]
        run.t_reached = lib.cx_t_reached(x)
        run.tick = lib.cx_last_tick(x)

    try:
        for r, a, sent, v in cp.ring_init:
            if lib.cx_ring_push(x, r, a, sent, v):
                raise MemoryError("the C executor's histories")
        ev = lib.cx_last_event(x).contents
        E = run.E
        while True:
            code = cx_run(x, E, BATCH)
            flush()
            if code == PAUSED or code == ROWS_FULL:
                if signals.signum:
                    sync()
                    raise run.signal_stop(run.tick)
                if code == PAUSED:
                    tr = lib.cx_t_reached(x) / base
                    for f in periodic:
                        f(tr)
                continue
            sync()
            if code == DONE:
                return
            if code == ERROR:
                raise RuntimeError(f"the C executor: {ev.message.decode()}")
            I, t = insts[ev.inst], ev.tick
            run.tick = t
            if code == FAILED or code == TERMINATE:
                st = I.b.call_failed(ev.call.decode(), ev.status, t / base, ev.h,
                                     ev.t_end if code == TERMINATE else None)
                names["fail_step"](I, t, st, base)
            elif code == NONFINITE:
                s = sum(I.b.vals)
                if s - s != 0.0:
                    names["fail_nonfinite"](I, t, ev.tv, base)
                lib.cx_accept(x, 1)
            elif code == STOP:
                names["condition"](run.conds[ev.cond], ev.tv, base)
            elif code == DEFER:
                cond = run.conds[ev.cond]
                if cond.fn(*cond.args):      # Python decides (and raises where it raises)
                    lib.cx_accept(x, 1)
                    names["condition"](cond, ev.tv, base)
                lib.cx_accept(x, 0)
            else:
                raise RuntimeError(f"the C executor returned {code}")
    finally:
        lib.cx_free(x)

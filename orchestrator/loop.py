"""The master loop: communication points in time order, each handed to the algorithm.

:func:`master_loop`'s reference loop (:func:`heap_loop`) keeps a heap of (next tick, rank,
instance); at each point it pops the due instances and calls
``algorithm.point(due, t, read, step)``; after each point it
reads ``run.signals`` (a ``signals.StopFlag``) and ends the run by ``run.signal_stop`` when a
SIGINT or SIGTERM has arrived (never inside an FMU call: the handlers only set the flag).  ``read`` copies an
instance's inputs (slice copies, direct copies, histories); ``step`` steps it, checks the
status, then ``after_step`` the finiteness, publishes into histories, hands the row to the
recorder, checks the stop conditions; ``step`` schedules the instance's next point.  Observers' ``periodic`` runs
about every 256 points.  A failure or a stop condition ends the loop with :class:`Stop`.

With ``RunOptions.executor`` "auto", the C executor (``cexec/``) runs every point when
its planner allows (``cexec/engine.py``, the same handlers below for every event it hands
back); else, or with "compiled": between the points before the schedule's periodic part and
the rest, the periodic part runs
compiled (``lean.py``: one generated function per point of one cycle, every branch resolved
once per run); ``RunOptions(executor="reference")`` runs the reference loop below alone, and
the tests compare the two (tests/orchestrator/test_lean_loop.py).

``read`` and ``step`` are deliberately long closures over local names: they run once per
instance per point (the hot path), and every attribute lookup or call saved here is
measured in ``benchmarks/run.py``.
"""
from __future__ import annotations

import heapq
import math

from .backends import status_name
from .cexec import engine as cexec_engine
from .lean import compile_lean, initial_heap


class Stop(Exception):
    """The end of a run before stop: a failure or a stop condition (status, tick, message)."""

    def __init__(self, status: str, tick: int | None, message: str, **extra):
        super().__init__(message)
        self.status, self.tick, self.message, self.extra = status, tick, message, extra


def master_loop(run, algorithm, periodic: list) -> None:
    """Run every point before ``run.E``; ``run`` has ``insts``, ``S``, ``E``, ``base`` and
    receives ``tick`` (the current point) and ``t_reached`` (the latest output time).
    The C executor runs every point when it can (:func:`run_in_c`); else the reference loop
    runs the points before the schedule's periodic part, the compiled cycles of ``lean.py``
    the periodic part, the reference loop again the rest (:func:`heap_loop`)."""
    run.t_reached = run.S
    if run_in_c(run, algorithm, periodic):
        return
    lean = compile_lean(run, algorithm, handlers()) if run.options.executor != "reference" else None
    why = {"reason": run.executor["reason"]} if run.executor else {}
    run.executor = {"used": "compiled" if lean is not None else "reference", **why}
    heap_loop(run, algorithm, periodic, lean)
    run.t_reached = run.E   # all points before stop are done; continuous instances are at stop


def heap_loop(run, algorithm, periodic: list, lean) -> None:
    """The reference loop (a heap of next points) over every point before ``run.E``, the
    periodic part handed to :func:`compiled_cycles` when ``lean`` (``lean.compile_lean``'s
    result) is not None."""
    S, E, base = run.S, run.E, run.base
    heap = initial_heap(run.insts.values(), S, E)
    heappop, heappush = heapq.heappop, heapq.heappush
    point = algorithm.point
    signals = run.signals
    tf = 0.0
    npts = 0

    def read(I, t):
        buf = I.b.in_buf
        for j0, j1, B, g in I.blocks:
            buf[j0:j1] = g(B.vals)
        for j, B, i in I.direct:
            buf[j] = B.vals[i]
        for j, ring in I.rings:
            buf[j] = ring.read(t)

    def step(I, t):
        b = I.b
        nt = I.next_tick(t, E)
        if I.continuous:
            st = b.step(tf, (nt - t) / base)
            tv = nt
        else:
            st = b.step(tf, I.h)
            tv = nt if I.end else t
        if st > 1:
            fail_step(I, t, st, base)
        after_step(I, t, tv, base)
        if tv > run.t_reached:
            run.t_reached = tv
        if nt < E:
            heappush(heap, (nt, I.rank, I))

    def after_point(t):
        """A signal ends the run after the point; the observers' periodic hook."""
        nonlocal npts
        if signals.signum:
            raise run.signal_stop(t)
        npts += 1
        if npts & 255 == 0:
            tr = run.t_reached / base
            for f in periodic:
                f(tr)

    def reference(until):
        """The points before ``until`` from the heap."""
        nonlocal tf
        due = []
        while heap:
            t = heap[0][0]
            if t >= until:
                break
            tf = t / base
            run.tick = t
            due.clear()
            while heap and heap[0][0] == t:
                due.append(heappop(heap)[2])
            point(due, t, read, step)
            after_point(t)

    if lean is None:
        reference(E)
        return
    reference(lean.T)
    if sorted((t, r) for t, r, _ in heap) != sorted((t, r) for t, r, _ in lean.snapshot):
        raise RuntimeError("lean loop: the heap at the periodic part is not the compiled one")
    compiled_cycles(run, lean, after_point)
    heap = lean.heap_at(lean.cycles)
    heapq.heapify(heap)
    reference(E)


def compiled_cycles(run, lean, after_point) -> None:
    """The periodic part: ``lean.cycles`` times the cycle's point functions, ``after_point(t)``
    (the reference loop's: signals, observers) after each point."""
    T, L, points, base = lean.T, lean.L, lean.points, run.base
    lean.begin()
    for c in range(lean.cycles):
        t0 = T + c * L
        for off, fn in points:
            t = t0 + off
            run.tick = t
            fn(t, t / base)
            after_point(t)
    lean.finish()


def handlers() -> dict:
    """The reference loop's handlers the fast paths call (the compiled points, the C executor's
    events): the same statuses, messages and rows."""
    return {"fail_step": fail_step, "fail_nonfinite": fail_nonfinite, "condition": condition,
            "after_step": after_step}


def run_in_c(run, algorithm, periodic: list) -> bool:
    """Every point of ``run`` through the C executor (``cexec/``) when ``run.options.executor``
    is "auto" and its planner allows (True); else False, with ``run.executor`` saying why."""
    if run.options.executor != "auto":
        return False
    cplan, reason = cexec_engine.prepare(run, algorithm)
    if cplan is None:
        run.executor = {"used": "compiled", "reason": reason}
        return False
    run.executor = {"used": "c", "points": cplan.n_points}
    cexec_engine.run(run, cplan, periodic, handlers())
    run.t_reached = run.E    # all points before stop are done; continuous instances are at stop
    return True


def after_step(I, t: int, tv: int, base: int) -> None:
    """What follows a successful step of ``I`` at point t (outputs ``I.b.vals`` valid at tick
    tv): the count, the non-finite check, publications into histories, the row, the stop
    conditions (the reference loop's ``step``, and the lean loop's after a C call stopped)."""
    I.steps += 1
    vals = I.b.vals
    s = sum(vals)
    if s - s != 0.0:
        fail_nonfinite(I, t, tv, base)
    for ring, i in I.pubs:
        ring.publish(tv, vals[i])
    row = I.row
    if row is not None:
        row(tv / base, vals)
    for cond in I.conds:
        if tv >= cond.after and cond.fn(*cond.args):
            condition(cond, tv, base)


def fail_step(I, t: int, st: int, base: int):
    b = I.b
    if b.end_at is not None:
        ended_by_fmu(I, t, base)
    raise Stop("failed", t, f"{I.name}: {b.failed_call} at t={t / base!r} s returned "
               f"{status_name(st)}", instance=I.name, fmi_status=status_name(st), call=b.failed_call)


def ended_by_fmu(I, t: int, base: int):
    """The FMU asked to end the simulation (FMI 2.0 fmi2Terminated, FMI 3.0
    terminateSimulation) after its step at t: its last row (stamped when its outputs are
    valid: ``b.end_at``, or t for start-of-step semantics), then the run ends "stopped"
    (exit code 0), as fmpy's master ends it."""
    b = I.b
    t_end = b.end_at if I.end else t / base
    if I.row is not None:
        I.row(t_end, b.vals)
    raise Stop("stopped", t, f"{I.name}: the FMU requested the end of the simulation at t={t_end!r} s",
               t=t_end, instance=I.name, call=b.failed_call)


def fail_nonfinite(I, t: int, tv: int, base: int):
    bad = [n for n, v in zip(I.out_names, I.b.vals) if not isinstance(v, str) and not math.isfinite(v)]
    raise Stop("failed", tv, f"{I.name}: non-finite output {', '.join(bad)} after the step at "
               f"t={t / base!r} s", instance=I.name, fmi_status="OK", call="non-finite output",
               variables=bad)


def condition(cond, tv: int, base: int):
    sc = cond.spec
    if cond.error is not None:   # its evaluation raised (conditions.make_condition_function)
        e = cond.error
        raise Stop("failed", tv, f"stop condition {sc.expr!r} cannot be evaluated at t={tv / base!r} s: "
                   f"{type(e).__name__}: {e}", call="stop condition",
                   condition={"index": sc.index, "expr": sc.expr, "error": f"{type(e).__name__}: {e}"})
    msg = f"stop condition {sc.expr!r} true at t={tv / base!r} s"
    if sc.message:
        msg += f": {sc.message}"
    raise Stop(sc.status, tv, msg, condition={"index": sc.index, "expr": sc.expr,
                                              "status": sc.status, "message": sc.message})

"""The planner: a run (set up, before its first point) as the C executor's plan, or why not.

:func:`make_plan` reads what the reference loop would do (``loop.py``): the points on ticks
alone (``lean.tick_points``, the periodic part found and checked as ``lean.schedule`` finds
it: a head, one cycle repeated, a tail), per point the ops the algorithm makes
(``algorithm.point`` called with recording ``read`` / ``step``), per step its step size and
output tick as the reference computes them (``(nt - t) / base`` or the instance's ``h``), and
the stop conditions compiled to the executor's stack machine (``exprs.py``).  What the
executor cannot do the same way makes it return a reason (one line) instead: the run then
takes the Python loop.
"""
from __future__ import annotations

import ctypes
import heapq

import numpy as np

from .. import lean
from ..links import AgeTap, Ring
from . import (ABI, OP_AGE, OP_COPY, OP_RING, OP_STEP, Cond, ExprOp, Functions, Instance, LinkParams, Op, Pcg64,
               Plan, Point, Pub, RingPlan)
from .exprs import NotCompilable, compile_expr

ROW_CAP = 2048            # rows per instance between two hand-overs to the recorder
MAX_POINTS = 200_000      # head + cycle + tail points of a plan (a schedule without a short period)
_EXACT = 2 ** 53


class CPlan:
    """A plan and everything it points into (kept alive with it): ``plan`` (``cx_plan``),
    ``cinsts`` (the ``cx_instance`` array), ``insts`` (the loop's ``Inst`` per index), ``rows``
    (per index: the row buffer, a float64 array (ROW_CAP, 1 + n_rec), or None), ``ring_init``
    ((ring, arrival, value) to push before the first point)."""

    __slots__ = ("plan", "cinsts", "insts", "rows", "ring_init", "keep", "n_points", "needs_gil")


def why_not(run) -> str | None:
    """Why the C executor cannot run ``run`` exactly as the reference loop, or None.
    Instances whose calls need the GIL held (pythonfmu FMUs) are driven too: the executor is
    then called with the GIL held (``engine.py``)."""
    for I in run.insts.values():
        h = I.b.c_handle()
        if h is None:
            return f"{I.name}: not an FMI instance on the all-Real scalar path (typed or array variables, " \
                   "the python backend, or a replaced step)"
        if I.row is not None and I.sink is None:
            return f"{I.name}: its rows go to several observers (no single row sink)"
        for j, ring in I.rings:
            if not isinstance(ring, (Ring, AgeTap)):
                return f"{I.name}.{I.in_names[j]}: a history the executor does not know ({type(ring).__name__})"
    if max(abs(run.E), abs(run.S), run.base) >= _EXACT:
        return "ticks beyond 2**53"
    return None


def make_plan(run, algorithm) -> CPlan | str:
    """The plan of ``run`` (after setup: instances bound, histories holding their initial
    values), or a one-line reason it cannot be run in C."""
    reason = why_not(run)
    if reason is not None:
        return reason
    insts = list(run.insts.values())
    index = {id(I.b): k for k, I in enumerate(insts)}
    rings, ring_index = [], {}
    for I in insts:
        for ring, _ in I.pubs:
            if id(ring) not in ring_index:
                ring_index[id(ring)] = len(rings)
                rings.append(ring)
    try:
        expr, conds, cond_structs = _conditions(run, insts)
    except NotCompilable as e:
        return f"a stop condition the C executor does not evaluate as Python: {e}"
    ops: list[Op] = []
    sched = _segments(run, algorithm, insts, ops, index, ring_index)
    if isinstance(sched, str):
        return sched
    head, body, tail, T, L, cycles = sched
    cp = CPlan()
    cp.insts, cp.keep, cp.n_points = insts, [], len(head) + len(body) + len(tail)
    cp.needs_gil = any(I.b.c_handle().needs_gil for I in insts)
    pubs, cond_list = _instances(cp, insts, ring_index, conds)
    cp.ring_init = [(ring_index[id(r)], float(a), int(sent), float(v)) for r in rings for a, v, sent in r.entries()]
    p = Plan()
    p.abi, p.n_inst, p.base, p.start, p.stop = ABI, len(insts), run.base, run.S, run.E
    p.T, p.L, p.cycles = T, L, cycles
    for name, items, typ in (("head", head, Point), ("cycle", body, Point), ("tail", tail, Point),
                             ("ops", ops, Op), ("pubs", pubs, Pub),
                             ("rings", [_ring_plan(r, run.base, cp.keep) for r in rings], RingPlan),
                             ("conds", cond_structs, Cond),
                             ("cond_list", cond_list, ctypes.c_int32), ("expr", expr, ExprOp)):
        arr = (typ * max(1, len(items)))(*items)
        cp.keep.append(arr)
        setattr(p, name, ctypes.addressof(arr))
        setattr(p, f"n_{name}", len(items))
    cp.plan = p
    return cp


def _segments(run, algorithm, insts, ops, index, ring_index):
    """(head, cycle, tail points, T, L, cycles) with their ops appended to ``ops``, the periodic
    part found and checked as ``lean.schedule`` finds it; or a reason (too many points)."""
    S, E, base = run.S, run.E, run.base

    def points(seq, relative_to: int = 0) -> list[Point]:
        return [_point(t, due, nexts, t - relative_to, algorithm, ops, index, ring_index, base)
                for t, due, nexts in seq]

    sched = lean.schedule(insts, S, E)
    cycles = 0
    if sched is not None:
        T, L, cycle, snapshot, max_next = sched
        cycles = (E - 1 - max_next) // L + 1 if max_next < E else 0
    if cycles > 0:
        head = points(lean.tick_points(lean.initial_heap(insts, S, E), E, T))
        body = points(((T + off, due, nexts) for off, due, nexts in cycle), T)
        heap = [(t + cycles * L, r, I) for t, r, I in snapshot]
        heapq.heapify(heap)
        tail = points(lean.tick_points(heap, E))
    else:
        T = L = 0
        body, tail, seq = [], [], []
        for pt in lean.tick_points(lean.initial_heap(insts, S, E), E):
            seq.append(pt)
            if len(seq) > MAX_POINTS:
                return f"no periodic schedule of at most {lean.MAX_CYCLE_POINTS} points per cycle"
        head = points(seq)
    n = len(head) + len(body) + len(tail)
    if n > MAX_POINTS:
        return f"a plan of {n} points (at most {MAX_POINTS})"
    return head, body, tail, T, L, cycles


def _instances(cp: CPlan, insts, ring_index: dict, conds: dict) -> tuple[list, list]:
    """``cp.cinsts`` (one cx_instance per instance, from its ``c_handle()``) and ``cp.rows`` (the
    row buffers); the plan's publications and per-instance condition list."""
    pubs, cond_list = [], []
    cinsts = (Instance * len(insts))()
    cp.rows = []
    for k, I in enumerate(insts):
        h = I.b.c_handle()
        ci = cinsts[k]
        name = I.name.encode("utf-8")
        cp.keep += [name, h]
        ci.name, ci.fmi, ci.component = name, h.fmi, h.component
        f = Functions()
        for n, addr in h.functions.items():
            setattr(f, n, addr)
        ci.f = f
        ci.n_in, ci.n_out = len(h.in_buf), len(h.out_buf)
        ci.in_vr, ci.out_vr = ctypes.addressof(h.in_vr), ctypes.addressof(h.out_vr)
        ci.in_buf, ci.out_buf = ctypes.addressof(h.in_buf), ctypes.addressof(h.out_buf)
        rows = None
        if I.row is not None:
            ci.n_rec = I.rec_n
            rows = np.zeros((ROW_CAP, 1 + I.rec_n))
            ci.rows, ci.row_cap = rows.ctypes.data, ROW_CAP
        cp.rows.append(rows)
        ci.steps = I.steps
        ci.first_pub, ci.n_pub = len(pubs), len(I.pubs)
        pubs += [Pub(ring_index[id(ring)], i) for ring, i in I.pubs]
        ci.first_cond, ci.n_cond = len(cond_list), len(I.conds)
        cond_list += [conds[id(c)] for c in I.conds]
    cp.cinsts = cinsts
    return pubs, cond_list


def _ring_plan(ring, base: int, keep: list) -> RingPlan:
    """A connection's history for linkmodel.h: its link model's parameters and state now
    (``links.Ring.c_state``: the generator's state, the model's, the fifo rule's last arrival)."""
    f = ring.c_state(base)
    p = LinkParams()
    for name, _ in LinkParams._fields_:
        if name != "trace":
            setattr(p, name, f[name])
    trace = (ctypes.c_double * max(1, len(f["trace"])))(*f["trace"])
    keep.append(trace)
    p.trace = ctypes.cast(trace, ctypes.POINTER(ctypes.c_double))
    g = Pcg64(f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])
    return RingPlan(p, g, f["tpos"], f["spike_left"], f["bad"], 0, f["last"])


def _point(t, due, nexts, tick, algorithm, ops, index, ring_index, base) -> Point:
    """The ops of the point at ``t`` appended to ``ops``; the point (``tick``: t, or its offset in
    the cycle)."""
    nt_of = {id(I): nt for I, nt in zip(due, nexts)}
    first, reach, steps = len(ops), 0, 0
    for kind, I in lean.point_ops(algorithm, t, due):
        k = index[id(I.b)]
        if kind == "read":
            for j, B, i in I.links:
                ops.append(Op(OP_COPY, k, j, index[id(B)], i, 0.0))
            for j, ring in I.rings:
                if isinstance(ring, AgeTap):
                    ops.append(Op(OP_AGE, k, j, ring_index[id(ring.ring)], 0, 0.0))
                else:
                    ops.append(Op(OP_RING, k, j, ring_index[id(ring)], 0, 0.0))
            continue
        h, dtv = lean.step_size(I, t, nt_of[id(I)], base)
        reach = dtv if not steps else max(reach, dtv)
        steps += 1
        ops.append(Op(OP_STEP, k, dtv, 0, 0, h))
    return Point(tick, first, len(ops) - first, reach, 1 if steps else 0, 0)


def _conditions(run, insts):
    """The stop conditions as (expression ops, {id(loop Cond): index}, cx_cond per index)
    (raises NotCompilable)."""
    var = {}
    for k, I in enumerate(insts):
        for v, i in I.out_index.items():
            var[(I.name, v)] = (k, i)
    expr, index, structs = [], {}, []
    for n, cond in enumerate(run.conds):
        sc = cond.spec
        code = compile_expr(sc.code, sc.refs, var)
        index[id(cond)] = n
        structs.append(Cond(cond.after, len(expr), len(code)))
        expr += [ExprOp(op, inst, idx, 0, value) for op, inst, idx, value in code]
    return expr, index, structs

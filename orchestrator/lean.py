"""The lean master loop: the schedule's periodic part compiled once per run into per-point
functions (issue 17); ``loop.master_loop`` runs it between two stretches of the reference loop.

Every communication point of a run is an integer tick, every period an integer number of
ticks, so the schedule is periodic: from some point T on, the points in ``[T + kL, T + (k+1)L)``
(L the least common multiple of the periods) are those of ``[T, T + L)`` shifted by kL, with
the same due instances, the same continuous step lengths and the same algorithm order.
:func:`compile_lean` finds T by running the reference loop's scheduling (``Inst.next_tick``,
the same heap ordering) on ticks alone, without stepping anything, and checks the periodicity
instead of assuming it: the heap at T + L must be the heap at T shifted by L.  For one cycle it
records what the algorithm does at each point (``algorithm.point`` called with recording
``read`` / ``step``), and writes one Python function per point of the cycle with every read
and step of that point inline and every branch of the reference loop resolved: no heap, no
per-instance continuous/discrete test, no loop over empty publication or condition lists,
constants (step size, output-time offset, input slices) bound as names.  What it does per
instance is the reference ``step`` of ``loop.py``, in the same order: the backend's step, the
status check, the step count, the non-finite check, publications into histories, the row to
the recorder (for a ``results.RowStore`` of an instance with a C double output buffer: its
time and the buffer's bytes appended inline, the reference loop's ``row(t, vals)`` without the
call), the stop conditions.  The one difference: ``run.t_reached`` is updated once per
point (after its last step) rather than per step; nothing reads it inside a point.

With the C step helper (``backends/cstep.py``; ``RunOptions.c_step``), each run of a point's ops that
the helper can do (fmi2 instances on the all-Real path: input copies from such instances,
SetReal, DoStep, GetReal, statuses, the non-finite check) is one ``qs_run`` call, and the
Python lines after it are each step's count, ``vals``, row and stop conditions (``_segments``
says where a run must end: after a step with publications or stop conditions, at a change of
GIL kind, at an op the helper cannot do).  A call that stops early goes to ``c_slow``: the
Python part of the steps before, then the reference handler of the failed call or the
reference non-finite check, and the rest of the run of ops if that check passes.
Instances nothing in Python reads during the points keep no ``vals`` list (``_lazy``,
``Lean.finish``).

``RunOptions(executor="reference")`` runs the reference loop alone (the tests compare the two
on every kind of schedule; ``c_step=False`` or the helper unavailable keeps the points in Python).  A cycle of more than ``MAX_CYCLE_POINTS`` points, or a run shorter
than its periodic part, runs the reference loop alone.
"""
from __future__ import annotations

import ctypes
import heapq
import math

from .backends import cstep

MAX_CYCLE_POINTS = 4096


class Lean:
    """The compiled periodic part: from tick ``T``, ``cycles`` repetitions of ``points``
    ((offset, function) per point of one cycle of length ``L``); ``heap_at(k)`` is the
    reference loop's heap after k cycles; ``lazy``: the fmi2 instances whose ``vals`` the
    compiled points do not keep (nothing in Python reads them there): ``finish`` sets them."""

    __slots__ = ("T", "L", "cycles", "points", "snapshot", "lazy", "base", "row_ticks")

    def begin(self) -> None:
        """Before the first compiled point: the recorder's stores whose rows the points append
        without their time (``_row_store``) are told those times (``RowStore.implicit``:
        ``row_ticks``, each store's row ticks within a cycle, in order)."""
        for store, offsets in self.row_ticks:
            store.implicit(self.T, self.L, offsets, self.base)

    def finish(self) -> None:
        """After the last compiled point: every instance's ``vals`` its outputs (the reference
        loop reads them on); the stores' rows have their times again."""
        for b in self.lazy:
            b.vals = b.out_buf[:]
        for store, _ in self.row_ticks:
            store.end_implicit()

    def heap_at(self, k: int) -> list:
        d = k * self.L
        return [(t + d, r, I) for t, r, I in self.snapshot]


def initial_heap(insts, S: int, E: int) -> list:
    """The reference loop's heap before the first point: (first tick, rank, instance)."""
    heap = []
    for I in insts:
        first = S if I.continuous else S + I.spec.phase_ticks
        if first < E:
            heap.append((first, I.rank, I))
    heapq.heapify(heap)
    return heap


def _cycle_length(insts) -> int:
    L = 1
    for I in insts:
        pers = [I.period] if not I.continuous else [p for _, p in I.sources]
        for p in pers:
            if p:
                L = L * p // math.gcd(L, p)
    return L


def _periodic_from(insts, S: int) -> int:
    """A tick from which the schedule is periodic (checked by compile_lean, not assumed):
    after every instance's first point and every continuous grid's first source point."""
    A = S
    for I in insts:
        if not I.continuous:
            A = max(A, S + I.spec.phase_ticks)
        for ph, _ in I.sources:
            A = max(A, ph)
    return A


def _key(heap) -> list:
    return sorted((t, r) for t, r, _ in heap)


def tick_points(heap: list, E: int, until: int | None = None):
    """The reference loop's points on ticks alone, from ``heap`` (a heap of (tick, rank,
    instance), advanced in place) up to ``until`` (exclusive; None: stop): (tick, due
    instances in pop order, the next tick of each) per point."""
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        t = heap[0][0]
        if until is not None and t >= until:
            return
        due = []
        while heap and heap[0][0] == t:
            due.append(pop(heap)[2])
        nexts = []
        for I in due:
            nt = I.next_tick(t, E)
            nexts.append(nt)
            if nt < E:
                push(heap, (nt, I.rank, I))
        yield t, tuple(due), tuple(nexts)


def _schedule(insts, S: int, E: int):
    """The schedule's periodic part on ticks alone: (T, L, cycle, snapshot, max_next) or None;
    cycle: (offset, due instances in pop order, next tick of each) per point of [T, T + L)."""
    L = _cycle_length(insts)
    heap = initial_heap(insts, S, E)
    for _ in tick_points(heap, E, _periodic_from(insts, S)):
        pass
    if not heap:
        return None
    T, snapshot = heap[0][0], list(heap)
    cycle, max_next = [], 0
    for t, due, nexts in tick_points(heap, E, T + L):
        cycle.append((t - T, due, nexts))
        max_next = max(max_next, *nexts)
        if len(cycle) > MAX_CYCLE_POINTS:
            return None
    if not heap or _key(heap) != [(t + L, r) for t, r in _key(snapshot)]:
        return None            # the run ends before one whole cycle, or it is not periodic
    return T, L, cycle, snapshot, max_next


def compile_lean(run, algorithm, names: dict) -> Lean | None:
    """The compiled periodic part of ``run``'s schedule, or None (reference loop only).
    ``names``: the helpers of ``loop.py`` (fail_step, fail_nonfinite, condition, after_step)."""
    insts = list(run.insts.values())
    S, E, base = run.S, run.E, run.base
    sched = _schedule(insts, S, E)
    if sched is None:
        return None
    T, L, cycle, snapshot, max_next = sched
    cycles = (E - 1 - max_next) // L + 1 if max_next < E else 0
    if cycles <= 0:
        return None
    idx = {I.name: k for k, I in enumerate(insts)}
    # DT: the points' time as the C helper's argument (one c_double, its value set per point)
    env = {"base": base, "run": run, "c_slow": c_slow, "DT": ctypes.c_double(), **names}
    for k, I in enumerate(insts):
        env[f"I{k}"] = I
        env[f"b{k}"] = I.b
        env[f"step{k}"] = I.b.step
    lean = Lean()
    lean.T, lean.L, lean.cycles, lean.snapshot = T, L, cycles, snapshot
    lean.points = []
    c_points = run.options.c_step and cstep.library() is not None
    lean.lazy = _lazy(insts, c_points)
    lean.base = base
    row_ticks: dict = {}        # instance name -> (store, its rows' tick offsets in a cycle)
    for n, (off, due, nexts) in enumerate(cycle):
        t = T + off
        ops = []
        algorithm.point(list(due), t, lambda I, t: ops.append(("read", I)), lambda I, t: ops.append(("step", I)))
        nt_of = {I.name: nt for I, nt in zip(due, nexts)}
        lines = ["def point(t, tf):"]
        dtv_max = None
        hd = {}
        for op, I in ops:
            if op == "step":
                nt = nt_of[I.name]
                h = (nt - t) / base if I.continuous else I.h
                dtv = (nt - t) if I.continuous else (I.period if I.end else 0)
                dtv_max = dtv if dtv_max is None else max(dtv_max, dtv)
                hd[I.name] = (h, dtv)
        for op, I in ops:
            if op == "step" and _row_store(I) is not None:
                row_ticks.setdefault(I.name, (_row_store(I), []))[1].append(off + hd[I.name][1])
        segs = _segments(ops) if c_points else [("py", ops)]
        if any(kind == "c" for kind, _ in segs):
            lines.append("    dtf = DT")
            lines.append("    dtf.value = tf")
        for m, seg in enumerate(segs):
            if seg[0] == "c":
                lines += _c_lines(seg[1], idx, env, hd, f"{n}_{m}", base, names, lean.lazy)
                continue
            for op, I in seg[1]:
                k = idx[I.name]
                if op == "read":
                    lines += _read_lines(I, k, env)
                else:
                    lines += _step_lines(I, k, env, *hd[I.name], f"{n}_{k}")
        if dtv_max is not None:
            lines += [f"    tr = t + {dtv_max}", "    if tr > run.t_reached:", "        run.t_reached = tr"]
        lines.append("    return None")
        ns = dict(env)
        exec(compile("\n".join(lines), f"<lean point {n}>", "exec"), ns)   # noqa: S102 - our own text
        lean.points.append((off, ns["point"]))
    lean.row_ticks = list(row_ticks.values())
    return lean


def _c_able(I, op: str) -> bool:
    """Whether the C helper can do this op: an fmi2 instance on the raw all-Real path
    (``b.step_op()``), and for a read every zero-delay source such an instance too (histories are
    read in Python, before the op's segment)."""
    if not _c_own(I.b):
        return False
    return op == "step" or all(_c_own(B) for _, B, _ in I.links)


def _c_own(b) -> bool:
    """``b`` has a C helper op (None if its ``step`` was replaced after configure: a wrapper,
    a test hook must run, so its instance keeps its Python lines)."""
    return b.step_op() is not None


def _segments(ops: list) -> list:
    """The point's ops as ("c", ops) runs for one qs_run call each and ("py", ops) runs.  A C
    run ends after a step whose instance publishes into histories or has stop conditions
    (Python must run those before any later op), and where the GIL kind changes."""
    segs, cur, gil = [], None, None
    for op, I in ops:
        if not _c_able(I, op):
            cur = None
            if segs and segs[-1][0] == "py":
                segs[-1][1].append((op, I))
            else:
                segs.append(("py", [(op, I)]))
            continue
        if cur is None or I.b.keep_gil != gil:
            cur, gil = [], I.b.keep_gil
            segs.append(("c", cur))
        cur.append((op, I))
        if op == "step" and (I.pubs or I.conds):
            cur = None
    return segs


class CSegment:
    """One qs_run call of a point: the plan, and per op the instance, step size and output-time
    offset of its step (None for a read alone)."""

    __slots__ = ("plan", "items", "run", "base", "names")


def _lazy(insts, c_points: bool) -> list:
    """The fmi2 instances (C helper) whose ``vals`` nothing in Python reads during the compiled
    points, so the fast path leaves them out (the C helper copies from the outputs buffer,
    stop conditions read it through ``Outputs``, the recorder's RowStore appends its bytes):
    no row but an inline one (``_row_store``), no publications of their own, every
    instance reading them reads in C, and every stop condition reading them belongs to C
    instances only (a Python step evaluates its conditions on the backends' ``vals``)."""
    if not c_points:
        return []
    read = set()
    for I in insts:
        if not _c_able(I, "read"):
            read.update(id(B) for _, B, _ in I.links)
        for cond in I.conds:
            if not all(_c_able(J, "step") for J in insts if any(J.b is b for b in cond.args)):
                read.update(id(b) for b in cond.args)
    return [I.b for I in insts if _c_able(I, "step") and (I.row is None or _row_store(I) is not None)
            and not I.pubs and id(I.b) not in read]


class Outputs:
    """What a stop condition reads of a C-helper instance in the compiled points: ``vals``
    its outputs buffer (the values its ``vals`` list would hold)."""

    __slots__ = ("vals",)

    def __init__(self, b):
        self.vals = b.out_buf


def _c_lines(seg: list, idx: dict, env: dict, hd: dict, tag: str, base: int, names: dict,
             lazy: list) -> list[str]:
    """A run of C-able ops: histories read in Python, then one qs_run call; its fast path
    (every op ran through) does each step's Python part (``_post_lines``), its slow path
    ``c_slow`` (a failed call, a non-finite output)."""
    ops, items, keep, out = [], [], [], []
    pending = None            # (instance, copies) of a read not yet attached to an op
    for op, I in seg:
        b = I.b
        if op == "read":
            for m, (j, ring) in enumerate(I.rings):
                k = idx[I.name]
                env[f"rr{k}_{m}"], env[f"buf{k}"] = ring.read, b.in_buf
                out.append(f"    buf{k}[{j}] = rr{k}_{m}(t)")
            if pending is not None:
                ops.append(_copy_op(*pending, keep))
                items.append(None)
            pending = (I, I.links) if I.links else None
            continue
        h, dtv = hd[I.name]
        o = cstep.make_op(b, h)
        if pending is not None and pending[0] is I:
            cstep.copies(o, pending[1], keep)
            pending = None
        elif pending is not None:
            ops.append(_copy_op(*pending, keep))
            items.append(None)
            pending = None
        ops.append(o)
        items.append((I, h, dtv))
    if pending is not None:
        ops.append(_copy_op(*pending, keep))
        items.append(None)
    S = CSegment()
    S.plan, S.items, S.base, S.names = cstep.Plan(ops, keep), items, base, names
    S.run = cstep.prototypes(cstep.library(), seg[0][1].b.keep_gil)[0]
    env[f"S{tag}"], env[f"Q{tag}"], env[f"P{tag}"], env[f"R{tag}"] = S, S.run, S.plan.ops, S.plan.res
    n = S.plan.n
    out.append(f"    r = Q{tag}(P{tag}, 0, {n}, dtf, R{tag})")
    out.append(f"    if r != {n}:")
    out.append(f"        c_slow(S{tag}, r, t, tf, dtf)")
    out.append("    else:")
    for it in items:
        if it is not None:
            I, _, dtv = it
            out += _post_lines(I, idx[I.name], env, dtv, "        ", any(I.b is b for b in lazy))
    if out[-1] == "    else:":
        out.append("        pass")
    return out


def _copy_op(I, links, keep) -> "cstep.Op":
    o = cstep.make_op(I.b)
    o.do_step = 0
    cstep.copies(o, links, keep)
    return o


def _post_lines(I, k: int, env: dict, dtv: int, ind: str, lazy: bool) -> list[str]:
    """What the reference ``step`` does after a step that the C helper made and checked (the
    statuses, the outputs' finiteness): the count, the outputs as the instance's ``vals``
    (unless ``lazy``: ``Lean.finish``), publications, the row, the stop conditions."""
    env[f"I{k}"], env[f"b{k}"], env[f"out{k}"] = I, I.b, I.b.out_buf
    out = [f"{ind}I{k}.steps += 1"]
    if not lazy:
        out.append(f"{ind}vals = b{k}.vals = out{k}[:]")
    if I.pubs or I.conds or (I.row is not None and _row_store(I) is None):
        out.append(f"{ind}tv = t + {dtv}")
    return out + _tail_lines(I, k, env, ind, outputs=True)


def c_slow(S, r: int, t: int, tf: float, dtf) -> None:
    """A qs_run call stopped at op ``r``: the Python part of the steps before it, then the
    reference path's answer: a failed call (the instance's own handler, then ``fail_step``),
    or outputs the C check flagged (the reference check decides; if they pass, the rest of
    the segment runs on)."""
    plan, items, done = S.plan, S.items, 0
    while True:
        for it in items[done:r]:
            if it is not None:
                _post(S, *it, t)
        if r == plan.n:
            return
        I, h, dtv = items[r]
        code, st = plan.res[0], plan.res[1]
        if code != cstep.NONFINITE:
            S.names["fail_step"](I, t, I.b.c_failed(code, st, tf, h), S.base)
        _post(S, I, h, dtv, t)     # the reference check decides
        done = r + 1
        r = S.run(plan.ops, done, plan.n, dtf, plan.res) if done < plan.n else plan.n


def _post(S, I, h, dtv, t) -> None:
    """The instance's outputs as its ``vals`` (and those of the C-helper instances its stop
    conditions read: a lazy one's may be old), then the reference loop's ``after_step``."""
    I.b.vals = I.b.out_buf[:]
    for cond in I.conds:
        for b in cond.args:
            if b.step_op() is not None:
                b.vals = b.out_buf[:]
    S.names["after_step"](I, t, t + dtv, S.base)


def _read_lines(I, k: int, env: dict) -> list[str]:
    """``loop.master_loop``'s ``read``: slice copies, direct copies, histories."""
    if not (I.blocks or I.direct or I.rings):
        return []
    env[f"buf{k}"] = I.b.in_buf
    out = []
    for m, (j0, j1, B, g) in enumerate(I.blocks):
        env[f"g{k}_{m}"], env[f"B{k}_{m}"] = g, B
        out.append(f"    buf{k}[{j0}:{j1}] = g{k}_{m}(B{k}_{m}.vals)")
    for m, (j, B, i) in enumerate(I.direct):
        env[f"D{k}_{m}"] = B
        out.append(f"    buf{k}[{j}] = D{k}_{m}.vals[{i}]")
    for m, (j, ring) in enumerate(I.rings):
        env[f"rr{k}_{m}"] = ring.read
        out.append(f"    buf{k}[{j}] = rr{k}_{m}(t)")
    return out


def _step_lines(I, k: int, env: dict, h: float, dtv: int, tag: str) -> list[str]:
    """``loop.master_loop``'s ``step`` for one instance at one point of the cycle, in its order."""
    env[f"H{tag}"] = h
    out = [f"    st = step{k}(tf, H{tag})",
           f"    if st > 1:",
           f"        fail_step(I{k}, t, st, base)",
           f"    I{k}.steps += 1",
           f"    vals = b{k}.vals",
           f"    s = sum(vals)",
           f"    tv = t + {dtv}",
           f"    if s - s != 0.0:",
           f"        fail_nonfinite(I{k}, t, tv, base)"]
    return out + _tail_lines(I, k, env, "    ")


def _row_store(I):
    """The recorder's row sink of ``I`` when its row is written inline from the backend's output
    buffer (no ``vals`` list needed), else None."""
    store = I.sink
    if store is not None and store.floats and I.b.out_buf is not None:
        return store
    return None


def _tail_lines(I, k: int, env: dict, ind: str, outputs: bool = False) -> list[str]:
    """Publications, the row, the stop conditions of one step (``vals``, ``tv`` bound);
    ``outputs``: the conditions read C-helper instances through ``Outputs``."""
    out = []
    for m, (ring, i) in enumerate(I.pubs):
        env[f"pub{k}_{m}"] = ring.publish
        out.append(f"{ind}pub{k}_{m}(tv, vals[{i}])")
    if I.row is not None:
        store = _row_store(I)
        if store is not None:
            # the recorder's row inline: the bytes of the output buffer appended (its time is
            # the store's: Lean.begin)
            env[f"rb{k}"], env[f"rv{k}"] = store.append_bytes, store.view(I.b.out_buf)
            out.append(f"{ind}rb{k}(rv{k})")
        else:
            env[f"row{k}"] = I.row
            out.append(f"{ind}row{k}(tv / base, vals)")
    for m, cond in enumerate(I.conds):
        env[f"C{k}_{m}"], env[f"F{k}_{m}"] = cond, cond.fn
        args = []
        for a, B in enumerate(cond.args):
            env[f"X{k}_{m}_{a}"] = Outputs(B) if outputs and B.step_op() is not None else B
            args.append(f"X{k}_{m}_{a}")
        out.append(f"{ind}if tv >= {cond.after} and F{k}_{m}({', '.join(args)}):")
        out.append(f"{ind}    condition(C{k}_{m}, tv, base)")
    return out

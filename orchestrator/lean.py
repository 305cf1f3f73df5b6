"""The lean master loop: the schedule's periodic part compiled once per run into per-point
functions; ``loop.master_loop`` runs it between two stretches of the reference loop.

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

The C executor (``cexec/``) runs the whole schedule in C where its planner allows; these
compiled points are the Python fast path for the runs it leaves (typed instances, the python
backend, a stop condition it does not compile), and ``tick_points`` / ``schedule`` /
``point_ops`` / ``step_size`` are the schedule both read.

``RunOptions(executor="reference")`` runs the reference loop alone (the tests compare the two
on every kind of schedule).  A cycle of more than ``MAX_CYCLE_POINTS`` points, or a run
shorter than its periodic part, runs the reference loop alone.
"""
from __future__ import annotations

import heapq
import math

MAX_CYCLE_POINTS = 4096


class Lean:
    """The compiled periodic part: from tick ``T``, ``cycles`` repetitions of ``points``
    ((offset, function) per point of one cycle of length ``L``); ``heap_at(k)`` is the
    reference loop's heap after k cycles."""

    __slots__ = ("T", "L", "cycles", "points", "snapshot", "base", "row_ticks")

    def begin(self) -> None:
        """Before the first compiled point: the recorder's stores whose rows the points append
        without their time (``_row_store``) are told those times (``RowStore.implicit``:
        ``row_ticks``, each store's row ticks within a cycle, in order)."""
        for store, offsets in self.row_ticks:
            store.implicit(self.T, self.L, offsets, self.base)

    def finish(self) -> None:
        """After the last compiled point: the stores' rows have their times again."""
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


def schedule(insts, S: int, E: int):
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


def step_size(I, t: int, nt: int, base: int) -> tuple[float, int]:
    """(the step size, the outputs' tick offset) of ``I``'s step from point t to nt, as the
    reference loop's ``step`` computes them."""
    if I.continuous:
        return (nt - t) / base, nt - t
    return I.h, (I.period if I.end else 0)


def point_ops(algorithm, t: int, due) -> list:
    """What ``algorithm.point`` does at point t: ("read" | "step", instance) in its order."""
    ops = []
    algorithm.point(list(due), t, lambda I, t: ops.append(("read", I)), lambda I, t: ops.append(("step", I)))
    return ops


def compile_lean(run, algorithm, names: dict) -> Lean | None:
    """The compiled periodic part of ``run``'s schedule, or None (reference loop only).
    ``names``: the helpers of ``loop.py`` (fail_step, fail_nonfinite, condition, after_step)."""
    insts = list(run.insts.values())
    S, E, base = run.S, run.E, run.base
    sched = schedule(insts, S, E)
    if sched is None:
        return None
    T, L, cycle, snapshot, max_next = sched
    cycles = (E - 1 - max_next) // L + 1 if max_next < E else 0
    if cycles <= 0:
        return None
    idx = {I.name: k for k, I in enumerate(insts)}
    env = {"base": base, "run": run, **names}
    for k, I in enumerate(insts):
        env[f"I{k}"] = I
        env[f"b{k}"] = I.b
        env[f"step{k}"] = I.b.step
    lean = Lean()
    lean.T, lean.L, lean.cycles, lean.snapshot = T, L, cycles, snapshot
    lean.points = []
    lean.base = base
    row_ticks: dict = {}        # instance name -> (store, its rows' tick offsets in a cycle)
    for n, (off, due, nexts) in enumerate(cycle):
        t = T + off
        ops = point_ops(algorithm, t, due)
        nt_of = {I.name: nt for I, nt in zip(due, nexts)}
        lines = ["def point(t, tf):"]
        hd = {I.name: step_size(I, t, nt_of[I.name], base) for op, I in ops if op == "step"}
        for op, I in ops:
            if op == "step" and _row_store(I) is not None:
                row_ticks.setdefault(I.name, (_row_store(I), []))[1].append(off + hd[I.name][1])
            k = idx[I.name]
            if op == "read":
                lines += _read_lines(I, k, env)
            else:
                lines += _step_lines(I, k, env, *hd[I.name], f"{n}_{k}")
        if hd:
            lines += [f"    tr = t + {max(d for _, d in hd.values())}", "    if tr > run.t_reached",
                      "        run.t_reached = tr"]
            lines[-2] += ":"
        lines.append("    return None")
        ns = dict(env)
        exec(compile("\n".join(lines), f"<lean point {n}>", "exec"), ns)   # noqa: S102 - our own text
        lean.points.append((off, ns["point"]))
    lean.row_ticks = list(row_ticks.values())
    return lean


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


def _tail_lines(I, k: int, env: dict, ind: str) -> list[str]:
    """Publications, the row, the stop conditions of one step (``vals``, ``tv`` bound)."""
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
            env[f"X{k}_{m}_{a}"] = B
            args.append(f"X{k}_{m}_{a}")
        out.append(f"{ind}if tv >= {cond.after} and F{k}_{m}({', '.join(args)}):")
        out.append(f"{ind}    condition(C{k}_{m}, tv, base)")
    return out

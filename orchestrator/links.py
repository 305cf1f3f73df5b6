"""How a value travels along a connection at run time: a direct copy, or a history.

A zero-delay connection between instances whose order at a point the algorithm fixes is a
direct copy of the producer's current output (``direct_blocks`` groups them into slice
copies); any other (a delay, jitter, or two continuous instances under Gauss-Seidel) goes
through a :class:`Ring`: the values published with their arrival ticks (a link model,
``linkmodel.py``, draws them), read by the consumer and by an ``age_to`` input (:class:`AgeTap`).
"""
from __future__ import annotations

import operator
from collections import deque

NEG_INF = float("-inf")


class Ring:
    """Per-connection history of (arrival tick, value, send tick), arrivals increasing.

    ``model`` (``linkmodel.Arrivals``, or None for a fixed delay) gives each sample's arrival
    (None: lost, the consumer keeps what it holds).  ``fifo``: an arrival earlier than the
    previous one waits for it (head-of-line blocking); otherwise (``order = "latest"``) a
    sample arriving at or after a newer one is dropped when the newer one is queued.  The
    first entry is the value the consumer holds (``init``: the producer's value after
    initialization, arrived at -inf)."""

    __slots__ = ("q", "d", "model", "arrival", "fifo", "last")

    def __init__(self, delay_ticks: int, model=None, fifo: bool = True):
        self.q = deque()
        self.d = delay_ticks
        self.model = model
        self.arrival = model.arrival if model is not None else None
        self.fifo = fifo
        self.last = NEG_INF

    def init(self, value, tick: int) -> None:
        self.q.append((NEG_INF, value, tick))

    def publish(self, tick: int, value: float) -> None:
        arrival = self.arrival
        if arrival is None:
            self.q.append((tick + self.d, value, tick))
            return
        a = arrival(tick)
        if a is None:
            return
        q = self.q
        if self.fifo:
            if a < self.last:
                a = self.last
            self.last = a
        else:
            while len(q) > 1 and q[-1][0] >= a:
                q.pop()
        q.append((a, value, tick))

    def entries(self) -> list[tuple]:
        """The queue as (arrival tick, value, send tick), the held value first."""
        return list(self.q)

    def c_state(self, base: int) -> dict:
        """What the C twin needs to carry this connection on from now (a C executor taking
        over mid-run): ``linkmodel.c_state`` (the ``lm_params`` fields, the generator's state,
        the model's), ``last`` (the fifo rule's previous arrival), ``order`` and ``entries``."""
        from .linkmodel import c_state
        f = c_state(self.model, self.d, base)
        f.update(order=1 if self.fifo else 0, last=self.last, entries=self.entries())
        return f

    def read(self, tick: int) -> float:
        q = self.q
        while len(q) > 1 and q[1][0] <= tick:
            q.popleft()
        return q[0][1]

    def sent(self, tick: int) -> int:
        """The send tick of the value held at ``tick``."""
        q = self.q
        while len(q) > 1 and q[1][0] <= tick:
            q.popleft()
        return q[0][2]


class AgeTap:
    """``age_to``: the age (s) at a read of the value a connection's consumer holds."""

    __slots__ = ("ring", "base")

    def __init__(self, ring: Ring, base: int):
        self.ring, self.base = ring, base

    def read(self, tick: int) -> float:
        return (tick - self.ring.sent(tick)) / self.base


def direct_blocks(direct):
    """Split zero-delay inputs into blocks copied with one slice assignment
    (consecutive inputs j0..j1-1 from one producer, read with an itemgetter: a grouped
    connection's variables) and the remaining single copies.  Same values, same
    destination: only fewer Python-level iterations per step."""
    blocks, single, run = [], [], []

    def close():
        if len(run) > 1:
            blocks.append((run[0][0], run[-1][0] + 1, run[0][1], operator.itemgetter(*(i for _, _, i in run))))
        else:
            single.extend(run)
        run.clear()

    for j, B, i in sorted(direct, key=lambda x: x[0]):
        if run and (B is not run[-1][1] or j != run[-1][0] + 1):
            close()
        run.append((j, B, i))
    close()
    return single, blocks

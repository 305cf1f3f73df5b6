"""How a value travels along a connection at run time: a direct copy, or a history.

A zero-delay connection between instances whose order at a point the algorithm fixes is a
direct copy of the producer's current output (``direct_blocks`` groups them into slice
copies); any other (a delay, jitter, or two continuous instances under Gauss-Seidel) goes
through a :class:`Ring`: the values published with their arrival ticks.
"""
from __future__ import annotations

import operator
from collections import deque

NEG_INF = float("-inf")
DRAW_BLOCK = 1024     # jitter draws made at a time (the C executor asks for the same blocks)


class Ring:
    """Per-connection history of (arrival tick, value), arrivals non-decreasing."""

    __slots__ = ("q", "d", "jit", "rng", "buf", "k", "last")

    def __init__(self, delay_ticks: int, jitter_ticks: float, rng):
        self.q = deque()
        self.d = delay_ticks
        self.jit = jitter_ticks
        self.rng = rng
        self.buf = None
        self.k = 0
        self.last = NEG_INF

    def publish(self, tick: int, value: float) -> None:
        a = tick + self.d
        if self.jit:
            k = self.k
            if self.buf is None or k >= DRAW_BLOCK:
                self.buf = (self.rng.random(DRAW_BLOCK) * self.jit).tolist()
                k = 0
            a = a + self.buf[k]
            self.k = k + 1
            if a < self.last:
                a = self.last
        self.last = a
        self.q.append((a, value))

    def read(self, tick: int) -> float:
        q = self.q
        while len(q) > 1 and q[1][0] <= tick:
            q.popleft()
        return q[0][1]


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

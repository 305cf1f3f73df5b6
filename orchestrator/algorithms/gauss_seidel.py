"""Gauss-Seidel (the default): at a point, each due instance reads its inputs right before
its own step, so a discrete consumer sees the outputs its producers computed at this point
(dataflow order; an algebraic loop of direct-feedthrough instances cannot be ordered)."""
from __future__ import annotations

from ..dataflow import dataflow_order
from .base import register


class GaussSeidel:
    name = "gauss-seidel"
    loop_fix = ("add a delay > 0 on one connection of the loop, make one of its instances "
                "continuous, or use algorithm = \"jacobi\"")
    ssp_note = ("algorithm gauss-seidel (a fixed-step master gives every instance the "
                "values of the previous step, i.e. jacobi)")

    def order(self, scen) -> list[str]:
        return dataflow_order(scen)

    def history_link(self, producer_end: bool, consumer_end: bool) -> bool:
        # two end-of-step instances (continuous or standard semantics) step one after the
        # other at a point: the consumer must read the value the producer had at the point,
        # not the one after its step
        return producer_end and consumer_end

    def point(self, due, t, read, step) -> None:
        for I in due:
            read(I, t)
            step(I, t)


GAUSS_SEIDEL = register(GaussSeidel())

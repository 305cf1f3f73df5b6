"""Jacobi: at a point every due instance reads its inputs first, then all step; a consumer
sees its producers' outputs of the previous point (no algebraic loops; what a fixed-step
SSP master such as libcosim does)."""
from __future__ import annotations

from ..dataflow import dataflow_order
from .base import register


class Jacobi:
    name = "jacobi"
    loop_fix = ""
    ssp_note = None

    def order(self, scen) -> list[str]:
        # every instance reads the previous point's values: a loop does not matter
        try:
            return dataflow_order(scen)
        except ValueError:
            return [n for n, i in scen.instances.items() if not i.end_of_step]

    def history_link(self, producer_end: bool, consumer_end: bool) -> bool:
        return False

    def point(self, due, t, read, step) -> None:
        for I in due:
            read(I, t)
        for I in due:
            step(I, t)


JACOBI = register(Jacobi())

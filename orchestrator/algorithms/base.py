"""The scheduling-algorithm contract and its registry.

At each communication point the master loop (``orchestrator/loop.py``) collects the due
instances (start-of-step discrete ones in dataflow order, then those with outputs at the end of
the step: standard semantics and continuous) and hands them to the
scenario's algorithm, which decides when each instance reads its inputs relative to the
steps of the others.  An algorithm is one object with:

* ``name``: the value of ``algorithm = "..."`` in a scenario;
* ``order(scen) -> list[str]``: the order of the discrete instances at a point (called
  once while loading; raise ``ValueError`` with a one-line reason, e.g. an algebraic loop,
  if the scenario cannot be run so; the loader reports it as a problem with ``loop_fix``);
* ``history_link(producer_end, consumer_end) -> bool`` (each: outputs valid at the end of
  the step, i.e. continuous or standard step semantics, ``stepsemantics.py``): whether a zero-delay
  connection must go through a value history (the value published at the point, not the
  producer's current output) instead of a direct copy (called once per connection while
  planning);
* ``point(due, t, read, step) -> None``: one communication point; ``read(I, t)`` copies
  instance I's inputs, ``step(I, t)`` steps it (and records, publishes, checks stop
  conditions).  Every due instance is read and stepped exactly once, in an order that
  depends on ``due`` alone (not on ``t`` or on values): the lean loop (``lean.py``) calls it
  once per point of the schedule's cycle with recording ``read`` / ``step`` and replays
  what it did;
* ``ssp_note``: None if a fixed-step SSP master (every instance reads the previous step's
  values) runs the scenario the same way, else the note ``write_ssp`` adds about it.

Register a new algorithm with :func:`register` in its own module and import that module in
``algorithms/__init__.py`` (see orchestrator/README, "How to add things").
"""
from __future__ import annotations

from typing import Callable, Protocol


class Algorithm(Protocol):
    name: str
    loop_fix: str
    ssp_note: str | None

    def order(self, scen) -> list[str]: ...

    def history_link(self, producer_end: bool, consumer_end: bool) -> bool: ...

    def point(self, due: list, t: int, read: Callable, step: Callable) -> None: ...


REGISTRY: dict[str, Algorithm] = {}


def register(algorithm: Algorithm) -> Algorithm:
    """Add an algorithm under its name (names are unique)."""
    if algorithm.name in REGISTRY:
        raise ValueError(f"algorithm {algorithm.name!r} is registered twice")
    REGISTRY[algorithm.name] = algorithm
    return algorithm

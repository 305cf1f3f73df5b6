"""Observers of the master loop: recording and progress, kept out of the loop's code.

An observer has three hooks (``Observer``):

* ``register(name, names, units) -> row | None``: once per instance before the first
  point; ``names`` are the variables recorded for it (the first ``len(names)`` of the
  instance's outputs).  A callable ``row(t, values)`` returned here is called after every
  step of that instance with the time of its outputs (float, s) and the list of its
  output values (the backend's fresh list; the first ``len(names)`` are the recorded ones);
  it is the only per-step call, so it must be cheap;
* ``periodic(t)``: about every 256 communication points, with the simulated time reached;
* ``close(t)``: once at the end of the run (every exit path); ``t`` is the time reached
  when the loop finished normally, else None.

:class:`CsvRecorder` streams one CSV per recorded instance (``results.CsvWriter``); another
recorder (a binary buffer written at the end, say) only has to keep this contract and the
file layout ``load_run`` reads.  :class:`ProgressObserver` draws the progress bar.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Protocol

from .results import CsvWriter


class Observer(Protocol):
    def register(self, name: str, names: list[str], units: list[str | None]) -> Callable | None: ...

    def periodic(self, t: float) -> None: ...

    def close(self, t: float | None) -> None: ...


class CsvRecorder:
    """``<instance>.csv`` per recorded instance: rows kept in memory and written as text
    in batches (every ``periodic`` call, about 256 points), flushed to disk about once per
    wall second, everything written on ``close``."""

    def __init__(self, out_dir: Path, flush_interval: float = 1.0):
        self.out_dir = Path(out_dir)
        self.writers: dict[str, CsvWriter] = {}
        self.flush_interval = flush_interval
        self._last_flush = time.perf_counter()

    def register(self, name, names, units):
        if not names:
            return None
        w = CsvWriter(self.out_dir / f"{name}.csv", list(names), units)
        self.writers[name] = w
        return w.write

    def rows(self, name: str) -> int:
        w = self.writers.get(name)
        return w.rows if w is not None else 0

    def periodic(self, t):
        now = time.perf_counter()
        flush = now - self._last_flush > self.flush_interval
        for w in self.writers.values():
            w.flush() if flush else w.drain()
        if flush:
            self._last_flush = now

    def close(self, t):
        for w in self.writers.values():
            try:
                w.close()
            except Exception:  # noqa: BLE001 - close the others
                pass


class ProgressObserver:
    """The progress bar (``progress.ProgressBar``) on a stream (default stderr)."""

    def __init__(self, start: float, stop: float, stream=None, label: str = ""):
        from .progress import ProgressBar

        self.bar = ProgressBar(start, stop, stream=stream, label=label)

    def register(self, name, names, units):
        return None

    def periodic(self, t):
        self.bar.update(t)

    def close(self, t):
        if t is not None:
            self.bar.close(t)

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
file layout ``load_run`` reads.  :class:`MemoryRecorder` keeps the same values in memory
instead (``run_scenario(..., keep_data=True)``: ``RunResult.data``, what ``load_run`` would read
back from the CSVs: their text is exact).  :class:`ProgressObserver` draws the progress bar.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

from .results import CsvWriter, _column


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


class MemoryRecorder:
    """The recorded rows of every instance kept in memory, no file: :meth:`data` gives
    ``{instance: {"time": array, var: array, ...}}``, the arrays ``load_run`` returns for the
    CSVs of :class:`CsvRecorder` (float64, or str objects for a String column; the CSV text is
    exact, so the values are the same).
    Rows are kept as the backend's lists and turned into a float64 block on every
    ``periodic`` call (about 256 points), so memory is 8 bytes per recorded value."""

    def __init__(self):
        self._names: dict[str, list[str]] = {}
        self._kept: dict[str, tuple[list, list]] = {}
        self._blocks: dict[str, list] = {}
        self._rows: dict[str, int] = {}

    def register(self, name, names, units):
        if not names:
            return None
        n = len(names)
        ts: list = []
        vs: list = []
        self._names[name], self._kept[name], self._blocks[name], self._rows[name] = list(names), (ts, vs), [], 0

        def row(t, values, ts_append=ts.append, vs_append=vs.append):
            ts_append(t)
            vs_append(values if len(values) == n else values[:n])
        return row

    def rows(self, name: str) -> int:
        kept = self._kept.get(name)
        return self._rows.get(name, 0) + (len(kept[0]) if kept else 0)

    def periodic(self, t):
        for name, (ts, vs) in self._kept.items():
            if ts:
                times = [float(x) for x in ts] if ts[0].__class__ is str else ts   # a time given as text
                a = np.empty((len(ts), len(self._names[name]) + 1))
                try:
                    a[:, 1:] = vs
                except (TypeError, ValueError):   # String values: an object block (str, and floats)
                    a = np.empty(a.shape, dtype=object)
                    a[:, 1:] = [[x if isinstance(x, str) else float(x) for x in v] for v in vs]
                a[:, 0] = times
                self._blocks[name].append(a)
                self._rows[name] += len(ts)
                ts.clear()
                vs.clear()

    def close(self, t):
        self.periodic(t)

    def data(self) -> dict[str, dict[str, np.ndarray]]:
        self.periodic(None)
        out = {}
        for name, names in self._names.items():
            blocks = self._blocks[name]
            a = np.concatenate(blocks) if blocks else np.empty((0, len(names) + 1))
            out[name] = {n: _column(a[:, i]) for i, n in enumerate(["time", *names])}
        return out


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

"""Observers of the master loop: recording and progress, kept out of the loop's code.

An observer has three hooks (``Observer``):

* ``register(name, names, units, floats=False) -> row | None``: once per instance before the
  first point; ``names`` are the variables recorded for it (the first ``len(names)`` of the
  instance's outputs).  A callable ``row(t, values)`` returned here is called after every
  step of that instance with the time of its outputs (float, s) and its output values: the
  backend's fresh list, or its C double buffer of the outputs (a ctypes array or numpy view,
  reused: copy what you keep); the first ``len(names)`` are the recorded ones.  It is the only
  per-step call, so it must be cheap.  ``floats``: every recorded value is a C double (Real
  outputs read through a double buffer; otherwise ints, strings or any Python number may come);
* ``periodic(t)``: about every 256 communication points, with the simulated time reached;
* ``close(t)``: once at the end of the run (every exit path); ``t`` is the time reached
  when the loop finished normally, else None.

A recorder may also offer a row sink (``sink(name) -> results.RowStore | None``): the store
whose ``row`` it returned from ``register``.  A fast path that makes the rows elsewhere (the
compiled points' inline rows from the output buffer, the C executor's row buffers) appends
them to the sink directly (``append_bytes`` of ``view(buf)`` with ``implicit`` times,
``append_block``) instead of calling ``row``; the rows are the same.

:class:`CsvRecorder` streams one CSV per recorded instance (``results.CsvWriter``: rows kept
binary in a ``results.RowStore``, text in blocks); another recorder only has to keep this
contract and the file layout ``load_run`` reads.  :class:`MemoryRecorder` keeps the same values
in memory instead (``run_scenario(..., recording="memory")``: ``RunResult.data``, what
``load_run`` would read back from the CSVs: their text is exact), or beside them ("both": the
CSV recorder's blocks, one store).  :class:`ProgressObserver` draws the progress bar.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

from .results import CHUNK_ROWS, CsvWriter, RowStore, _column, lists_block


class Observer(Protocol):
    def register(self, name: str, names: list[str], units: list[str | None],
                 floats: bool = False) -> Callable | None: ...

    def periodic(self, t: float) -> None: ...

    def close(self, t: float | None) -> None: ...


class RowSinkObserver(Observer, Protocol):
    def sink(self, name: str) -> RowStore | None: ...


class CsvRecorder:
    """``<instance>.csv`` per recorded instance: rows kept binary (``results.RowStore``) and
    written as text in blocks (every ``CHUNK_ROWS`` rows of an instance, and on every flush),
    flushed to disk about once per wall second, everything written on ``close``.
    ``memory``: a :class:`MemoryRecorder` that keeps the same blocks (``recording="both"``:
    one store per instance serves both)."""

    def __init__(self, out_dir: Path, flush_interval: float = 1.0, memory: "MemoryRecorder | None" = None):
        self.out_dir = Path(out_dir)
        self.writers: dict[str, CsvWriter] = {}
        self.flush_interval = flush_interval
        self._last_flush = time.perf_counter()
        self.memory = memory

    def register(self, name, names, units, floats=False):
        if not names:
            return None
        w = CsvWriter(self.out_dir / f"{name}.csv", list(names), units, floats=floats,
                      keep=self.memory is not None)
        self.writers[name] = w
        if self.memory is not None:
            self.memory.adopt(name, list(names), w)
        return w.store.row

    def sink(self, name: str) -> RowStore | None:
        w = self.writers.get(name)
        return w.store if w is not None else None

    def rows(self, name: str) -> int:
        w = self.writers.get(name)
        return w.rows if w is not None else 0

    def periodic(self, t):
        now = time.perf_counter()
        flush = now - self._last_flush > self.flush_interval
        for w in self.writers.values():
            if flush:
                w.flush()
            elif w.store.pending() >= CHUNK_ROWS:
                w.drain()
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
    The rows are kept binary (``results.RowStore``) and taken as float64 blocks every
    ``CHUNK_ROWS`` rows, so memory is 8 bytes per recorded value.  With a CSV recorder
    (``CsvRecorder(memory=...)``) it keeps that recorder's blocks instead of its own rows."""

    def __init__(self):
        self._names: dict[str, list[str]] = {}
        self._stores: dict[str, RowStore] = {}         # its own rows ("memory")
        self._blocks: dict[str, list] = {}
        self._writers: dict[str, CsvWriter] = {}       # the CSV recorder's ("both")

    def adopt(self, name: str, names: list[str], writer: CsvWriter) -> None:
        """Keep the blocks of a CSV writer (its rows are the same)."""
        self._names[name], self._writers[name], self._blocks[name] = names, writer, writer.blocks

    def register(self, name, names, units, floats=False):
        if not names or name in self._writers:
            return None
        store = RowStore(len(names), floats)
        self._names[name], self._stores[name], self._blocks[name] = list(names), store, []
        return store.row

    def sink(self, name: str) -> RowStore | None:
        return self._stores.get(name)

    def rows(self, name: str) -> int:
        if name in self._writers:
            return self._writers[name].rows
        s = self._stores.get(name)
        return s.rows + s.pending() if s is not None else 0

    def _take(self, name: str, store: RowStore) -> None:
        b = store.take()
        if b is not None:
            self._blocks[name].append(lists_block(*b, store.n) if isinstance(b, tuple) else b)

    def periodic(self, t):
        for name, store in self._stores.items():
            if store.pending() >= CHUNK_ROWS:
                self._take(name, store)

    def close(self, t):
        for name, store in self._stores.items():
            self._take(name, store)

    def data(self) -> dict[str, dict[str, np.ndarray]]:
        self.close(None)
        for w in self._writers.values():
            w.drain()          # rows not yet written (the CSV recorder closes its writers first)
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

    def register(self, name, names, units, floats=False):
        return None

    def periodic(self, t):
        self.bar.update(t)

    def close(self, t):
        if t is not None:
            self.bar.close(t)

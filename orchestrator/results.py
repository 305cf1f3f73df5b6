"""Run directories: streamed CSV per instance, run.json, and a loader.

Layout of a run directory::

    run.json            resolved scenario, FMU GUIDs and sha256, versions, seed,
                        wall time, end status (written at the start with status
                        "running" and rewritten on every exit path)
    <instance>.csv      one row per communication point of that instance:
                        ``time [s],var1 [unit],var2,...`` then values written
                        with repr() (shortest round-trip text: the floats are
                        exact)

:func:`load_run` returns ``{instance: {"time": array, var: array, ...}}``.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

_frepr = float.__repr__
_HDR_RX = re.compile(r"^(?P<name>.*?)(?: \[(?P<unit>[^\]]*)\])?$")


class CsvWriter:
    """Streams rows ``time, values...`` to ``path``; flushed by the caller
    (the recorder flushes all writers about once per wall second) and on close."""

    __slots__ = ("path", "_f", "rows", "_n", "_tt")

    def __init__(self, path: Path, names: list[str], units: list[str | None], time_text: list | None = None):
        self.path = Path(path)
        self._f = open(self.path, "w", encoding="utf-8", newline="\n", buffering=1 << 16)
        cols = ["time [s]"] + [f"{n} [{u}]" if u else n for n, u in zip(names, units)]
        self._f.write(",".join(cols) + "\n")
        self._f.flush()   # the header is on disk from the start: a killed run's CSV still names its columns
        self.rows = 0
        self._n = len(names)
        # [time, its text]: shared by the writers of one run, so a point's time is formatted once
        self._tt = time_text if time_text is not None else [None, ""]

    def write(self, t, values) -> None:
        """One row; ``t`` is the time (float, or its text); ``values`` the recorded values
        first (longer lists are cut to the recorded columns)."""
        tt = self._tt
        if t != tt[0]:
            tt[0] = t
            tt[1] = t if t.__class__ is str else repr(t)
        t = tt[1]
        if len(values) != self._n:
            values = values[:self._n]
        if values:
            try:
                text = ','.join(map(_frepr, values))
            except TypeError:      # Integer / Boolean columns (ints, booleans as 0/1)
                text = ','.join(map(repr, values))
            self._f.write(f"{t},{text}\n")
        else:
            self._f.write(t + "\n")
        self.rows += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            try:
                self._f.close()
            finally:
                self._f = None


def write_json_atomic(path: Path, data: dict) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=False, default=str)
        f.write("\n")
    os.replace(tmp, path)


def read_csv(path: Path) -> tuple[list[str], list[str | None], np.ndarray]:
    """(names, units, 2-D array); a truncated last line (a run killed while
    writing) is ignored."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n")
        lines = f.read().split("\n")
    names, units = [], []
    for col in header.split(","):
        m = _HDR_RX.match(col)
        names.append(m.group("name"))
        units.append(m.group("unit"))
    ncol = len(names)
    rows = []
    for ln in lines:
        if not ln:
            continue
        parts = ln.split(",")
        if len(parts) != ncol:
            break
        try:
            rows.append([float(x) for x in parts])
        except ValueError:
            break
    arr = np.array(rows, dtype=float).reshape(len(rows), ncol)
    return names, units, arr


def load_run(run_dir) -> dict[str, dict[str, np.ndarray]]:
    """{instance: {"time": array, variable: array, ...}} for every CSV of the run."""
    run_dir = Path(run_dir)
    meta = load_run_info(run_dir)
    out: dict[str, dict[str, np.ndarray]] = {}
    files = {}
    if meta:
        for name, inst in meta.get("instances", {}).items():
            if inst.get("csv"):
                files[name] = run_dir / inst["csv"]
    else:
        files = {p.stem: p for p in sorted(run_dir.glob("*.csv"))}
    for name, p in files.items():
        if not p.exists():
            continue
        names, _units, arr = read_csv(p)
        out[name] = {n: arr[:, i].copy() for i, n in enumerate(names)}
    return out


def load_run_info(run_dir) -> dict:
    p = Path(run_dir) / "run.json"
    if not p.exists():
        return {}
    with open(p, encoding="utf-8") as f:
        return json.load(f)

"""Run directories: streamed CSV per instance, run.json, and a loader.

Layout of a run directory::

    run.json            resolved scenario, FMU GUIDs and sha256, versions, seed,
                        wall time, end status (written at the start with status
                        "running" and rewritten on every exit path)
    <instance>.csv      one row per communication point of that instance:
                        ``time [s],var1 [unit],var2,...`` then values written
                        with repr() (shortest round-trip text: the floats are
                        exact; ``format_rows`` writes that text in batches)

:func:`load_run` returns ``{instance: {"time": array, var: array, ...}}``.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import os
import re
from pathlib import Path

import numpy as np

_frepr = float.__repr__
_HDR_RX = re.compile(r"^(?P<name>.*?)(?: \[(?P<unit>[^\]]*)\])?$")


class CsvWriter:
    """Streams rows ``time, values...`` to ``path``.

    :meth:`write` (once per step: the hot path) only keeps the row; :meth:`drain` (the
    recorder calls it about every 256 points, and :meth:`close`) turns the kept rows into
    text and hands it to the file; :meth:`flush` (about once per wall second) pushes the
    file's buffer to disk.  A run that stops for any reason closes its writers, so the CSV
    holds every row recorded.  The text is :func:`format_rows`' (the same bytes as
    :func:`format_rows_reference`, ``repr()`` of every value)."""

    __slots__ = ("path", "_f", "rows", "_n", "_ts", "_vs")

    def __init__(self, path: Path, names: list[str], units: list[str | None]):
        self.path = Path(path)
        self._f = open(self.path, "wb", buffering=1 << 16)
        cols = [csv_cell(c) for c in ["time [s]"] + [f"{n} [{u}]" if u else n for n, u in zip(names, units)]]
        self._f.write((",".join(cols) + "\n").encode("utf-8"))
        self._f.flush()   # the header is on disk from the start: a killed run's CSV still names its columns
        self.rows = 0
        self._n = len(names)
        self._ts: list = []      # kept rows: times ...
        self._vs: list = []      # ... and value lists (the recorded columns)

    def write(self, t, values) -> None:
        """One row; ``t`` is the time (float, or its text); ``values`` the recorded values
        first (longer lists are cut to the recorded columns).  The lists are kept, not
        copied: the caller hands a fresh list per row."""
        if len(values) != self._n:
            values = values[:self._n]
        self._ts.append(t)
        self._vs.append(values)
        self.rows += 1

    def drain(self) -> None:
        """The kept rows as text into the file."""
        ts, vs = self._ts, self._vs
        if not ts or self._f is None:
            return
        self._ts, self._vs = [], []
        self._f.write(format_rows(ts, vs))

    def flush(self) -> None:
        if self._f is not None:
            self.drain()
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            try:
                self.drain()
            finally:
                f, self._f = self._f, None
                f.close()


def quote(s: str) -> str:
    """A String value as a CSV field (RFC 4180): always between double quotes (so the text
    "1.5" stays a string), a double quote inside written twice; commas and line breaks are
    kept as they are, inside the quotes."""
    return '"' + s.replace('"', '""') + '"'


def csv_cell(name: str) -> str:
    """A header cell: quoted (RFC 4180) only if it holds a comma, a quote or a line break
    (an array element ``A[1,2]``)."""
    return quote(name) if any(c in name for c in ',"\r\n') else name


def _cell(v) -> str:
    return quote(v) if isinstance(v, str) else repr(v)


def format_rows_reference(ts: list, vs: list) -> bytes:
    """CSV text of rows ``ts[i], vs[i]...``: ``repr()`` of the time (its text if a str),
    ``float.__repr__`` of every value (shortest round-trip text: the floats are exact), or
    ``repr`` of every value of a row holding ints (Integer / Boolean outputs) and
    :func:`quote` of its String values.
    The definition of the CSV format; :func:`format_rows` is its fast path."""
    out = []
    for t, values in zip(ts, vs):
        t = t if t.__class__ is str else repr(t)
        if not values:
            out.append(t + "\n")
            continue
        try:
            text = ','.join(map(_frepr, values))
        except TypeError:      # Integer / Boolean columns (ints, booleans as 0/1), Strings
            text = ','.join(map(_cell, values))
        out.append(f"{t},{text}\n")
    return "".join(out).encode("utf-8")


# Fast path: orjson writes floats as shortest round-trip digits (Ryu) like repr(), about ten
# times faster, with the same text wherever 1e-4 <= |x| < 1e16 (and for 0.0, -0.0); outside
# that range repr() switches to exponent notation and orjson's layout differs (1e-05 vs
# 0.00001, 1e+16 vs 1e16), so those values (and non-finite ones) are masked with a sentinel
# and written by repr().  The sentinel's text "1e-300" cannot come from an unmasked value
# (no exponent inside the range).  tests/test_results_format.py compares both paths.
_SENTINEL, _SENTINEL_TEXT = 1e-300, b"1e-300"


def format_rows(ts: list, vs: list) -> bytes:
    """Same bytes as :func:`format_rows_reference`; falls back to it without orjson, for a
    time given as text, values that are not all floats (Integer / Boolean outputs), ragged
    rows."""
    if _orjson is None or not vs or not vs[0]:
        return format_rows_reference(ts, vs)
    try:
        if set(map(type, ts)) != _FLOAT_ONLY or set(map(type, _chain(vs))) != _FLOAT_ONLY:
            return format_rows_reference(ts, vs)      # ints (exact up to UInt64) stay repr's
        a = np.empty((len(ts), len(vs[0]) + 1))
        a[:, 0] = ts
        a[:, 1:] = vs
    except (TypeError, ValueError):
        return format_rows_reference(ts, vs)
    ab = np.abs(a)
    odd = ~((ab >= 1e-4) & (ab < 1e16)) & (a != 0.0)
    if odd.any():
        reprs = [_frepr(x).encode() for x in a[odd].tolist()]
        a[odd] = _SENTINEL
    else:
        reprs = None
    text = _orjson.dumps(a, option=_orjson.OPT_SERIALIZE_NUMPY)[2:-2].replace(b"],[", b"\n") + b"\n"
    if reprs:
        parts = text.split(_SENTINEL_TEXT)
        out = [parts[0]]
        for r, p in zip(reprs, parts[1:]):
            out.append(r)
            out.append(p)
        text = b"".join(out)
    return text


try:
    import orjson as _orjson
except ImportError:    # the reference path only (slower, same text)
    _orjson = None
_FLOAT_ONLY = {float}
_chain = itertools.chain.from_iterable


def write_json_atomic(path: Path, data: dict) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=False, default=str)
        f.write("\n")
    os.replace(tmp, path)


def read_csv(path: Path) -> tuple[list[str], list[str | None], np.ndarray]:
    """(names, units, 2-D array); a truncated last line (a run killed while
    writing) is ignored.  A file with String columns (quoted fields) is read with the csv
    module: the array is then of dtype object (floats, and str for the String values)."""
    with open(path, encoding="utf-8", newline="") as f:
        header = f.readline().rstrip("\r\n")
        body = f.read()
    names, units = [], []
    for col in (next(csv.reader([header])) if '"' in header else header.split(",")):
        m = _HDR_RX.match(col)
        names.append(m.group("name"))
        units.append(m.group("unit"))
    ncol = len(names)
    rows = []
    if '"' in body:
        reader = csv.reader(io.StringIO(body), quoting=csv.QUOTE_NONNUMERIC, strict=True)
        try:
            for parts in reader:
                if not parts:
                    continue
                if len(parts) != ncol:
                    break
                rows.append(parts)
        except (csv.Error, ValueError):
            pass
        arr = np.empty((len(rows), ncol), dtype=object)
        for i, r in enumerate(rows):
            arr[i, :] = r
        return names, units, arr
    for ln in body.split("\n"):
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


def _column(col: np.ndarray) -> np.ndarray:
    """A column of read_csv's array: floats, or (a String column) an object array of str."""
    if col.dtype == object and not any(isinstance(x, str) for x in col):
        return col.astype(float)
    return col.copy()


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
        out[name] = {n: _column(arr[:, i]) for i, n in enumerate(names)}
    return out


def load_run_info(run_dir) -> dict:
    p = Path(run_dir) / "run.json"
    if not p.exists():
        return {}
    with open(p, encoding="utf-8") as f:
        return json.load(f)

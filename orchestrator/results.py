"""Run directories: streamed CSV per instance, run.json, and a loader.

Layout of a run directory::

    run.json            resolved scenario, FMU GUIDs and sha256, versions, seed,
                        wall time, end status (written at the start with status
                        "running" and rewritten on every exit path)
    <instance>.csv      one row per communication point of that instance:
                        ``time,var1,var2,...`` (the variables' names: the
                        units are run.json's ``instances.<name>.units``, time
                        in seconds; fmpy.util.read_csv reads the file) then values written
                        with repr() (shortest round-trip text: the floats are
                        exact); the rows are kept binary during the run
                        (``RowStore``) and ``format_block`` writes that text
                        block by block

:func:`load_run` returns ``{instance: {"time": array, var: array, ...}}``.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import os
import re
from array import array
from pathlib import Path

import numpy as np

_frepr = float.__repr__
_HDR_RX = re.compile(r"^(?P<name>.*?)(?: \[(?P<unit>[^\]]*)\])?$")


CHUNK_ROWS = 4096   # rows of an instance turned into one block (and its text) at a time


class RowStore:
    """The recorded rows of one instance, kept binary during the run.

    :meth:`row` (the hot path of the reference loop: once per step) appends the time and the
    first ``n`` values to two ``array('d')`` buffers: from a C double buffer (a ctypes array or
    a numpy view: its bytes, one ``frombytes`` per row, no Python float made) or from a list.
    ``floats=True`` is the caller's promise that every recorded value is a C double (an FMU's
    Real outputs read through a double buffer; the run's ``RunOptions.binary_rows``); otherwise (Integer / Boolean / String
    columns, or a python backend whose model may hand ints) the rows are kept as the lists
    they came in, exactly.  :meth:`take` turns the rows kept so far into one block:
    ``float64`` of shape (rows, 1 + n), time first, or (lists mode) the lists themselves.

    The lean loop's compiled points append only the values (``append_bytes`` of :meth:`view`
    of the backend's output buffer: one C call per row); their times are known in advance
    (:meth:`implicit`: the cycles' ticks) and made by :meth:`take`, vectorised."""

    __slots__ = ("n", "floats", "rows", "_t", "_v", "_ts", "_vs", "append_bytes", "_segs")

    def __init__(self, n: int, floats: bool):
        self.n, self.floats = n, floats
        self.rows = 0                  # rows taken by take()
        self._t, self._v = array("d"), array("d")   # explicit times; every row's values
        self._ts: list = []            # lists mode: times and value lists, kept as handed
        self._vs: list = []
        self.append_bytes = self._v.frombytes
        # stretches of rows whose times are implicit: [first row, end row or None while open,
        # T, L, tick offsets within a cycle (int64), base]
        self._segs: list = []

    def view(self, buf) -> memoryview:
        """The bytes of the first ``n`` doubles of ``buf`` (for :attr:`append_bytes`)."""
        mv = memoryview(buf)
        if mv.format not in ("d", "<d") or mv.itemsize != 8 or len(mv) < self.n:
            raise TypeError(f"a row buffer must hold at least {self.n} C doubles, not {mv.format!r} x {len(mv)}")
        return mv.cast("B")[:8 * self.n]

    def _kept(self) -> int:
        return self.rows + len(self._v) // self.n

    def implicit(self, T: int, L: int, offsets: list, base: int) -> None:
        """From the next row on, rows come without their time: row q of the stretch is at
        tick ``T + (q // m) * L + offsets[q % m]`` (m = len(offsets)), time ``tick / base``
        (the lean loop's cycles, ``T`` the first cycle's tick, ``L`` its length); until
        :meth:`end_implicit`, or a row handed to :meth:`row` at another time."""
        self.end_implicit()
        self._segs.append([self._kept(), None, T, L, np.array(offsets, dtype=np.int64), base])

    def end_implicit(self) -> None:
        if self._segs and self._segs[-1][1] is None:
            self._segs[-1][1] = self._kept()

    def row(self, t, values) -> None:
        """One row: ``t`` the time (float), ``values`` a list (kept, not copied: the caller
        hands a fresh list per row) or a C double buffer (copied); longer than ``n``: cut."""
        if not self.floats:
            self._ts.append(t)
            self._vs.append(values if values.__class__ is list else list(values))
            return
        if self._segs and self._segs[-1][1] is None:
            r0, _, T, L, offs, base = self._segs[-1]
            q = self._kept() - r0
            if (T + (q // len(offs)) * L + int(offs[q % len(offs)])) / base != t:
                self.end_implicit()        # not the stretch's next row: an explicit time
            else:
                t = None                   # the stretch's next row (a compiled point's slow path)
        if t is not None:
            self._t.append(t)
        if values.__class__ is list:
            self._v.fromlist(values if len(values) == self.n else values[:self.n])
        else:
            self._v.frombytes(self.view(values))

    def append_block(self, a) -> None:
        """Rows made elsewhere (the C executor's row buffers): ``a`` a C-contiguous float64
        array (rows, 1 + n), time first; explicit times (an implicit stretch ends)."""
        if not self.floats:
            for r in a.tolist():
                self.row(r[0], r[1:])
            return
        self.end_implicit()
        if len(a):
            self._t.frombytes(a[:, 0].tobytes())
            self._v.frombytes(a[:, 1:].tobytes())

    def pending(self) -> int:
        return len(self._v) // self.n + len(self._ts)

    def _times(self, r0: int, k: int) -> np.ndarray:
        """The times of rows r0 .. r0 + k - 1: implicit stretches made, the rest explicit."""
        t = np.empty(k)
        explicit = np.ones(k, dtype=bool)
        keep = []
        for seg in self._segs:
            s0, s1, T, L, offs, base = seg
            end = r0 + k if s1 is None else s1
            lo, hi = max(s0, r0), min(end, r0 + k)
            if lo < hi:
                q = np.arange(lo - s0, hi - s0)
                m = len(offs)
                t[lo - r0:hi - r0] = (T + (q // m) * L + offs[q % m]) / base
                explicit[lo - r0:hi - r0] = False
            if s1 is None or s1 > r0 + k:
                keep.append(seg)
        self._segs = keep
        ex = np.frombuffer(self._t)
        if int(explicit.sum()) != len(ex):
            raise RuntimeError(f"recorder: {len(ex)} explicit row times for {int(explicit.sum())} rows")
        t[explicit] = ex
        del ex
        return t

    def take(self):
        """The rows kept since the last call, as one block (None if none): a ``float64``
        array (rows, 1 + n); in lists mode, ``(ts, vs)``, the lists as handed (the caller
        decides what they become: :func:`lists_block`)."""
        if self._ts:
            ts, vs = self._ts, self._vs
            self._ts, self._vs = [], []
            self.rows += len(ts)
            return ts, vs
        k = len(self._v) // self.n
        if not k:
            return None
        a = np.empty((k, self.n + 1))
        a[:, 0] = self._times(self.rows, k) if self._segs else np.frombuffer(self._t)
        v = np.frombuffer(self._v)
        a[:, 1:] = v.reshape(k, self.n)
        del v                          # the buffer's export, before it shrinks
        del self._t[:]
        del self._v[:]
        self.rows += k
        return a


def lists_block(ts: list, vs: list, n: int) -> np.ndarray:
    """The rows of a lists-mode take as one array (rows, 1 + n): float64 when every value is
    a float, else of dtype object (floats, and the str of String values)."""
    times = [float(x) for x in ts] if ts[0].__class__ is str else ts   # a time given as text
    a = np.empty((len(ts), n + 1))
    try:
        a[:, 1:] = [v if len(v) == n else v[:n] for v in vs]
    except (TypeError, ValueError):   # String values: an object block (str, and floats)
        a = np.empty(a.shape, dtype=object)
        a[:, 1:] = [[x if isinstance(x, str) else float(x) for x in v[:n]] for v in vs]
    a[:, 0] = times
    return a


def block_text(block, n: int) -> list:
    """The CSV text of a :meth:`RowStore.take` block (the bytes of :func:`format_rows_reference`),
    as pieces to write in turn."""
    if isinstance(block, tuple):
        ts, vs = block
        return [format_rows(ts, [v if len(v) == n else v[:n] for v in vs])]
    return block_parts(block)


class CsvWriter:
    """Streams rows ``time, values...`` to ``path``.

    The rows are kept binary (:class:`RowStore`, ``store``; :meth:`write` = ``store.row``);
    :meth:`drain` (the recorder calls it every ``CHUNK_ROWS`` rows, on every flush and on
    :meth:`close`) turns them into text and hands it to the file; :meth:`flush` (about once
    per wall second) pushes the file's buffer to disk.  A run that stops for any reason
    closes its writers, so the CSV holds every row recorded.  The text is the same bytes as
    :func:`format_rows_reference` (``repr()`` of every value).  ``keep``: the blocks are also
    kept (``blocks``) for the memory recorder (``recording="both"``)."""

    __slots__ = ("path", "_f", "store", "blocks", "_n")

    def __init__(self, path: Path, names: list[str], units: list[str | None], floats: bool = False,
                 keep: bool = False):
        self.path = Path(path)
        self._f = open(self.path, "wb", buffering=1 << 16)
        cols = [csv_cell(c) for c in ["time", *names]]    # units: run.json (runinfo.py)
        self._f.write((",".join(cols) + "\n").encode("utf-8"))
        self._f.flush()   # the header is on disk from the start: a killed run's CSV still names its columns
        self._n = len(names)
        self.store = RowStore(len(names), floats)
        self.blocks: list | None = [] if keep else None

    def write(self, t, values) -> None:
        """One row (``store.row``; the recorder hands ``store.row`` itself to the loop)."""
        self.store.row(t, values)

    @property
    def rows(self) -> int:
        return self.store.rows + self.store.pending()

    def drain(self) -> None:
        """The kept rows as text into the file."""
        if self._f is None:
            return
        b = self.store.take()
        if b is None:
            return
        if self.blocks is not None:
            self.blocks.append(lists_block(*b, self._n) if isinstance(b, tuple) else b)
        for piece in block_text(b, self._n):
            self._f.write(piece)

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


# Fast path: orjson writes floats as shortest round-trip digits (Ryu) like repr(), several
# times faster, with the same text wherever 1e-4 <= |x| < 1e16 (and for 0.0, -0.0); outside
# that range repr() switches to exponent notation and orjson's layout differs (1e-05 vs
# 0.00001, 1e-6 vs 1e-06), so those values (and non-finite ones) are found vectorised and
# written by repr().  tests/orchestrator/test_results_format.py and tests/orchestrator/test_recording.py compare both paths.


def format_block(a: np.ndarray) -> bytes:
    """The CSV text of a float64 block (rows, 1 + n; time first): the bytes of
    :func:`format_rows_reference` of its rows."""
    return b"".join(block_parts(a))


def block_parts(a: np.ndarray) -> list:
    """:func:`format_block`'s text as pieces to write in turn (memoryviews of one buffer and
    repr()'s text of the odd values: the text is not copied once more to join them).
    orjson writes the block's values as one flat list ``[v,v,...]``; every ``1 + n``-th comma
    becomes a line break (numpy on the bytes: no per-row Python and no replace pass)."""
    if _orjson is None or a.size == 0:
        return [format_rows_reference(a[:, 0].tolist(), a[:, 1:].tolist())]
    flat = a.ravel()
    ok = np.abs(flat)
    fine = ok >= 1e-4            # False for nan too
    fine &= ok < 1e16
    fine |= flat == 0.0
    out = bytearray(_orjson.dumps(flat, option=_orjson.OPT_SERIALIZE_NUMPY))
    view = np.frombuffer(out, np.uint8)
    sep = np.flatnonzero(view == 44)           # the commas between values (a float's text has none)
    view[sep[a.shape[1] - 1::a.shape[1]]] = 10     # the last of every row: a line break
    view[-1] = 10                              # the closing bracket: the last line's end
    mv = memoryview(out)
    if fine.all():
        return [mv[1:]]
    odd = np.flatnonzero(~fine)                # each odd value's text replaced by repr's
    bounds = np.concatenate(([0], sep, [len(out) - 1]))
    pieces, prev = [], 1
    for s, e, x in zip((bounds[odd] + 1).tolist(), bounds[odd + 1].tolist(), flat[odd].tolist()):
        pieces.append(mv[prev:s])
        pieces.append(_frepr(x).encode())
        prev = e
    pieces.append(mv[prev:])
    return pieces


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
    return format_block(a)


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


def parse_header(header: str) -> tuple[list[str], list[str | None]]:
    """(names, units) of a CSV header line: plain names (units None) or the earlier
    ``name [unit]`` cells."""
    names, units = [], []
    for col in (next(csv.reader([header])) if '"' in header else header.split(",")):
        m = _HDR_RX.match(col)
        names.append(m.group("name"))
        units.append(m.group("unit"))
    return names, units


def read_csv(path: Path) -> tuple[list[str], list[str | None], np.ndarray]:
    """(names, units, 2-D array); a truncated last line (a run killed while
    writing) is ignored.  The units are the header's: None for a header of plain names (the
    current format: the units are in run.json, :func:`run_units`); a file of the earlier
    format (``time [s],x [m],...``) gives its names without and its units from the brackets.  A file with String columns (quoted fields) is read with the csv
    module: the array is then of dtype object (floats, and str for the String values)."""
    with open(path, encoding="utf-8", newline="") as f:
        header = f.readline().rstrip("\r\n")
        body = f.read()
    names, units = parse_header(header)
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


def csv_names(path: Path) -> list[str]:
    """The variable names of a run CSV's header (the first line only is read)."""
    with open(path, encoding="utf-8", newline="") as f:
        header = f.readline().rstrip("\r\n")
    cols = next(csv.reader([header])) if '"' in header else header.split(",")
    return [_HDR_RX.match(c).group("name") for c in cols]


def iter_columns(path: Path, names: list[str], rows: int = 1 << 16):
    """The columns ``names`` of a numeric run CSV in chunks of at most ``rows`` rows: one
    ``{name: float array}`` per chunk, so a file of any length costs the memory of a chunk.
    Stops, as :func:`read_csv` does, at a truncated last line or a row that is not numbers."""
    import itertools

    all_names = csv_names(path)
    idx = [all_names.index(n) for n in names]
    ncol = len(all_names)
    with open(path, encoding="utf-8", newline="") as f:
        f.readline()
        while True:
            lines = list(itertools.islice(f, rows))
            if not lines:
                return
            try:   # numpy's parser for a chunk of whole rows; the line by line rules below otherwise
                arr = np.loadtxt(lines, delimiter=",", usecols=idx, ndmin=2, dtype=float)
                if len(lines[-1].split(",")) == ncol and lines[-1].endswith("\n"):
                    yield {n: arr[:, k] for k, n in enumerate(names)}
                    continue
            except ValueError:
                pass
            good = []
            for ln in lines:
                parts = ln.rstrip("\r\n").split(",")
                if len(parts) != ncol:
                    break
                try:
                    good.append([float(parts[i]) for i in idx])
                except ValueError:
                    break
            if good:
                arr = np.array(good, dtype=float).reshape(len(good), len(idx))
                yield {n: arr[:, k] for k, n in enumerate(names)}
            if len(good) < len(lines):
                return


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


def run_units(info: dict) -> dict[str, dict[str, str | None]]:
    """{instance: {"time": "s", variable: unit or None}} from a run.json dict (``load_run_info``)."""
    out = {}
    for name, inst in (info.get("instances") or {}).items():
        rec = inst.get("recorded") or []
        units = inst.get("units") or [None] * len(rec)
        out[name] = {"time": "s", **{v: u or None for v, u in zip(rec, units)}}
    return out


def load_run_info(run_dir) -> dict:
    p = Path(run_dir) / "run.json"
    if not p.exists():
        return {}
    with open(p, encoding="utf-8") as f:
        return json.load(f)

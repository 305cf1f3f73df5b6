"""Recording kept binary (results.RowStore) against its reference path (every row
kept as the list handed, RunOptions(binary_rows=False)) and against the CSV format's definition
(results.format_rows_reference, repr() of every value): rows handed as C double buffers
(ctypes arrays, numpy views) or lists, awkward values, chunk boundaries, Integer / Boolean /
String columns, the memory recorder alone and beside the CSVs, rows on disk after a flush,
and whole runs through the lean loop's inline rows."""
from __future__ import annotations

import ctypes
import json
import math
import random
import struct

import numpy as np
import pytest

from orchestrator import RunOptions, load_run, loop, observers, results, run_scenario
from orchestrator.vartypes import Text
from orchestrator_support import generic_fmus, write_scenario
from test_orchestrator_runs import MIX, fmt

AWKWARD = [0.0, -0.0, 1e16, -1e16, 1e-5, -1e-5, 1e-4, math.nextafter(1e-4, 0), 9999999999999998.0,
           5e-324, 1e-300, 1.7976931348623157e308, 0.1, 1 / 3, 100.0, 123456789012345.6, 2.5e-07,
           float("nan"), float("inf"), -float("inf"), 1.0, -2.0, 1e15, 1.5e-4]


def _doubles(rng, n):
    out = []
    while len(out) < n:
        kind = rng.randrange(3)
        if kind == 0:
            out.append(struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0])
        elif kind == 1:
            out.append(rng.gauss(0, 1) * 10.0 ** rng.randint(-7, 4))
        else:
            out.append(rng.choice(AWKWARD))
    return out


def _rows(seed, nrows, nout):
    rng = random.Random(seed)
    return [i * 0.005 if i % 7 else rng.choice(AWKWARD[:17]) for i in range(nrows)], \
        [_doubles(rng, nout) for _ in range(nrows)]


def _expected(names, ts, vs):
    return (",".join(["time", *names]) + "\n").encode() + results.format_rows_reference(ts, vs)


@pytest.mark.parametrize("chunk", [1, 5, 64, 4096])
def test_buffer_and_list_rows_give_the_reference_text(tmp_path, monkeypatch, chunk):
    """Rows as ctypes arrays, numpy views and lists (longer than the recorded columns: cut),
    drained at irregular points and every ``chunk`` rows: the bytes of repr() per value."""
    monkeypatch.setattr(results, "CHUNK_ROWS", chunk)
    monkeypatch.setattr(observers, "CHUNK_ROWS", chunk)
    names, nout = ["a", "b", "c"], 5
    ts, vs = _rows(17, 700, nout)
    buf = (ctypes.c_double * nout)()
    arr = np.zeros(nout + 2)[1:-1]          # a numpy view into a larger array
    rng = random.Random(5)
    rec = observers.CsvRecorder(tmp_path, flush_interval=1e9)
    row = rec.register("x", names, [None] * 3, floats=True)
    for i, (t, v) in enumerate(zip(ts, vs)):
        k = i % 3
        if k == 0:
            buf[:] = v
            row(t, buf)
        elif k == 1:
            arr[:] = v
            row(t, arr)
        else:
            row(t, list(v))
        if rng.random() < 0.02:
            rec.periodic(t)
    rec.close(None)
    assert (tmp_path / "x.csv").read_bytes() == _expected(names, ts, [v[:3] for v in vs])
    assert rec.rows("x") == 700


def test_the_reference_path_gives_the_same_bytes(tmp_path, monkeypatch):
    ts, vs = _rows(3, 300, 4)
    out = {}
    for binary in (True, False):
        w = results.CsvWriter(tmp_path / f"{binary}.csv", ["p", "q", "r", "s"], ["m", None, "s", None], floats=binary)
        assert w.store.floats is binary
        for i, (t, v) in enumerate(zip(ts, vs)):
            w.write(t, v)
            if i % 100 == 99:
                w.drain()
        w.close()
        out[binary] = (tmp_path / f"{binary}.csv").read_bytes()
    assert out[True] == out[False]
    assert out[True].startswith(b"time,p,q,r,s\n") and out[True].count(b"\n") == 301


def test_typed_columns_stay_exact(tmp_path):
    """Integer / Boolean values (ints up to UInt64), Strings with quotes and commas, and floats
    of a row beside them: written as repr() / quoted, never as floats; the memory copy keeps
    the str values."""
    ts = [0.0, 0.5, 1.0]
    vs = [[1.5, 2**64 - 1, 1, Text('say "hi", x')], [-0.0, 3, 0, Text("")], [1e-5, -7, 1, Text("1.5")]]
    mem = observers.MemoryRecorder()
    rec = observers.CsvRecorder(tmp_path, memory=mem)
    row = rec.register("t", ["f", "i", "b", "s"], [None] * 4)
    assert mem.register("t", ["f", "i", "b", "s"], [None] * 4) is None    # one store serves both
    for t, v in zip(ts, vs):
        row(t, v)
    rec.close(None)
    text = (tmp_path / "t.csv").read_bytes()
    assert text == b'time,f,i,b,s\n0.0,1.5,18446744073709551615,1,"say ""hi"", x"\n' \
                   b'0.5,-0.0,3,0,""\n1.0,1e-05,-7,1,"1.5"\n'
    d = mem.data()["t"]
    assert d["s"].tolist() == ['say "hi", x', "", "1.5"] and d["f"].tolist() == [1.5, -0.0, 1e-5]


def test_ints_handed_for_a_real_column_are_not_made_floats(tmp_path):
    """floats=False (a python backend's model may hand ints for a Real output): the int keeps
    its repr ("0", not "0.0"), as the reference writes it."""
    w = results.CsvWriter(tmp_path / "x.csv", ["a", "b"], [None, None])
    w.write(0.0, [0, 1.5])
    w.write(0.5, [np.float64(2.0), 1.5])
    w.close()
    assert (tmp_path / "x.csv").read_bytes() == b"time,a,b\n0.0,0,1.5\n0.5,2.0,1.5\n"


@pytest.mark.parametrize("floats", [True, False])
def test_memory_alone_and_beside_the_csv_hold_what_the_csv_holds(tmp_path, monkeypatch, floats):
    monkeypatch.setattr(observers, "CHUNK_ROWS", 7)
    ts, vs = _rows(11, 100, 3)
    mem_alone, mem_both = observers.MemoryRecorder(), observers.MemoryRecorder()
    rec = observers.CsvRecorder(tmp_path, memory=mem_both)
    rows = [o.register("x", ["a", "b", "c"], [None] * 3, floats) for o in (rec, mem_both, mem_alone)]
    assert rows[1] is None
    for i, (t, v) in enumerate(zip(ts, vs)):
        rows[0](t, v)
        rows[2](t, list(v))
        if i % 3 == 0:
            rec.periodic(t)
            mem_alone.periodic(t)
    assert mem_alone.rows("x") == mem_both.rows("x") == rec.rows("x") == 100
    rec.close(None)
    mem_alone.close(None)
    read = load_run(tmp_path)["x"]
    for d in (mem_alone.data()["x"], mem_both.data()["x"]):
        assert list(d) == ["time", "a", "b", "c"]
        for k, col in d.items():
            assert col.dtype == np.float64
            np.testing.assert_array_equal(col, read[k])
            assert np.signbit(col).tolist() == np.signbit(read[k]).tolist()   # -0.0 kept


def test_a_flush_puts_every_row_on_disk(tmp_path):
    """What a run killed without warning keeps: the rows up to the last flush (about once per
    wall second; here every periodic call), whatever the chunk."""
    rec = observers.CsvRecorder(tmp_path, flush_interval=0.0)
    row = rec.register("x", ["a"], [None], floats=True)
    buf = (ctypes.c_double * 1)()
    for i in range(10):
        buf[0] = i * 0.25
        row(i * 0.1, buf)
    rec.periodic(1.0)
    names, _, a = results.read_csv(tmp_path / "x.csv")     # read while the writer is open
    assert names == ["time", "a"] and a.shape == (10, 2) and a[-1, 1] == 2.25
    rec.close(None)


def test_a_buffer_of_the_wrong_kind_is_refused():
    s = results.RowStore(3, True)
    with pytest.raises(TypeError, match="at least 3 C doubles"):
        s.view((ctypes.c_float * 3)())
    with pytest.raises(TypeError, match="at least 3 C doubles"):
        s.view((ctypes.c_double * 2)())


def test_runs_through_the_inline_rows_match_the_reference_path(tmp_path, monkeypatch):
    """A multirate run (a continuous instance, delays, jitter) through the fmi backend: the lean loop's
    inline rows (bytes of the output buffers) and the reference path (lists, the reference
    loop) give the same CSV bytes, the same run.json rows and the same memory arrays."""
    scen = write_scenario(tmp_path, fmt(MIX, generic_fmus()))
    compiled = []
    orig = loop.compile_lean

    def spy(*a, **k):
        compiled.append(orig(*a, **k))
        return compiled[-1]

    monkeypatch.setattr(loop, "compile_lean", spy)
    res = run_scenario(scen, out_dir=tmp_path / "fast", recording="both", backend="fmi",
                       options=RunOptions(executor="compiled"))
    assert res.status == "completed", res.message
    names = {n for _, fn in compiled[0].points for n in fn.__code__.co_names}
    assert any(f"rb{k}" in names for k in range(5))      # the inline rows did run
    ref = run_scenario(scen, out_dir=tmp_path / "ref", recording="both", backend="fmi",
                       options=RunOptions(executor="reference", binary_rows=False))
    fast_files = sorted(p.name for p in (tmp_path / "fast").glob("*.csv"))
    assert fast_files == ["c150.csv", "c200.csv", "c250.csv", "src.csv", "x.csv"]
    for f in fast_files:
        assert (tmp_path / "fast" / f).read_bytes() == (tmp_path / "ref" / f).read_bytes(), f
    rows = {k: json.loads((tmp_path / d / "run.json").read_text())["instances"] for k, d in
            (("fast", "fast"), ("ref", "ref"))}
    assert {n: i.get("rows") for n, i in rows["fast"].items()} == {n: i.get("rows") for n, i in rows["ref"].items()}
    for inst, cols in res.data.items():
        for k, col in cols.items():
            np.testing.assert_array_equal(col, ref.data[inst][k])


def test_blocks_with_and_without_odd_values():
    """The two ways format_block writes (every value in orjson's repr-equal range, and not):
    the reference bytes, also for one row and one column."""
    for rows in ([[0.5, 1.0, -0.0], [1.0, 2.5, 3.0]], [[0.005, 1e-5, 2.0], [0.01, 2.0, float("nan")]],
                 [[1e-300]], [[0.25]], [[0.1, 1e16], [0.2, 1e-4]]):
        a = np.array(rows)
        want = results.format_rows_reference(a[:, 0].tolist(), a[:, 1:].tolist())
        assert results.format_block(a) == want
        assert b"".join(results.block_parts(a)) == want


def test_implicit_times_of_the_compiled_cycles(monkeypatch):
    """Rows appended without their time (the lean loop's cycles: ``RowStore.implicit``)
    between rows with explicit times, taken in the middle of a stretch, a row handed through
    ``row`` at the stretch's next time (a compiled point's slow path) and one at another time
    (it ends the stretch): every time is ``tick / base`` as the reference loop computes it."""
    base, T, L, offs = 3000, 7, 20, [0, 6, 13]
    s = results.RowStore(2, True)
    buf = (ctypes.c_double * 2)()
    want = []

    def explicit(tick):
        buf[:] = [tick * 1.5, -tick]
        s.row(tick / base, buf)
        want.append([tick / base, tick * 1.5, -tick])

    def implicit(q, T=T):
        tick = T + (q // 3) * L + offs[q % 3]
        buf[:] = [tick * 1.5, -tick]
        s.append_bytes(s.view(buf))
        want.append([tick / base, tick * 1.5, -tick])

    explicit(1)
    explicit(4)
    s.implicit(T, L, offs, base)
    blocks = []
    for q in range(50):
        if q == 17:
            tick = T + (q // 3) * L + offs[q % 3]
            s.row(tick / base, [tick * 1.5, -tick])       # the next row, handed with its time
            want.append([tick / base, tick * 1.5, -tick])
        else:
            implicit(q)
        if q in (4, 30):
            blocks.append(s.take())
    s.end_implicit()
    explicit(10**6 + 1)
    s.implicit(10**6 + 3, L, offs, base)
    implicit(0, 10**6 + 3)
    explicit(10**6 + 5)                                  # another time: the stretch ends there
    explicit(10**6 + 9)
    blocks.append(s.take())
    got = np.concatenate(blocks)
    assert got.tolist() == want and s.rows == len(want) == 56 and s.take() is None

"""The CSV text's fast path (results.format_rows, orjson + repr for the values outside
1e-4 <= |x| < 1e16) against its definition (results.format_rows_reference: repr of every
value), and CsvWriter with and without the fast path: the same bytes."""
import math
import random
import struct

import pytest

from orchestrator import results


def _random_doubles(rng, n):
    out = []
    while len(out) < n:
        x = struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0]
        if math.isfinite(x):
            out.append(x)
    return out


EDGES = [0.0, -0.0, 1e-4, -1e-4, math.nextafter(1e-4, 0), math.nextafter(1e-4, 1), 1e16, -1e16,
         math.nextafter(1e16, 0), math.nextafter(1e16, 2e16), 9999999999999998.0, 5e-324, 1e-300,
         -1e-300, 2.1e-300, 1.7976931348623157e308, 0.1, 1 / 3, 100.0, 123456789012345.6,
         float("nan"), float("inf"), -float("inf"), 1e-05, 1.234e-05, 2e-07]


def _rows(rng, nrows, ncols):
    ts = [i * 0.005 for i in range(nrows)]
    vs = []
    for i in range(nrows):
        kind = i % 3
        if kind == 0:       # any bit pattern (most outside the orjson range)
            vs.append(_random_doubles(rng, ncols))
        elif kind == 1:     # simulation-like magnitudes
            vs.append([rng.gauss(0, 1) * 10.0 ** rng.randint(-7, 4) for _ in range(ncols)])
        else:
            vs.append([rng.choice(EDGES) for _ in range(ncols)])
    return ts, vs


def test_fast_path_is_the_reference_text():
    pytest.importorskip("orjson")
    rng = random.Random(17)
    for ncols in (1, 3, 17):
        ts, vs = _rows(rng, 600, ncols)
        assert results.format_rows(ts, vs) == results.format_rows_reference(ts, vs)
    ts = [rng.choice(EDGES[:-3]) for _ in range(300)]          # odd times too
    vs = [[rng.choice(EDGES)] for _ in range(300)]
    assert results.format_rows(ts, vs) == results.format_rows_reference(ts, vs)


def test_fallbacks_give_the_reference_text():
    ts, vs = ["0.5", 1.0], [[1.0, 2.0], [3.0, 4.0]]            # a time as text
    assert results.format_rows(ts, vs) == b"0.5,1.0,2.0\n1.0,3.0,4.0\n"
    ts, vs = [0.5, 1.0], [[1.0, 2.0], [3.0]]                   # ragged rows
    assert results.format_rows(ts, vs) == results.format_rows_reference(ts, vs)
    ts, vs = [0.5, 1.0], [[1.5, 2**64 - 1, 1], [2.5, 3, 0]]    # Integer / Boolean columns: exact ints
    assert results.format_rows(ts, vs) == b"0.5,1.5,18446744073709551615,1\n1.0,2.5,3,0\n"


def test_writer_same_bytes_with_and_without_fast_path(tmp_path, monkeypatch):
    rng = random.Random(3)
    ts, vs = _rows(rng, 700, 5)

    def write(path):
        w = results.CsvWriter(path, ["a", "b", "c", "d", "e"], ["m", None, "s", None, None])
        for i, (t, v) in enumerate(zip(ts, vs)):
            w.write(t, v + [9.0])          # longer lists are cut to the recorded columns
            if i % 256 == 255:
                w.drain()
        w.close()
        return path.read_bytes()

    fast = write(tmp_path / "fast.csv")
    monkeypatch.setattr(results, "_orjson", None)
    ref = write(tmp_path / "ref.csv")
    assert fast == ref
    assert ref.startswith(b"time [s],a [m],b,c [s],d,e\n") and ref.count(b"\n") == 701
    names, units, arr = results.read_csv(tmp_path / "fast.csv")
    assert arr.shape == (700, 6) and arr[1, 0] == 0.005

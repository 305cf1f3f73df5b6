"""Results that FMI tools read: plain variable names as CSV headers (units in
run.json), so fmpy.util.read_csv gives a ``time`` field and fmpy.util.plot_result takes the file;
the as-of join of every instance on one time axis; ``quadfmu export RUNDIR --format
csv|mat|parquet``, each format read back and compared with the run's own CSVs."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator import load_run
from orchestrator.export import export_run, joined
from orchestrator.results import read_csv, run_units
from quadfmu.cli import main

REPO = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())   # the checkout


def _synthetic(run_dir: Path) -> Path:
    """Two instances at different rates, one with a String column (the earlier header format
    for one of them: it is still read)."""
    run_dir.mkdir()
    (run_dir / "a.csv").write_text("time,p,q\n0.0,1.0,10.0\n0.1,2.0,20.0\n0.2,3.0,30.0\n")
    (run_dir / "b.csv").write_text('time [s],r [m/s],tag\n0.05,-1.5,"x"\n0.15,-2.5,"y, z"\n')
    info = {"instances": {"a": {"csv": "a.csv", "recorded": ["p", "q"], "units": ["m", None],
                                "parameters": {"k": 2.5, "name": "text"}},
                          "b": {"csv": "b.csv", "recorded": ["r", "tag"], "units": ["m/s", None],
                                "parameters": {}}}}
    (run_dir / "run.json").write_text(json.dumps(info))
    return run_dir


def test_headers_are_plain_names_with_units_in_run_json(tmp_path):
    d = _synthetic(tmp_path / "run")
    assert read_csv(d / "a.csv")[:2] == (["time", "p", "q"], [None, None, None])
    assert read_csv(d / "b.csv")[:2] == (["time", "r", "tag"], ["s", "m/s", None])   # the earlier format
    assert run_units(json.loads((d / "run.json").read_text())) == {
        "a": {"time": "s", "p": "m", "q": None}, "b": {"time": "s", "r": "m/s", "tag": None}}
    data = load_run(d)
    assert list(data["b"]["tag"]) == ["x", "y, z"] and data["a"]["q"].tolist() == [10.0, 20.0, 30.0]


def test_joined_is_an_as_of_join_on_the_union_of_times(tmp_path):
    t, cols, units = joined(_synthetic(tmp_path / "run"))
    assert t.tolist() == [0.0, 0.05, 0.1, 0.15, 0.2]
    assert list(cols) == ["a.p", "a.q", "b.r", "b.tag"]
    assert cols["a.p"].tolist() == [1.0, 1.0, 2.0, 2.0, 3.0]
    r = cols["b.r"].tolist()
    assert math.isnan(r[0]) and r[1:] == [-1.5, -1.5, -2.5, -2.5]     # NaN before b's first sample
    assert cols["b.tag"].tolist() == [None, "x", "x", "y, z", "y, z"]
    assert units == {"a.p": "m", "a.q": None, "b.r": "m/s", "b.tag": None}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("export") / "hover"
    code = main(["run", str(REPO / "scenarios" / "hover.toml"), "--set", "stop=0.25", "--out", str(out),
                 "--quiet", "--fmus", "native"])
    assert code == 0
    return out


def test_fmpy_reads_a_runs_csv(run_dir):
    from fmpy.util import read_csv as fmpy_read_csv

    head = (run_dir / "plant.csv").read_text().splitlines()[0]
    assert head == "time,x,y,z,vx,vy,vz,phi,theta,psi,m_total"
    res = fmpy_read_csv(str(run_dir / "plant.csv"))
    ours = load_run(run_dir)["plant"]
    assert res.dtype.names[0] == "time" and set(res.dtype.names) == set(ours)
    for name in res.dtype.names:
        assert np.array_equal(res[name], ours[name]), name
    info = json.loads((run_dir / "run.json").read_text())
    assert run_units(info)["plant"]["z"] == "m" and run_units(info)["plant"]["phi"] == "rad"


def test_fmpy_plot_result_takes_a_runs_csv(run_dir):
    """fmpy.util.plot_result draws through create_plotly_figure, which looks up 'time' (plotly:
    not a dependency of quadfmu nor of fmpy; skipped without it)."""
    pytest.importorskip("plotly")
    from fmpy.util import create_plotly_figure, read_csv as fmpy_read_csv

    fig = create_plotly_figure(fmpy_read_csv(str(run_dir / "plant.csv")), names=["z", "phi"])
    assert len(fig.data) == 2


def _expected(run_dir):
    t, cols, units = joined(run_dir)
    data = load_run(run_dir)
    n = sum(len(d) - 1 for d in data.values())
    assert len(cols) == n and len(t) == len(np.unique(np.concatenate([d["time"] for d in data.values()])))
    return t, cols, units


def test_export_csv_round_trips(run_dir, capsys):
    from fmpy.util import read_csv as fmpy_read_csv

    assert main(["export", str(run_dir)]) == 0
    path = run_dir / "export" / "hover.csv"
    assert capsys.readouterr().out.strip() == f"wrote {path}"
    t, cols, _ = _expected(run_dir)
    res = fmpy_read_csv(str(path))
    assert res.dtype.names == ("time", *cols)
    assert np.array_equal(res["time"], t)
    for name, v in cols.items():
        assert np.array_equal(res[name], v, equal_nan=True), name
    # every instance's own samples are in the joined table unchanged
    plant = load_run(run_dir)["plant"]
    rows = np.searchsorted(res["time"], plant["time"])
    assert np.array_equal(res["plant.z"][rows], plant["z"])


def _dymola_read(path):
    """A Dymola / OpenModelica 'binTrans' result file read as ModelicaRes and DyMat read it."""
    sio = pytest.importorskip("scipy.io")
    m = sio.loadmat(path, chars_as_strings=False)
    rows = lambda a: ["".join(r).rstrip() for r in a]                         # noqa: E731
    assert rows(m["Aclass"]) == ["Atrajectory", "1.1", "", "binTrans"]
    names, descr, info = rows(m["name"].T), rows(m["description"].T), m["dataInfo"]
    blocks = {1: m["data_1"].T, 2: m["data_2"].T}
    out = {}
    for i, name in enumerate(names):
        block, col = int(info[0, i]), int(info[1, i])
        data = blocks[block or 2]
        out[name] = (descr[i], data[:, abs(col) - 1])
    return out


def test_export_mat_round_trips(run_dir, tmp_path):
    pytest.importorskip("scipy.io")
    assert main(["export", str(run_dir), "--format", "mat", "-o", str(tmp_path / "r.mat")]) == 0
    got = _dymola_read(tmp_path / "r.mat")
    t, cols, units = _expected(run_dir)
    assert np.array_equal(got["time"][1], t)
    for name, v in cols.items():
        descr, values = got[name]
        assert np.array_equal(values, v, equal_nan=True), name
        assert descr == (f"[{units[name]}]" if units[name] else ""), name
    params = json.loads((run_dir / "run.json").read_text())["instances"]["ctrl"]["parameters"]
    assert got["ctrl.mass_hat"][1].tolist() == [params["mass_hat"]] * 2      # data_1: start and end


def test_export_parquet_round_trips(run_dir, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    assert main(["export", str(run_dir), "--format", "parquet", "-o", str(tmp_path / "r.parquet")]) == 0
    table = pq.read_table(tmp_path / "r.parquet")
    t, cols, units = _expected(run_dir)
    assert table.column_names == ["time", *cols]
    assert np.array_equal(table["time"].to_numpy(), t)
    for name, v in cols.items():
        assert np.array_equal(table[name].to_numpy(), v, equal_nan=True), name
        meta = table.schema.field(name).metadata or {}
        assert meta.get(b"unit") == (units[name].encode() if units[name] else None), name
    assert json.loads(table.schema.metadata[b"run.json"])["instances"]["plant"]["csv"] == "plant.csv"


def test_export_strings_and_bad_input(tmp_path, monkeypatch, capsys):
    d = _synthetic(tmp_path / "run")
    path, notes = export_run(d, "csv")
    assert path.read_text().splitlines() == ["time,a.p,a.q,b.r,b.tag", '0.0,1.0,10.0,nan,""',
                                             '0.05,1.0,10.0,-1.5,"x"', '0.1,2.0,20.0,-1.5,"x"',
                                             '0.15,2.0,20.0,-2.5,"y, z"', '0.2,3.0,30.0,-2.5,"y, z"']
    if pytest.importorskip("scipy.io"):
        path, notes = export_run(d, "mat")
        assert notes == ["b.tag: a String variable, not written (MAT 4 holds numbers)"]
        assert set(_dymola_read(path)) == {"time", "a.k", "a.p", "a.q", "b.r"}
    assert main(["export", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "run.json").write_text(json.dumps({"instances": {"a": {"csv": None, "recorded": []}}}))
    assert main(["export", str(empty)]) == 2
    assert "no recorded rows" in capsys.readouterr().err and not (empty / "export").exists()
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    assert main(["export", str(d), "--format", "parquet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'quadfmu[export]'" in err[0], err
    assert not (d / "export" / "run.parquet").exists()

"""`quadfmu sweep`: grid and random points, validation, Dask execution on a
2-worker LocalCluster (same metrics as one-by-one runs), resume, and isolation of runs
that fail or kill their worker process."""
from __future__ import annotations

import csv
import json
import sqlite3
from pathlib import Path

import pytest

from orchestrator import load_scenario, run_scenario
from orchestrator_support import generic_fmus
from quadfmu.analysis import flight_metrics
from quadfmu import sweep as S
from quadfmu.sweep import studies as studies_mod
from quadfmu.cli import main

SCEN = Path(__file__).resolve().parents[2] / "scenarios"


def _write(tmp: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_grid_zip_and_random_points_are_reproducible_from_the_seed(tmp_path):
    text = f"""
base = ["{SCEN / 'flight_test_smc.toml'}", "{SCEN / 'flight_test_pid.toml'}"]
[set]
stop = 2.0
[axes]
"connections[mocap->ctrl].delay" = [0.0, 0.05]
attitude.rate = [100, 150, 300]
[zip.noise]
seed = [1, 2]
mocap.seed = [11, 12]
[random]
n = 3
seed = {{SEED}}
[random.draw]
"ctrl.mass_hat" = {{ uniform = [0.8, 1.0] }}
"traj.circle_speed" = {{ choice = [0.5, 1.0] }}
"""
    a = S.parse_sweep(_write(tmp_path, text.replace("{SEED}", "7"), "a.toml"))
    b = S.parse_sweep(_write(tmp_path, text.replace("{SEED}", "7"), "b.toml"))
    c = S.parse_sweep(_write(tmp_path, text.replace("{SEED}", "8"), "c.toml"))
    pa, pb, pc = list(S.points(a)), list(S.points(b)), list(S.points(c))
    assert len(pa) == 2 * 2 * 3 * 2 * 3
    assert pa == pb
    assert [v["ctrl.mass_hat"] for _, v in pa] != [v["ctrl.mass_hat"] for _, v in pc]
    assert all(0.8 <= v["ctrl.mass_hat"] <= 1.0 for _, v in pa)
    # zipped keys move together; the grid is the full product
    assert {(v["seed"], v["mocap.seed"]) for _, v in pa} == {(1, 11), (2, 12)}
    assert {(v["connections[mocap->ctrl].delay"], v["attitude.rate"]) for _, v in pa} == {
        (d, r) for d in (0.0, 0.05) for r in (100, 150, 300)}
    assert a.columns == ["base", "connections[mocap->ctrl].delay", "attitude.rate", "seed", "mocap.seed",
                         "ctrl.mass_hat", "traj.circle_speed"]
    assert a.grid_axes == ["connections[mocap->ctrl].delay", "attitude.rate"]


def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, fmu_dir, capsys):
    base = SCEN / "flight_test_asmc.toml"
    cases = {
        f'base = "{base}"\nbogus = 1\n': "unknown key 'bogus'",
        '[axes]\nseed = [1]\n': "base: missing",
        'base = "nowhere.toml"\n': "no such scenario file",
        f'base = "{base}"\n[axes]\nseed = 3\n': "axes.seed: expected a non-empty list",
        f'base = "{base}"\n[zip.n]\nseed = [1, 2]\nmocap.seed = [1]\n': "zip.n: the lists differ in length",
        f'base = "{base}"\n[random]\nn = 2\n[random.draw]\nseed = {{ normal = [0, 1] }}\n': "random.seed",
        f'base = "{base}"\n[axes]\nconnections[mocap->ctrl].delay = [0.0]\n': "must be quoted",
    }
    for text, needle in cases.items():
        p = _write(tmp_path, text)
        with pytest.raises(S.SweepError) as e:
            S.parse_sweep(p)
        assert needle in str(e.value), (text, e.value.problems)
        assert str(p) in e.value.problems[0]
    # problems of the resolved scenarios (found by load_scenario), every one, before any run
    p = _write(tmp_path, f'base = "{base}"\n[axes]\n"connections[nowhere].delay" = [0.0]\n'
                         'ctrl.not_a_parameter = [1.0, 2.0]\nattitude.rate = [-5]\n')
    with pytest.raises(S.SweepError) as e:
        S.load_sweep(p)
    text = "\n".join(e.value.problems)
    assert "connections[nowhere].delay" in text and "not_a_parameter" in text and "rate" in text
    assert main(["sweep", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "not_a_parameter" in err and str(p) in err
    assert not (tmp_path / "out").exists()


def _small_sweep(tmp_path: Path) -> Path:
    return _write(tmp_path, f"""
name = "small"
base = ["{SCEN / 'flight_test_smc.toml'}", "{SCEN / 'flight_test_pid.toml'}"]
[set]
stop = 2.5
[axes]
"connections[mocap->ctrl].delay" = [0.0, 0.04]
""")


def test_sweep_on_two_workers_equals_one_by_one_and_resumes(tmp_path, fmu_dir):
    # FMUs snapshotted into the sweep's folder (as `quadfmu sweep` does): a rebuild meanwhile changes nothing
    sw = S.load_sweep(_small_sweep(tmp_path), fmu_store=tmp_path / "out" / "fmus")
    assert len(sw.runs) == 4
    assert all(str(tmp_path) in r.overrides["ctrl.fmu"] for r in sw.runs)
    # the key is the scenario resolved against build/fmus: the same whichever folder the sweep writes to
    assert [r.key for r in sw.runs] == [r.key for r in S.load_sweep(_small_sweep(tmp_path)).runs]
    (tmp_path / "empty").mkdir()  # a report before any result: the summary, no plots
    assert S.report(sw, tmp_path / "empty") == [tmp_path / "empty" / "summary.md"]
    out = tmp_path / "out"
    stats = S.execute(sw, out, workers=2, progress=False)
    assert stats == {**stats, "total": 4, "skipped": 0, "completed": 4, "failed": 0}
    rows = {r["key"]: r for r in _rows(out)}
    assert set(rows) == {r.key for r in sw.runs}
    for i, run in enumerate(sw.runs):  # the same scenarios run here, one by one, in this process
        res = run_scenario(run.base, overrides=run.overrides, out_dir=tmp_path / f"ref{i}")
        ref = flight_metrics(res.load())
        assert load_scenario(run.base, overrides=run.overrides).fingerprint() == run.check
        got = rows[run.key]
        assert got["status"] == res.status == "completed"
        assert "recovery_time_s" not in ref and got["recovery_time_s"] == "nan"  # stop before the drop
        assert got["controller"] == run.controller
        assert got["connections[mocap->ctrl].delay"] == repr(run.values["connections[mocap->ctrl].delay"])
        for m in set(S.METRICS) - {"recovery_time_s"}:
            assert float(got[m]) == ref[m], (m, got[m], ref[m])
    assert float(rows[sw.runs[0].key]["rms_error_m"]) > 0

    # rerun into the same folder: everything skipped, nothing started
    stats = S.execute(sw, out, workers=2, progress=False)
    assert (stats["skipped"], stats["completed"], stats["failed"]) == (4, 0, 0)
    # results.csv is an export, never read back: a torn last line of it changes nothing
    text = (out / "results.csv").read_text()
    (out / "results.csv").write_text(text[: text.rindex(",", 0, len(text) - 1)])
    stats = S.execute(sw, out, workers=2, progress=False)
    assert (stats["skipped"], stats["completed"], stats["failed"]) == (4, 0, 0)
    assert (out / "results.csv").read_text() == text
    # an interrupted sweep (two rows stored), a row whose JSON is torn and a foreign row:
    # only the three runs without a complete row of this sweep run again
    con = sqlite3.connect(out / "results.sqlite")
    with con:
        con.execute("DELETE FROM results WHERE key IN (?, ?)", (sw.runs[1].key, sw.runs[3].key))
        con.execute("UPDATE results SET row = substr(row, 1, 40) WHERE key = ?", (sw.runs[2].key,))
        row = {**_rows(out)[0], "key": "from-another-sweep"}
        con.execute("INSERT INTO results VALUES ('from-another-sweep', 'completed', ?, 'now')", (json.dumps(row),))
    con.close()
    stats = S.execute(sw, out, workers=2, progress=False)
    assert (stats["skipped"], stats["completed"], stats["failed"]) == (1, 3, 0)
    assert [r["key"] for r in _rows(out)] == [r.key for r in sw.runs]   # the sweep's order
    files = S.report(sw, out)
    assert (out / "summary.md").read_text().count("(1/1)") == 4
    assert any(f.suffix == ".png" for f in files)


def test_a_run_that_raises_is_a_failed_result(fmu_dir):
    row = S.run_task({"key": "k", "scenario": "/nonexistent/scenario.toml", "overrides": {}})
    assert row["status"] == "failed" and "ScenarioError" in row["reason"] and "nonexistent" in row["reason"]
    # a worker whose files differ from the client's (the key is the client's fingerprint) runs nothing
    row = S.run_task({"key": "0" * 64, "scenario": str(SCEN / "hover.toml"), "overrides": {"stop": 0.1}})
    assert row["status"] == "failed" and "differs on this worker" in row["reason"]


def test_failing_and_worker_killing_runs_are_recorded_and_the_others_complete(tmp_path, capsys, monkeypatch):
    fmu = generic_fmus()["SweepCrasher"]
    _write(tmp_path, f"""
stop = 1.0
[instances.c]
fmu = "{fmu}"
rate = 100
""", "crash.toml")
    p = _write(tmp_path, """
base = "crash.toml"
[zip.case]        # ok, raise (Fatal), os._exit, segfault, ok
"c.mode" = [0, 1, 2, 3, 0]
"c.crash_at" = [0.5, 0.5, 0.5, 0.5, 0.6]
""")
    out = tmp_path / "out"
    monkeypatch.chdir(tmp_path)  # a relative --out (the FMU snapshot paths the workers get are absolute)
    assert main(["sweep", str(p), "--workers", "2", "--out", "out", "--keep-runs"]) == 1
    rows = {r["c.mode"] + "/" + r["c.crash_at"]: r for r in _rows(out)}
    assert len(rows) == 5
    assert rows["0/0.5"]["status"] == rows["0/0.6"]["status"] == "completed"
    assert rows["1/0.5"]["status"] == "failed" and "deliberate exception" in rows["1/0.5"]["reason"]
    for k in ("2/0.5", "3/0.5"):
        assert rows[k]["status"] == "failed" and "worker process died" in rows[k]["reason"], rows[k]
    assert len(list((out / "runs").iterdir())) == 5  # --keep-runs: a run directory per run
    summary = (out / "summary.md").read_text()
    assert summary.count("| failed |") == 3
    assert "2 ran, 3 failed" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["latency_study", "attitude_rate_study"])
def test_shipped_sweeps_validate(name, fmu_dir):
    sw = S.load_sweep(SCEN / "sweeps" / f"{name}.toml")
    assert len(sw.runs) in (40, 48) and {r.controller for r in sw.runs} == {
        "SMC (boundary layer)", "MRAC", "ASMC", "PID"}


def test_reproduce_report_section_from_a_sweep(tmp_path, fmu_dir, monkeypatch):
    studies = tmp_path / "sweeps"
    studies.mkdir()
    _small_sweep(tmp_path).rename(studies / "tiny.toml")
    monkeypatch.setattr(studies_mod, "SHIPPED", studies)
    monkeypatch.setattr(studies_mod, "REPORT_STUDIES", ("tiny",))
    md = S.report_section(tmp_path / "report", workers=2)
    assert "### tiny" in md and "#### `connections[mocap->ctrl].delay`" in md
    figs = [ln for ln in md if ln.startswith("![](figures/sweep_tiny_")]
    assert figs and all((tmp_path / "report" / ln[4:-1]).exists() for ln in figs)
    assert len(_rows(tmp_path / "report" / "sweeps" / "tiny")) == 4

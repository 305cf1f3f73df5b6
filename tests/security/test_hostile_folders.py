"""Hostile folders: a folder a killed run left, a full disk, a sweep
into another command's folder."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from hostile_support import NATIVE, QUADFMU, one_line_exit2, quadfmu, scenario


@pytest.fixture(scope="module")
def traj(fmu_dir):
    return NATIVE / "Trajectory.fmu"


def test_row9_folder_of_a_run_killed_at_its_start_is_recognised_and_reused(tmp_path, traj):
    """kill -9 right after .reserve appeared: the folder holds .lock and .reserve only."""
    from orchestrator import run_scenario
    from orchestrator.runfolder import RESERVE_BYTES

    out = tmp_path / "run"
    out.mkdir()
    (out / ".lock").write_text('{"pid": 999999999, "what": "run"}\n')   # nobody holds it
    (out / ".reserve").write_bytes(bytes(RESERVE_BYTES))
    res = quadfmu("info", out, cwd=tmp_path)
    assert res.returncode == 0 and "EMPTY: a run was killed while it started" in res.stdout, res.stdout + res.stderr
    r = run_scenario(str(scenario(tmp_path / "s.toml", traj)), out_dir=out, force=True)
    assert r.exit_code == 0 and (out / "run.json").is_file() and not (out / ".reserve").exists()


def test_row9_a_foreign_file_still_protects_the_folder(tmp_path, traj):
    from orchestrator import ScenarioError, run_scenario

    out = tmp_path / "run"
    out.mkdir()
    (out / ".reserve").write_bytes(b"")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ScenarioError, match="holds no run"):
        run_scenario(str(scenario(tmp_path / "s.toml", traj)), out_dir=out, force=True)
    assert (out / "notes.txt").read_text() == "mine"


def _unshare_ok() -> bool:
    if not shutil.which("unshare"):
        return False
    return subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _unshare_ok(), reason="needs unshare -m (root) for a small tmpfs")
def test_row10_full_disk_new_out_is_one_line_exit_2(tmp_path, traj):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    scen = scenario(tmp_path / "s.toml", traj)
    script = (f"mount -t tmpfs -o size=64k tmpfs {mnt} && "
              f"(dd if=/dev/zero of={mnt}/fill bs=4k 2>/dev/null; true) && "
              f"exec {QUADFMU} run {scen} --out {mnt}/new --quiet")
    res = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=60)
    err = one_line_exit2(res)
    assert "the disk is full" in err, err


SWEEP = """name = "{name}"
base = ["{scen}"]
[axes]
"traj.hover_altitude" = [1.0, 2.0]
"""


def _sweep(tmp_path, traj, name: str):
    scen = scenario(tmp_path / "s.toml", traj)
    p = tmp_path / f"{name}.toml"
    p.write_text(SWEEP.format(name=name, scen=scen))
    return p


def test_row11_sweep_refuses_a_folder_holding_a_tuning_study(tmp_path, traj):
    out = tmp_path / "study"
    out.mkdir()
    (out / "study.db").write_bytes(b"SQLite format 3\x00")
    (out / "summary.md").write_text("the study's summary")
    res = quadfmu("sweep", _sweep(tmp_path, traj, "one"), "--out", out, "--flavour", "native", cwd=tmp_path)
    err = one_line_exit2(res)
    assert "holds a tuning study" in err, err
    assert (out / "summary.md").read_text() == "the study's summary"


def test_row11_sweep_refuses_the_results_of_another_sweep(tmp_path, traj):
    from quadfmu.sweep import parse_sweep
    from quadfmu.sweep.results import ResultsStore
    from quadfmu.sweep.spec import SweepError

    out = tmp_path / "sw"
    out.mkdir()
    one, other = parse_sweep(_sweep(tmp_path, traj, "one")), parse_sweep(_sweep(tmp_path, traj, "other"))
    ResultsStore(out, one).close()
    with pytest.raises(SweepError, match="holds the results of another sweep \\('one', not 'other'\\)"):
        ResultsStore(out, other)
    ResultsStore(out, one).close()    # the same sweep resumes


@pytest.mark.skipif(not _unshare_ok(), reason="needs unshare -m (root) for a small tmpfs")
def test_row10_disk_full_mid_run_run_json_counts_the_rows_the_csv_holds(tmp_path, traj):
    import json

    mnt = tmp_path / "mnt"
    mnt.mkdir()
    scen = scenario(tmp_path / "s.toml", traj, stop=600, rate=1000)
    script = (f"mount -t tmpfs -o size=768k tmpfs {mnt} && "
              f"{QUADFMU} run {scen} --out {mnt}/run --quiet; echo \"exit=$?\"; "
              f"cat {mnt}/run/run.json; echo; echo \"lines=$(wc -l < {mnt}/run/traj.csv)\"")
    res = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    assert "exit=1" in res.stdout and "Traceback" not in res.stderr, res.stdout[-800:] + res.stderr[-800:]
    body = res.stdout.split("exit=1", 1)[1]
    info = json.loads(body[: body.rindex("lines=")])
    lines = int(body.rsplit("lines=", 1)[1])
    assert "the disk is full" in info["status"]["message"] or "No space" in info["status"]["message"], info["status"]
    assert info["instances"]["traj"]["rows"] == lines - 1, (info["instances"]["traj"]["rows"], lines)

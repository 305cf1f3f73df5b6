"""A sweep's folder against concurrent writers and a killed writer: one sweep per
folder (the second fails at once, naming the first), a sweep killed with SIGKILL resumes
with every run stored exactly once, SIGTERM ends it as Ctrl-C does (exit 143, resumable), and
the watchdog (a gone local worker replaced; no worker at all: the runs still out fail)."""
from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

from orchestrator.folderlock import holder
from orchestrator_support import generic_fmus
from quadfmu.cli import main

QUADFMU = Path(sys.executable).parent / "quadfmu"


def _slow_sweep(tmp: Path, n: int) -> Path:
    """n runs of 1 s wall each (20 steps that sleep 50 ms): slow enough to act on mid-sweep."""
    (tmp / "slow.toml").write_text(f"""
stop = 1.0
[instances.c]
fmu = "{generic_fmus()['SweepCrasher']}"
rate = 20
parameters = {{ sleep = 0.05 }}
""")
    p = tmp / "sweep.toml"
    p.write_text(f'name = "slow"\nbase = "slow.toml"\n[axes]\n"c.crash_at" = {[10.0 + i for i in range(n)]}\n')
    return p


def _start(tmp: Path, sweep: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([QUADFMU, "sweep", sweep, "--workers", "1", "--out", out], cwd=tmp,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)   # its own process group: the workers die with it


def _wait_for(cond, proc: subprocess.Popen, timeout: float = 120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = cond()
        if value:
            return value
        assert proc.poll() is None, f"the sweep ended early: {proc.communicate()}"
        time.sleep(0.05)
    raise AssertionError("timed out")


def _stored(out: Path) -> list[str]:
    """The keys in the database, read while the sweep writes (a second connection)."""
    if not (out / "results.sqlite").exists():
        return []
    con = sqlite3.connect(f"{(out / 'results.sqlite').as_uri()}?mode=ro", uri=True, timeout=30)
    try:
        return [k for (k,) in con.execute("SELECT key FROM results")]
    except sqlite3.OperationalError:   # the table is not created yet
        return []
    finally:
        con.close()


def test_a_second_sweep_into_the_same_folder_fails_at_once(tmp_path, fmu_dir, capsys):
    sweep, out = _slow_sweep(tmp_path, 3), tmp_path / "out"
    first = _start(tmp_path, sweep, out)
    try:
        record = _wait_for(lambda: (holder(out) or {}).get("pid") and holder(out), first)  # record written
        assert record["pid"] == first.pid and record["what"] == "sweep"
        t0 = time.monotonic()
        assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out)]) == 2
        assert time.monotonic() - t0 < 5   # at once: nothing built, resolved or run
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"in use by sweep pid {first.pid}" in err, err
        stdout, stderr = first.communicate(timeout=180)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 0, stderr
    assert "3 ran, 0 failed, 0 already done" in stdout
    assert sorted(_stored(out)) == sorted(set(_stored(out))) and len(_stored(out)) == 3
    assert holder(out) is None   # the first sweep ended: the folder is free


def test_a_killed_sweep_resumes_with_every_run_exactly_once(tmp_path, fmu_dir, capsys):
    sweep, out = _slow_sweep(tmp_path, 5), tmp_path / "out"
    first = _start(tmp_path, sweep, out)
    try:
        _wait_for(lambda: len(_stored(out)) >= 2, first)
    finally:
        os.killpg(first.pid, signal.SIGKILL)
    first.communicate(timeout=60)
    assert first.returncode == -signal.SIGKILL
    done = _stored(out)
    assert 2 <= len(done) < 5
    assert holder(out) is None   # the kernel released the dead sweep's lock
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out)]) == 0
    assert f"{5 - len(done)} ran, 0 failed, {len(done)} already done" in capsys.readouterr().out
    keys = _stored(out)
    assert len(keys) == len(set(keys)) == 5 and set(done) <= set(keys)
    csv_keys = [ln.split(",", 1)[0] for ln in (out / "results.csv").read_text().splitlines()[1:]]
    assert sorted(csv_keys) == sorted(keys)


def test_a_sweep_into_an_unusable_folder_is_one_line_and_exit_2(tmp_path, capsys):
    sweep = _slow_sweep(tmp_path, 2)
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["sweep", str(sweep), "--out", str(f)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"--out {f}: cannot write there (it exists and is not a folder); choose another folder"]


def _group_gone(pgid: int, timeout: float = 20.0) -> bool:
    """The process group is empty (an exited worker is reaped by init shortly after the client)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_sigterm_ends_a_sweep_like_ctrl_c_exit_143_and_it_resumes(tmp_path, fmu_dir, capsys):
    sweep, out = _slow_sweep(tmp_path, 5), tmp_path / "out"
    first = _start(tmp_path, sweep, out)
    try:
        _wait_for(lambda: len(_stored(out)) >= 1, first)
        first.send_signal(signal.SIGTERM)   # the client only, as `kill PID` does
        stdout, stderr = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 143, stderr
    assert "terminated; finished runs are in" in stderr and "Traceback" not in stderr, stderr
    done = _stored(out)
    assert 1 <= len(done) < 5
    assert holder(out) is None
    assert _group_gone(first.pid)   # the client closed its local cluster: no worker left behind
    csv_keys = [ln.split(",", 1)[0] for ln in (out / "results.csv").read_text().splitlines()[1:]]
    assert sorted(csv_keys) == sorted(done)   # the export was written on the way out
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out)]) == 0
    assert f"{5 - len(done)} ran, 0 failed, {len(done)} already done" in capsys.readouterr().out
    keys = _stored(out)
    assert len(keys) == len(set(keys)) == 5 and set(done) <= set(keys)


def test_the_watchdog_replaces_a_gone_local_worker_and_fails_runs_when_no_worker_can_come(tmp_path, monkeypatch):
    """A local cluster's nanny that closes (it gave up restarting its worker: seen under load,
    where the sweep then waited forever) is replaced and the sweep completes; a scheduler
    without any worker for NO_WORKER_S fails the runs still out instead of waiting."""
    import threading

    from dask.distributed import Client, LocalCluster

    from quadfmu import sweep as S
    from quadfmu.execution import service as execution

    sw = S.load_sweep(_slow_sweep(tmp_path, 3))
    clusters = []
    real_open = execution.open_client

    def open_client(scheduler=None, workers=None):
        client, cluster = real_open(scheduler, workers)
        clusters.append(cluster)
        return client, cluster
    monkeypatch.setattr(execution, "open_client", open_client)

    def close_the_nanny():   # once the first result is stored: the only worker's nanny closes for good
        _wait_for(lambda: len(_stored(tmp_path / "a")) >= 1, _Alive())
        cluster = clusters[0]
        (nanny,) = cluster.workers.values()
        cluster.sync(nanny.close)
    t = threading.Thread(target=close_the_nanny, daemon=True)
    t.start()
    stats = S.execute(sw, tmp_path / "a", workers=1, progress=False)
    t.join(5)
    assert (stats["completed"], stats["failed"]) == (3, 0), stats

    monkeypatch.setattr(execution, "NO_WORKER_S", 1.0)
    with LocalCluster(n_workers=0, processes=True, dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        stats = S.execute(sw, tmp_path / "b", progress=False, client=client)
    assert (stats["completed"], stats["failed"]) == (0, 3), stats
    rows = S.read_results(tmp_path / "b")
    assert all("no worker connected to the scheduler for 1 s" in r["reason"] for r in rows), rows


class _Alive:
    """A stand-in for the process _wait_for watches: this process."""

    def poll(self):
        return None

"""A run folder against signals, a second writer, an earlier run and bad output paths.

Each run here is `python -m orchestrator run` in a subprocess (the fmi backend) on the generic
test FMUs; SweepCrasher sleeps in every step, so a signal usually lands inside an FMU call
(where a KeyboardInterrupt would otherwise end the run as an FMU failure)."""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import pytest

from orchestrator import run_scenario
from orchestrator.cli import main as orchestrator_main
from orchestrator.results import read_csv
from orchestrator_support import generic_fmus, write_scenario

SLOW = """
name = "slow"
stop = 100.0
[instances.src]
fmu = "{ClockSource}"
rate = 50
[instances.c]
fmu = "{SweepCrasher}"
rate = 50
parameters = {{ sleep = 0.004 }}
[instances.x]
fmu = "{Integrator}"
continuous = true
[[connections]]
from = "src.time"
to = "x.u"
"""


@pytest.fixture(scope="module")
def slow(tmp_path_factory) -> Path:
    fmus = generic_fmus()
    return write_scenario(tmp_path_factory.mktemp("scen"), SLOW.format(**{k: str(v) for k, v in fmus.items()}))


def _start(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "orchestrator", "run", str(scenario), "--out", str(out),
                             "--quiet", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_started(proc: subprocess.Popen, out: Path, timeout: float = 120.0) -> None:
    """Until run.json exists (the folder is locked and the FMUs are about to be loaded)."""
    t0 = time.monotonic()
    while not (out / "run.json").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the run did not start"
        time.sleep(0.02)


def _check_consistent(out: Path, state: str, code: int, signame: str) -> dict:
    """run.json says how and when the run ended; every CSV is complete up to that time: no torn
    row, as many rows as run.json counts, a discrete instance's points all there up to t, a
    continuous one's state at or after t."""
    info = json.loads((out / "run.json").read_text())
    st = info["status"]
    assert (st["state"], info["exit_code"], st["signal"]) == (state, code, signame), st
    assert st["message"] == f"{state} by {signame} at t={st['t']!r} s" and st["signal_at"]
    t = st["t"]
    for name, inst in info["instances"].items():
        text = (out / inst["csv"]).read_text()
        assert text.endswith("\n") and text.count("\n") == inst["rows"] + 1, (name, inst["rows"])
        times = read_csv(out / inst["csv"])[2][:, 0]
        if inst["continuous"]:
            assert inst["rows"] == inst["steps"] + 1 and times[-1] >= t, (name, times[-3:], t)
        else:
            period = Fraction(inst["period_s"])
            assert inst["rows"] == inst["steps"]
            assert list(times) == [float(k * period) for k in range(len(times))]   # t = tick / base, rounded once
            assert not len(times) or t - float(period) < times[-1] <= t, (name, times[-1], t)
    return info


def test_sigint_at_random_moments_always_ends_the_run_interrupted(slow, tmp_path):
    rng = random.Random(15)
    outs = [tmp_path / f"r{k}" for k in range(20)]
    for batch in (outs[i:i + 4] for i in range(0, len(outs), 4)):   # 4 at a time: 2 cores
        procs = [(_start(slow, out), out) for out in batch]
        for proc, out in procs:
            _wait_started(proc, out)
            time.sleep(rng.uniform(0.0, 0.8))   # in the setup, or somewhere in the loop
            proc.send_signal(signal.SIGINT)
        for proc, out in procs:
            stdout, stderr = proc.communicate(timeout=120)
            assert proc.returncode == 130, (out, stdout, stderr)
            assert "INTERRUPTED: interrupted by SIGINT" in stdout and "Traceback" not in stderr, (stdout, stderr)
            _check_consistent(out, "interrupted", 130, "SIGINT")


def test_sigterm_ends_the_run_terminated(slow, tmp_path):
    out = tmp_path / "run"
    proc = _start(slow, out)
    _wait_started(proc, out)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, (stdout, stderr)
    assert "TERMINATED: terminated by SIGTERM" in stdout
    info = _check_consistent(out, "terminated", 143, "SIGTERM")
    assert info["status"]["t"] > 0   # it got into the loop


def _info(out: Path) -> str:
    r = subprocess.run([sys.executable, "-m", "orchestrator", "info", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_a_killed_run_is_recognised_as_dead(slow, tmp_path):
    out = tmp_path / "run"
    proc = _start(slow, out)
    try:
        _wait_started(proc, out)
        time.sleep(2.5)   # rows flushed (about once per wall second)
        assert f"status: RUNNING (run pid {proc.pid}" in _info(out)
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    text = _info(out)
    assert "status: DEAD: run.json says running, but pid" in text, text
    assert json.loads((out / "run.json").read_text())["process"]["pid"] == proc.pid
    for name in ("src", "c", "x"):   # every CSV has its header, and rows up to the kill
        assert (out / f"{name}.csv").read_text().startswith("time,")
    assert "src: src.csv, last row at t=" in text
    from quadfmu.api import load

    assert load(out).status == "dead"


def test_one_run_per_folder_and_no_mixing_with_an_earlier_run(slow, tmp_path, capsys):
    out = tmp_path / "run"
    first = _start(slow, out)
    try:
        _wait_started(first, out)
        assert orchestrator_main(["run", str(slow), "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 2 and f"in use by run pid {first.pid}" in err[0], err
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    assert first.returncode == 130
    info = _check_consistent(out, "interrupted", 130, "SIGINT")
    assert info["process"]["pid"] == first.pid   # the first run's files only
    # a new run into the folder of an earlier one: refused, unless --force (which empties it first)
    (out / "stale.txt").write_text("from before")
    assert orchestrator_main(["run", str(slow), "--out", str(out), "--quiet", "--set", "stop=0.1"]) == 2
    assert "holds an earlier run" in capsys.readouterr().err and (out / "stale.txt").exists()
    assert orchestrator_main(["run", str(slow), "--out", str(out), "--quiet", "--set", "stop=0.1", "--force"]) == 0
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "run.json").read_text())["process"]["pid"] == os.getpid()
    assert sorted(p.name for p in out.iterdir()) == ["c.csv", "run.json", "src.csv", "x.csv"]   # no .lock left
    # --force never deletes a folder that is not a run's
    other = tmp_path / "notes"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert orchestrator_main(["run", str(slow), "--out", str(other), "--quiet", "--force"]) == 2
    assert "not empty and holds no run" in capsys.readouterr().err and (other / "notes.txt").exists()


def test_out_naming_a_file_is_one_line_and_exit_2(slow, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert orchestrator_main(["run", str(slow), "--out", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"error: --out {f}: cannot write there (it exists and is not a folder); choose another folder"
    assert len(err) == 2 and f.read_text() == "x"
    assert orchestrator_main(["run", str(slow), "--out", str(f / "sub"), "--quiet"]) == 2
    assert "cannot write there" in capsys.readouterr().err


_ROOT = os.geteuid() == 0 and shutil.which("unshare") is not None


@pytest.mark.skipif(not _ROOT, reason="needs root and unshare -m (a private tmpfs as the output filesystem)")
@pytest.mark.parametrize("case", ["read-only", "full before", "full during"])
def test_out_on_a_read_only_or_full_filesystem(case, tmp_path):
    fmus = generic_fmus()
    fast = write_scenario(tmp_path, f"""
stop = 20.0
[instances.src]
fmu = "{fmus['ClockSource']}"
rate = 5000
""", "fast.toml")
    mnt, copy = tmp_path / "mnt", tmp_path / "copy"
    mnt.mkdir()
    opts = {"read-only": "ro,size=1m", "full before": "size=128k", "full during": "size=640k"}[case]
    script = (f"mount -t tmpfs -o {opts} tmpfs {mnt} || exit 99; "
              f"{sys.executable} -m orchestrator run {fast} --out {mnt}/run --quiet; rc=$?; "
              f"cp -a {mnt}/run {copy} 2>/dev/null; exit $rc")
    r = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    if r.returncode == 99:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr}")
    assert "Traceback" not in r.stderr, r.stderr
    if case == "read-only":
        assert r.returncode == 2 and r.stderr.splitlines()[0].startswith(f"error: --out {mnt}/run: cannot write there (")
        assert "Read-only file system" in r.stderr and not copy.exists()
    elif case == "full before":   # not even room for the run's reserve: nothing runs
        assert r.returncode == 2, r.stderr
        assert "cannot write there (the disk is full)" in r.stderr.splitlines()[0]
    else:   # the disk fills during the run: failed, and run.json says why
        assert r.returncode == 1, (r.stdout, r.stderr)
        info = json.loads((copy / "run.json").read_text())
        st = info["status"]
        assert st["state"] == "failed" and info["exit_code"] == 1
        assert "cannot write the results" in st["message"] and "No space left on device" in st["message"]
        assert "FAILED: cannot write the results" in r.stdout
        assert not (copy / ".reserve").exists()

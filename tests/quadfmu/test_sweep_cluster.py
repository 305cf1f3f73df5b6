"""Sweeps on workers that share no filesystem with the client: a scheduler and two
workers started with Dask's own commands, each worker in its own mount namespace in which the
checkout and the client's output folders are hidden (tmpfs over them), its Python a venv
outside the checkout with the project installed from a wheel. The FMUs reach the workers by
content (quadfmu.sweep.cluster), the results come back as data."""
from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from orchestrator_support import generic_fmus
from quadfmu import sweep as S

ROOT = Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"
BIN = Path(sys.executable).parent

pytestmark = [
    pytest.mark.skipif(os.geteuid() != 0, reason="needs root for a mount namespace per worker (unshare -m)"),
    pytest.mark.skipif(shutil.which("unshare") is None, reason="no unshare(1) on this machine"),
]


def _worker_venv(where: Path) -> Path:
    """A venv outside the checkout: the project installed non-editable from its wheel; the
    dependencies are this environment's own (its site-packages linked file by file, without the
    editable quadfmu: the same versions, which the environment check compares, and no download)."""
    venv = where / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300)
    ours = Path(next(p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()))
    theirs = venv / ours.relative_to(Path(sys.prefix))

    def link(src, dst):
        try:
            os.link(src, dst)
        except OSError:  # another filesystem
            shutil.copy2(src, dst)

    skip = shutil.ignore_patterns("__editable__*", "quadfmu-*.dist-info", "__pycache__")
    shutil.copytree(ours, theirs, ignore=skip, copy_function=link, dirs_exist_ok=True, symlinks=True)
    wheels = where / "wheel"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT)],
                   check=True, timeout=600, cwd=where, capture_output=True)
    wheel = next(wheels.glob("quadfmu-*.whl"))
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, timeout=600, cwd=where, capture_output=True)
    return venv


class Cluster:
    def __init__(self, base: Path, venv: Path, hidden: list[Path]):
        self.base, self.venv, self.hidden, self.workers = base, venv, hidden, {}
        env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0",
               "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0"}
        sfile = base / "scheduler.json"
        self.scheduler = subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sfile)], env=env, cwd=base, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=open(base / "scheduler.log", "w"))
        t0 = time.monotonic()
        while not sfile.exists() or not sfile.read_text().strip():
            assert self.scheduler.poll() is None and time.monotonic() - t0 < 120, (base / "scheduler.log").read_text()
            time.sleep(0.1)
        time.sleep(0.2)
        self.address = json.loads(sfile.read_text())["address"]

    def start_worker(self, name: str, pythonpath: Path | None = None) -> subprocess.Popen:
        """A `dask worker` (with its nanny) in its own mount namespace: the checkout and the
        client's output folders are empty tmpfs there (checked before it starts)."""
        local = self.base / f"local-{name}"
        local.mkdir(exist_ok=True)
        mounts = [f"mount -t tmpfs none {shlex.quote(str(d))}" for d in self.hidden]
        probe = [f'test -z "$(ls -A {shlex.quote(str(d))})"' for d in self.hidden]
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        if pythonpath:
            env["PYTHONPATH"] = str(pythonpath)
        cmd = [str(self.venv / "bin" / "python"), "-m", "dask", "worker", self.address, "--name", name, "--nworkers", "1",
               "--nthreads", "1", "--no-dashboard", "--local-directory", str(local), "--death-timeout", "60"]
        script = " && ".join(mounts + probe + ["exec " + " ".join(map(shlex.quote, cmd))])
        log = open(self.base / f"worker-{name}.log", "w")
        proc = subprocess.Popen(["unshare", "-m", "--propagation", "private", "sh", "-c", script], env=env,
                                cwd=local, start_new_session=True, stdout=log, stderr=log)  # cwd: not hidden
        self.workers[name] = proc
        return proc

    def log(self, name: str) -> str:
        return (self.base / f"worker-{name}.log").read_text()[-3000:]

    def stop_worker(self, name: str) -> None:
        proc = self.workers.pop(name)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def close(self) -> None:
        for name in list(self.workers):
            self.stop_worker(name)
        os.killpg(self.scheduler.pid, signal.SIGKILL)
        self.scheduler.wait(timeout=30)


def _names(client) -> set[str]:
    return {w["name"] for w in client.scheduler_info(n_workers=-1)["workers"].values()}


def _wait(cond, what: str, timeout: float = 180.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from dask.distributed import Client

    base = tmp_path_factory.mktemp("cluster")
    out = tmp_path_factory.mktemp("client-out")  # every client output folder of this module
    venv = _worker_venv(tmp_path_factory.mktemp("worker-python"))
    c = Cluster(base, venv, [ROOT, out])
    client = None
    try:
        for name in ("w1", "w2"):
            c.start_worker(name)
        client = Client(c.address, timeout=60)
        _wait(lambda: {"w1", "w2"} <= _names(client) or any(p.poll() is not None for p in c.workers.values()),
              "two workers")
        for name, p in c.workers.items():
            assert p.poll() is None, f"worker {name} ended:\n{c.log(name)}"
        yield SimpleNamespace(c=c, client=client, out=out, address=c.address)
    finally:
        if client is not None:
            client.close()
        c.close()


def _local_rows(sw) -> dict:
    """The same runs in this process (the client's FMU paths): what a local run gives."""
    return {r.key: S.run_task({"key": r.key, "check": r.check, "scenario": r.scenario, "overrides": r.overrides})
            for r in sw.runs}


def test_a_sweep_runs_on_workers_that_see_none_of_the_clients_files(cluster, fmu_dir):
    (cluster.out / "a").mkdir()
    p = cluster.out / "a" / "sweep.toml"
    p.write_text(f"""
name = "remote"
base = ["{SCEN / 'flight_test_smc.toml'}", "{SCEN / 'flight_test_pid.toml'}"]
[set]
stop = 1.5
[axes]
attitude.rate = [100, 300]
""")
    sw = S.parse_sweep(p)
    out = cluster.out / "a" / "out"
    stats, _ = S.run_in_folder(sw, out, scheduler=cluster.address, build=False, progress=False, keep_runs=True)
    assert stats["completed"] == 4 and stats["failed"] == 0, S.read_results(out)
    rows = {r["key"]: r for r in S.read_results(out)}
    local = _local_rows(sw)
    assert set(rows) == set(local)
    for key, row in rows.items():
        assert row["status"] == local[key]["status"] == "completed", row
        for m in ("t_end_s", *S.METRICS):
            a, b = float(row[m]), float(local[key][m])
            assert a == b or (a != a and b != b), f"{m}: {a} on the cluster, {b} locally"
    # --keep-runs: each run's folder came back as data into the client's DIR/runs
    assert sorted(d.name for d in (out / "runs").iterdir()) == sorted(k[:16] for k in rows)
    assert all((out / "runs" / k[:16] / "run.json").is_file() for k in rows)


def test_a_run_that_kills_its_worker_fails_alone(cluster):
    fmu = generic_fmus()["SweepCrasher"]
    d = cluster.out / "b"
    d.mkdir()
    (d / "crash.toml").write_text(f'stop = 1.0\n[instances.c]\nfmu = "{fmu}"\nrate = 100\n')
    p = d / "sweep.toml"
    p.write_text('base = "crash.toml"\n[zip.case]\n"c.mode" = [0, 2, 0]\n"c.crash_at" = [0.5, 0.5, 0.6]\n')
    out = d / "out"
    stats, _ = S.run_in_folder(S.parse_sweep(p), out, scheduler=cluster.address, build=False, progress=False)
    rows = {f"{r['c.mode']}/{r['c.crash_at']}": r for r in S.read_results(out)}
    assert stats["completed"] == 2 and stats["failed"] == 1, rows
    assert rows["0/0.5"]["status"] == rows["0/0.6"]["status"] == "completed"
    assert rows["2/0.5"]["status"] == "failed" and "worker process died" in rows["2/0.5"]["reason"]
    # the nannies restart the killed workers
    _wait(lambda: {"w1", "w2"} <= _names(cluster.client), "the workers back")


def test_a_worker_with_another_quadfmu_version_is_refused(cluster):
    from quadfmu.sweep.cluster import EnvironmentCheck, check_workers

    client = cluster.client
    fake = cluster.c.base / "fake-quadfmu"
    (fake / "quadfmu-9.9.9.dist-info").mkdir(parents=True, exist_ok=True)
    (fake / "quadfmu-9.9.9.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: quadfmu\nVersion: 9.9.9\n")
    here = S.cluster.environment()["quadfmu"]
    # connected before the sweep: refused before any run (SweepError: one line naming it)
    try:
        client.unregister_worker_plugin(EnvironmentCheck.name)
    except Exception:  # noqa: BLE001 - not registered yet
        pass
    cluster.c.start_worker("odd", pythonpath=fake)
    _wait(lambda: "odd" in _names(client), "the odd worker")
    with pytest.raises(S.SweepError) as e:
        check_workers(client, "python")
    assert len(e.value.problems) == 1, e.value.problems
    line = e.value.problems[0]
    odd = next(a for a, w in client.scheduler_info(n_workers=-1)["workers"].items() if w["name"] == "odd")
    assert f"worker {odd} refused: quadfmu 9.9.9 there, {here} here" in line, line
    cluster.c.stop_worker("odd")
    _wait(lambda: "odd" not in _names(client), "the odd worker gone")
    # joining later: refused by the plugin, its line reaches the client, the worker leaves
    lines: list[str] = []
    check_workers(client, "python", on_refused=lines.append)
    proc = cluster.c.start_worker("odd2", pythonpath=fake)
    _wait(lambda: lines, "the refusal of the late worker")
    assert "refused: quadfmu 9.9.9 there" in lines[0], lines
    _wait(lambda: proc.poll() is not None, "the late worker to close", timeout=60)
    assert "odd2" not in _names(client)
    cluster.c.workers.pop("odd2")


def test_a_tuning_study_runs_on_the_cluster(cluster, fmu_dir):
    import optuna

    from quadfmu.cli import main

    d = cluster.out / "tune"
    d.mkdir()
    p = d / "tune.toml"
    p.write_text(f"""
name = "remote"
controller = "asmc"
[sampler]
kind = "random"
seed = 3
pruning = false
[gains]
K_psi = [2.0, 4.0]
[training]
scenarios = ["{SCEN / 'hover.toml'}"]
seeds = [101]
[training.set]
stop = 0.5
""")
    out = d / "out"
    assert main(["tune", str(p), "--out", str(out), "--trials", "2", "--scheduler", cluster.address]) == 0
    study = optuna.load_study(study_name="remote", storage=f"sqlite:///{out / 'study.db'}")
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE"]

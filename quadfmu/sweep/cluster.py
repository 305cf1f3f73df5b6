"""Workers that share no filesystem with the client: the FMUs travel by content and every
worker's environment is checked before it runs anything.

- :class:`FMUFile` (a Dask ``WorkerPlugin``, one per FMU, named by its sha256): the client
  registers it once per sweep; the scheduler hands it to every worker, running or joining
  later; its ``setup`` verifies the bytes against the sha256 and writes them once into the
  worker's own local folder (``<worker local_directory>/quadfmu-fmus/<sha256>/NAME.fmu``).
- :func:`localize` (in the task): the run's FMU paths (the client's ``DIR/fmus`` snapshot)
  swapped for the worker's copies, each verified against its sha256 before anything runs.
- :func:`environment` / :func:`differences`: the versions that matter (Python minor, quadfmu,
  fmpy, numpy, pythonfmu for the python flavour, the platform); :func:`check_workers` asks every
  connected worker and refuses a mismatch (one line per worker, raised as ``SweepError``, before
  any run); :class:`EnvironmentCheck` (a ``WorkerPlugin``) does the same on a worker that joins
  later: it logs the line to the client (topic :data:`REFUSED_TOPIC`) and closes that worker,
  whose tasks go elsewhere (:func:`refused_here` makes a task on it reschedule).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

REFUSED_TOPIC = "quadfmu-worker-refused"
_CACHE = "quadfmu-fmus"
_VERIFIED: dict = {}  # worker-local path -> (size, mtime_ns) of a file whose sha256 was checked


def _sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _cache_dir() -> Path:
    from distributed import get_worker

    return Path(get_worker().local_directory) / _CACHE


class FMUFile(WorkerPlugin):
    """One FMU by content: ``setup`` writes it into the worker's local folder after checking
    its sha256 (a file already there with the right content is kept). Idempotent: registered
    again (the next sweep), the scheduler keeps the one it has."""

    idempotent = True

    def __init__(self, sha256: str, name: str, data: bytes):
        self.sha256, self.name, self.data = sha256, name, data

    def setup(self, worker):
        if _sha256_bytes(self.data) != self.sha256:
            raise RuntimeError(f"FMU {self.name}: the bytes received do not have sha256 {self.sha256}")
        dst = Path(worker.local_directory) / _CACHE / self.sha256 / self.name
        if dst.exists() and dst.stat().st_size == len(self.data):
            return
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
        tmp.write_bytes(self.data)
        os.replace(tmp, dst)


def fmu_table(overrides) -> dict[str, str]:
    """{client path: sha256} of every FMU named by the ``INST.fmu`` keys of the override dicts."""
    from orchestrator.fmufiles import sha256_file

    table: dict[str, str] = {}
    for ov in overrides:
        for k, v in ov.items():
            if k.endswith(".fmu") and v not in table:
                table[v] = sha256_file(Path(v))
    return table


def ship_fmus(client, table: dict[str, str]) -> None:
    """Register one :class:`FMUFile` per distinct FMU (idempotent: a plugin already on the
    scheduler is not sent again), so every worker, present or future, holds each by content.
    The scheduler keeps them for workers that join later (memory: the distinct FMUs used)."""
    for path, sha in sorted(table.items(), key=lambda kv: kv[1]):
        client.register_plugin(FMUFile(sha, Path(path).name, Path(path).read_bytes()), name=f"quadfmu-fmu-{sha}-{Path(path).name}")


def localize(overrides: dict, fmus: dict[str, str]) -> dict:
    """The run's overrides with each FMU path of the client replaced by this worker's copy,
    verified against its sha256 (once per file and process); raises RuntimeError naming the
    FMU if the copy is missing or differs."""
    from orchestrator.fmufiles import sha256_file

    cache = _cache_dir()
    out = dict(overrides)
    for k, v in overrides.items():
        if not k.endswith(".fmu") or v not in fmus:
            continue
        sha = fmus[v]
        local = cache / sha / Path(v).name
        if not local.is_file():
            raise RuntimeError(f"{k}: FMU {Path(v).name} (sha256 {sha[:16]}) is not on this worker "
                               f"({local} missing: the FMUFile plugin did not run here)")
        st = local.stat()
        if _VERIFIED.get(local) != (st.st_size, st.st_mtime_ns):
            if sha256_file(local) != sha:
                raise RuntimeError(f"{k}: this worker's copy {local} does not have sha256 {sha}")
            _VERIFIED[local] = (st.st_size, st.st_mtime_ns)
        out[k] = str(local)
    return out


def pack_folder(folder: Path) -> bytes:
    """A run's folder as zip bytes (a kept run folder travels back to the client as data)."""
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(Path(folder).rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(folder).as_posix())
    return buf.getvalue()


def unpack_folder(data: bytes, folder: Path) -> None:
    """The client side of :func:`pack_folder` (replaces ``folder``)."""
    import io
    import shutil
    import zipfile

    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        for n in z.namelist():  # names written by pack_folder: relative, no '..'
            if n.startswith("/") or ".." in Path(n).parts:
                raise RuntimeError(f"run folder archive: unexpected member {n!r}")
        z.extractall(folder)


# ---------------------------------------------------------------------------- environment

_PACKAGES = ("quadfmu", "fmpy", "numpy", "pythonfmu")


def environment() -> dict:
    """The versions that matter on this process: Python minor, the packages, the platform."""
    import platform
    import sys
    from importlib.metadata import PackageNotFoundError, version

    env = {"python": f"{sys.version_info.major}.{sys.version_info.minor}",
           "platform": f"{platform.system()}-{platform.machine()}"}
    for p in _PACKAGES:
        try:
            env[p] = version(p)
        except PackageNotFoundError:
            env[p] = "not installed"
    return env


def differences(here: dict, there: dict, flavour: str) -> list[str]:
    """'KEY A there, B here' for every key that matters for ``flavour`` (the native flavour's
    FMUs hold no Python: pythonfmu is not compared)."""
    keys = ["python", "platform", "quadfmu", "fmpy", "numpy"] + (["pythonfmu"] if flavour == "python" else [])
    return [f"{k} {there.get(k, '?')} there, {here.get(k, '?')} here" for k in keys if there.get(k) != here.get(k)]


def refusal(address: str, diffs: list[str]) -> str:
    return (f"worker {address} refused: " + "; ".join(diffs)
            + " (install the client's versions on it: README 'Sweeps', 'An existing Dask cluster')")


class EnvironmentCheck(WorkerPlugin):
    """The client's environment; a worker whose own differs is refused: the line goes to the
    client (``REFUSED_TOPIC``) and the worker closes before it runs a task."""

    name = "quadfmu-environment-check"

    def __init__(self, expected: dict, flavour: str):
        self.expected, self.flavour = expected, flavour

    def setup(self, worker):
        diffs = differences(self.expected, environment(), self.flavour)
        worker._quadfmu_refused = refusal(worker.address, diffs) if diffs else None
        if diffs:
            worker.log_event(REFUSED_TOPIC, worker._quadfmu_refused)
            worker.loop.add_callback(worker.close, reason="quadfmu: environment differs from the client's",
                                     nanny=True)


def refused_here() -> bool:
    """In a task: True if this worker was refused (its tasks are rescheduled elsewhere)."""
    from distributed import get_worker

    try:
        return bool(getattr(get_worker(), "_quadfmu_refused", None))
    except ValueError:  # not in a worker
        return False


def check_workers(client, flavour: str, on_refused=None) -> None:
    """Refuse a worker whose environment differs from this process's, before any run: raises
    ``SweepError`` with one line per differing worker. Then registers :class:`EnvironmentCheck`
    for workers that join later (their line goes to ``on_refused``, default: stderr)."""
    import sys

    from .spec import SweepError

    here = environment()
    theirs = client.run(environment)
    lines = [refusal(addr, d) for addr, env in sorted(theirs.items())
             if (d := differences(here, env, flavour))]
    if lines:
        raise SweepError(lines)
    say = on_refused or (lambda line: print(line, file=sys.stderr))
    client.subscribe_topic(REFUSED_TOPIC, lambda event: say(event[1]))
    client.register_plugin(EnvironmentCheck(here, flavour), name=EnvironmentCheck.name)


def prepare_workers(client, overrides, flavour: str = "python") -> dict[str, str]:
    """What a caller does before it submits :func:`quadfmu.sweep.run_task` tasks: check every
    worker's environment (:func:`check_workers`), ship the FMUs the override dicts name
    (:func:`ship_fmus`) and return their table, the ``"fmus"`` entry of each task's spec."""
    check_workers(client, flavour)
    table = fmu_table(overrides)
    ship_fmus(client, table)
    return table

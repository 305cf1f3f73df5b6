"""Running a sweep's pending runs: :func:`execute` holds the folder's lock and the results
database, submits every pending run to the execution service (:mod:`quadfmu.execution`: a local
cluster of worker processes or an existing scheduler; its signal handling, retry of a dead
worker's run and watchdog) and stores each result as it arrives. SIGINT / SIGTERM end the sweep
with :class:`SweepInterrupted` once the results in hand are stored (``quadfmu sweep`` exits 130 or
143; a rerun resumes).
"""
from __future__ import annotations

import time
from pathlib import Path

from quadfmu.execution import Interrupted, open_service

from .results import ResultsStore
from .spec import Run, Sweep
from .task import run_task

# a signal ended the sweep: the service's Interrupted (``signum``, ``exit_code`` 130 / 143)
SweepInterrupted = Interrupted


def _failed_row(run: Run, reason: str) -> dict:
    return {"key": run.key, "status": "failed", "t_end_s": float("nan"), "reason": reason,
            "wall_time_s": float("nan")}


def execute(sw: Sweep, out: Path, scheduler: str | None = None, workers: int | None = None,
            keep_runs: bool = False, progress: bool = True, client=None, flavour: str = "python") -> dict:
    """Run the sweep's pending runs; returns {"total", "skipped", "completed", "failed", "wall_s"}.
    ``client``: an existing dask Client to use (not closed here). Holds ``out``'s lock for the
    duration (raises ``orchestrator.folderlock.FolderBusy`` if another process writes there).
    Every worker's environment is checked first and the FMUs reach the workers by content
    (:mod:`.cluster`; ``flavour`` says which versions matter): a worker needs no file of
    this machine, and the results (and ``keep_runs``' folders) come back as data.
    SIGINT / SIGTERM (main thread): :class:`SweepInterrupted` once the results so far are stored."""
    from orchestrator.folderlock import lock_folder

    with lock_folder(out, "sweep"):
        res = ResultsStore(out, sw)
        try:
            return _execute(sw, out, res, scheduler, workers, keep_runs, progress, client, flavour)
        finally:
            res.close()


def _execute(sw: Sweep, out: Path, res: ResultsStore, scheduler, workers, keep_runs, progress, client,
             flavour) -> dict:
    pending = [r for r in sw.runs if r.key not in res.done]
    stats = {"total": len(sw.runs), "skipped": len(sw.runs) - len(pending), "completed": 0, "failed": 0}
    t0 = time.perf_counter()
    if pending:
        from .cluster import prepare_workers

        with open_service(scheduler, workers, client) as service:
            # SweepError before any run for a worker that differs; the FMUs by content
            fmus = prepare_workers(service.client, [r.overrides for r in pending], flavour)
            bar = _progress(len(pending), stats["skipped"]) if progress else None
            try:
                specs = _specs(pending, fmus, out, keep_runs, service)
                for run in pending:
                    service.submit(run_task, specs[run.key], tag=run)
                for done in service.completed():
                    run = done.tag
                    row = done.value if done.ok else _failed_row(run, done.reason)
                    _store(run, row, out, res)
                    ok = row["status"] != "failed"
                    stats["completed" if ok else "failed"] += 1
                    if bar:
                        bar.advance(postfix=f"{stats['completed']} done, {stats['failed']} failed")
            finally:
                if bar:
                    bar.close()
    stats["wall_s"] = time.perf_counter() - t0
    return stats


def _progress(total: int, skipped: int):
    """The sweep's bar (orchestrator.progress: whole lines when stderr is not a terminal)."""
    from orchestrator.progress import Progress

    return Progress(total, desc="sweep" + (f" ({skipped} already done)" if skipped else ""), unit="run")


def _is_local(service) -> bool:
    from dask.distributed import LocalCluster

    return isinstance(service.cluster or getattr(service.client, "cluster", None), LocalCluster)


def _specs(pending: list[Run], fmus: dict, out: Path, keep_runs: bool, service) -> dict[str, dict]:
    """key -> the task's spec (:func:`run_task`). No fingerprint check on the worker (its FMU
    paths are its own): the sha256 of every FMU is verified there instead, the scenario
    travels as data. --keep-runs: a local cluster's workers write DIR/runs/KEY themselves (a
    run that kills its worker leaves its folder); other workers return the folder as data."""
    local = _is_local(service)
    specs = {}
    for run in pending:
        run_dir = str(out / "runs" / run.key[:16]) if keep_runs and local else (True if keep_runs else None)
        specs[run.key] = {"key": run.key, "check": None, "fmus": fmus, "scenario": run.scenario,
                          "overrides": run.overrides, "run_dir": run_dir}
    return specs


def _store(run: Run, row: dict, out: Path, res: ResultsStore) -> None:
    """One result into the database (a shipped run folder unpacked first)."""
    from .cluster import unpack_folder

    if "run_files" in row:
        unpack_folder(row.pop("run_files"), out / "runs" / run.key[:16])
    res.add({**row, "controller": run.controller, **run.values})

"""Running a sweep's pending runs on Dask: the scheduler settings, the client (a local
cluster of worker processes or an existing scheduler) and :func:`execute`."""
from __future__ import annotations

import os
import time
from pathlib import Path

from .progress import SweepProgress
from .results import ResultsStore
from .spec import Run, Sweep
from .task import run_task


def dask_config() -> dict:
    """The scheduler settings of a sweep: a task whose worker dies is failed at once
    (not retried on another worker), and a worker holds one task at a time, so a
    dying worker takes down only the run that killed it."""
    return {"distributed.scheduler.allowed-failures": 0,
            "distributed.scheduler.worker-saturation": 1.0}


def open_client(scheduler: str | None = None, workers: int | None = None):
    """(client, cluster or None): a LocalCluster of worker processes, or an existing scheduler."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set(dask_config())
    # a lost result is recomputed, a dead worker is a failed row: no log lines on the progress bar
    logging.getLogger("distributed.client").setLevel(logging.ERROR)
    if scheduler:
        return Client(scheduler), None
    import signal
    import threading

    n = workers or os.cpu_count() or 1
    # the worker processes inherit SIGINT ignored: Ctrl-C reaches this process only, which
    # cancels the runs and closes the cluster (no traceback from every worker)
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, memory_limit=0)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    return Client(cluster), cluster


def _failed_row(run: Run, exc: BaseException) -> dict:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        reason = ("the worker process died while running it, twice (KilledWorker: an FMU took its host "
                  "down)")
    else:
        reason = f"{type(exc).__name__}: {exc}"
    return {"key": run.key, "status": "failed", "t_end_s": float("nan"), "reason": reason}


def execute(sw: Sweep, out: Path, scheduler: str | None = None, workers: int | None = None,
            keep_runs: bool = False, progress: bool = True, client=None, flavour: str = "python") -> dict:
    """Run the sweep's pending runs; returns {"total", "skipped", "completed", "failed", "wall_s"}.
    ``client``: an existing dask Client to use (not closed here). Holds ``out``'s lock for the
    duration (raises ``orchestrator.folderlock.FolderBusy`` if another process writes there).
    Every worker's environment is checked first and the FMUs reach the workers by content
    (:mod:`.cluster`; ``flavour`` says which versions matter): a worker needs no file of
    this machine, and the results (and ``keep_runs``' folders) come back as data."""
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
    if not pending:
        stats["wall_s"] = 0.0
        return stats
    own = client is None
    cluster = None
    try:
        if own:
            client, cluster = open_client(scheduler, workers)
        else:
            import dask

            dask.config.set(dask_config())
        from dask.distributed import as_completed

        from distributed import KilledWorker

        from .cluster import prepare_workers, unpack_folder

        from dask.distributed import LocalCluster

        local = isinstance(cluster or getattr(client, "cluster", None), LocalCluster)
        # SweepError before any run for a worker that differs; the FMUs by content
        fmus = prepare_workers(client, [r.overrides for r in pending], flavour)
        bar = SweepProgress(len(pending), stats["skipped"]) if progress else None
        by_future, specs, attempts = {}, {}, {}

        def submit(run, i, attempt):
            fut = client.submit(run_task, specs[run.key],
                                key=f"quadfmu-run-{run.key[:20]}-{os.getpid()}-{int(t0)}-{attempt}",
                                pure=False, priority=-i)
            by_future[fut] = run
            attempts[run.key] = attempt
            return fut

        for i, run in enumerate(pending):
            # no fingerprint check on the worker (its FMU paths are its own): the sha256 of
            # every FMU is verified there instead, the scenario travels as data
            # --keep-runs: a local cluster's workers write DIR/runs/KEY themselves (a run that
            # kills its worker leaves its folder); other workers return the folder as data
            run_dir = str(out / "runs" / run.key[:16]) if keep_runs and local else (True if keep_runs else None)
            specs[run.key] = {"key": run.key, "check": None, "fmus": fmus, "scenario": run.scenario,
                              "overrides": run.overrides, "run_dir": run_dir}
            submit(run, i, 1)
        try:
            ac = as_completed(list(by_future))
            for fut in ac:
                run = by_future.pop(fut)
                try:
                    row = fut.result()
                except KilledWorker as e:
                    # a worker that dies fails every task it held, the run that killed it and
                    # possibly one already handed to it: run each such task once more, alone
                    # on a fresh worker; a run that kills its worker twice is the culprit
                    if attempts[run.key] < 2:
                        ac.add(submit(run, 0, 2))
                        continue
                    row = _failed_row(run, e)
                    row["wall_time_s"] = float("nan")
                except Exception as e:  # noqa: BLE001 - a lost task: recorded
                    row = _failed_row(run, e)
                    row["wall_time_s"] = float("nan")
                if "run_files" in row:
                    unpack_folder(row.pop("run_files"), out / "runs" / run.key[:16])
                row = {**row, "controller": run.controller, **run.values}
                res.add(row)
                ok = row["status"] != "failed"
                stats["completed" if ok else "failed"] += 1
                if bar:
                    bar.update(ok)
        except KeyboardInterrupt:
            client.cancel(list(by_future))
            raise
        finally:
            if bar:
                bar.finish()
    finally:
        if own and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    stats["wall_s"] = time.perf_counter() - t0
    return stats

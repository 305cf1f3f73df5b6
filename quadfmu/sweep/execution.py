"""Running a sweep's pending runs on Dask: the scheduler settings, the client (a local
cluster of worker processes or an existing scheduler) and :func:`execute`.

:func:`execute` holds the folder's lock and the results database; :class:`_Batch` submits
every pending run as a task, collects the results as they arrive (a run whose worker died
is run once more, one such run at a time) and watches the cluster between them:

* SIGINT and SIGTERM only set a flag (``orchestrator.signals.deferred_signals``): the
  collection stops after the result in hand is stored, the runs still out are cancelled
  and :class:`SweepInterrupted` (a KeyboardInterrupt) is raised with the signal's number
  (``quadfmu sweep`` exits 130 or 143; a rerun resumes);
* the watchdog: a local cluster whose worker is gone for good (its nanny closed instead of
  restarting it) gets a fresh worker; when no worker is left and none can come (a local
  cluster that cannot start one, or an existing scheduler without a worker for
  :data:`NO_WORKER_S`), the runs still out are recorded as failed with the reason, so the
  sweep ends instead of waiting forever.
"""
from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

from .progress import SweepProgress
from .results import ResultsStore
from .spec import Run, Sweep
from .task import run_task

# an existing scheduler without any worker this long: the runs still out are failed
NO_WORKER_S = 60.0
# a local cluster: how many workers the watchdog starts in place of ones gone for good
REPLACEMENTS_PER_WORKER = 3
_TICK_S = 0.2        # the collection's poll of the signal flag
_WATCH_EVERY_S = 1.0  # the watchdog's look at the cluster


class SweepInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the sweep; every result received before is stored.
    ``signum``; ``exit_code`` 128 + signum (130, 143)."""

    def __init__(self, signum: int):
        import signal

        super().__init__(f"sweep stopped by {signal.Signals(signum).name}")
        self.signum, self.exit_code = signum, 128 + signum


def dask_config() -> dict:
    """The settings of a sweep. Scheduler: a task whose worker dies is failed at once (not
    retried on another worker), and a worker holds one task at a time, so a dying worker takes
    down only the run that killed it. Workers (those of a local cluster, which inherit this
    process's config; workers started elsewhere keep theirs): no statistical profiler (it samples
    the running task's stack every 10 ms for the dashboard, which a sweep does not show) and the
    event-loop tick and system monitor at 1 s and 5 s instead of 20 ms and 0.5 s: a worker's own
    threads took 0.14 s of CPU beside a 0.65 s run with the defaults, 0.02 s with these (a 40 s
    flight test on one local worker, median of 6, load 9-11)."""
    return {"distributed.scheduler.allowed-failures": 0,
            "distributed.scheduler.worker-saturation": 1.0,
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "5s"}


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
    n = workers or os.cpu_count() or 1
    # the worker processes ignore SIGINT (worker_signals, preloaded): Ctrl-C reaches this process
    # only, which cancels the runs and closes the cluster (no traceback from every worker); this
    # process does not ignore it meanwhile (_connected defers it: a signal while the cluster
    # starts ends the sweep once it has started, it is never lost)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, preload=[_WORKER_SIGNALS],
                           dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, memory_limit=0)
    return Client(cluster), cluster


_WORKER_SIGNALS = "quadfmu.sweep.worker_signals"


def _failed_row(run: Run, exc: BaseException | str) -> dict:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        reason = ("the worker process died while running it, twice (KilledWorker: an FMU took its host "
                  "down)")
    elif isinstance(exc, str):
        reason = exc
    else:
        reason = f"{type(exc).__name__}: {exc}"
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

        with _connected(client, scheduler, workers) as (client, cluster):
            # SweepError before any run for a worker that differs; the FMUs by content
            fmus = prepare_workers(client, [r.overrides for r in pending], flavour)
            bar = SweepProgress(len(pending), stats["skipped"]) if progress else None
            try:
                batch = _Batch(client, cluster, _specs(pending, fmus, out, keep_runs, client, cluster))
                for run, row in batch.results(pending):
                    _store(run, row, out, res)
                    ok = row["status"] != "failed"
                    stats["completed" if ok else "failed"] += 1
                    if bar:
                        bar.update(ok)
            finally:
                if bar:
                    bar.finish()
    stats["wall_s"] = time.perf_counter() - t0
    return stats


@contextlib.contextmanager
def _connected(client, scheduler, workers):
    """(client, cluster or None): the caller's client (left open), or one of :func:`open_client` (closed)."""
    if client is not None:
        import dask

        dask.config.set(dask_config())
        yield client, None
        return
    from orchestrator.signals import deferred_signals

    with deferred_signals() as early:   # SIGINT / SIGTERM while the cluster starts: a flag
        client, cluster = open_client(scheduler, workers)
    try:
        if early.signum:
            raise SweepInterrupted(early.signum)
        yield client, cluster
    finally:
        with deferred_signals() as late:   # and while it closes (distributed's tracebacks otherwise)
            client.close()
            if cluster is not None:
                cluster.close()
    if late.signum:
        raise SweepInterrupted(late.signum)


def _is_local(client, cluster) -> bool:
    from dask.distributed import LocalCluster

    return isinstance(cluster or getattr(client, "cluster", None), LocalCluster)


def _specs(pending: list[Run], fmus: dict, out: Path, keep_runs: bool, client, cluster) -> dict[str, dict]:
    """key -> the task's spec (:func:`run_task`). No fingerprint check on the worker (its FMU
    paths are its own): the sha256 of every FMU is verified there instead, the scenario
    travels as data. --keep-runs: a local cluster's workers write DIR/runs/KEY themselves (a
    run that kills its worker leaves its folder); other workers return the folder as data."""
    local = _is_local(client, cluster)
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


class _Batch:
    """The pending runs as Dask tasks: :meth:`results` submits them and yields (run, row) as
    they complete, with the retry, the signal flag and the watchdog of the module docstring."""

    def __init__(self, client, cluster, specs: dict[str, dict]):
        self.client, self.cluster, self.specs = client, cluster, specs
        self.by_future: dict = {}
        self.attempts: dict[str, int] = {}
        self.retries: list[Run] = []     # runs whose worker died, waiting for their second attempt
        self.retrying: str | None = None  # the key of the second attempt in flight (one at a time)
        self.t0 = int(time.time())
        self.ac = None
        self.no_worker_since: float | None = None
        self.replaced = 0
        self._watched = 0.0

    def submit(self, run: Run, priority: int, attempt: int):
        fut = self.client.submit(run_task, self.specs[run.key],
                                 key=f"quadfmu-run-{run.key[:20]}-{os.getpid()}-{self.t0}-{attempt}",
                                 pure=False, priority=priority)
        self.by_future[fut] = run
        self.attempts[run.key] = attempt
        return fut

    def results(self, pending: list[Run]):
        from dask.distributed import as_completed

        from orchestrator.signals import deferred_signals

        # with_results: as_completed fetches each result in the background, so a result that must
        # be recomputed (its worker died before handing it over) never blocks this loop
        self.ac = as_completed([self.submit(run, -i, 1) for i, run in enumerate(pending)],
                               with_results=True, raise_errors=False)
        with deferred_signals() as flag:
            try:
                while not self.ac.is_empty() or self.retries:
                    ready = self.ac.next_batch(block=False)
                    for fut, value in ready:   # every result in hand is stored, also after a signal
                        item = self._row(fut, value)
                        if item is not None:
                            yield item
                    if flag.signum:
                        raise SweepInterrupted(flag.signum)
                    if not ready:
                        yield from self._watch()
                        with self.ac.thread_condition:
                            self.ac.thread_condition.wait(timeout=_TICK_S)
            except BaseException:
                self.client.cancel(list(self.by_future))
                raise

    def _row(self, fut, value) -> tuple[Run, dict] | None:
        """(run, row) of a finished task, or None when it was submitted again."""
        from distributed import KilledWorker

        run = self.by_future.pop(fut)
        if run.key == self.retrying:
            self.retrying = None
        exc = None if fut.status == "finished" else (value[1] if isinstance(value, tuple) and len(value) == 3
                                                     else value)
        if isinstance(exc, KilledWorker) and self.attempts[run.key] < 2:
            # a worker that dies fails every task it held: the run that killed it and any
            # other handed to it. Each such run gets a second attempt, one at a time, so
            # that no other run shares its worker; a run that kills its worker twice is the
            # culprit
            self.retries.append(run)
            item = None
        elif exc is None:
            item = run, value
        else:
            item = run, _failed_row(run, exc if isinstance(exc, BaseException)
                                    else f"the task ended {fut.status} ({exc!r})")
        if self.retrying is None and self.retries:
            self.retrying = self.retries[0].key
            self.ac.add(self.submit(self.retries.pop(0), 0, 2))
        return item

    def _watch(self):
        """About once a second: replace a local worker gone for good; with no worker left and
        none to come, yield a failed row for every run still out (the sweep then ends)."""
        now = time.monotonic()
        if now - self._watched < _WATCH_EVERY_S or not (self.by_future or self.retries):
            return
        self._watched = now
        reason = None
        if self.cluster is not None:
            reason = self._replace_gone_workers()
        elif not self.client.scheduler_info().get("workers"):
            self.no_worker_since = self.no_worker_since or now
            if now - self.no_worker_since >= NO_WORKER_S:
                reason = (f"no worker connected to the scheduler for {NO_WORKER_S:.0f} s (start workers "
                          f"and rerun the sweep: it resumes)")
        else:
            self.no_worker_since = None
        if reason is None:
            return
        self.client.cancel(list(self.by_future))
        self.ac.clear()   # the cancelled tasks are not waited for
        for fut, run in list(self.by_future.items()):
            del self.by_future[fut]
            yield run, _failed_row(run, reason)
        while self.retries:
            run = self.retries.pop(0)
            yield run, _failed_row(run, reason)

    def _replace_gone_workers(self) -> str | None:
        """A local cluster: a nanny that closed (it gave up restarting its worker process, seen
        under heavy load) is replaced by a new one under the same name. The reason to fail
        the runs still out when no worker is left and no more may be started, else None."""
        from distributed.core import Status

        gone = [name for name, w in list(self.cluster.workers.items())
                if getattr(w, "status", None) in (Status.closed, Status.closing, Status.failed)]
        limit = REPLACEMENTS_PER_WORKER * max(1, len(self.cluster.worker_spec))
        if gone and self.replaced < limit:
            for name in gone:
                self.cluster.workers.pop(name, None)
            self.replaced += len(gone)
            self.cluster.scale(len(self.cluster.worker_spec))   # starts the missing ones
            return None
        if gone and len(gone) == len(self.cluster.workers):
            return (f"no worker left: the local cluster's {len(gone)} worker(s) closed and "
                    f"{self.replaced} replacement(s) were started (rerun the sweep: it resumes)")
        return None

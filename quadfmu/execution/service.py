"""The service (:class:`Service`), its Dask settings and its clients; the contract is the package's docstring."""
from __future__ import annotations

import contextlib
import os
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from orchestrator.signals import Interrupted, StopFlag, deferred_signals

# an existing scheduler without any worker this long: the tasks still out end with the reason
NO_WORKER_S = 60.0
# a local cluster: how many workers the watchdog starts in place of ones gone for good, per worker
REPLACEMENTS_PER_WORKER = 3
_TICK_S = 0.1          # the collection's look at the signal flag while no result is ready
_WATCH_EVERY_S = 1.0   # the watchdog's look at the cluster
_WORKER_SIGNALS = "quadfmu.execution.worker_signals"
DIED_TWICE = ("the worker process died while running it, twice (KilledWorker: an FMU took its host down)")


def dask_config() -> dict:
    """The settings of the service. Scheduler: a task whose worker dies is failed at once (the
    service retries it itself, alone), and a worker holds one task at a time, so a dying worker
    takes down only the task it was running. Workers (those of a local cluster, which inherit this
    process's config; workers started elsewhere keep theirs): no statistical profiler (it samples
    the running task's stack every 10 ms for a dashboard nobody reads here) and the event-loop tick
    and system monitor at 1 s and 5 s instead of 20 ms and 0.5 s, which cut a worker's own CPU
    beside a run about sevenfold (benchmarks/README.md, the sweep throughput notes)."""
    return {"distributed.scheduler.allowed-failures": 0,
            "distributed.scheduler.worker-saturation": 1.0,
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "5s"}


def open_client(scheduler: str | None = None, workers: int | None = None):
    """(client, cluster or None): a LocalCluster of ``workers`` worker processes (default one per
    core, one thread each), or a client of the existing ``scheduler``."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set(dask_config())
    # a lost result is recomputed, a dead worker is a failed task: no log lines on the progress bar
    logging.getLogger("distributed.client").setLevel(logging.ERROR)
    if scheduler:
        return Client(scheduler), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, preload=[_WORKER_SIGNALS],
                           dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, memory_limit=0)
    return Client(cluster), cluster


@contextlib.contextmanager
def open_service(scheduler: str | None = None, workers: int | None = None, client=None) -> Iterator["Service"]:
    """``with open_service(...) as service:`` a local cluster of ``workers`` processes (default one
    per core), the existing ``scheduler``, or ``client`` (the caller's: left open). For the whole
    block, from before the cluster starts to after it closes, SIGINT and SIGTERM only set the
    service's flag: :meth:`Service.completed` raises :class:`Interrupted` at its next look, and a
    block that ends without collecting raises it on the way out (main thread; elsewhere signals
    are the main thread's business)."""
    with deferred_signals() as flag:
        own = client is None
        if own:
            client, cluster = open_client(scheduler, workers)
        else:
            import dask

            dask.config.set(dask_config())
            cluster = None
        try:
            yield Service(client, cluster, flag)
            if flag.signum:
                raise Interrupted(flag.signum)
        finally:
            if own:   # distributed prints tracebacks when a signal interrupts the closing: deferred too
                client.close()
                if cluster is not None:
                    cluster.close()


@dataclass(eq=False)
class Ticket:
    """One submitted task: ``tag`` is the caller's (what the task was for)."""
    fn: Callable
    args: tuple
    cost: float
    tag: Any
    seq: int
    attempt: int = 1
    future: Any = field(default=None, repr=False)


@dataclass
class Done:
    """How a task ended: ``value`` (its return value), or ``error`` and ``reason`` (one line)."""
    ticket: Ticket
    value: Any = None
    error: BaseException | None = None
    reason: str = ""

    @property
    def tag(self):
        return self.ticket.tag

    @property
    def ok(self) -> bool:
        return self.error is None

    def result(self):
        """The task's return value; its exception raised here when it failed."""
        if self.error is not None:
            raise self.error
        return self.value


class Service:
    """Tasks on a Dask client (the package's docstring says what every caller is guaranteed)."""

    def __init__(self, client, cluster=None, flag: StopFlag | None = None):
        from dask.distributed import as_completed

        self.client, self.cluster = client, cluster
        self._flag = flag if flag is not None else StopFlag()   # open_service's deferred signals
        # with_results: each result is fetched in the background, so a result that must be
        # recomputed (its worker died before handing it over) never blocks the collection
        self._ac = as_completed(with_results=True, raise_errors=False)
        self._out: dict = {}               # future -> Ticket, for every task still out
        self._retries: list[Ticket] = []   # tasks whose worker died, waiting for their second attempt
        self._retrying: Ticket | None = None
        self._seq, self._stamp = 0, uuid.uuid4().hex[:12]   # keys unique across services and clients
        self._watched, self._no_worker_since, self._replaced = 0.0, None, 0

    @property
    def workers(self) -> int:
        """The workers connected now (at least 1)."""
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    @property
    def busy(self) -> bool:
        """Some task submitted has not been yielded by :meth:`completed` yet."""
        return bool(self._out or self._retries)

    def submit(self, fn: Callable, *args, cost: float = 0.0, tag=None) -> Ticket:
        """``fn(*args)`` on a worker; among the tasks waiting, the highest ``cost`` starts first."""
        t = Ticket(fn, args, float(cost), tag, self._seq)
        self._seq += 1
        self._send(t)
        return t

    def _send(self, t: Ticket) -> None:
        name = getattr(t.fn, "__name__", "task").strip("_").replace("_", "-")
        t.future = self.client.submit(t.fn, *t.args, key=f"{name}-{self._stamp}-{t.seq}-{t.attempt}",
                                      pure=False, priority=t.cost)
        self._out[t.future] = t
        self._ac.add(t.future)

    def cancel(self, tickets) -> None:
        """These tasks are not run (or their result is dropped); :meth:`completed` never yields them."""
        for t in list(tickets):
            if self._out.pop(t.future, None) is not None:
                t.future.cancel()
            if t in self._retries:
                self._retries.remove(t)

    def completed(self) -> Iterator[Done]:
        """One :class:`Done` per task as tasks end, until none is out (more may be submitted meanwhile).
        A signal (open_service's flag): the results in hand are yielded, then :class:`Interrupted`.
        Leaving the loop early (an exception, ``break``) cancels every task still out."""
        flag = self._flag
        try:
            while self.busy:
                ready = self._ac.next_batch(block=False)
                for fut, value in ready:   # every result in hand is yielded, also after a signal
                    done = self._done(fut, value)
                    if done is not None:
                        yield done
                if flag.signum:
                    raise Interrupted(flag.signum)
                if not ready:
                    yield from self._watch()
                    with self._ac.thread_condition:   # a result put before this look is not waited for
                        if not self._ac.has_ready():
                            self._ac.thread_condition.wait(timeout=_TICK_S)
            if flag.signum:
                raise Interrupted(flag.signum)
        except BaseException:
            self.cancel([*self._out.values(), *self._retries])
            raise

    def map(self, fn: Callable, arglists: list[tuple], costs: list[float] | None = None) -> list[Done]:
        """``fn(*args)`` for each of ``arglists``, their :class:`Done` in that order (nothing else may be out)."""
        if self.busy:
            raise RuntimeError("Service.map: other tasks are still out; collect them first")
        tickets = [self.submit(fn, *args, cost=costs[i] if costs else 0.0, tag=i) for i, args in enumerate(arglists)]
        out: list[Done | None] = [None] * len(tickets)
        for done in self.completed():
            out[done.tag] = done
        return out

    def _done(self, fut, value) -> Done | None:
        """The Done of a finished future; None when it was cancelled or is submitted once more."""
        from distributed import KilledWorker

        t = self._out.pop(fut, None)
        if t is None:
            return None
        if t is self._retrying:
            self._retrying = None
        done = None
        if fut.status == "finished":
            done = Done(t, value)
        else:
            exc = value[1] if isinstance(value, tuple) and len(value) == 3 else value
            if isinstance(exc, KilledWorker) and t.attempt < 2:
                # a worker that dies fails every task it held: each gets a second attempt, one at a
                # time, so that no other retried task shares its worker
                self._retries.append(t)
            elif isinstance(exc, KilledWorker):
                done = Done(t, error=exc, reason=DIED_TWICE)
            elif isinstance(exc, BaseException):
                done = Done(t, error=exc, reason=f"{type(exc).__name__}: {exc}")
            else:
                why = f"the task ended {fut.status} ({exc!r})"
                done = Done(t, error=RuntimeError(why), reason=why)
        if self._retrying is None and self._retries:
            self._retrying = self._retries.pop(0)
            self._retrying.attempt = 2
            self._send(self._retrying)
        return done

    def _watch(self) -> Iterator[Done]:
        """About once a second: replace a local worker gone for good; with no worker left and
        none to come, a failed Done for every task still out."""
        now = time.monotonic()
        if now - self._watched < _WATCH_EVERY_S or not self.busy:
            return
        self._watched = now
        reason = None
        if self.cluster is not None:
            reason = self._replace_gone_workers()
        elif not self.client.scheduler_info().get("workers"):
            self._no_worker_since = self._no_worker_since or now
            if now - self._no_worker_since >= NO_WORKER_S:
                reason = (f"no worker connected to the scheduler for {NO_WORKER_S:.0f} s (start workers and "
                          f"rerun: a sweep or a study resumes)")
        else:
            self._no_worker_since = None
        if reason is None:
            return
        left = [*self._out.values(), *self._retries]
        self.cancel(left)
        self._retrying = None
        self._ac.clear()   # the cancelled tasks are not waited for
        for t in left:
            yield Done(t, error=RuntimeError(reason), reason=reason)

    def _replace_gone_workers(self) -> str | None:
        """A local cluster: a nanny that closed (it gave up restarting its worker process, seen
        under heavy load) is replaced by a new one under the same name. The reason to end the
        tasks still out when no worker is left and no more may be started, else None."""
        from distributed.core import Status

        gone = [name for name, w in list(self.cluster.workers.items())
                if getattr(w, "status", None) in (Status.closed, Status.closing, Status.failed)]
        limit = REPLACEMENTS_PER_WORKER * max(1, len(self.cluster.worker_spec))
        if gone and self._replaced < limit:
            for name in gone:
                self.cluster.workers.pop(name, None)
            self._replaced += len(gone)
            self.cluster.scale(len(self.cluster.worker_spec))   # starts the missing ones
            return None
        if gone and len(gone) == len(self.cluster.workers):
            return (f"no worker left: the local cluster's {len(gone)} worker(s) closed and "
                    f"{self._replaced} replacement(s) were started (rerun: a sweep or a study resumes)")
        return None

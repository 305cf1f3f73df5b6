"""The one execution service: sweep, tune and reproduce hand their work to it and receive results.

A caller opens a :class:`Service` (:func:`open_service`: a local cluster of worker processes, an
existing Dask scheduler, or a client the caller owns), submits tasks (a picklable function and its
arguments, with an optional ``cost``: among the tasks waiting for a worker the costliest starts
first, equal costs in submission order) and iterates :meth:`Service.completed`, which yields one
:class:`Done` per task as tasks end, in any order; a caller may submit more tasks or cancel some while
it iterates.

Every caller gets the same guarantees, written once here:

* **signals**: for the whole ``with open_service(...)`` block (the cluster starting, the tasks
  submitted and collected, the caller's own work between results, the cluster closing) SIGINT and
  SIGTERM only set the service's flag (``orchestrator.signals.deferred_signals``), so no exception
  is ever raised inside the caller's bookkeeping or a library's call; the collection yields the
  results already in hand, cancels the tasks still out and raises :class:`Interrupted` (a
  KeyboardInterrupt: ``signum``, ``exit_code`` 130 / 143), and a block that ends without
  collecting raises it on the way out. The worker
  processes of a local cluster ignore SIGINT (:mod:`.worker_signals`), so Ctrl-C at a terminal
  reaches the caller's process only;
* **dead workers**: a task whose worker process died (an FMU can take its host down) is submitted
  once more, alone among the retried tasks, so that a task that kills its worker twice is the
  culprit and the only task it takes down; its :class:`Done` then carries the reason;
* **the watchdog**: a local cluster's worker gone for good (its nanny closed instead of restarting
  it) is replaced, up to :data:`REPLACEMENTS_PER_WORKER` per worker; when no worker is left and none
  can come (that limit reached, or an existing scheduler without any worker for
  :data:`NO_WORKER_S`), every task still out ends with the reason, so the caller never waits forever.

Progress is the caller's to show, with the one reporter of every long command,
``orchestrator.progress.Progress``.
"""
from __future__ import annotations

from orchestrator.signals import Interrupted

from .service import NO_WORKER_S, REPLACEMENTS_PER_WORKER, Done, Service, dask_config, open_client, open_service

__all__ = ["Done", "Interrupted", "NO_WORKER_S", "REPLACEMENTS_PER_WORKER", "Service", "dask_config",
           "open_client", "open_service"]

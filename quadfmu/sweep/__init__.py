"""`quadfmu sweep`: parameter sweeps of scenarios on Dask (`dask.distributed`).

One module per concern, in the order a sweep goes through them:

| module | what lives there |
|---|---|
| :mod:`.spec` | the sweep-file format (its docstring), the data model (:class:`Sweep`, :class:`Run`), :func:`parse_sweep`, :func:`points` |
| :mod:`.resolve` | every run resolved and checked with ``orchestrator.load_scenario``, its key, the FMU snapshot in ``DIR/fmus/`` |
| :mod:`.task` | :func:`run_task`: one run in a worker process, returns a small dict (never raises) |
| :mod:`.results` | the row schema (:data:`METRICS`), the database ``DIR/results.sqlite`` (:class:`ResultsStore`: one transaction per result, resuming) and its export ``DIR/results.csv`` |
| :mod:`.cluster` | workers that share no filesystem with the client: the FMUs by content (a worker plugin per sha256), the workers' environment check, run folders as data |
| :mod:`.execution` | :func:`execute`: the pending runs through the execution service (:mod:`quadfmu.execution`: local cluster or ``--scheduler``), each result stored as it arrives |
| :mod:`.summary` | ``summary.md`` and the plots (:func:`report`) |
| :mod:`.studies` | the shipped studies as the last section of ``quadfmu reproduce --sweeps`` |
| :mod:`.command` | :func:`run_in_folder` (lock, build, resolve, execute, report: what every caller does) and the ``quadfmu sweep`` command with its exit codes |

Everything a caller needs is importable from here (``from quadfmu import sweep as S``).
"""
from .command import run_in_folder, sweep_command
from quadfmu.execution import dask_config, open_client

from .execution import SweepInterrupted, execute
from .resolve import load_sweep, resolve
from .results import DONE_STATUSES, METRICS, ResultsStore, csv_columns, read_results
from .spec import Run, Sweep, SweepError, parse_sweep, points
from .studies import REPORT_STUDIES, SHIPPED, report_section
from .summary import plot, report, summarize
from .task import run_task

__all__ = ["DONE_STATUSES", "METRICS", "REPORT_STUDIES", "SHIPPED", "ResultsStore", "Run", "Sweep",
           "SweepError", "SweepInterrupted", "csv_columns", "dask_config", "execute", "load_sweep",
           "open_client", "parse_sweep", "plot", "points", "read_results", "report", "report_section",
           "resolve", "run_in_folder", "run_task", "summarize", "sweep_command"]

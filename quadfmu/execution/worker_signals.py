"""Preloaded by the worker processes of the service's local cluster (``open_client``): SIGINT
ignored, so that Ctrl-C at a terminal (sent to the whole process group) reaches the caller's
process only, which cancels the tasks and closes the cluster (no traceback from every worker).
The caller's process itself never ignores it (a signal while the cluster starts is honoured once
it has started)."""
from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)

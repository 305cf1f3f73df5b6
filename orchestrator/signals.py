"""SIGINT and SIGTERM during a run: a flag the master loop reads between communication points.

While :class:`deferred_signals` is active (the whole of a run, from before the first FMU call
to after the last), SIGINT (Ctrl-C) and SIGTERM (``kill``, ``timeout``, systemd, container
runtimes) only set :attr:`StopFlag.signum`; no exception is ever raised inside an FMU call
(a Python FMU's code runs in this interpreter, and a KeyboardInterrupt raised there would
end the run as an FMU failure). The loop ends the run after the current point, as
``interrupted`` (SIGINT, exit code 130) or ``terminated`` (SIGTERM, 143); the previous
handlers are restored when the block ends. A further signal while the run finishes is
recorded (``count``) and changes nothing.

Outside the main thread (a Dask worker's task thread) handlers cannot be installed: the block
changes nothing there (signals go to the main thread, which is not inside the FMU calls). A
signal the process ignores (``SIG_IGN``: ``nohup``, a worker started with SIGINT ignored)
stays ignored.
"""
from __future__ import annotations

import signal
import threading
import time

# signal -> (run status, exit code: 128 + the signal's number, the shell's convention)
ENDINGS = {signal.SIGINT: ("interrupted", 128 + signal.SIGINT),
           signal.SIGTERM: ("terminated", 128 + signal.SIGTERM)}


class RunInterrupted(KeyboardInterrupt):
    """Raised by ``run_scenario`` after a run that a signal ended, once the run directory is
    finished and the handlers are restored: ``result`` (the RunResult), ``signum``. A
    KeyboardInterrupt, so that a caller's loop over runs stops as it did on Ctrl-C."""

    def __init__(self, result, signum: int):
        super().__init__(f"{result.status} by {signal.Signals(signum).name}")
        self.result, self.signum = result, signum


class StopFlag:
    """``signum`` (0 until a signal arrives), ``at`` (its wall-clock time, s since the epoch),
    ``count`` (signals received)."""

    __slots__ = ("signum", "at", "count")

    def __init__(self):
        self.signum, self.at, self.count = 0, None, 0

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else ""

    @property
    def ending(self) -> tuple[str, int]:
        """(status, exit code) of a run ended by this signal."""
        return ENDINGS[self.signum]


class deferred_signals:
    """``with deferred_signals() as flag:`` SIGINT and SIGTERM set ``flag`` instead of acting."""

    def __init__(self, signums=tuple(ENDINGS)):
        self.signums = signums
        self.flag = StopFlag()
        self._old: dict = {}

    def _handler(self, signum, frame):
        flag = self.flag
        flag.count += 1
        if not flag.signum:
            flag.signum, flag.at = signum, time.time()

    def __enter__(self) -> StopFlag:
        if threading.current_thread() is threading.main_thread():
            for s in self.signums:
                old = signal.getsignal(s)
                if old is signal.SIG_IGN:
                    continue
                self._old[s] = old
                signal.signal(s, self._handler)
        return self.flag

    def __exit__(self, *exc) -> None:
        for s, old in self._old.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)
        self._old.clear()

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

A console command is covered from its first instant (:func:`command_signals`, the first
statement of its ``main``, before any heavy import: a KeyboardInterrupt raised inside
``import numpy`` printed tracebacks and even crashed the interpreter): SIGINT and SIGTERM only
set the command's flag while it starts. A run (:class:`deferred_signals`) adopts a signal
that came before it, so it ends at once with the signal's status; a command that wants
exceptions from then on calls :func:`release` once its imports are done (a pending signal
raises :class:`Interrupted` there; later SIGINT raises KeyboardInterrupt and SIGTERM
:class:`Interrupted`). ``toplevel.guarded_main`` turns a recorded signal into the exit code
128 + its number and one line. This module imports nothing but the standard library.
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


class Interrupted(KeyboardInterrupt):
    """A signal ended the command outside a run: ``signum``, ``exit_code`` (130, 143)."""

    def __init__(self, signum: int):
        super().__init__(f"{ENDINGS[signum][0]} by {signal.Signals(signum).name}")
        self.signum, self.exit_code = signum, ENDINGS[signum][1]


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
        _record(self.flag, signum)
        if _COMMAND is not None:
            _record(_COMMAND, signum)

    def __enter__(self) -> StopFlag:
        if _COMMAND is not None and _COMMAND.signum and not self.flag.signum:
            self.flag.signum, self.flag.at = _COMMAND.signum, _COMMAND.at   # came before the block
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


def _record(flag: StopFlag, signum: int) -> None:
    flag.count += 1
    if not flag.signum:
        flag.signum, flag.at = signum, time.time()


_COMMAND: StopFlag | None = None   # the console command's flag (command_signals)


def command_signals() -> StopFlag:
    """The first statement of a console command's ``main``: SIGINT and SIGTERM set the command's
    flag (main thread; a signal the process ignores stays ignored)."""
    global _COMMAND
    _COMMAND = flag = StopFlag()
    hold()
    return flag


def hold() -> None:
    """SIGINT and SIGTERM set the command's flag again (after :func:`release`: while the command
    ends, ``toplevel.guarded_main``). Nothing without :func:`command_signals`."""
    flag = _COMMAND
    if flag is None or threading.current_thread() is not threading.main_thread():
        return

    def flag_only(signum, frame):
        _record(flag, signum)
    for s in ENDINGS:
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, flag_only)


def pending() -> int:
    """The number of the first signal the command received (0: none; no command_signals: 0)."""
    return _COMMAND.signum if _COMMAND is not None else 0


def release() -> None:
    """The command's start-up is over: a signal received so far raises :class:`Interrupted`
    here; from now on SIGINT raises KeyboardInterrupt and SIGTERM :class:`Interrupted` (each
    also recorded in the command's flag). Nothing without :func:`command_signals`."""
    flag = _COMMAND
    if flag is None:
        return
    if threading.current_thread() is threading.main_thread():
        def raising(signum, frame):
            _record(flag, signum)
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise Interrupted(signum)
        for s in ENDINGS:
            if signal.getsignal(s) is not signal.SIG_IGN:
                signal.signal(s, raising)
    if flag.signum:
        raise Interrupted(flag.signum)

"""The progress reporter of every long command (a run, a sweep, a tuning study, a reproduction).

:class:`Progress` is tqdm's bar on a terminal.  On any other stream (a log file, a pipe, a CI
console) it writes tqdm's same text as whole lines (ASCII bar), at most one every
``log_every`` wall seconds, plus one when it closes, so a log gets a few readable lines instead of
one line of thousands of ``\\r``-joined characters.

* ``Progress(total, desc, unit)``; ``set(n)`` (an absolute position, e.g. the simulated time) or
  ``advance(k)``; ``postfix`` on either: text after the counts (``"3 done, 1 failed"``);
* ``note(text)``: a line of its own (a failed trial) that does not break the bar;
* ``close()``: the last state, then the line ends (idempotent).

:class:`ProgressBar` is the simulated-time bar of one run (``update(sim_t)``, ``close(sim_t)``),
with the real-time factor (simulated seconds per wall second) as its postfix.
"""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: float, desc: str = "", unit: str = "it", stream=None,
                 log_every: float = 10.0, min_interval: float = 0.2, bar_format: str | None = None):
        self.total, self.desc, self.unit = total, desc, unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar_format, self.log_every = bar_format, log_every
        self.n, self.postfix = 0, ""
        self.t0 = time.perf_counter()
        self._last = -1e9
        self._bar = None
        self._closed = False
        self._dirty = True          # a state not written yet (the non-terminal lines)
        if self.tty:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit=unit, file=self.stream, mininterval=min_interval,
                             bar_format=bar_format, leave=True, **_size(self.stream))

    def line(self) -> str:
        """The current state as one line (tqdm's text, ASCII bar)."""
        from tqdm import tqdm

        return tqdm.format_meter(self.n, self.total, time.perf_counter() - self.t0, prefix=self.desc,
                                 unit=self.unit, postfix=self.postfix or None, ascii=True, ncols=100,
                                 bar_format=self.bar_format)

    def set(self, n: float, postfix: str | None = None, force: bool = False, total: float | None = None) -> None:
        """Position ``n`` (of ``total``: changed when given, e.g. a total that grows)."""
        if self._closed:
            return
        if total is not None and total != self.total:
            self.total = total
            if self._bar is not None:
                self._bar.total = total
        if postfix is not None:
            self.postfix = postfix
        if self._bar is not None:
            if postfix is not None:
                self._bar.set_postfix_str(postfix, refresh=False)
            self._bar.update(n - self._bar.n)
            if force:
                self._bar.refresh()
            self.n = n
            return
        self.n, self._dirty = n, True
        now = time.perf_counter()
        if force or now - self._last >= self.log_every:
            self._last, self._dirty = now, False
            self._write(self.line() + "\n")

    def advance(self, k: float = 1, postfix: str | None = None) -> None:
        self.set(self.n + k, postfix)

    def note(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self._write(text + "\n")

    def close(self) -> None:
        if self._closed:
            return
        if self._bar is not None:
            self._bar.refresh()
            self._bar.close()
        elif self._dirty:
            self.set(self.n, force=True)
        self._closed = True

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):   # the stream went away: progress is never worth an error
            pass


def _size(stream) -> dict:
    """{} (tqdm measures the terminal), or a width and height where the terminal reports none
    (a pty without a size, where tqdm would draw nothing)."""
    import os

    try:
        size = os.get_terminal_size(stream.fileno())
    except (OSError, ValueError, AttributeError):
        return {"ncols": 100, "nrows": 24}
    return {} if size.columns > 0 and size.lines > 0 else {"ncols": 100, "nrows": 24}


class ProgressBar:
    """One run's simulated time from ``t_start`` to ``t_stop`` (the run observer's bar)."""

    FORMAT = "{desc}: {percentage:5.1f}%|{bar}| t={n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]"

    def __init__(self, t_start: float, t_stop: float, stream=None, label: str = "", log_every: float = 5.0):
        self.t0, self.t1 = float(t_start), float(t_stop)
        self.wall0 = time.perf_counter()
        self.progress = Progress(max(self.t1 - self.t0, 0.0), desc=label or "run", unit="s", stream=stream,
                                 log_every=log_every, bar_format=self.FORMAT)

    def _postfix(self, sim_t: float) -> str:
        wall = time.perf_counter() - self.wall0
        rtf = (sim_t - self.t0) / wall if wall > 0 else float("inf")
        return f"x{rtf:.1f} real time"

    def update(self, sim_t: float, force: bool = False) -> None:
        done = min(max(sim_t - self.t0, 0.0), self.t1 - self.t0)
        self.progress.set(done, self._postfix(sim_t), force=force)

    def close(self, sim_t: float) -> None:
        self.update(sim_t)
        self.progress.close()

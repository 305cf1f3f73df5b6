"""The sweep's progress line on stderr."""
from __future__ import annotations

import sys
import time


class SweepProgress:
    """runs done, failed and remaining, with an estimate of the time left (stderr)."""

    def __init__(self, total: int, skipped: int, stream=None, width: int = 24):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        n = self.done + self.failed
        todo = self.total - n
        el = time.perf_counter() - self.t0
        eta = f"~{el / n * todo:.0f} s left" if n else "estimating"
        k = int(round(self.width * n / self.total)) if self.total else self.width
        return (f"sweep [{'#' * k}{'-' * (self.width - k)}] {self.done} done, {self.failed} failed, "
                f"{todo} remaining" + (f" ({self.skipped} already done)" if self.skipped else "") +
                f"; {el:.0f} s, {eta}")

    def update(self, ok: bool | None = None, force: bool = False) -> None:
        if ok is True:
            self.done += 1
        elif ok is False:
            self.failed += 1
        now = time.perf_counter()
        if force or now - self._last >= (0.2 if self.tty else 10.0) or self.done + self.failed == self.total:
            self._last = now
            self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

"""A tiny dependency-free progress bar on stderr.

``ProgressBar(total_seconds).update(sim_t)`` redraws at most every
``min_interval`` wall seconds: bar, simulated time, wall time, real-time factor
(simulated seconds per wall second).  On a non-terminal stream it prints a
plain line every few seconds instead of redrawing.
"""
from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, t_start: float, t_stop: float, stream=None, width: int = 28,
                 min_interval: float = 0.2, label: str = ""):
        self.t0, self.t1 = float(t_start), float(t_stop)
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.label = label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.min_interval = min_interval if self.tty else max(min_interval, 5.0)
        self.wall0 = time.perf_counter()
        self._last = -1e9
        self._shown = False

    def line(self, sim_t: float) -> str:
        span = self.t1 - self.t0
        frac = 0.0 if span <= 0 else min(1.0, max(0.0, (sim_t - self.t0) / span))
        wall = time.perf_counter() - self.wall0
        rtf = (sim_t - self.t0) / wall if wall > 0 else float("inf")
        n = int(round(frac * self.width))
        bar = "#" * n + "-" * (self.width - n)
        lab = f"{self.label} " if self.label else ""
        return (f"{lab}[{bar}] {frac * 100:5.1f}%  t={sim_t:.3f}/{self.t1:.3f} s  "
                f"wall {wall:.1f} s  x{rtf:.1f} real time")

    def update(self, sim_t: float, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self._last < self.min_interval:
            return
        self._last = now
        if self.tty:
            self.stream.write("\r" + self.line(sim_t) + "\x1b[K")
        else:
            self.stream.write(self.line(sim_t) + "\n")
        self.stream.flush()
        self._shown = True

    def close(self, sim_t: float) -> None:
        self.update(sim_t, force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

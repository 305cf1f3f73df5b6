"""One progress reporter for every long command: tqdm's bar on
a terminal, whole lines (no carriage return) anywhere else."""
from __future__ import annotations

import io

from orchestrator.progress import Progress, ProgressBar


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_whole_lines_at_most_one_per_interval_and_the_last():
    out = io.StringIO()
    p = Progress(10, desc="sweep", unit="run", stream=out, log_every=3600)
    for k in range(10):
        p.advance(postfix=f"{k + 1} done, 0 failed")
    p.note("  trial 3 failed: no reason")
    p.close()
    p.close()                                  # idempotent
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 3, lines              # the first state, the note, the end
    assert lines[0].startswith("sweep:  10%|") and "1/10" in lines[0] and "1 done, 0 failed" in lines[0]
    assert lines[1] == "  trial 3 failed: no reason"
    assert lines[2].startswith("sweep: 100%|") and "10/10" in lines[2] and "10 done" in lines[2]
    assert all(ch.isascii() for ch in text)


def test_a_growing_total_and_the_run_bar():
    out = io.StringIO()
    p = Progress(4, desc="reproduce", unit="run", stream=out, log_every=0)
    p.set(2, postfix="hover seed 1")
    p.set(3, postfix="spiral", total=6)
    p.close()
    lines = out.getvalue().splitlines()
    assert "2/4" in lines[0] and "3/6" in lines[1] and len(lines) == 2
    out = io.StringIO()
    bar = ProgressBar(0.0, 20.0, stream=out, label="hover", log_every=3600)
    for t in (0.5, 5.0, 12.0):
        bar.update(t)
    bar.close(20.0)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "t=0.500/20.000 s" in lines[0] and "real time" in lines[0]
    assert lines[1].startswith("hover: 100.0%|") and "t=20.000/20.000 s" in lines[1]


def test_on_a_terminal_tqdm_redraws_one_line():
    out = _Tty()
    p = Progress(3, desc="tune asmc", unit="trial", stream=out, min_interval=0)
    for _ in range(3):
        p.advance(postfix="best 0.1")
    p.close()
    text = out.getvalue()
    assert text.count("\r") >= 3 and text.endswith("\n") and text.count("\n") == 1
    assert "tune asmc: 100%" in text and "3/3" in text

"""Signals at random moments of a command's start-up.

Each try starts the command, waits until its own handler is installed (``/proc/PID/status``
shows SIGTERM caught: ``orchestrator.signals.command_signals``, the first statement of
``main``; before it the interpreter itself starts: ``site`` and an editable install's ``.pth``
run no project code), then sends SIGINT or SIGTERM after a random delay and checks the
outcome: exit 128 + the signal's number, no traceback, run.json's exit code the same.

    .venv/bin/python tests/security/stress_signals.py [--runs 50] [--sweeps 50] [--seed 1]

prints every bad try and a summary (tests/security/test_hostile_signals.py runs a few tries).
"""
from __future__ import annotations

import argparse
import json
import random
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_support import NATIVE, start  # noqa: E402

SIGCGT_TERM = 1 << (signal.SIGTERM - 1)


@dataclass
class Try:
    signum: int
    delay: float
    code: int | None
    numpy_at_handler: bool | None   # numpy already mapped when the handler appeared
    traceback: bool
    run_json_code: int | None
    stderr: str

    @property
    def ok(self) -> bool:
        want = 128 + self.signum
        return (self.code == want and not self.traceback and self.numpy_at_handler is False
                and self.run_json_code in (None, want))


def _handler_installed(pid: int) -> tuple[bool, bool]:
    """(SIGTERM caught, numpy mapped) of process ``pid``."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        cgt = int(next(ln for ln in status.splitlines() if ln.startswith("SigCgt:")).split()[1], 16)
        if not cgt & SIGCGT_TERM:
            return False, False
        return True, "numpy" in Path(f"/proc/{pid}/maps").read_text()
    except (OSError, StopIteration):
        return False, False


def one_try(args: list, out: Path, signum: int, delay: float, cwd: Path, timeout: float = 120) -> Try:
    p = start(*args, "--out", out, cwd=cwd)
    numpy_at = None
    t_end = time.monotonic() + 20
    while time.monotonic() < t_end and p.poll() is None:
        seen, numpy_at = _handler_installed(p.pid)
        if seen:
            break
        time.sleep(0.002)
    time.sleep(delay)
    p.send_signal(signum)
    try:
        _, err = p.communicate(timeout=timeout)
    finally:
        p.kill()
    rj = None
    if (out / "run.json").is_file():
        rj = json.loads((out / "run.json").read_text()).get("exit_code")
    return Try(signum, delay, p.returncode, numpy_at, "Traceback" in err, rj, err)


def run_case(tmp: Path) -> list:
    """The `quadfmu run` command of a native trajectory run (300 000 points: the C executor
    steps them in a fraction of a second, the CSV text takes longer, so the run outlasts the
    0.6 s window of the signals even on a quiet machine)."""
    scen = tmp / "sig.toml"
    scen.write_text(f'stop = 300\n[instances.traj]\nfmu = "{NATIVE / "Trajectory.fmu"}"\nrate = 1000\n')
    return ["run", scen, "--quiet"]


def sweep_case(tmp: Path) -> list:
    """`quadfmu sweep` of 4 native runs on one local worker."""
    scen = run_case(tmp)[1]
    sweep = tmp / "sig_sweep.toml"
    sweep.write_text(f'name = "sig"\nbase = ["{scen}"]\n[axes]\n"traj.hover_altitude" = [1.0, 2.0, 3.0, 4.0]\n')
    return ["sweep", sweep, "--workers", "1", "--flavour", "native"]


def tries(case, n: int, tmp: Path, rng: random.Random, max_delay: float) -> list[Try]:
    args = case(tmp)
    out = []
    for i in range(n):
        signum = rng.choice((signal.SIGINT, signal.SIGTERM))
        out.append(one_try(args, tmp / f"{args[0]}-{i}", signum, rng.uniform(0.0, max_delay), tmp))
    return out


def main() -> int:
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--sweeps", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    bad = 0
    with tempfile.TemporaryDirectory() as d:
        for name, case, n, md in (("run", run_case, a.runs, 0.6), ("sweep", sweep_case, a.sweeps, 3.0)):
            res = tries(case, n, Path(d), rng, md)
            for t in res:
                if not t.ok:
                    bad += 1
                    print(f"{name}: {signal.Signals(t.signum).name} after {t.delay:.3f} s: exit {t.code}, "
                          f"run.json {t.run_json_code}, traceback {t.traceback}, numpy before handler "
                          f"{t.numpy_at_handler}: {t.stderr.strip().splitlines()[-1:]}")
            print(f"{name}: {sum(t.ok for t in res)}/{len(res)} ok "
                  f"(traceback {sum(t.traceback for t in res)}, lost "
                  f"{sum(t.code == 0 for t in res)}, crash {sum((t.code or 0) < 0 for t in res)})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""A run's folder: one writer, a clean start, room for the last word, a dead writer recognised.

:func:`open_run_folder` is called by ``run_scenario`` after the scenario is valid and before
anything is instantiated:

* it takes the folder's lock (``folderlock``; a second run into the same folder fails at once,
  naming the holder, exit 2 for the command line);
* a folder that holds an earlier run (a ``run.json``) is emptied with ``force`` and refused
  without it; a non-empty folder without ``run.json`` is refused either way (``--force`` never
  deletes what is not a run), except one holding only what a run killed while it started
  leaves (:data:`LEFTOVERS`: ``.lock``, ``.reserve``, ``run.json.tmp``): it is reused;
* it writes ``.reserve`` (:data:`RESERVE_BYTES`), deleted right before the final ``run.json``
  is written: a run that fills the disk still records how it ended;
* problems (the folder is a file, not writable, the disk is full, busy) are one line each,
  raised as ``ScenarioError`` before any FMU is loaded.

:func:`run_state` reads a run folder back: the state in ``run.json`` or, for a ``running`` one,
``running`` (a live process holds the lock) or ``dead`` (nobody does: the writer was killed,
with SIGKILL say, or its machine stopped). :func:`describe_run` is the text of
``info RUNDIR``.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from .folderlock import LOCK_NAME, FolderBusy, FolderUnusable, describe, holder, lock_folder, process_alive
from .folderlock import why as _why
from .problems import ScenarioError

RESERVE_NAME = ".reserve"
RESERVE_BYTES = 256 * 1024


class RunFolder:
    """The locked folder of one run: :meth:`free_reserve` before the last write, :meth:`close`
    (releases the lock) at the very end."""

    def __init__(self, path: Path, lock):
        self.path, self.lock = path, lock

    @property
    def process(self) -> dict:
        """pid, process start time and host of the writer (for run.json)."""
        r = self.lock.record
        return {"pid": r.get("pid"), "proc_start": r.get("proc_start"), "host": r.get("host")}

    def free_reserve(self) -> None:
        try:
            (self.path / RESERVE_NAME).unlink()
        except OSError:
            pass

    def close(self) -> None:
        self.free_reserve()
        self.lock.release()


# what a run leaves before its run.json exists (killed while it started): no run to keep
LEFTOVERS = (LOCK_NAME, RESERVE_NAME, "run.json.tmp")


def leftovers_only(folder: Path) -> bool:
    """``folder`` holds nothing but what a run killed while it started leaves (LEFTOVERS), and
    at least one of them."""
    try:
        names = {p.name for p in folder.iterdir()}
    except OSError:
        return False
    return bool(names) and names <= set(LEFTOVERS)


def open_run_folder(out, force: bool = False) -> RunFolder:
    out = Path(out)
    try:
        lock = lock_folder(out, "run")
    except (FolderBusy, FolderUnusable) as e:
        raise ScenarioError([f"--out {e}"]) from None
    try:
        entries = [p for p in out.iterdir() if p.name not in LEFTOVERS]   # a killed start's: reused
        if entries:
            if not (out / "run.json").is_file():
                raise ScenarioError([f"--out {out}: the folder is not empty and holds no run (no run.json); "
                                     "fix: choose a new or empty folder"])
            if not force:
                raise ScenarioError([f"--out {out}: holds an earlier run ({len(entries)} files); fix: use "
                                     "--force to replace it, or another --out"])
            for p in entries:
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
        with open(out / RESERVE_NAME, "wb") as f:
            f.write(bytes(RESERVE_BYTES))
            f.flush()
    except ScenarioError:
        lock.release()
        raise
    except OSError as e:
        lock.release()
        raise ScenarioError([f"--out {out}: cannot write there ({_why(e)}); fix: free space or choose "
                             "another folder"]) from None
    return RunFolder(out, lock)


def _last_time(csv: Path) -> float | None:
    """The time of the last complete row of a run CSV (reads only its end)."""
    try:
        with open(csv, "rb") as f:
            f.seek(0, 2)
            size = f.tell()
            f.seek(max(0, size - 65536))
            tail = f.read().decode("utf-8", "replace")
    except OSError:
        return None
    lines = tail.split("\n")
    for ln in reversed(lines[:-1]):   # the text after the last newline is a torn row
        try:
            return float(ln.split(",", 1)[0])
        except ValueError:
            continue
    return None


def run_state(run_dir) -> dict:
    """{"state", "info" (run.json), "holder" (the live writer's lock record or None),
    "process" (the writer recorded in run.json)}; state is the recorded one, or for a run
    that says ``running``: ``running`` (its writer lives) or ``dead``. Raises FileNotFoundError
    without run.json, ValueError if it is not JSON."""
    run_dir = Path(run_dir)
    info = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
    if not isinstance(info, dict):
        raise ValueError("run.json does not hold an object")
    status = info.get("status")
    state = str(status.get("state", "unknown")) if isinstance(status, dict) else "unknown"
    live = holder(run_dir) if state == "running" else None
    proc = info.get("process") or {}
    if state == "running" and live is None:
        # a lock file nobody holds: its writer is gone (the kernel releases a dead process's
        # lock); without one (a writer that took none), the recorded pid and start time tell
        if (run_dir / LOCK_NAME).exists() or process_alive(proc.get("pid"), proc.get("proc_start")) is False:
            state = "dead"
    return {"state": state, "info": info, "holder": live, "process": proc}


def describe_run(run_dir) -> list[str]:
    """The lines of ``info RUNDIR``: what ran, how it ended (or that it runs, or died), the files."""
    run_dir = Path(run_dir)
    st = run_state(run_dir)
    info, state = st["info"], st["state"]
    status = info.get("status") if isinstance(info.get("status"), dict) else {}
    lines = [f"run {info.get('name', '')!r} in {run_dir}  (backend {info.get('backend')}, algorithm "
             f"{info.get('algorithm')}, seed {info.get('seed')}, started {info.get('started_at')})"]
    if info.get("scenario_file"):
        lines.append(f"  scenario: {info['scenario_file']}")
    proc = st["process"]
    who = f"pid {proc.get('pid')} on {proc.get('host')}" if proc.get("pid") else "the process that wrote it"
    if state == "running":
        writer = describe(st["holder"]) if st["holder"] else who
        lines.append(f"  status: RUNNING ({writer})")
    elif state == "dead":
        lines.append(f"  status: DEAD: run.json says running, but {who} is gone (killed, or its machine "
                     "stopped) without recording an end; the CSVs hold what it wrote before")
    else:
        lines.append(f"  status: {state.upper()}: {status.get('message', '')} (exit code {info.get('exit_code')}, "
                     f"finished {info.get('finished_at')}, wall {info.get('wall_time_s') or 0:.2f} s)")
    for name, inst in (info.get("instances") or {}).items():
        csv = inst.get("csv")
        if not csv:
            continue
        p = run_dir / csv
        if not p.exists():
            lines.append(f"  {name}: {csv} missing")
            continue
        last = _last_time(p)
        rows = f"{inst['rows']} rows, " if state not in ("running", "dead") and "rows" in inst else ""
        lines.append(f"  {name}: {csv}, {rows}last row at t={last!r} s" if last is not None
                     else f"  {name}: {csv}, no complete row")
    return lines

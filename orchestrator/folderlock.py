"""One writer per output folder: an exclusive lock on ``DIR/.lock``, held while the writer lives.

A writer (a run, a sweep, any command that fills a folder) calls :func:`lock_folder` before it
writes anything there; a second writer into the same folder, from any process, gets
:class:`FolderBusy` at once, whose message names the holder. The lock is ``fcntl.flock`` on the
open lock file: the kernel releases it when the holding process ends, however it ends (SIGKILL
included), so a folder whose lock can be taken has no live writer. :func:`holder` answers that
question for a status check (``running`` in a status file with no live holder: the writer died).

The lock file holds one JSON record of the last holder: ``pid``, ``proc_start`` (the process's
start time in clock ticks since boot, from ``/proc/PID/stat``; a pid is reused, the pair is
not), ``host``, ``since`` (when the lock was taken, ISO 8601), ``what`` (e.g. ``run``) and
``command``. The file stays when the lock is released (removing it would let two writers lock
two different files of the same name); only its lock says whether someone holds it.

Within one process the lock is re-entrant: a caller that holds a folder may call code that
locks it again (a command locks its folder before it prepares anything, the function it then
calls locks it too); the lock is released when the outermost holder releases it.
"""
from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

LOCK_NAME = ".lock"
_held: dict[str, list] = {}   # realpath of the folder -> [open lock file, count, record]


class FolderBusy(Exception):
    """Another live process writes into the folder. ``str()`` is the one-line message."""

    def __init__(self, folder: Path, record: dict | None):
        self.folder, self.record = Path(folder), record or {}
        super().__init__(f"{self.folder}: in use by {describe(self.record)}; wait for it to end or "
                         "write somewhere else (another --out)")


class FolderUnusable(Exception):
    """The folder cannot be created or written (it is a file, no permission, disk full...).
    ``str()`` is the one-line message."""

    def __init__(self, folder: Path, err: OSError | str):
        self.folder = Path(folder)
        super().__init__(f"{self.folder}: cannot write there ({why(err)}); "
                         f"{'free space or ' if why(err) == DISK_FULL else ''}choose another folder")


DISK_FULL = "the disk is full"


def why(err: OSError | str) -> str:
    """The reason of a failed write in words ("the disk is full" for ENOSPC and EDQUOT)."""
    import errno

    if isinstance(err, str):
        return err
    if err.errno in (errno.ENOSPC, errno.EDQUOT):
        return DISK_FULL
    return err.strerror or str(err)


def describe(record: dict) -> str:
    """``run pid 1234 on host (since 2026-12-16T02:40:01+0000): mytool run x.toml``."""
    if not record.get("pid"):
        return "another process (its record in the lock file is unreadable)"
    text = f"{record.get('what') or 'a writer'} pid {record['pid']}"
    if record.get("host"):
        text += f" on {record['host']}"
    if record.get("since"):
        text += f" (since {record['since']})"
    if record.get("command"):
        text += f": {record['command']}"
    return text


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks since boot), None if it does not exist or
    the system has no ``/proc``."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat[stat.rindex(")") + 2:].split()[19])   # field 22; the name may hold spaces


def process_alive(pid: int | None, proc_start: int | None) -> bool | None:
    """Is the process of this (pid, start time) still running? None when it cannot be told
    (no /proc, or another host's record)."""
    if not pid:
        return None
    now = process_start(int(pid))
    if now is None:
        return False if Path("/proc/self/stat").exists() else None
    return proc_start is None or now == proc_start


def _record(what: str) -> dict:
    return {"pid": os.getpid(), "proc_start": process_start(os.getpid()), "host": socket.gethostname(),
            "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "what": what,
            "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else ""}


def _read(f) -> dict:
    try:
        f.seek(0)
        data = json.loads(f.read() or "{}")
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


class FolderLock:
    """The lock of one folder held by this process; :meth:`release` (or leaving the ``with``
    block) gives it up."""

    def __init__(self, key: str, folder: Path):
        self._key, self.folder = key, folder

    @property
    def record(self) -> dict:
        return _held[self._key][2]

    def release(self) -> None:
        entry = _held.get(self._key)
        if entry is None:
            return
        entry[1] -= 1
        if entry[1] == 0:
            del _held[self._key]
            try:
                fcntl.flock(entry[0], fcntl.LOCK_UN)
            finally:
                entry[0].close()
        self._key = None

    def __enter__(self) -> FolderLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lock_folder(folder, what: str = "writer", wait: float = 0.5) -> FolderLock:
    """Create ``folder`` (and its parents) if needed and lock it for this process; raises
    :class:`FolderBusy` naming the holder if another live process holds it (after ``wait``
    seconds of retries: a status check holds the lock for a moment), :class:`FolderUnusable`
    if the folder cannot be created or written."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise FolderUnusable(folder, "it exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FolderUnusable(folder, e) from None
    key = os.path.realpath(folder)
    if key in _held:
        _held[key][1] += 1
        return FolderLock(key, folder)
    try:
        f = open(Path(key) / LOCK_NAME, "a+", encoding="utf-8")
    except OSError as e:
        raise FolderUnusable(folder, e) from None
    deadline = time.monotonic() + wait
    while True:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            if time.monotonic() >= deadline:
                record = _read(f)
                f.close()
                raise FolderBusy(folder, record) from None
            time.sleep(0.02)
    record = _record(what)
    try:
        f.seek(0)
        f.truncate()
        f.write(json.dumps(record) + "\n")
        f.flush()
    except OSError as e:
        fcntl.flock(f, fcntl.LOCK_UN)
        try:
            f.close()   # flushes what the failed write left buffered: fails the same way
        except OSError:
            pass
        raise FolderUnusable(folder, e) from None
    _held[key] = [f, 1, record]
    return FolderLock(key, folder)


def holder(folder) -> dict | None:
    """The record of the live process that holds ``folder``'s lock, or None if nobody does
    (never locked, or its holder ended: a ``running`` status there is a dead writer's)."""
    key = os.path.realpath(Path(folder))
    if key in _held:
        return dict(_held[key][2])
    try:
        f = open(Path(key) / LOCK_NAME, encoding="utf-8")
    except OSError:
        return None
    with f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _read(f) or {"pid": None}
        fcntl.flock(f, fcntl.LOCK_UN)
        return None

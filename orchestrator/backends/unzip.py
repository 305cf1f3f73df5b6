"""Unzipping FMUs: a folder per instance, or one per process for pythonfmu FMUs (see :func:`unzip`)."""
from __future__ import annotations

import atexit
import os
import shutil
import threading

_EXTRACTED: dict[tuple, str] = {}
_NOT_LOADED = ("sources/", "documentation/")


def run_time_member(name: str) -> bool:
    """The archive members an instance may read at run time (not its sources, documentation)."""
    return not name.startswith(_NOT_LOADED)
_EXTRACT_LOCK = threading.Lock()


def unzip(info) -> tuple[str, bool]:
    """Unzip an FMU; return (folder, owned) where owned means "delete it when the
    instance is closed".

    pythonfmu FMUs share this process's interpreter and ``sys.modules``: a module
    imported from one FMU's ``resources/`` (the model, its packages, pythonfmu itself)
    stays cached for every later instance, so its folder must outlive the run (deleting
    it makes the next instance of the same model fail, or crash the process, measured
    with the project's plant FMU). They are therefore unzipped once per process and file
    version, reused by later runs (a sweep worker unzips each FMU once), and removed at
    interpreter exit or by :func:`cleanup_extracted`.  Other FMUs get a folder per
    instance, removed when the instance is closed, without the archive's ``sources/`` and
    ``documentation/`` (:func:`run_time_member`: a run loads the binary, never the sources; fewer
    files to write and remove per run).  Extraction is bounded and checked
    (``archives.extract_all``)."""
    from ..archives import extract_all as extract

    if not info.is_pythonfmu:
        return extract(str(info.path), include=run_time_member), True
    st = os.stat(info.path)
    key = (str(info.path), st.st_size, st.st_mtime_ns)
    with _EXTRACT_LOCK:
        d = _EXTRACTED.get(key)
        if d is None or not os.path.isdir(d):
            d = _EXTRACTED[key] = extract(str(info.path))
    return d, False


def cleanup_extracted() -> None:
    """Remove the unzipped pythonfmu FMUs of this process (also done at exit)."""
    with _EXTRACT_LOCK:
        for d in _EXTRACTED.values():
            shutil.rmtree(d, ignore_errors=True)
        _EXTRACTED.clear()


atexit.register(cleanup_extracted)

"""The orchestrator's own C library (the C executor, cexec/), compiled on first use.

:func:`load` compiles C sources with the machine's C compiler (``$CC`` or ``cc``: the compiler
of :data:`fmubuild.LINUX64`, called through :func:`fmubuild.compile_c` with :data:`CFLAGS`) into
a shared library cached by the hash of the sources, the headers, the compiler and the flags in
``$ORCHESTRATOR_CACHE`` (default ``$XDG_CACHE_HOME/orchestrator`` or ``~/.cache/orchestrator``)
and loads it with ctypes.  A build or load that fails gives None and one line on stderr
(once per library and process): the caller's Python path runs instead, with the same results.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import sys
import tempfile
from pathlib import Path

from . import fmubuild

CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC"]   # after -shared; symbols visible (ctypes)
PLATFORM = fmubuild.LINUX64      # whose compiler builds the library ($CC or cc)

_LOADED: dict[str, object] = {}     # name -> library or None, once tried
NOTES: dict[str, str] = {}          # name -> why it is not used (one line)


def cache_dir() -> Path:
    d = os.environ.get("ORCHESTRATOR_CACHE")
    if d:
        return Path(d)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "orchestrator"


def compiler() -> str:
    return PLATFORM.compiler()


def build(name: str, sources: list[Path], include_dirs: list[Path] = (), libs: list[str] = ()) -> Path:
    """The shared library of ``sources`` linked with ``libs`` (names: ``"m"``), cached; raises
    :class:`fmubuild.BuildError` (:class:`fmubuild.CompilerMissing` without a compiler)."""
    cc = compiler()
    digest = hashlib.sha256()
    for f in sorted({*sources, *(h for d in include_dirs for h in Path(d).glob("*.h"))}):
        digest.update(f.name.encode() + b"\0" + f.read_bytes())
    digest.update("\0".join([cc, "-shared", *CFLAGS, *libs, sys.platform]).encode())
    d = cache_dir()
    lib = d / f"{name}-{digest.hexdigest()[:16]}{'.dll' if sys.platform == 'win32' else '.so'}"
    if lib.exists():
        return lib
    d.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=lib.stem + "-", suffix=lib.suffix, dir=d)
    os.close(fd)
    try:
        fmubuild.compile_c(PLATFORM, sources, tmp, flags=CFLAGS, include_dirs=include_dirs, libs=libs, name=lib.name)
        os.replace(tmp, lib)        # atomic: a concurrent process finds a whole library or none
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


def load(name: str, what: str, sources: list[Path], include_dirs: list[Path] = (), libs: list[str] = ()):
    """The loaded library ``name`` (built by :func:`build`), or None with one line on stderr
    saying why (``what``: how the message names it; ``NOTES[name]`` keeps the line)."""
    if name not in _LOADED:
        try:
            _LOADED[name] = ctypes.CDLL(str(build(name, sources, include_dirs, libs)))
        except (OSError, fmubuild.BuildError) as e:
            _LOADED[name] = None
            why = e.summary if isinstance(e, fmubuild.BuildError) else e
            NOTES[name] = f"{what} is not used ({why}); the Python path runs (same results)"
            print(f"orchestrator: {NOTES[name]}", file=sys.stderr, flush=True)
    return _LOADED[name]


def forget(name: str) -> None:
    """Try ``name`` again at the next :func:`load` (tests: another compiler, another cache)."""
    _LOADED.pop(name, None)
    NOTES.pop(name, None)

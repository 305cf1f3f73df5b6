"""Running Windows executables of the tests under Wine (tests/fmus/test_win64.py; any test of a win64
binary, e.g. a closed-loop container's, uses the same).

One persistent WINEPREFIX under build/wine/ (created by the first run: about 6-13 s wall on the
2-core test machine, 0.7 GB), WINEDEBUG=-all, no Mono / Gecko installer; one process at a time
per prefix (a file lock).  :func:`skip_reason` says why a win64 test cannot run here (no
mingw-w64, no Wine: `make test` installs both as root on Debian), :func:`skip_or_fail` skips with
it, or fails where ``CI`` is set."""
from __future__ import annotations

import fcntl
import math
import os
import shutil
import struct
import subprocess
from pathlib import Path

from orchestrator import fmubuild
from quadfmu.build import REPO

WINE_DIR = REPO / "build" / "wine"


def wine() -> str | None:
    return shutil.which("wine") or shutil.which("wine64")


def skip_reason() -> str | None:
    """None when win64 binaries are built here and Wine runs them, else why not (one line)."""
    platforms, notes = fmubuild.available()
    if fmubuild.WIN64 not in platforms:
        return next(n for n in notes if n.startswith(f"no {fmubuild.WIN64.name}"))
    if wine() is None:
        return "wine not found (Debian: apt-get install wine wine64; make test installs it as root)"
    return None


def skip_or_fail() -> None:
    """Skip the calling test with :func:`skip_reason`, or fail it where ``CI`` is set in the
    environment (as CI services set it): there the Windows test must run (`make test` installs
    what it needs as root)."""
    import pytest

    reason = skip_reason()
    if reason and os.environ.get("CI", "").lower() not in ("", "0", "false"):
        pytest.fail(f"{reason}; CI={os.environ['CI']}: the Windows test must run on CI")
    if reason:
        pytest.skip(reason)


def windows_path(p: Path) -> str:
    """The path as a Windows program under Wine sees it (Wine's Z: drive is the Unix root)."""
    return "Z:" + str(Path(p).resolve()).replace("/", "\\")


def run(exe: Path, args, timeout: float = 600) -> subprocess.CompletedProcess:
    """``exe args...`` in a Windows process under Wine (text output; Windows ends lines with \\r\\n)."""
    WINE_DIR.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, WINEPREFIX=str(WINE_DIR / "prefix"), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")   # no Mono / Gecko installer on the first run
    with open(WINE_DIR / ".lock", "w") as lock:   # one prefix, one user at a time
        fcntl.flock(lock, fcntl.LOCK_EX)
        return subprocess.run([wine(), str(exe), *map(str, args)], capture_output=True, text=True,
                              timeout=timeout, env=env)


def ulps(a: float, b: float) -> int:
    """Distance of two doubles in units in the last place (0: the same bits; NaN equals NaN)."""
    if math.isnan(a) and math.isnan(b):
        return 0
    ia, ib = (struct.unpack("<q", struct.pack("<d", x))[0] for x in (a, b))
    ia, ib = (i if i >= 0 else -(1 << 63) - i for i in (ia, ib))   # monotonic integer order
    return abs(ia - ib)

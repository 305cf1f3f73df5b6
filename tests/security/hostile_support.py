"""Helpers of the hostile-input suite (tests/security/): doctored FMUs, scenarios, and the
`quadfmu` command in a subprocess with bounded memory and default signal handling.

``HOSTILE_QUADFMU`` (an environment variable) names another `quadfmu` executable to run the
suite's command-line cases against (e.g. the main checkout's ``.venv/bin/quadfmu``: each case
must fail there and pass here)."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
QUADFMU = os.environ.get("HOSTILE_QUADFMU") or str(Path(sys.executable).with_name("quadfmu"))
NATIVE = ROOT / "build" / "fmus" / "native"


def _limits(as_mb: int | None):
    def pre():
        # a child of a background job inherits SIGINT ignored: the tests send real signals
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if as_mb:
            lim = as_mb << 20
            resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    return pre


def quadfmu(*args, cwd=None, env=None, as_mb: int | None = 1500, timeout: float = 120,
            stdin=subprocess.DEVNULL) -> subprocess.CompletedProcess:
    """`quadfmu ARGS` in a subprocess (address space limited to ``as_mb`` MiB): its result,
    stdout and stderr as text."""
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([QUADFMU, *map(str, args)], cwd=cwd, env=e, capture_output=True, text=True,
                          timeout=timeout, preexec_fn=_limits(as_mb), stdin=stdin)


def start(*args, cwd=None, env=None, as_mb: int | None = 1500) -> subprocess.Popen:
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.Popen([QUADFMU, *map(str, args)], cwd=cwd, env=e, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_limits(as_mb),
                            stdin=subprocess.DEVNULL)


def doctor_fmu(src: Path, dest: Path, md=None, add: dict | None = None, drop=()) -> Path:
    """A copy of the FMU ``src`` at ``dest``: its modelDescription.xml passed through ``md``
    (text -> text), entries ``add`` (name -> bytes) added, names in ``drop`` left out."""
    with zipfile.ZipFile(src) as z:
        members = {n: z.read(n) for n in z.namelist() if n not in drop}
    if md is not None:
        members["modelDescription.xml"] = md(members["modelDescription.xml"].decode()).encode()
    members.update(add or {})
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for n, b in members.items():
            z.writestr(n, b)
    return dest


def scenario(path: Path, fmu: Path, body: str = "", stop: float = 0.05, inst: str = "traj",
             rate: int = 100) -> Path:
    """A one-instance scenario file (the instance ``inst`` of ``fmu``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'stop = {stop}\n{body}\n[instances.{inst}]\nfmu = "{fmu}"\nrate = {rate}\n')
    return path


def one_line_exit2(res: subprocess.CompletedProcess) -> str:
    """The result's stderr, after asserting exit 2 and no traceback."""
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr and "unexpected error" not in res.stderr, res.stderr[-2000:]
    return res.stderr

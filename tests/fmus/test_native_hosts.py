"""The native FMUs in a host this project did not write in Python: the plain C host of
tests/c_host/ (FMI 2.0), with an empty environment and again inside a mount namespace where
every Python installation of the machine is hidden (tmpfs over the Python prefixes and the
virtual environment, every libpython replaced by an empty file): same outputs.  The pythonfmu
FMU of the same model fails there, which shows that the hiding works."""
from __future__ import annotations

import glob
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from interop_support import normalized, run_fmpy, write_spec
from native_support import NAMES, native_fmu
from test_interop_c_host import _instance_lines, _run_c_host, _target, c_host  # noqa: F401 (fixture)


def test_every_native_fmu_in_the_c_host_equals_fmpy_two_instances_each(fmu_dir, c_host, tmp_path):  # noqa: F811
    """One C host process (empty environment), every native FMU twice, in lockstep."""
    fmus = [native_fmu(fmu_dir, n) for n in NAMES]
    res = _run_c_host(c_host, fmus + fmus, tmp_path)
    assert res.returncode == 0, f"C host failed (rc {res.returncode}):\n{res.stderr[-3000:]}"
    for i, fmu in enumerate(fmus + fmus):
        lines = normalized(_instance_lines(res.stdout, i))
        assert lines == normalized(run_fmpy(fmu)), f"instance {i} ({fmu.name}) differs from fmpy"
        assert lines[-1].startswith("step"), f"{fmu.name} stopped early: {lines[-1]}"


def _python_everywhere() -> tuple[list[str], list[str]]:
    """(directories to cover with a tmpfs, libpython files to replace by an empty file)."""
    dirs = {sys.prefix, sys.base_prefix, sys.exec_prefix, str(Path.home() / ".pyenv"),
            *glob.glob("/usr/lib/python3*"), *glob.glob("/usr/local/lib/python3*"),
            *glob.glob("/opt/python*"), *glob.glob("/opt/conda*")}
    dirs = sorted(d for d in dirs if Path(d).is_dir())
    # the outermost only (a tmpfs over a parent already hides its children)
    dirs = [d for d in dirs if not any(d != o and d.startswith(o.rstrip("/") + "/") for o in dirs)]
    libs = sorted({str(Path(p).resolve()) for pat in ("/usr/lib/libpython*", "/usr/lib/*/libpython*",
                                                      "/usr/local/lib/libpython*", "/lib/*/libpython*",
                                                      "/lib/libpython*")
                   for p in glob.glob(pat) if Path(p).is_file()})   # symlinks resolved: each file once
    libs = [p for p in libs if not any(p.startswith(d.rstrip("/") + "/") for d in dirs)]
    return dirs, libs


@pytest.mark.skipif(os.name != "posix" or not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="needs root for a mount namespace (unshare -m)")
@pytest.mark.skipif(shutil.which("unshare") is None, reason="no unshare(1) on this machine")
def test_native_fmus_run_with_every_python_hidden(fmu_dir, c_host, tmp_path):  # noqa: F811
    fmus = [native_fmu(fmu_dir, n) for n in NAMES]
    control = fmu_dir / f"{NAMES[0]}.fmu"   # the pythonfmu flavour of the first twin
    args = []
    for i, fmu in enumerate(fmus + [control]):
        spec = tmp_path / f"spec{i}.txt"
        write_spec(fmu, spec)
        args.append([str(_target(fmu, tmp_path)), str(spec)])
    dirs, libs = _python_everywhere()
    assert any(Path(sys.base_prefix) == Path(d) or Path(sys.base_prefix).is_relative_to(d) for d in dirs)
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    mounts = [f"mount -t tmpfs none {shlex.quote(d)}" for d in dirs]
    mounts += [f"mount --bind {shlex.quote(str(empty))} {shlex.quote(lib)}" for lib in libs]
    # inside: prove the hiding, then run the host with an empty environment
    probe = (f"test -z \"$(ls -A {shlex.quote(sys.base_prefix) if Path(sys.base_prefix).exists() else '/'} "
             f"2>/dev/null)\" || {{ echo 'base prefix still visible' >&2; exit 97; }}")
    for lib in libs:
        probe += f"; test ! -s {shlex.quote(lib)} || {{ echo '{lib} still readable' >&2; exit 97; }}"

    def hidden(host_args):
        script = " && ".join(mounts + ["{ " + probe + "; }", "exec env -i " + " ".join(map(shlex.quote, host_args))])
        return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script],
                              capture_output=True, text=True, timeout=120)

    res = hidden([str(c_host), *[a for pair in args[:-1] for a in pair]])
    if res.returncode != 0 and "mount" in res.stderr and "permission" in res.stderr.lower():
        pytest.skip(f"mount not permitted here: {res.stderr.strip()}")
    assert res.returncode == 0, f"rc {res.returncode}:\n{res.stderr[-3000:]}"
    normal = _run_c_host(c_host, fmus, tmp_path)
    assert normal.returncode == 0, normal.stderr[-2000:]
    for i, fmu in enumerate(fmus):
        assert _instance_lines(res.stdout, i) == _instance_lines(normal.stdout, i), f"{fmu.name} differs"
        assert _instance_lines(res.stdout, i), f"{fmu.name}: no output"
    ctrl = hidden([str(c_host), *args[-1]])
    assert ctrl.returncode != 0 and ctrl.returncode != 97, \
        f"the pythonfmu {control.name} ran with Python hidden: the hiding does not work\n{ctrl.stderr[-2000:]}"

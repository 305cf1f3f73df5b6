"""Every FMU of the project runs in a plain C host (tests/c_host/fmi2_host.c),
in a process with an EMPTY environment (no LD_PRELOAD, no PYTHONHOME/PATH),
and gives bit-identical outputs to fmpy driving the same calls."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from interop_support import SCRIPTS, fmu_path, normalized, run_fmpy, write_spec

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """tests/c_host/fmi2_host.c compiled with the system C compiler."""
    import fmpy

    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, "-O1", "-Wall", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(HOST_SOURCE), "-o", str(exe), "-ldl"], check=True)
    return exe


def _run_c_host(c_host: Path, fmu: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    spec = tmp_path / "spec.txt"
    write_spec(fmu, spec)
    if shutil.which("unzip"):
        target = fmu  # the host unzips it itself
    else:  # no unzip on this machine: extract here, the host takes the folder
        from fmpy import extract
        target = Path(extract(str(fmu), unzipdir=str(tmp_path / "unzipped")))
    return subprocess.run([str(c_host), str(target), str(spec)], env={}, capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize("script", SCRIPTS)
def test_c_host_matches_fmpy(fmu_dir, c_host, tmp_path, script):
    fmu = fmu_path(fmu_dir, script)
    res = _run_c_host(c_host, fmu, tmp_path)
    assert res.returncode in (0, 1), f"{fmu.name}: C host failed (rc {res.returncode}):\n{res.stderr}"
    c_lines = normalized(res.stdout.splitlines())
    py_lines = normalized(run_fmpy(fmu))
    assert c_lines == py_lines, f"{fmu.name}: C host and fmpy differ\nC stderr:\n{res.stderr}"
    # the generic input pattern is meant to be valid for every FMU: a full run
    assert res.returncode == 0 and c_lines[-1].startswith("step"), \
        f"{fmu.name}: stopped early: {c_lines[-1]}\n{res.stderr}"


def test_plain_pythonfmu_binary_fails_in_c_host(fmu_dir, c_host, tmp_path):
    """Baseline: pythonfmu's own binary (kept as libpythonfmu-export.so) cannot load
    in a non-Python host; the wrapper is what makes it work."""
    from fmpy import extract

    fmu = fmu_path(fmu_dir, SCRIPTS[0])
    d = Path(extract(str(fmu), unzipdir=str(tmp_path / "plain")))
    lib = next((d / "binaries" / "linux64").glob("*.so"))
    mid = [p for p in (d / "binaries" / "linux64").glob("*.so") if p.name != "libpythonfmu-export.so"][0]
    shutil.copy(d / "binaries" / "linux64" / "libpythonfmu-export.so", mid)
    spec = tmp_path / "spec.txt"
    write_spec(fmu, spec)
    res = subprocess.run([str(c_host), str(d), str(spec)], env={}, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2 and "undefined symbol" in res.stderr, (lib, res.stdout, res.stderr)

"""Every FMU of the project runs in a plain C host (tests/c_host/fmi_host.c),
in a process with an EMPTY environment (no LD_PRELOAD, no PYTHONHOME/PATH),
and gives bit-identical outputs to fmpy driving the same calls."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from interop_support import SCRIPTS, compile_c_host, fmu_path, normalized, run_fmpy, write_spec


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """tests/c_host/fmi_host.c compiled with the system C compiler."""
    return compile_c_host(tmp_path_factory.mktemp("c_host"))


def _target(fmu: Path, tmp_path: Path) -> Path:
    if shutil.which("unzip"):
        return fmu  # the host unzips it itself
    from fmpy import extract  # no unzip on this machine: extract here, the host takes the folder
    return Path(extract(str(fmu), unzipdir=str(tmp_path / f"unzipped-{fmu.stem}")))


def _run_c_host(c_host: Path, fmus: list[Path], tmp_path: Path) -> subprocess.CompletedProcess:
    """One C host process running the FMUs as instances in lockstep (empty environment)."""
    args = []
    for i, fmu in enumerate(fmus):
        spec = tmp_path / f"spec{i}.txt"
        write_spec(fmu, spec)
        args += [str(_target(fmu, tmp_path)), str(spec)]
    return subprocess.run([str(c_host), *args], env={}, capture_output=True, text=True, timeout=60)


def _instance_lines(stdout: str, i: int) -> list[str]:
    return [line.split(" ", 1)[1] for line in stdout.splitlines() if line.split(" ", 1)[0] == str(i)]


@pytest.mark.parametrize("script", SCRIPTS)
def test_c_host_matches_fmpy(fmu_dir, c_host, tmp_path, script):
    fmu = fmu_path(fmu_dir, script)
    res = _run_c_host(c_host, [fmu], tmp_path)
    assert res.returncode in (0, 1), f"{fmu.name}: C host failed (rc {res.returncode}):\n{res.stderr}"
    c_lines = normalized(_instance_lines(res.stdout, 0))
    py_lines = normalized(run_fmpy(fmu))
    assert c_lines == py_lines, f"{fmu.name}: C host and fmpy differ\nC stderr:\n{res.stderr}"
    # the generic input pattern is meant to be valid for every FMU: a full run
    assert res.returncode == 0 and c_lines[-1].startswith("step"), \
        f"{fmu.name}: stopped early: {c_lines[-1]}\n{res.stderr}"


def test_every_fmu_twice_in_one_c_host_process(fmu_dir, c_host, tmp_path):
    """As a co-simulation master would: all FMUs loaded in one non-Python process,
    two instances of each (one binary), stepped in lockstep; every instance gives
    fmpy's outputs."""
    fmus = [fmu_path(fmu_dir, s) for s in SCRIPTS]
    res = _run_c_host(c_host, fmus + fmus, tmp_path)
    assert res.returncode == 0, f"C host failed (rc {res.returncode}):\n{res.stderr[-3000:]}"
    for i, fmu in enumerate(fmus + fmus):
        assert normalized(_instance_lines(res.stdout, i)) == normalized(run_fmpy(fmu)), \
            f"instance {i} ({fmu.name}) differs from fmpy"


def test_plain_pythonfmu_binary_fails_in_c_host(fmu_dir, c_host, tmp_path):
    """Baseline: pythonfmu's own binary (kept as libpythonfmu-export.so) cannot load
    in a non-Python host; the wrapper is what makes it work."""
    from fmpy import extract

    fmu = fmu_path(fmu_dir, "quadrotor_plant_fmu")  # needs numpy
    d = Path(extract(str(fmu), unzipdir=str(tmp_path / "plain")))
    lib = d / "binaries" / "linux64" / "libpythonfmu-export.so"
    wrapper = [p for p in lib.parent.glob("*.so") if p != lib][0]
    shutil.copy(lib, wrapper)
    spec = tmp_path / "spec.txt"
    write_spec(fmu, spec)
    res = subprocess.run([str(c_host), str(d), str(spec)], env={}, capture_output=True, text=True,
                         timeout=60)
    assert not res.stdout
    assert res.returncode == 2 and "undefined symbol: _Py_NoneStruct" in res.stderr, res.stderr


def test_environment_of_the_host_wins(fmu_dir, c_host, tmp_path):
    """PYTHONPATH set by the host is kept (README: override for another machine):
    pointing it elsewhere hides numpy, and instantiation fails cleanly."""
    fmu = fmu_path(fmu_dir, "quadrotor_plant_fmu")  # needs numpy
    spec = tmp_path / "spec.txt"
    write_spec(fmu, spec)
    res = subprocess.run([str(c_host), str(_target(fmu, tmp_path)), str(spec)],
                         env={"PYTHONPATH": str(tmp_path)}, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "No module named" in res.stderr, res.stderr

"""The built wheel holds everything `quadfmu build` needs.

The checkout's packaging files and packages are copied to a temporary folder (pip's build
writes build/ and *.egg-info into the source tree; a copy keeps the checkout untouched and
the test parallel-safe), `pip wheel` builds the wheel, and the wheel is installed with
`--no-deps` into a fresh venv that finds the already-installed dependencies (fmpy, pythonfmu,
numpy, ...) through a path file naming this interpreter's site-packages (a plain path: the
editable install of quadfmu there is not activated, its finder is only run from a .pth of a
site directory). The fresh venv's `quadfmu build` and `quadfmu validate` then run in a third
folder that has no checkout in it.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("quadfmu", "modelkit", "plant", "controllers", "fmus", "orchestrator")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")


def _run(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{cmd} exited {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    return r


def _source_copy(dest: Path) -> Path:
    dest.mkdir()
    for f in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / f, dest / f)
    for pkg in PACKAGES:
        shutil.copytree(REPO / pkg, dest / pkg, ignore=IGNORE)
    return dest


@pytest.mark.skipif(shutil.which(os.environ.get("CC", "cc")) is None, reason="needs a C compiler")
def test_wheel_install_builds_and_validates_the_fmus(tmp_path):
    src = _source_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheels, src], cwd=src)
    (wheel,) = wheels.glob("quadfmu-*.whl")

    # every C source and header of the checkout's packages is in the wheel
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    native = sorted(str(p.relative_to(REPO)) for pkg in PACKAGES for p in (REPO / pkg).rglob("*")
                    if p.suffix in (".c", ".h") and "__pycache__" not in p.parts)
    assert "fmus/native/quadfmu_pyboot.c" in native
    assert [n for n in native if n not in names] == []

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv])
    py = venv / "bin" / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    _run([sys.executable, "-m", "pip", "--python", py, "install", "-q", "--no-deps", "--no-index", wheel])
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "zz_test_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")

    work = tmp_path / "work"   # no checkout here: build/fmus is created in the current folder
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = _run([py, "-c", "import quadfmu.build as b; print(b.__file__); print(b.DEFAULT_OUT)"],
                 cwd=work, env=env).stdout.split()
    assert Path(where[0]).is_relative_to(site), where     # the installed copy, not the checkout
    assert Path(where[1]) == work / "build" / "fmus"

    _run([venv / "bin" / "quadfmu", "build"], cwd=work, env=env)
    fmus = work / "build" / "fmus"
    built = sorted(str(p.relative_to(fmus)) for p in fmus.rglob("*.fmu"))   # native/ flavour included
    assert "QuadrotorPlant.fmu" in built
    out = _run([venv / "bin" / "quadfmu", "validate"], cwd=work, env=env).stdout
    assert sorted(line.removesuffix(": ok") for line in out.splitlines()) == built, out
    # the FMU bundles the installed model packages and runs the wrapper built for this venv
    with zipfile.ZipFile(work / "build" / "fmus" / "QuadrotorPlant.fmu") as z:
        members = z.namelist()
    assert any(m.endswith("plant/quadrotor.py") or m.endswith("plant/__init__.py") for m in members)
    assert "binaries/linux64/libpythonfmu-export.so" in members

"""Shared helpers for tests/test_orchestrator_*.py: builds the generic test FMUs
(tests/fmus_generic/*.py with pythonfmu, plus a C FMI 3.0 FMU) once into a
cache folder keyed by the hash of their sources, safe under pytest-xdist."""
from __future__ import annotations

import fcntl
import hashlib
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from quadfmu import build

HERE = Path(__file__).parent
SRC = HERE / "fmus_generic"

# extra files bundled into an FMU's resources: {script: [files in fmus_generic/]}
PROJECT_FILES = {"thin_fmu.py": ["orch_thin_base.py"]}

# units added to modelDescription.xml after the pythonfmu build: {fmu: {variable: unit}}
UNITS = {"TypedIO": {"pos": "m", "in_m": "m", "in_s": "s"}}


def _key() -> str:
    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode() + sys.version.encode())
    for p in sorted(SRC.iterdir()):
        if p.is_file():
            h.update(p.name.encode() + p.read_bytes())
    h.update(Path(__file__).read_bytes())
    h.update(Path(build.__file__).read_bytes())  # build._add_units writes the units
    return h.hexdigest()[:16]


def build_fmi3(dest: Path) -> Path | None:
    """Compile tests/fmus_generic/fmi3_counter.c into Counter3.fmu (None without gcc)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        return None
    import fmpy

    inc = Path(fmpy.__file__).parent / "c-code"
    work = dest / "fmi3_build"
    (work / "binaries" / "x86_64-linux").mkdir(parents=True, exist_ok=True)
    so = work / "binaries" / "x86_64-linux" / "Counter3.so"
    # fmpy loads every FMI 3 function it knows: export error-returning stubs for the rest
    src = (SRC / "fmi3_counter.c").read_text()
    implemented = set(re.findall(r"\b(fmi3\w+)\s*\(", src))
    header = (inc / "fmi3Functions.h").read_text()
    names = re.findall(r"^#define (fmi3\w+)\s+fmi3FullName", header, re.M)
    stubs = "".join(f"int {n}(void) {{ return 3; }}\n" for n in names if n not in implemented)
    (work / "stubs.c").write_text(stubs)
    subprocess.run([gcc, "-shared", "-fPIC", "-O1", "-I", str(inc), "-o", str(so),
                    str(SRC / "fmi3_counter.c"), str(work / "stubs.c")], check=True, capture_output=True)
    shutil.copy(SRC / "fmi3_counter_modelDescription.xml", work / "modelDescription.xml")
    fmu = dest / "Counter3.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(work / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/x86_64-linux/Counter3.so")
    shutil.rmtree(work)
    return fmu


def generic_fmus() -> dict[str, Path]:
    """{model name: path} of the built generic test FMUs (built once, cached)."""
    from pythonfmu.builder import FmuBuilder

    root = Path(tempfile.gettempdir()) / f"quadfmu-orchestrator-test-fmus-{_key()}"
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = root / ".done"
        if not done.exists():
            for script in sorted(SRC.glob("*_fmu.py")):
                extra = PROJECT_FILES.get(script.name, ())
                fmu = Path(FmuBuilder.build_FMU(script, dest=root, project_files=[SRC / f for f in extra]))
                if fmu.stem in UNITS:
                    build._add_units(fmu, UNITS[fmu.stem])
            build_fmi3(root)
            done.write_text("ok")
    return {p.stem: p for p in root.glob("*.fmu")}


def write_scenario(tmp: Path, text: str, name: str = "scenario.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p

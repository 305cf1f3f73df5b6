"""Shared helpers for tests/test_orchestrator_*.py: builds the generic test FMUs
(tests/fmus_generic/*.py with pythonfmu, plus a C FMI 3.0 FMU) once into a
cache folder keyed by the hash of their sources, safe under pytest-xdist."""
from __future__ import annotations

import fcntl
import hashlib
import re
import shutil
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


def build_c_fmu(dest: Path, source: str, identifier: str, fmi_major: int) -> Path | None:
    """Compile tests/fmus_generic/<source>.c with <source>_modelDescription.xml into
    dest/<identifier>.fmu with the system compiler ($CC or cc, ``fmubuild.compile_c``) and fmpy's
    FMI headers (None without a compiler).  fmpy loads every FMI function it knows: the ones the
    source does not define are exported as stubs returning Error."""
    import fmpy

    from orchestrator import fmubuild

    if fmubuild.LINUX64 not in fmubuild.available()[0]:
        return None

    inc = Path(fmpy.__file__).parent / "c-code"
    work = dest / f"{identifier}_build"
    platform = "x86_64-linux" if fmi_major >= 3 else "linux64"
    (work / "binaries" / platform).mkdir(parents=True, exist_ok=True)
    so = work / "binaries" / platform / f"{identifier}.so"
    src = (SRC / f"{source}.c").read_text()
    implemented = set(re.findall(rf"\b(fmi{fmi_major}\w+)\s*[(,]", src))   # also GETTER(fmi3GetX, ...)
    header = (inc / f"fmi{fmi_major}Functions.h").read_text()
    names = re.findall(rf"^#define (fmi{fmi_major}\w+)\s+fmi{fmi_major}FullName", header, re.M)
    stubs = "".join(f"int {n}(void) {{ return 3; }}\n" for n in names if n not in implemented)
    (work / "stubs.c").write_text(stubs)
    # -ffp-contract=off: no fused multiply-add, the C arithmetic is Python's, bit for bit
    fmubuild.compile_c(fmubuild.LINUX64, [SRC / f"{source}.c", work / "stubs.c"], so,
                       flags=("-fPIC", "-O1", "-ffp-contract=off"), include_dirs=[inc])
    shutil.copy(SRC / f"{source}_modelDescription.xml", work / "modelDescription.xml")
    fmu = dest / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(work / "modelDescription.xml", "modelDescription.xml")
        z.write(so, f"binaries/{platform}/{identifier}.so")
    shutil.rmtree(work)
    return fmu


def description_only_fmu(dest: Path, source: str, identifier: str) -> Path:
    """dest/<identifier>.fmu holding only tests/fmus_generic/<source>_modelDescription.xml
    (for what the orchestrator must refuse before loading any binary)."""
    fmu = dest / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(SRC / f"{source}_modelDescription.xml", "modelDescription.xml")
    return fmu


def build_fmi3(dest: Path) -> Path | None:
    """Compile tests/fmus_generic/fmi3_counter.c into Counter3.fmu (None without gcc)."""
    return build_c_fmu(dest, "fmi3_counter", "Counter3", 3)


def declare_start_of_step(fmu: Path) -> None:
    """The generic test FMUs are written in the project's convention (outputs computed at t,
    held over the step): give them the step-semantics annotation the project's FMUs carry."""
    import xml.etree.ElementTree as ET

    from orchestrator.stepsemantics import annotation

    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    holder = ET.Element("x")
    annotation(holder, 2)
    mv = list(root).index(root.find("ModelVariables"))
    root.insert(mv, holder[0])
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    build._write_members(fmu, members)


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
                declare_start_of_step(fmu)
            build_fmi3(root)
            build_c_fmu(root, "typed2", "Typed2", 2)     # standard step semantics, every FMI 2.0 type
            build_c_fmu(root, "creal2", "CReal2", 2)     # Real only (the C executor), failure modes
            build_c_fmu(root, "typed3", "Typed3", 3)     # FMI 3.0 scalar types
            build_c_fmu(root, "array3", "Array3", 3)     # FMI 3.0 arrays
            for src, ident in (("clocked3", "Clocked3"),):
                description_only_fmu(root, src, ident)   # refused at load: no binary needed
            done.write_text("ok")
    return {p.stem: p for p in root.glob("*.fmu")}


def c_fmus_or_skip() -> dict[str, Path]:
    """generic_fmus(), with the C test models (Typed2, ...): the test is skipped without a C compiler
    (tests/orchestrator/test_fmi_types.py, tests/orchestrator/test_step_semantics.py)."""
    import pytest

    f = generic_fmus()
    if "Typed2" not in f:
        pytest.skip("no C compiler")
    return f


def write_scenario(tmp: Path, text: str, name: str = "scenario.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p

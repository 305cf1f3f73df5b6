"""Writing a container FMU: the inner FMUs extracted under ``resources/fmus/``, the configuration
``resources/container.cfg`` (instances, variables, the executor's plan), the C sources under
``sources/`` and the binary compiled from them for this platform."""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from ..archives import ArchiveError, check_archive, read_member
from ..model import Scenario
from ..problems import ScenarioError
from .interface import Interface

C_DIR = Path(__file__).with_name("c")
# the container's own C files, and those of the FMI version it implements
CORE_SOURCES = ["container.c", "container_inner.c"]
CORE_HEADERS = ["container.h", "container_inner.h", "container_exec.h"]
FMI_HEADERS = ["fmi2TypesPlatform.h", "fmi2FunctionTypes.h", "fmi2Functions.h",
               "fmi3PlatformTypes.h", "fmi3FunctionTypes.h", "fmi3Functions.h"]


def platform_dir(fmi: int) -> str:
    """The binaries/ folder of this machine for an FMU of FMI version ``fmi``."""
    machine = "aarch64" if platform.machine().lower() in ("aarch64", "arm64") else "x86_64"
    if sys.platform == "win32":
        return "win64" if fmi == 2 else "x86_64-windows"
    if sys.platform == "darwin":
        return "darwin64" if fmi == 2 else f"{machine}-darwin"
    return "linux64" if fmi == 2 else f"{machine}-linux"


def lib_suffix() -> str:
    return ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"


def fmi_include() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _escape(text: str) -> str:
    """A configuration token: whitespace and % written as %XX."""
    out = []
    for ch in str(text):
        out.append(f"%{ord(ch):02X}" if ch in " \t\r\n%" else ch)
    return "".join(out) or "%00"


def _members(z: zipfile.ZipFile, fmu: Path) -> list[zipfile.ZipInfo]:
    """The members of an inner FMU, names and sizes checked (``archives.check_archive``: no
    zip-slip, within the limits)."""
    try:
        check_archive(z, str(fmu))
    except ArchiveError as e:
        raise ScenarioError([str(e)]) from None
    return z.infolist()


def nest_fmus(scen: Scenario, names: list[str]) -> dict[str, str]:
    """``{instance: folder under resources/fmus/}``: one folder per FMU file (by content)."""
    folders, by_hash = {}, {}
    for name in names:
        path = Path(scen.instances[name].fmu.path)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest not in by_hash:
            stem = "".join(c if c.isalnum() or c in "_-" else "_" for c in path.stem) or "fmu"
            used = set(by_hash.values())
            folder, k = stem, 2
            while folder in used:
                folder, k = f"{stem}_{k}", k + 1
            by_hash[digest] = folder
        folders[name] = f"fmus/{by_hash[digest]}"
    return folders


def check_binaries(scen: Scenario, names: list[str]) -> list[str]:
    """Problems: an inner FMU without a binary for this platform."""
    problems = []
    for name in names:
        info = scen.instances[name].fmu
        want = f"binaries/{platform_dir(info.fmi_major)}/{info.model_identifier}{lib_suffix()}"
        with zipfile.ZipFile(info.path) as z:
            if want not in z.namelist():
                problems.append(f"instances.{name}.fmu: {Path(info.path).name} has no {want}; fix: use an FMU "
                                "with a binary for this platform (a container loads its FMUs' binaries)")
    return problems


def config_text(scen: Scenario, itf: Interface, folders: dict[str, str], token: str, plan: str) -> str:
    names = list(scen.instances)
    tb = scen.timebase
    base = tb.ticks_per_second
    lines = ["orchestrator-container 1", f"token {_escape(token)}",
             f"time {base} {int(scen.start * base)} {int(scen.stop * base)}", f"instances {len(names)}"]
    for name in names:
        info = scen.instances[name].fmu
        lines.append(" ".join([name, str(info.fmi_major), _escape(info.model_identifier), _escape(info.guid),
                               folders[name]]))
    lines.append(f"variables {len(itf.variables)}")
    cols: dict[int, int] = {}
    for v in itf.variables:
        col = -1
        if v.kind == "output":
            col = cols.get(v.inst, 0)
            cols[v.inst] = col + 1
        start = v.start if v.start is not None else "0"
        start = {"true": "1", "false": "0"}.get(start, start)
        given = v.kind == "parameter" and v.inner.name in scen.instances[names[v.inst]].parameters
        lines.append(" ".join([str(v.vr), v.kind[0] if v.kind != "link" else "l", v.ctype[0].lower(),
                               str(v.inst if v.kind != "link" else 0), str(v.inner.vr if v.inner else 0), v.inner.type if v.inner else "Real",
                               str(col), start, "1" if given or v.kind == "input" else "0", _escape(v.name)]))
    lines.append(f"init {len(itf.init_values)}")
    for inst, var, value in itf.init_values:
        value = {"true": "1", "false": "0"}.get(value, value)
        lines.append(f"{inst} {var.vr} {var.type} {value}")
    lines.append(f"plan {len(plan.encode())}")
    return "\n".join(lines) + "\n" + plan


def compile_binary(src: Path, sources: list[str], target: Path) -> None:
    """``sources`` (in ``src``) into the shared library ``target``: the orchestrator's C build
    (``cbuild.build``: $CC, cached by the hash of the sources, headers, compiler and flags; the
    same sources give the same binary whatever the container's configuration)."""
    from .. import cbuild, fmubuild

    libs = ["m", "dl"] if sys.platform.startswith("linux") else ["m"]
    try:
        lib = cbuild.build("container", [src / s for s in sources], include_dirs=[src], libs=libs)
    except fmubuild.CompilerMissing as e:
        raise ScenarioError([str(e)]) from None
    shutil.copyfile(lib, target)


def source_files(fmi: int, extra: list[Path]) -> tuple[list[Path], list[str]]:
    """(every file of sources/, the .c files to compile): the container's C, the executor's
    (``extra``) and the FMI headers."""
    wrapper = f"container_fmi{fmi}.c"
    files = [C_DIR / f for f in CORE_SOURCES + CORE_HEADERS + [wrapper]] + list(extra)
    files += [fmi_include() / h for h in FMI_HEADERS]
    return files, [f.name for f in files if f.suffix == ".c"]


def write_fmu(target: Path, md: bytes, cfg: str, scen: Scenario, folders: dict[str, str], fmi: int,
              model_identifier: str, extra_sources: list[Path], build_description) -> None:
    """The archive: modelDescription.xml, resources/, sources/, binaries/<this platform>/."""
    files, c_files = source_files(fmi, extra_sources)
    with tempfile.TemporaryDirectory(prefix="container-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for f in files:
            shutil.copyfile(f, src / f.name)
        if fmi == 3:
            (src / "buildDescription.xml").write_bytes(build_description(c_files))
        lib = Path(tmp) / (model_identifier + lib_suffix())
        compile_binary(src, c_files, lib)
        part = target.with_name(target.name + ".part")
        try:
            _write_archive(part, md, lib, src, cfg, scen, folders, fmi)
            os.replace(part, target)
        finally:
            if part.exists():
                part.unlink()


def _write_archive(part: Path, md: bytes, lib: Path, src: Path, cfg: str, scen: Scenario, folders: dict,
                   fmi: int) -> None:
    """The archive's members, written to ``part``."""
    with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.write(lib, f"binaries/{platform_dir(fmi)}/{lib.name}")
        for f in sorted(src.iterdir()):
            z.write(f, f"sources/{f.name}")
        z.writestr("resources/container.cfg", cfg)
        done = set()
        for name, folder in folders.items():
            if folder in done:
                continue
            done.add(folder)
            path = Path(scen.instances[name].fmu.path)
            with zipfile.ZipFile(path) as inner:
                for info in _members(inner, path):
                    if not info.is_dir():
                        try:
                            data = read_member(inner, info.filename, str(path), "MAX_ENTRY_BYTES")
                        except ArchiveError as e:
                            raise ScenarioError([str(e)]) from None
                        z.writestr(f"resources/{folder}/{info.filename}", data)

"""`quadfmu build` and `quadfmu validate`: every FMU of the project.

Every script ``fmus/*_fmu.py`` is one FMU (named after its model class, e.g.
``QuadrotorPlant.fmu``).  Each FMU bundles the script, ``fmus/quadfmu_slave.py``
and the model packages ``plant/`` and ``controllers/`` in its resources, so it
needs only Python and numpy at run time.  A build is skipped when the
sha256 of all those sources (and the pythonfmu version, this file, the
wrapper's C source and the interpreter it is built for) is unchanged.

After pythonfmu writes the FMU, its modelDescription.xml is replaced by the one
``quadfmu.model_description`` writes for the native flavour too (units, types,
variabilities, output dependencies, DefaultExperiment; pythonfmu 0.7.0 cannot
declare most of them), keeping pythonfmu's GUID.

Portability (Linux): pythonfmu's binary does not link libpython, so a host that
is not a Python process cannot load it.  The build compiles
``fmus/native/quadfmu_pyboot.c`` with the system C compiler (``$CC`` or ``cc``,
through ``orchestrator.fmubuild.compile_c``)
into ``binaries/linux64/<modelIdentifier>.so`` and keeps pythonfmu's binary
beside it as ``libpythonfmu-export.so``: the wrapper loads the building
interpreter's libpython globally, sets PYTHONHOME/PYTHONPATH (where unset) to
the building interpreter's prefix and site-packages, then forwards every FMI
call (see the C file), with each extraction folder's Python code in its own
module namespace (``fmus/native/quadfmu_boot.py``).  pythonfmu's win64 binary
is removed (untested, and without the wrapper's fixes).
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib
import inspect
import io
import json
import os
import shutil
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator import fmubuild
from quadfmu import model_description
from quadfmu.model_description import BASE_UNITS  # one unit table for every flavour

REPO = Path(__file__).resolve().parent.parent
FMU_SOURCES = REPO / "fmus"
BUNDLED_PACKAGES = ("modelkit", "plant", "controllers")
# A source checkout (pyproject.toml beside the packages; the editable install of `make build`) builds
# into its own build/fmus, which the shipped scenarios name; an installed wheel has no such folder
# (REPO is site-packages), so it builds into build/fmus of the current directory.
DEFAULT_OUT = (REPO if (REPO / "pyproject.toml").is_file() else Path.cwd()) / "build" / "fmus"
HASH_FILE = ".build-hashes.json"
NATIVE_SOURCE = FMU_SOURCES / "native" / "quadfmu_pyboot.c"
# the Python half of the binary and pythonfmu's entry module (see quadfmu_boot.py): resources/<name>
BOOT_FILES = ("quadfmu_boot.py", "quadfmu_entry.py")   # in fmus/native/
ENTRY_MODULE = "quadfmu_entry"
CORE_BINARY = "libpythonfmu-export.so"   # pythonfmu's binary, renamed (see the C file)
WRAPPER_CFLAGS = ("-fPIC", "-O2", "-fvisibility=hidden", "-Wall")   # the wrapper's (not the models' C99 flags)

def fmu_scripts() -> list[Path]:
    return sorted(FMU_SOURCES.glob("*_fmu.py"))


def adapter_classes() -> list[tuple[Path, type]]:
    """(script, adapter class) of every FMU script."""
    return [(script, _model_class(script)) for script in fmu_scripts()]


def _bundled_files() -> list[Path]:
    files = [FMU_SOURCES / "quadfmu_slave.py"]
    for pkg in BUNDLED_PACKAGES:
        files += sorted(p for p in (REPO / pkg).rglob("*")
                        if p.is_file() and "__pycache__" not in p.parts and p.suffix in (".py", ".toml"))
    return files


def _boot_files() -> list[Path]:
    return [NATIVE_SOURCE.parent / name for name in BOOT_FILES]


def python_runtime() -> dict[str, str]:
    """What the Linux wrapper bakes in: the building interpreter's libpython and paths."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    paths = sysconfig.get_paths()
    site = [paths["purelib"]] + ([paths["platlib"]] if paths["platlib"] != paths["purelib"] else [])
    return {
        "libpython": str(Path(libdir) / soname),
        "soname": soname,
        "pythonhome": sys.base_prefix,
        "pythonpath": os.pathsep.join(site),
        "version": f"{sys.version_info.major}.{sys.version_info.minor}",
    }


def source_hash(script: Path) -> str:
    import pythonfmu

    h = hashlib.sha256(f"pythonfmu {pythonfmu.__version__}\n".encode())
    h.update(json.dumps(python_runtime(), sort_keys=True).encode())
    h.update(Path(__file__).read_bytes())  # this file post-processes every FMU
    for f in model_description.description_sources():
        h.update(f.name.encode())
        h.update(f.read_bytes())
    for f in [script, NATIVE_SOURCE, *_boot_files()] + _bundled_files():
        h.update(str(f.relative_to(REPO)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _model_class(script: Path):
    """The adapter class of a script (pythonfmu's rule: longest MRO)."""
    from pythonfmu import Fmi2Slave

    if str(FMU_SOURCES) not in sys.path:
        sys.path.insert(0, str(FMU_SOURCES))
    module = importlib.import_module(script.stem)
    classes = [c for _, c in inspect.getmembers(module, inspect.isclass)
               if issubclass(c, Fmi2Slave) and not inspect.isabstract(c)]
    return max(classes, key=lambda c: len(inspect.getmro(c)))


def _write_members(fmu: Path, members: dict[str, bytes]) -> None:
    """Rewrite the FMU archive with these members (name -> bytes), atomically."""
    tmp = fmu.with_suffix(f".{os.getpid()}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in members.items():
            z.writestr(n, data)
    tmp.replace(fmu)


def _write_atomically(path: Path, data: bytes) -> None:
    """path's new content in one os.replace (a reader sees the old file or the new one)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _add_units(fmu: Path, units: dict[str, str]) -> None:
    """Rewrite modelDescription.xml with UnitDefinitions and unit attributes."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    used = sorted({u for u in units.values() if u and u != "1"})
    unknown = [u for u in used if u not in BASE_UNITS]
    if unknown:
        raise ValueError(f"{fmu.name}: unit(s) {unknown} have no entry in quadfmu.model_description.BASE_UNITS; add them")
    if used:
        ud = ET.Element("UnitDefinitions")
        for u in used:
            ET.SubElement(ET.SubElement(ud, "Unit", name=u), "BaseUnit",
                          {k: str(v) for k, v in BASE_UNITS[u].items()})
        idx = list(root).index(root.find("CoSimulation")) + 1
        root.insert(idx, ud)
    for sv in root.iter("ScalarVariable"):
        u = units.get(sv.get("name"))
        real = sv.find("Real")
        if real is not None and u and u != "1":
            real.set("unit", u)
    ET.indent(root)
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    _write_members(fmu, members)


def _describe(fmu: Path, cls, probe) -> None:
    """modelDescription.xml from quadfmu.model_description (the native flavour's generator:
    DefaultExperiment, units, Integer/Enumeration/Boolean types, discrete variability of sampled
    outputs, output dependencies), keeping pythonfmu's GUID; checks that the variables the
    adapter registers with pythonfmu are the described ones (name, value reference, type,
    causality, variability)."""
    import pythonfmu

    from quadfmu.model_description import describe, fmi2_xml

    info = describe(cls)
    registered = [(v.name, v.value_reference, type(v).__name__, v.causality.name, v.variability.name)
                  for v in probe.vars.values()]
    # an Enumeration is registered as a pythonfmu Integer (FMI 2.0 accesses it so)
    described = [(v.name, v.vr, "Integer" if v.type == "Enumeration" else v.type, v.causality, v.variability)
                 for v in info.variables]
    if registered != described:
        diff = [(a, b) for a, b in zip(registered, described) if a != b] or (len(registered), len(described))
        raise RuntimeError(f"{fmu.name}: the adapter registers other variables than quadfmu.model_description "
                           f"describes (registered, described): {diff}")
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    guid = ET.fromstring(members["modelDescription.xml"]).get("guid")
    from importlib.metadata import version

    members["modelDescription.xml"] = fmi2_xml(
        info, guid=guid, generation_tool=f"PythonFMU {pythonfmu.__version__}", version=version("quadfmu"),
        can_serialize_state=False, needs_execution_tool=True)
    from quadfmu import fmudoc
    from quadfmu.native import twin_source

    # the interface reference (FMI's place for it)
    members[fmudoc.INDEX_HTML] = fmudoc.html(cls, twin=twin_source(cls) is not None).encode()
    _write_members(fmu, members)


def _c_string(text: str) -> str:
    """A C string literal (json escaping is valid C for these paths)."""
    return json.dumps(text)


def compile_wrapper(out_dir: Path) -> Path:
    """Compile fmus/native/quadfmu_pyboot.c for this interpreter (cached by content)."""
    import fmpy

    rt = python_runtime()
    if not Path(rt["libpython"]).exists():
        raise RuntimeError(
            f"quadfmu build: {rt['libpython']} not found; the FMUs need a Python built with "
            "--enable-shared (sysconfig Py_ENABLE_SHARED=1) so that non-Python hosts can load them")
    include = Path(fmpy.__file__).parent / "c-code"
    py_include = Path(sysconfig.get_paths()["include"])
    if not (py_include / "Python.h").exists():
        raise RuntimeError(
            f"quadfmu build: {py_include / 'Python.h'} not found; the FMUs' C wrapper needs the building "
            f"Python's headers (Debian: apt-get install libpython{rt['version']}-dev)")
    defines = {"QUADFMU_LIBPYTHON": rt["libpython"], "QUADFMU_LIBPYTHON_SONAME": rt["soname"],
               "QUADFMU_PYTHONHOME": rt["pythonhome"], "QUADFMU_PYTHONPATH": rt["pythonpath"]}
    what = [fmubuild.LINUX64.compiler(), WRAPPER_CFLAGS, defines, str(py_include)]
    key = hashlib.sha256(NATIVE_SOURCE.read_bytes() + json.dumps(what).encode()).hexdigest()[:16]
    native = out_dir / ".native"
    target = native / f"quadfmu_pyboot-{key}.so"
    if target.exists():
        return target
    native.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    fmubuild.compile_c(fmubuild.LINUX64, [NATIVE_SOURCE], tmp, flags=WRAPPER_CFLAGS, include_dirs=[py_include, include],
                       cflags=[f"-D{k}={_c_string(v)}" for k, v in defines.items()], libs=("dl", "pthread", "m"),
                       name=NATIVE_SOURCE.name)
    tmp.replace(target)
    return target


def _install_wrapper(fmu: Path, wrapper: Path, script: Path) -> None:
    """binaries/linux64/<id>.so -> libpythonfmu-export.so; the wrapper takes its name.
    The boot files go to resources/, slavemodule.txt names the entry module,
    quadfmu_script.txt the adapter script (see fmus/native/quadfmu_boot.py) and
    quadfmu_guid.txt the GUID the wrapper checks.
    pythonfmu's win64 binary is dropped: it has never run here and lacks the wrapper.
    generationTool names both tools (the binary is no longer pythonfmu's alone)."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist() if not n.startswith("binaries/win64/")}
    md = ET.fromstring(members["modelDescription.xml"])
    mid = md.find("CoSimulation").get("modelIdentifier")
    name = f"binaries/linux64/{mid}.so"
    members[f"binaries/linux64/{CORE_BINARY}"] = members.pop(name)
    members[name] = wrapper.read_bytes()
    for f in _boot_files():
        members[f"resources/{f.name}"] = f.read_bytes()
    members["resources/slavemodule.txt"] = ENTRY_MODULE.encode()
    members["resources/quadfmu_script.txt"] = script.stem.encode()
    members["resources/quadfmu_guid.txt"] = md.get("guid").encode()
    root = md
    from importlib.metadata import version

    root.set("generationTool", f"quadfmu build {version('quadfmu')} ({root.get('generationTool')})")
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    _write_members(fmu, members)


def build_all(out_dir: Path = DEFAULT_OUT, force: bool = False, verbose: bool = True) -> list[Path]:
    """Build every FMU whose sources changed; returns the FMU paths."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    hash_path = out_dir / HASH_FILE
    hashes = json.loads(hash_path.read_text()) if hash_path.exists() else {}
    built = []
    wrapper = None
    for script in fmu_scripts():
        cls = _model_class(script)
        fmu = out_dir / f"{cls.__name__}.fmu"
        digest = source_hash(script)
        if not force and fmu.exists() and hashes.get(script.name) == digest:
            if verbose:
                print(f"up to date  {fmu.relative_to(REPO) if fmu.is_relative_to(REPO) else fmu}")
            built.append(fmu)
            continue
        if wrapper is None:
            wrapper = compile_wrapper(out_dir)
        os.environ["QUADFMU_SOURCE_HASH"] = digest
        # pythonfmu writes its archive in place and the steps below rewrite it: all of that
        # happens in a staging folder beside the FMU (same filesystem), and one os.replace puts
        # the finished file in place, so a process using build/fmus meanwhile (a run, a sweep)
        # sees the old FMU or the new one, never a half-written file
        stage = Path(tempfile.mkdtemp(prefix=f".building-{cls.__name__}-", dir=out_dir))
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                staged = Path(FmuBuilder.build_FMU(
                    script, dest=stage,
                    project_files=[FMU_SOURCES / "quadfmu_slave.py"] + [REPO / p for p in BUNDLED_PACKAGES],
                    canHandleVariableCommunicationStepSize=True,
                    canGetAndSetFMUstate=True,
                ))
            probe = cls(instance_name="probe", resources=str(FMU_SOURCES))
            _describe(staged, cls, probe)
            _install_wrapper(staged, wrapper, script)
            from quadfmu import reference_result

            reference_result.add(staged)   # its outputs over the DefaultExperiment (FMI-LS-REF)
            os.replace(staged, fmu)
        finally:
            os.environ.pop("QUADFMU_SOURCE_HASH", None)
            shutil.rmtree(stage, ignore_errors=True)
        hashes[script.name] = digest
        _write_atomically(hash_path, json.dumps(hashes, indent=1).encode())
        if verbose:
            print(f"built       {fmu.relative_to(REPO) if fmu.is_relative_to(REPO) else fmu}")
        built.append(fmu)
    from quadfmu import native

    built += native.build_native(adapter_classes(), out_dir, force=force, verbose=verbose)
    from quadfmu import linkfmu   # the link FMU: native only, in its own folder

    built += native.build_native(linkfmu.adapters(), out_dir / linkfmu.LINKS_DIR, force=force, verbose=verbose)
    return built


def validate_all(out_dir: Path = DEFAULT_OUT) -> dict[str, list[str]]:
    """fmpy.validation.validate_fmu on every built FMU: name -> problems."""
    from fmpy.validation import validate_fmu

    out_dir = Path(out_dir)
    fmus = sorted(out_dir.glob("*.fmu")) + sorted(out_dir.glob("native/*.fmu")) + sorted(out_dir.glob("native/fmi3/*.fmu"))
    fmus += sorted(out_dir.glob("links/native/*.fmu")) + sorted(out_dir.glob("links/native/fmi3/*.fmu"))
    return {str(p.relative_to(out_dir)): list(validate_fmu(str(p))) for p in fmus}

"""C sources into an FMU's binaries, for every platform they can be compiled for here.

Generic (any FMU written in C, FMI 2.0 or 3.0; nothing here knows a model): :data:`PLATFORMS`
is the table of the platforms the sources build on (the FMI 2.0 and FMI 3.0 folder names, the
library suffix, the compiler and its flags), :func:`available` says which of them this machine
can compile for (and why not the others), :func:`build_binaries` compiles one set of sources
into ``binaries/<platform>/<modelIdentifier><suffix>`` for each of them and returns the FMU
archive's members (given a folder of ``objects`` kept over several builds, a source they share,
such as an FMU's FMI 2.0 and FMI 3.0 builds, is compiled once: the same bytes, 40 % fewer
compilations for the project's FMUs), :func:`compile_c` is one compiler call (a shared library,
an object or an executable such as a test host): the one place that assembles a compiler's
command line and runs it (the C executor's ``cbuild.py`` and an application's other C builds
call it with their own flags).

| platform | FMI 2.0 | FMI 3.0 | compiler (environment variable, default) | where |
|---|---|---|---|---|
| Linux x86-64 | ``linux64`` | ``x86_64-linux`` | ``CC``, ``cc`` | on a Linux x86-64 machine |
| Windows x86-64 | ``win64`` | ``x86_64-windows`` | ``CC_WIN64``, ``x86_64-w64-mingw32-gcc`` | cross-built with mingw-w64 wherever it is installed |

macOS (``darwin64`` / ``x86_64-darwin``, ``aarch64-darwin``) is not in the table: no compiler
for it runs here and no binary for an untested platform is shipped; an FMU's ``sources/`` is
what a Mac user compiles.

Every platform compiles with :data:`COMMON_CFLAGS` (C99, ``-O2``, no floating-point contraction,
no fast-math: the same IEEE operations in the same order on every platform), then the
platform's own flags: Linux ``-fPIC -fvisibility=hidden``; Windows ``-D__USE_MINGW_ANSI_STDIO=1``
(C99 ``printf`` / ``strtod``, not the system C library's), ``-static-libgcc`` (no mingw DLL
beside the FMU's: a Windows binary imports ``KERNEL32.dll`` and ``msvcrt.dll`` only) and
``-Wl,--no-insert-timestamp -Wl,--disable-auto-image-base`` (the same sources give the same
bytes: no time stamp, and no image base derived from the output's temporary path; the DLL is
relocatable), ``-s`` (stripped: the
debugging symbols of mingw's C99 stdio would quadruple its size).  Libraries are given by
name (``libs=("m",)``); on Windows the C library already holds libm and the loader functions
are ``KERNEL32``'s, so ``m`` and ``dl`` are dropped there.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform as _platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

COMMON_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")


COMPILE_TIMEOUT = 300   # seconds one compiler call may take (a compiler that hangs is an error)
STDERR_LINES = 20       # the compiler's last stderr lines a BuildError quotes
OUTPUTS = {"shared": ("-shared",), "object": ("-c",), "executable": ()}   # compile_c(output=...)


class BuildError(RuntimeError):
    """A compiler that is missing or failed.  ``summary`` is one line (the compiler, what failed,
    its first error line); ``str()`` adds its last stderr lines and the command."""

    def __init__(self, summary: str, details: str = ""):
        super().__init__(summary + (f"\n{details}" if details else ""))
        self.summary = summary


class CompilerMissing(BuildError):
    """The compiler cannot be run (not installed, not executable): the message says the fix."""


@dataclass(frozen=True)
class Platform:
    name: str                    # the FMI 2.0 folder name
    fmi3: str                    # the FMI 3.0 folder name
    suffix: str                  # of the shared library
    compiler_env: str            # the environment variable naming the compiler
    default_compiler: str
    cflags: tuple[str, ...]      # after COMMON_CFLAGS
    libs: dict                   # library name -> linker flag (None: nothing to link)
    exe_suffix: str = ""
    native_only: bool = False    # compiled only on a machine of this platform
    install_hint: str = ""

    def folder(self, fmi: int) -> str:
        """binaries/<folder> of this platform in an FMI ``fmi`` FMU (2 or 3)."""
        return self.fmi3 if int(fmi) >= 3 else self.name

    def binary(self, model_identifier: str, fmi: int) -> str:
        """The archive member of the binary: ``binaries/<folder>/<id><suffix>``."""
        return f"binaries/{self.folder(fmi)}/{model_identifier}{self.suffix}"

    def compiler(self) -> str:
        return os.environ.get(self.compiler_env) or self.default_compiler

    def fix(self) -> str:
        """How to get this platform's compiler (install it, or name one)."""
        return self.install_hint or f"set {self.compiler_env}"

    def lib_flags(self, libs) -> list[str]:
        return [f for f in (self.libs.get(name, f"-l{name}") for name in libs) if f]

    def identity(self) -> list:
        """What decides this platform's binaries besides the sources (for build caches)."""
        return [self.name, self.compiler(), *COMMON_CFLAGS, *self.cflags]


LINUX64 = Platform("linux64", "x86_64-linux", ".so", "CC", "cc", ("-fPIC", "-fvisibility=hidden"),
                   {"m": "-lm", "dl": "-ldl"}, native_only=True,
                   install_hint="install gcc (Debian/Ubuntu: apt-get install gcc) or set CC")
WIN64 = Platform("win64", "x86_64-windows", ".dll", "CC_WIN64", "x86_64-w64-mingw32-gcc",
                 ("-D__USE_MINGW_ANSI_STDIO=1", "-static-libgcc", "-Wl,--no-insert-timestamp",
                  "-Wl,--disable-auto-image-base", "-s"),
                 {"m": None, "dl": None}, exe_suffix=".exe",
                 install_hint="Debian/Ubuntu: apt-get install gcc-mingw-w64-x86-64; or set CC_WIN64")
PLATFORMS = (LINUX64, WIN64)


def by_name(name: str) -> Platform:
    """The platform of an FMI 2.0 or 3.0 folder name (``linux64``, ``x86_64-windows``, ...)."""
    for p in PLATFORMS:
        if name in (p.name, p.fmi3):
            return p
    raise KeyError(f"{name}: not a platform of {', '.join(p.name for p in PLATFORMS)}")


def host() -> Platform | None:
    """The platform of this machine, or None when it is not in the table."""
    machine = _platform.machine().lower()
    if machine in ("x86_64", "amd64"):
        if sys.platform.startswith("linux"):
            return LINUX64
        if sys.platform == "win32":
            return WIN64
    return None


def available(platforms=PLATFORMS) -> tuple[list[Platform], list[str]]:
    """(the platforms this machine can compile for, one line per other platform saying why not)."""
    here = host()
    ok, notes = [], []
    for p in platforms:
        cc = p.compiler()
        if p.native_only and p is not here:
            notes.append(f"no {p.name} binaries: this machine is not {p.name} "
                         f"({sys.platform} {_platform.machine()}) and {p.name} is built on {p.name} only")
        elif shutil.which(cc) is None:
            notes.append(f"no {p.name} binaries: compiler {cc!r} not found ({p.fix()})")
        else:
            ok.append(p)
    return ok, notes


def compile_c(platform: Platform, sources, target: Path, *, output: str = "shared", flags=None, cflags=(),
              include_dirs=(), libs=(), name: str = "", timeout: float = COMPILE_TIMEOUT) -> str:
    """One compiler call: ``sources`` into ``target`` for ``platform`` with its compiler.
    ``output``: "shared" (a shared library), "object" (``-c``) or "executable".  ``flags``: the
    flags before ``cflags`` (default COMMON_CFLAGS and the platform's, the FMU binaries' flags; a
    library with flags of its own, such as the C executor's, names them all); ``libs`` by name
    (:meth:`Platform.lib_flags`); ``name``: what messages call the output (default the target's or,
    for an object, the source's file name).  Returns the compiler's warnings (stderr, may be empty); raises
    CompilerMissing (the message names the compiler and the fix) or BuildError (the compiler's
    exit status, its last stderr lines and the command)."""
    base = [*COMMON_CFLAGS, *platform.cflags] if flags is None else list(flags)
    cmd = [platform.compiler(), *OUTPUTS[output], *base, *cflags, *[f"-I{d}" for d in include_dirs],
           *[str(s) for s in sources], "-o", str(target), *platform.lib_flags(libs)]
    what = f"compiling {name or Path(sources[0] if output == 'object' else target).name} for {platform.name}"
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except OSError as err:
        raise CompilerMissing(f"{what} needs the C compiler {cmd[0]!r}, which cannot be run ({err.strerror or err}); "
                              f"fix: {platform.fix()}") from None
    except subprocess.TimeoutExpired:
        raise BuildError(f"{what}: {cmd[0]!r} did not finish within {timeout:g} s", "command: " + " ".join(cmd)) from None
    if done.returncode != 0:
        lines = [ln for ln in (done.stderr or done.stdout).strip().splitlines() if ln.strip()]
        first = next((ln.strip() for ln in lines if "error:" in ln), lines[-1].strip() if lines else "")
        raise BuildError(f"{what} failed: {cmd[0]!r} exited {done.returncode}" + (f": {first}" if first else ""),
                         "\n".join([*lines[-STDERR_LINES:], "command: " + " ".join(cmd)]))
    return done.stderr.strip()


def _object(platform: Platform, source: Path, objects: Path, include_dirs, cflags) -> tuple[Path, str]:
    """``source`` compiled to an object in the folder ``objects``, reused when the platform, the
    flags, the source and the headers of ``include_dirs`` are the same (e.g. the files an FMU's
    FMI 2.0 and FMI 3.0 builds share).  (the object, the compiler's warnings)."""
    h = hashlib.sha256(json.dumps([platform.identity(), list(cflags)]).encode())
    h.update(Path(source).read_bytes())
    for d in include_dirs:
        for f in sorted(Path(d).glob("*.h")):
            h.update(f.name.encode() + b"\0" + f.read_bytes())
    obj = Path(objects) / f"{Path(source).stem}-{platform.name}-{h.hexdigest()[:24]}.o"
    if obj.exists():
        return obj, ""
    tmp = obj.with_suffix(f".{os.getpid()}.tmp")
    warnings = compile_c(platform, [source], tmp, output="object", cflags=cflags, include_dirs=include_dirs)
    os.replace(tmp, obj)
    return obj, warnings


def build_binaries(sources, model_identifier: str, fmi: int, *, include_dirs=(), cflags=(), libs=(),
                   platforms=None, objects: Path | None = None) -> dict[str, bytes]:
    """Compile ``sources`` (paths) into one shared library per platform (default: every
    :func:`available` one): ``{"binaries/<folder>/<id><suffix>": bytes}``.  With ``objects`` (a
    folder the caller keeps for a set of builds) each source is compiled to an object there once
    and linked from it, so builds that share sources compile them once (the binary is the same).
    Warnings are printed on stderr, not fatal (compilers differ); raises BuildError on a failure,
    CompilerMissing when no platform is given or available."""
    if platforms is None:
        platforms, notes = available()
        if not platforms:
            raise CompilerMissing(f"{model_identifier}: no platform to compile for: " + "; ".join(notes))
    members = {}
    with tempfile.TemporaryDirectory(prefix=f"fmubuild-{model_identifier}-") as tmp:
        for p in platforms:
            target = Path(tmp) / p.name / f"{model_identifier}{p.suffix}"
            target.parent.mkdir()
            if objects is None:
                warnings = compile_c(p, sources, target, include_dirs=include_dirs, cflags=cflags, libs=libs)
            else:
                built = [_object(p, s, objects, include_dirs, cflags) for s in sources]
                linked = compile_c(p, [o for o, _ in built], target, cflags=cflags, libs=libs)
                warnings = "\n".join(w for w in [*(w for _, w in built), linked] if w)
            if warnings:
                print(f"warnings compiling {model_identifier} ({p.name}):\n{warnings}", file=sys.stderr)
            members[p.binary(model_identifier, fmi)] = target.read_bytes()
    return members


def build_description_xml(model_identifier: str, sources, include_dirs=(), libraries=()) -> bytes:
    """FMI 3.0 ``sources/buildDescription.xml``: one C99 source-file set, its include folders
    (relative to ``sources/``) and the libraries it links."""
    from xml.etree import ElementTree as ET

    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for s in sources:
        ET.SubElement(sfs, "SourceFile", name=s)
    for d in include_dirs:
        ET.SubElement(sfs, "IncludeDirectory", name=d)
    for lib in libraries:
        ET.SubElement(bc, "Library", name=lib)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)

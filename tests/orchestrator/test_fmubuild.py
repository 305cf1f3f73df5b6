"""orchestrator.fmubuild, generic (no model): the platform table, what this machine compiles for,
and builds that share compiled objects give the bytes of a build that does not."""
from __future__ import annotations

import pytest

from orchestrator import fmubuild

SOURCE = """#include <math.h>
#ifdef _WIN32
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif
EXPORT double %s(double x) { return sin(x) * 2.0; }
"""


def test_platform_table():
    assert [(p.name, p.fmi3, p.suffix) for p in fmubuild.PLATFORMS] == \
        [("linux64", "x86_64-linux", ".so"), ("win64", "x86_64-windows", ".dll")]
    assert fmubuild.by_name("x86_64-windows") is fmubuild.WIN64 is fmubuild.by_name("win64")
    assert fmubuild.WIN64.binary("M", 3) == "binaries/x86_64-windows/M.dll"
    assert fmubuild.LINUX64.binary("M", 2) == "binaries/linux64/M.so"
    assert fmubuild.WIN64.lib_flags(["m", "dl", "z"]) == ["-lz"]
    with pytest.raises(KeyError, match="darwin64: not a platform"):
        fmubuild.by_name("darwin64")


def test_a_missing_compiler_is_a_reason_not_an_error(monkeypatch, tmp_path):
    monkeypatch.setenv("CC_WIN64", str(tmp_path / "nothing"))
    platforms, notes = fmubuild.available()
    assert fmubuild.WIN64 not in platforms
    assert f"no win64 binaries: compiler {str(tmp_path / 'nothing')!r} not found" in " ".join(notes)
    monkeypatch.setenv("CC", str(tmp_path / "nothing"))   # no compiler at all: an error naming why
    assert fmubuild.available()[0] == []
    with pytest.raises(fmubuild.BuildError, match="M: no platform to compile for: no linux64 binaries"):
        fmubuild.build_binaries([tmp_path / "a.c"], "M", 2)


def test_shared_objects_give_the_same_binaries(tmp_path):
    platforms = fmubuild.available()[0]
    if not platforms:
        pytest.skip("no C compiler")
    a, b = tmp_path / "a.c", tmp_path / "b.c"
    a.write_text(SOURCE % "twice_sin")
    b.write_text(SOURCE % "other")
    objects = tmp_path / "objects"
    objects.mkdir()
    plain = fmubuild.build_binaries([a, b], "M", 2, libs=("m",))
    shared = fmubuild.build_binaries([a, b], "M", 2, libs=("m",), objects=objects)
    again = fmubuild.build_binaries([a], "N", 3, libs=("m",), objects=objects)   # a.c: compiled once
    assert set(plain) == {p.binary("M", 2) for p in platforms}
    assert plain == shared
    assert set(again) == {p.binary("N", 3) for p in platforms}
    assert sorted(o.name.split("-")[:2] for o in objects.iterdir()) == \
        sorted([s, p.name] for s in ("a", "b") for p in platforms)


def test_compiler_errors_name_the_compiler_its_error_and_the_fix(tmp_path, monkeypatch):
    """compile_c, the one compiler call of the project (FMU binaries, the C executor's library,
    the Python wrapper): a missing compiler says the fix, a failed compile says the compiler's
    first error line in its summary and its last stderr lines and the command after it, a hung
    compiler is stopped at the timeout."""
    if fmubuild.LINUX64 not in fmubuild.available()[0]:
        pytest.skip("no C compiler")
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return undeclared_name; }\n")
    with pytest.raises(fmubuild.BuildError) as failed:
        fmubuild.compile_c(fmubuild.LINUX64, [bad], tmp_path / "bad.so")
    summary = failed.value.summary
    assert summary.startswith(f"compiling bad.so for linux64 failed: {fmubuild.LINUX64.compiler()!r} exited 1: ")
    assert "undeclared_name" in summary and "\n" not in summary
    assert str(failed.value).startswith(summary + "\n") and "command: " in str(failed.value)
    assert not isinstance(failed.value, fmubuild.CompilerMissing) and not (tmp_path / "bad.so").exists()

    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(fmubuild.CompilerMissing, match=r"compiling bad.so for linux64 needs the C compiler "
                       r"'.*no-such-cc', which cannot be run \(No such file or directory\); fix: install gcc"):
        fmubuild.compile_c(fmubuild.LINUX64, [bad], tmp_path / "bad.so")

    hung = tmp_path / "hung-cc"
    hung.write_text("#!/bin/sh\nexec sleep 30\n")
    hung.chmod(0o755)
    monkeypatch.setenv("CC", str(hung))
    with pytest.raises(fmubuild.BuildError, match="'.*hung-cc' did not finish within 0.2 s"):
        fmubuild.compile_c(fmubuild.LINUX64, [bad], tmp_path / "bad.so", timeout=0.2)

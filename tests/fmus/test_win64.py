"""Every native FMU's Windows binary (binaries/win64, binaries/x86_64-windows; the models' twins and
the link FMU NetworkLink) in a Windows
process: the C host tests/c_host/fmi_host.c, cross-built with mingw-w64 as the FMUs are
(orchestrator.fmubuild), runs under Wine every FMI 2.0 and FMI 3.0 native FMU in one process
(its DefaultExperiment, the generic input pattern of tests/interop_support.py) and its outputs
are compared with those of the same host source built for Linux on the linux64 binaries.
One Wine process for all FMUs (tests/wine_support.py); skipped, with the reason, where
mingw-w64 or Wine is missing (`make test` installs both as root on Debian), failed instead where
the environment sets CI."""
from __future__ import annotations

import shutil
import subprocess

import pytest

import wine_support
from interop_support import compile_c_host, write_spec
from native_support import NAMES, native_fmu

from orchestrator import fmubuild
from quadfmu import linkfmu, native

# The math library is not the same (fmus/c/README.md "On Windows"): the linux64 binaries call
# glibc's libm (as the Python twins do), the win64 ones mingw-w64's own sin, cos, log and pow
# (linked in) and the system msvcrt.dll's asin (Wine's here, Microsoft's on Windows), which round
# a small share of their results differently (at most 3 ULP on 1e5 random arguments each); sqrt,
# fmod, fabs, pow(x, 2.0) and the arithmetic are the same to the bit.  So an FMU calling none of
# the differing functions gives the same bits (EXACT), the others differ in a small share of
# their outputs by a few ULP of the linux64 value (measured: at most 3 ULP, 99.9 % identical).
EXACT = {"Faults", "NetworkLink"}   # measured bit-identical (default parameters)
# one more instance per FMI version with a bad parameter: the error message (MK_REPR's exponent
# notation included) reads the same on Windows (mingw's C99 printf, not msvcrt's)
BAD = {2: ("QuadrotorPlant", "mass", -1.25e-05, "mass = -1.25e-05: must be > 0"),
       3: ("QuadrotorPlant", "mass", -2.5e16, "mass = -2.5e+16: must be > 0")}
MAX_ULPS = 4                 # the largest difference allowed, in ULP of the linux64 value
MIN_IDENTICAL = 0.999        # the share of all outputs that must be bit-identical


def _lines(stdout: str) -> dict[int, list[list[str]]]:
    out: dict[int, list[list[str]]] = {}
    for line in stdout.splitlines():   # Windows writes \r\n
        words = line.split()
        out.setdefault(int(words[0]), []).append(words[1:])
    return out


@pytest.fixture(scope="module")
def win64_fmus(fmu_dir, tmp_path_factory):
    """(host executable per platform, [(FMU, unzipped folder, SPEC)]) or a skip naming what is missing."""
    from fmpy import read_model_description

    wine_support.skip_or_fail()
    tmp = tmp_path_factory.mktemp("win64")
    hosts = {}
    for p in (fmubuild.LINUX64, fmubuild.WIN64):
        (tmp / p.name).mkdir()
        hosts[p.name] = compile_c_host(tmp / p.name, p)
    fmus = []
    for fmi in (2, 3):
        for name in NAMES + ["NetworkLink"]:
            fmu = (native.out_dir_of(fmu_dir / linkfmu.LINKS_DIR, fmi) / f"{name}.fmu" if name == "NetworkLink"
                   else native_fmu(fmu_dir, name, fmi))
            folder = tmp / f"{name}-fmi{fmi}"
            shutil.unpack_archive(str(fmu), str(folder), "zip")
            for p in fmubuild.PLATFORMS:   # the binary each host loads is there
                assert (folder / p.binary(name, fmi)).is_file(), f"{fmu}: no {p.binary(name, fmi)}"
            ex = read_model_description(str(fmu)).defaultExperiment
            dt = float(ex.stepSize)
            spec = tmp / f"{name}-fmi{fmi}.spec"
            write_spec(fmu, spec, nsteps=round((float(ex.stopTime) - float(ex.startTime)) / dt), dt=dt)
            fmus.append((name, fmi, folder, spec))
    for fmi, (name, var, value, _) in BAD.items():
        folder = next(f for n, v, f, _ in fmus if (n, v) == (name, fmi))
        spec = tmp / f"{name}-fmi{fmi}-bad.spec"
        write_spec(native_fmu(fmu_dir, name, fmi), spec, nsteps=1)
        vr = next(v.valueReference for v in read_model_description(str(folder)).modelVariables if v.name == var)
        lines = spec.read_text().splitlines()
        words = lines[1].split()
        k = next(k for k in range(1, len(words), 2) if words[k] == str(vr))
        words[k + 1] = repr(value)
        spec.write_text("\n".join([lines[0], " ".join(words), *lines[2:]]) + "\n")
        fmus.append((name, f"{fmi}-bad", folder, spec))
    return hosts, fmus


def test_every_win64_fmu_under_wine_equals_linux64(win64_fmus):
    """Both hosts run every FMU in one process; the outputs at every step compared bit for bit
    (exit code 1: the BAD instances stop at initialisation, as they must)."""
    hosts, fmus = win64_fmus
    args = [(folder, spec) for _, _, folder, spec in fmus]
    linux = subprocess.run([str(hosts["linux64"]), *[str(a) for pair in args for a in pair]],
                           capture_output=True, text=True, timeout=120)
    assert linux.returncode == 1, f"linux64 host failed (rc {linux.returncode}):\n{linux.stderr[-3000:]}"
    win = wine_support.run(hosts["win64"], [wine_support.windows_path(a) for pair in args for a in pair])
    assert win.returncode == 1, f"win64 host under wine failed (rc {win.returncode}):\n{win.stderr[-3000:]}"
    a, b = _lines(linux.stdout), _lines(win.stdout)
    worst: dict[str, int] = {}
    values = identical = 0
    bad = [i for i, (_, fmi, _, _) in enumerate(fmus) if str(fmi).endswith("-bad")]
    for i in bad:
        fmi = int(fmus[i][1][0])
        assert a[i] == b[i] == [["status", f"fmi{fmi}ExitInitializationMode", "3"]], (a[i], b[i])
    messages = [[line for line in res.stderr.splitlines() if "bad parameter" in line] for res in (linux, win)]
    assert messages[0] == messages[1] and [BAD[fmi][3] in m for fmi, m in zip(BAD, messages[0])] == [True, True], \
        messages
    for i, (name, fmi, _, _) in enumerate(fmus):
        if i in bad:
            continue
        what = f"{name} FMI {fmi}.0"
        assert len(a[i]) == len(b[i]) > 1, f"{what}: {len(a[i])} linux64 lines, {len(b[i])} win64 lines"
        assert a[i][-1][0] == "step", f"{what}: stopped early: {a[i][-1]}"
        for row_a, row_b in zip(a[i], b[i]):
            head = 1 if row_a[0] == "init" else 2
            assert row_a[:head] == row_b[:head], f"{what}: {row_a[:head]} vs {row_b[:head]}"
            values += len(row_a) - head
            for x, y in zip(row_a[head:], row_b[head:]):
                if x != y:   # both hosts print %.17g: the same text is the same double
                    worst[what] = max(worst.get(what, 0), wine_support.ulps(float(x), float(y)))
                    identical -= 1
    identical += values
    assert not [w for w, d in worst.items() if d and w.split()[0] in EXACT], \
        f"an FMU calling no differing libm function differs: {worst}"
    assert max(worst.values(), default=0) <= MAX_ULPS, f"largest difference per FMU, ULP of the linux64 value: {worst}"
    assert identical >= MIN_IDENTICAL * values, f"{identical} of {values} values identical; per FMU: {worst}"
    # FMI 2.0 and 3.0 binaries of one model compute the same on Windows too
    n = len(NAMES) + 1
    assert all(b[i] == b[i + n] for i in range(n)), "a win64 FMI 3.0 binary differs from its FMI 2.0 one"

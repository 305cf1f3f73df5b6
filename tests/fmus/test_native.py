"""The native flavour: every native FMU in build/fmus/native against its Python twin,
and the framework's behaviour a host relies on.  Generic: every adapter with a C twin
(tests/native_support.TWINS) is covered; a model adds its twin cases to TWIN_CASES and a bad
parameter to BAD_PARAMETER."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
import zipfile

import pytest

from quadfmu import flavours, native

from native_controller_cases import CONTROLLER_BAD_PARAMETER, CONTROLLER_TWIN_CASES
from native_support import NAMES, Driven, assert_bit_identical, native_fmu, run

# name -> list of (parameters, stop time, step[, inputs]): run through both flavours, every output
# compared bit for bit at every step.  Models with inputs add inputs(times) -> {name: column}
# (the controllers: recorded in closed loops, tests/native_controller_cases.py).
TWIN_CASES = {
    "Faults": [
        ({}, 1.0, 0.01),
        # the flight test's motor fault (scenarios/flight_test_*.toml), around its start
        ({"fault1_rotor": 1.0, "fault1_start": 58.0, "fault1_efficiency": 0.5}, 59.0, 0.004),
        # ramps, two faults on one rotor (they multiply), a step at a non-representable time
        ({"fault1_rotor": 2.0, "fault1_start": 0.3, "fault1_efficiency": 0.25, "fault1_ramp": 0.7,
          "fault2_rotor": 2.0, "fault2_start": 0.1, "fault2_efficiency": 0.8, "fault2_ramp": 0.33,
          "fault3_rotor": 4.0, "fault3_start": 0.7, "fault3_efficiency": 0.0}, 1.5, 0.003),
    ],
    "Trajectory": [
        ({}, 60.0, 0.005),                                     # the paper's spiral, 200 Hz
        ({"trajectory": 3.0}, 80.0, 0.004),                    # the flight-test mission, 250 Hz
        ({"trajectory": 0.0, "start_x": 0.3, "start_altitude": 0.2, "hover_x": -1.1, "hover_y": 2.5,
          "hover_altitude": 1.7, "yaw": 0.4, "hover_transition_time": 3.3}, 4.0, 0.003),
        ({"trajectory": 0.0, "hover_transition_time": 0.0}, 0.5, 0.01),
        ({"trajectory": 2.0, "circle_radius": 0.7, "circle_speed": 1.9, "circle_altitude": 3.1,
          "speed_ramp_time": 0.9, "start_y": -2.0}, 20.0, 0.007),
        ({"trajectory": 1.0, "spiral_radius": 2.3, "spiral_climb_rate": -0.4, "spiral_speed": 0.6}, 30.0, 0.01),
    ],
    # no inputs (thrust 0): resting on the ground; tumbling in free fall; the reference path
    # (motor lag, centre-of-mass offset).  Recorded closed-loop inputs: tests/fmus/test_native_plant.py
    "QuadrotorPlant": [
        ({}, 1.0, 0.01),
        ({"ground_contact": 0.0, "p0": 1.0, "q0": -0.5, "r0": 2.0, "vx0": 1.0, "phi0": 0.2}, 2.0, 0.007),
        ({"tau_motor": 0.02, "r_Cz": 0.01, "ground_contact": 0.0, "q0": 0.3}, 1.0, 0.005),
    ],
    **CONTROLLER_TWIN_CASES,
    # inputs 0 (the noise, bias, latency and a dropout); recorded inputs: tests/fmus/test_native_plant.py
    "Sensor": [
        ({}, 1.0, 0.005),
        ({"seed": 3.0, "delay_samples": 2.0, "bias_attitude": 0.1, "fault1_channel": 0.0,
          "fault1_mode": 2.0, "fault1_start": 0.2, "fault1_end": 0.4}, 1.0, 0.004),
    ],
}
# name -> (parameters, text the error message must contain)
BAD_PARAMETER = {
    "Faults": ({"fault1_efficiency": 1.5}, "fault1_efficiency = 1.5: must be in [0, 1]"),
    "Trajectory": ({"trajectory": 3.0, "mission_descent_start": 4.0},
                   "mission_descent_start = 4.0: must be >= mission_takeoff_time = 5.0"),
    "QuadrotorPlant": ({"payload_mass": 1.5}, "payload_mass = 1.5: must be < mass = 1.2"),
    **CONTROLLER_BAD_PARAMETER,
    "Sensor": ({"delay_samples": 1001}, "delay_samples = 1001: must be an integer in [0, 1000]"),
}


def _cases():
    for name in NAMES:
        for k, case in enumerate(TWIN_CASES.get(name, ())):
            yield pytest.param(name, *case[:3], case[3] if len(case) > 3 else None, id=f"{name}-{k}")


def test_every_twin_has_cases():
    missing = [n for n in NAMES if n not in TWIN_CASES or n not in BAD_PARAMETER]
    assert not missing, f"add twin cases and a bad parameter for {missing} in tests/fmus/test_native.py"


def _inputs(case, times):
    return case[3](times) if len(case) > 3 and case[3] is not None else None


@pytest.mark.parametrize("name, params, stop, h, inputs", list(_cases()))
def test_native_equals_python_bit_for_bit(fmu_dir, name, params, stop, h, inputs):
    n = round(stop / h)
    times = [k * h for k in range(n + 1)]
    inp = _inputs((params, stop, h, inputs), times)
    names_py, py = run(fmu_dir / f"{name}.fmu", params, times, inp)
    names_c, c = run(native_fmu(fmu_dir, name), params, times, inp)
    assert names_c == names_py
    assert_bit_identical(c, py, names_c, f"{name} native vs python")


@pytest.mark.parametrize("fmi", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("name", NAMES)
def test_native_fmu_validates_and_needs_only_libc_and_libm(fmu_dir, name, fmi, tmp_path):
    """Valid; a binary for every platform this machine compiles for and no other (each runs in a
    test: linux64 here, win64 under Wine in tests/fmus/test_win64.py); the linux64 binary needs libc and
    libm only, the win64 one KERNEL32.dll and msvcrt.dll (on every Windows) only."""
    from fmpy.validation import validate_fmu

    from orchestrator import fmubuild

    path = native_fmu(fmu_dir, name, fmi)
    assert validate_fmu(str(path)) == []
    platforms = fmubuild.available()[0]
    with zipfile.ZipFile(path) as z:
        folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") > 1}
        assert folders == {p.folder(fmi) for p in platforms}, folders
        for p in platforms:
            (tmp_path / p.name).write_bytes(z.read(p.binary(name, fmi)))
    dyn = subprocess.run(["readelf", "-d", str(tmp_path / "linux64")], capture_output=True, text=True,
                         check=True).stdout
    needed = [line.split("[")[1].rstrip("]") for line in dyn.splitlines() if "(NEEDED)" in line]
    assert set(needed) <= {"libc.so.6", "libm.so.6"}, needed
    objdump = fmubuild.WIN64.compiler().replace("gcc", "objdump")
    if fmubuild.WIN64 in platforms and shutil.which(objdump):
        pe = subprocess.run([objdump, "-p", str(tmp_path / "win64")], capture_output=True, text=True,
                            check=True).stdout
        dlls = {line.split(":", 1)[1].strip() for line in pe.splitlines() if "DLL Name:" in line}
        assert dlls == {"KERNEL32.dll", "msvcrt.dll"}, dlls


@pytest.mark.parametrize("logging", [True, False], ids=["logging-on", "logging-off"])
@pytest.mark.parametrize("name", NAMES)
def test_bad_parameter_is_an_error_naming_it(fmu_dir, name, logging):
    params, text = BAD_PARAMETER[name]
    f = Driven(native_fmu(fmu_dir, name), name="bad", params=params, logging=logging)
    try:
        with pytest.raises(Exception, match="status 3"):
            f.init()
        errors = [m for status, m in f.log if status == 3]
        assert any(text in m and m.startswith("bad: bad parameter") for m in errors), f.log
        for t in (0.0, 0.01):   # latched: every later step fails too
            with pytest.raises(Exception, match="status 3"):
                f.step(t, 0.01)
    finally:
        f.close()


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_equals_fmi2(fmu_dir, name):
    """The same model source through both glues: identical outputs (every twin case, shortened)."""
    for case in TWIN_CASES[name]:
        params, stop, h = case[:3]
        times = [k * h for k in range(min(round(stop / h), 2000) + 1)]
        inp = _inputs(case, times)
        n2, a = run(native_fmu(fmu_dir, name, 2), params, times, inp)
        n3, b = run(native_fmu(fmu_dir, name, 3), params, times, inp)
        assert n2 == n3
        assert_bit_identical(b, a, n3, f"{name} FMI 3.0 vs FMI 2.0")


@pytest.mark.parametrize("name", NAMES)
def test_bad_parameter_message_equals_python(fmu_dir, name):
    """The C twin reports a bad parameter with the Python twin's words."""
    params, _ = BAD_PARAMETER[name]
    logs = []
    for path in (fmu_dir / f"{name}.fmu", native_fmu(fmu_dir, name)):
        f = Driven(path, name="bad", params=params)
        try:
            with pytest.raises(Exception):
                f.init()
            logs.append([m for status, m in f.log if status == 3])
        finally:
            f.close()
    assert logs[0] == logs[1]


def test_flavour_swaps_every_fmu_for_its_twin_with_the_same_csvs(tmp_path):
    """--flavour (quadfmu.flavours.flavour_overrides, used by run, reproduce, sweep, export-ssp):
    the time-only components of a shipped scenario (its trajectory and faults) through each
    flavour give byte-identical CSVs; a component without a twin is an error naming it."""
    import tomllib

    from orchestrator import run_scenario
    from orchestrator.problems import ScenarioError

    from quadfmu.build import REPO
    from quadfmu.flavours import flavour_overrides

    src = REPO / "scenarios" / "flight_test_pid.toml"
    raw = tomllib.loads(src.read_text())
    raw["instances"] = {k: v for k, v in raw["instances"].items() if k in ("traj", "faults")}
    for k in ("connections", "stop_when"):
        raw.pop(k, None)
    raw.update(stop=60.0, _base_dir=str(src.parent))
    raw["instances"]["faults"].setdefault("record", ["eta1", "eta2", "eta3", "eta4"])
    csvs = {}
    for flavour in ("python", "native", "native-fmi3"):
        ov = flavour_overrides(raw, {"faults.fault1_start": 30.0, "faults.fault1_ramp": 0.5}, flavour)
        res = run_scenario(raw, overrides=ov, out_dir=tmp_path / flavour, progress=False)
        assert res.status == "completed", res.message
        csvs[flavour] = {p.name: p.read_bytes() for p in sorted((tmp_path / flavour).glob("*.csv"))}
        assert set(csvs[flavour]) == {"traj.csv", "faults.csv"}
        swapped = {k: Path(v) for k, v in ov.items() if k.endswith(".fmu")}
        if flavour == "python":
            assert not swapped
        else:
            assert set(swapped) == {"traj.fmu", "faults.fmu"}
            assert all(p.parent == native.out_dir_of(REPO / "build" / "fmus", flavours.FLAVOURS[flavour])
                       for p in swapped.values()), swapped
    assert csvs["native"] == csvs["python"]
    assert csvs["native-fmi3"] == csvs["python"]
    if "QuadrotorPlant" not in NAMES:   # until the plant's twin exists
        with pytest.raises(ScenarioError, match="instances.plant.fmu: QuadrotorPlant.fmu has no native twin"):
            flavour_overrides(src, {}, "native")


def test_native_builds_are_cached_and_tokens_follow_the_sources(fmu_dir, capsys):
    """quadfmu build rebuilds a native FMU only when what goes into it changes; the GUID /
    instantiation token is derived from those inputs (the same in FMI 2.0 and 3.0)."""
    from fmpy import read_model_description

    from quadfmu.build import adapter_classes

    paths = [native_fmu(fmu_dir, n, fmi) for n in NAMES for fmi in (2, 3)]
    import fcntl

    with open(fmu_dir / ".build.lock", "w") as lock:   # the conftest's lock: parallel-safe
        fcntl.flock(lock, fcntl.LOCK_EX)
        before = {p: p.stat().st_mtime_ns for p in paths}
        native.build_native(adapter_classes(), fmu_dir, verbose=True)
        after = {p: p.stat().st_mtime_ns for p in paths}
    assert "built " not in capsys.readouterr().out
    assert after == before
    for n in NAMES:
        tokens = {read_model_description(str(native_fmu(fmu_dir, n, fmi))).guid for fmi in (2, 3)}
        assert len(tokens) == 1, (n, tokens)
    twins = {cls.__name__: (cls, twin) for _, cls, twin in native.twins(adapter_classes())}
    from quadfmu import model_description as md

    cls, twin = twins[NAMES[0]]
    info = md.describe(cls)
    assert native._token(info, twin) == read_model_description(str(native_fmu(fmu_dir, NAMES[0]))).guid
    changed = md.ModelInfo(info.model_identifier, info.description + " (changed)", info.variables,
                           info.feedthrough, info.default_experiment)
    assert native._token(changed, twin) != native._token(info, twin)


def test_without_the_cross_compiler_the_build_warns_once_and_ships_linux64(tmp_path, monkeypatch, capsys):
    """No mingw-w64 (CC_WIN64 names no program): the native build still succeeds, says so in one
    line on stderr, and the FMUs list linux64 / x86_64-linux only; the platforms are part of the
    build hash, so the next build with the compiler back adds the win64 binaries."""
    from fmpy import read_model_description

    from orchestrator import fmubuild
    from quadfmu import model_description as md
    from quadfmu.build import adapter_classes

    one = [(s, c) for s, c in adapter_classes() if c.__name__ == "Faults"]
    monkeypatch.setenv("CC_WIN64", str(tmp_path / "no-such-gcc"))
    built = native.build_native(one, tmp_path, verbose=False, versions=(3,))
    err = capsys.readouterr().err.splitlines()
    warnings = [line for line in err if "warning" in line]
    assert warnings == [f"quadfmu build: warning: no win64 binaries: compiler {str(tmp_path / 'no-such-gcc')!r} "
                        f"not found ({fmubuild.WIN64.install_hint}): the native FMUs list linux64 only"], err
    with zipfile.ZipFile(built[0]) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == ["binaries/x86_64-linux/Faults.so"]
    (_, cls, twin), = [t for t in native.twins(one)]
    info = md.describe(cls)
    assert native._digest(info, twin, 3, [fmubuild.LINUX64]) != native._digest(info, twin, 3, fmubuild.PLATFORMS)
    assert native._token(info, twin) == read_model_description(str(built[0])).guid   # the GUID does not change

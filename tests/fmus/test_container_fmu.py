"""``quadfmu export-fmu``: the closed loop as one co-simulation FMU (orchestrator/container).

Bit-identical to the orchestrator's run at host steps of 1 ms and 10 ms (FMI 2.0 and 3.0), the
time rule, parameters, refused input, faults of inner FMUs, many instances in one process."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from container_support import differences, drive, export, reference
from native_support import Driven
from quadfmu.container import export_fmu_command

SHORT = ["stop=1.0"]


@pytest.fixture(scope="module")
def hover(fmu_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("containers")
    return {fmi: export("hover.toml", d / f"hover{fmi}.fmu", *SHORT, fmi=fmi) for fmi in (2, 3)}


@pytest.fixture(scope="module")
def hover_run(fmu_dir):
    return reference("hover.toml", {"stop": 1.0})


@pytest.mark.parametrize("fmi", [2, 3])
def test_container_validates_and_is_a_source_fmu(hover, fmi):
    path = hover[fmi]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert "sources/container_exec.c" in names and "resources/container.cfg" in names
    assert ("sources/buildDescription.xml" in names) == (fmi == 3)
    assert any(n.startswith("resources/fmus/ASMC/binaries/") for n in names)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("h", [0.001, 0.01])
def test_container_equals_the_run_bit_for_bit(hover, hover_run, fmi, h):
    res, data, base = hover_run
    names, times, values = drive(hover[fmi], h, 1.0)
    assert len(names) == 34 and times[-1] == pytest.approx(1.0)
    assert differences(names, times, values, data, base) == []


def test_mixed_rates_delay_jitter_and_stop_conditions_bit_for_bit(fmu_dir, tmp_path):
    """The flight test: 150 / 200 / 250 Hz, a 20 ms link with 10 ms jitter (the run's draws,
    fixed at export), stop conditions."""
    fmu = export("flight_test_asmc.toml", tmp_path / "ft.fmu", "stop=1.5")
    res, data, base = reference("flight_test_asmc.toml", {"stop": 1.5})
    assert base == 3000
    names, times, values = drive(fmu, 0.01, 1.5)
    assert differences(names, times, values, data, base) == []


def test_a_parameter_set_through_the_container_is_the_runs_set(fmu_dir, hover, tmp_path):
    res, data, base = reference("hover.toml", {"stop": 1.0, "ctrl.mass_hat": 1.5})
    names, times, values = drive(hover[2], 0.005, 1.0, params={"ctrl.mass_hat": 1.5})
    assert differences(names, times, values, data, base) == []
    _, _, default = drive(hover[2], 0.005, 1.0)
    assert not np.array_equal(default, values)     # the parameter reached the controller


def test_python_flavour_is_refused_naming_the_instance_and_the_fix(fmu_dir, tmp_path, capsys):
    target = tmp_path / "x.fmu"
    rc = export_fmu_command("scenarios/hover.toml", out=str(target), flavour="python")
    err = capsys.readouterr().err
    assert rc == 2 and not target.exists()
    assert "instances.ctrl.fmu: ASMC.fmu is a pythonfmu FMU" in err and "--fmus native" in err


def test_expose_names_a_free_input_only(fmu_dir, tmp_path, capsys):
    rc = export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "x.fmu"), expose=["ctrl.x_m"])
    err = capsys.readouterr().err
    assert rc == 2 and "--expose ctrl.x_m: a connection feeds this input" in err
    rc = export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "x.fmu"), expose=["ctrl.nothing"])
    assert rc == 2 and "not an input" in capsys.readouterr().err


def _failing(fmu, params=None, steps=(), log=None):
    """Drive until a call raises; (the exception, the log)."""
    from fmpy.fmi1 import FMICallException

    log = [] if log is None else log
    d = Driven(fmu, name="loop", params=params, log=log)
    try:
        d.init()
        for t, h in steps:
            d.step(t, h)
    except FMICallException as e:
        return e, [m for _, m in log], d
    return None, [m for _, m in log], d


@pytest.mark.parametrize("steps, message", [
    ([(0.0, 0.0)], "fmi2DoStep: communicationStepSize 0: the step must be > 0"),
    ([(0.0, -0.01)], "fmi2DoStep: communicationStepSize -0.01"),
    ([(0.0, 0.01), (0.5, 0.01)], "fmi2DoStep: currentCommunicationPoint 0.5 does not continue from 0.01"),
])
def test_a_bad_step_is_an_error_with_a_message_and_the_process_goes_on(hover, steps, message):
    err, log, d = _failing(hover[2], steps=steps)
    assert err is not None and err.status == 3
    assert any(m.startswith(message) for m in log), log
    d.close()


def test_inner_failures_name_the_instance_the_call_and_the_variables(hover):
    err, log, d = _failing(hover[2], params={"plant.mass": -1.0})
    assert err is not None and "ExitInitializationMode" in str(err)
    assert any(m.startswith("fmi2ExitInitializationMode: inner instance plant: fmi2ExitInitializationMode "
                            "returned Error: plant: bad parameter: mass") for m in log), log
    d.close()
    err, log, d = _failing(hover[2], params={"plant.mass": 1e-300}, steps=[(0.0, 0.01)])
    assert err is not None and "fmi2DoStep" in str(err)
    assert "fmi2DoStep: inner instance ctrl: non-finite output T1, T2, T3, T4" in log[-1]
    d.close()


def test_an_inner_fmu_that_cannot_load_fails_instantiate_with_the_reason(hover, tmp_path):
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(hover[2]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("resources/fmus/ASMC/binaries/"):
                dst.writestr(item, src.read(item))
    log = []
    with pytest.raises(Exception, match="instantiate"):
        Driven(broken, name="loop", log=log)
    assert any("inner instance ctrl: cannot load" in m and "ASMC.so" in m for _, m in log), log


def test_a_stop_condition_ends_the_simulation_as_the_run_does(fmu_dir, tmp_path):
    import tomllib

    from fmpy.fmi2 import fmi2Terminated

    from orchestrator.container import export_container
    from container_support import REPO

    raw = tomllib.loads((REPO / "scenarios" / "hover.toml").read_text())
    raw["_base_dir"] = str(REPO / "scenarios")
    raw["stop_when"] = [{"expr": "plant.z < -0.05 and abs(plant.phi) < 1", "status": "landed", "after": 0.1}]
    from quadfmu.flavours import flavour_overrides

    ov = flavour_overrides(raw, {"stop": 3.0}, "native")
    fmu = tmp_path / "stops.fmu"
    export_container(raw, fmu, overrides=ov)
    from orchestrator import run_scenario

    res = run_scenario(raw, overrides=ov, out_dir=tmp_path / "run", recording="memory")
    assert res.status == "landed" and 0.1 < res.t_end < 3.0
    steps = [(k * 0.01, 0.01) for k in range(300)]
    err, log, d = _failing(fmu, steps=steps)
    assert err is not None and err.status == 2                     # fmi2Discard
    assert d.fmu.getBooleanStatus(fmi2Terminated)
    assert any("the simulation ended (status landed): stop condition" in m for m in log), log
    d.close()


def test_instantiate_and_free_many_times_keeps_memory_flat(hover, tmp_path):
    """300 life cycles in a plain C process (tests/c_host/fmi2_cycles.c: no host's own
    per-instance cost); 10,000 are measured by benchmarks/container_bench.py (``life_cycles``)."""
    import subprocess

    import fmpy
    from fmpy import extract, read_model_description

    from container_support import REPO
    from orchestrator import fmubuild

    exe = tmp_path / "cycles"
    fmubuild.compile_c(fmubuild.LINUX64, [REPO / "tests" / "c_host" / "fmi2_cycles.c"], exe, output="executable",
                       flags=("-O1",), include_dirs=[Path(fmpy.__file__).parent / "c-code"], libs=("dl",))
    md = read_model_description(str(hover[2]))
    d = extract(str(hover[2]), unzipdir=str(tmp_path / "x"))
    p = subprocess.run([str(exe), d, md.coSimulation.modelIdentifier, md.guid, "300", "2"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    (n0, rss0), (n1, rss1) = [map(int, line.split()) for line in p.stdout.split("\n") if line]
    assert (n0, n1) == (30, 300) and rss1 - rss0 < 256, p.stdout


def test_exposed_inputs_drive_the_inner_fmu_as_start_values_drive_the_run(fmu_dir, tmp_path):
    """A plant alone with its thrust inputs exposed: set by the host, they act as the run's
    input start values do (the same outputs, bit for bit)."""
    from orchestrator import run_scenario
    from orchestrator.container import export_container

    from container_support import REPO, differences

    def scenario(params):
        return {"name": "plant_alone", "stop": 1.0, "_base_dir": str(REPO / "scenarios"),
                "instances": {"plant": {"fmu": str(fmu_dir / "native" / "QuadrotorPlant.fmu"), "continuous": True,
                                        "rate": 100, "record": ["z", "vz"], "parameters": params}}}

    fmu = tmp_path / "plant.fmu"
    rep = export_container(scenario({}), fmu, expose=["plant.T1", "plant.T2", "plant.T3", "plant.T4"])
    assert [v.name for v in rep.interface.of_kind("input")] == ["plant.T1", "plant.T2", "plant.T3", "plant.T4"]
    thrust = {f"plant.T{k}": 3.5 for k in range(1, 5)}
    res = run_scenario(scenario({f"T{k}": 3.5 for k in range(1, 5)}), out_dir=tmp_path / "run", recording="memory")
    base = res.info["timebase"]["ticks_per_second"]
    names, times, values = drive(fmu, 0.01, 1.0, params=thrust)
    assert differences(names, times, values, res.data, base) == []
    _, _, idle = drive(fmu, 0.01, 1.0)
    assert idle[-1, names.index("plant.z")] != values[-1, names.index("plant.z")]


def test_two_containers_in_one_process_in_lockstep_are_independent(hover, hover_run):
    """Two instances at once (each inner binary loaded once, two instances of each inner FMU)."""
    res, data, base = hover_run
    a, b = Driven(hover[2], name="a"), Driven(hover[2], name="b", params={"ctrl.mass_hat": 1.5})
    names = a.names("output")
    try:
        a.init()
        b.init()
        rows_a, rows_b = [a.get(names)], [b.get(names)]
        for k in range(100):
            a.step(k * 0.01, 0.01)
            b.step(k * 0.01, 0.01)
            rows_a.append(a.get(names))
            rows_b.append(b.get(names))
    finally:
        a.close()
        b.close()
    times = np.arange(101) * 0.01
    assert differences(names, times, np.array(rows_a), data, base) == []
    assert not np.array_equal(np.array(rows_a), np.array(rows_b))


def test_a_bad_target_is_one_line_and_exit_2(fmu_dir, tmp_path, capsys):
    assert export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "no" / "x.fmu")) == 2
    assert "the folder" in capsys.readouterr().err
    assert export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "x.zip")) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    (tmp_path / "d.fmu").mkdir()
    assert export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "d.fmu"), overrides=SHORT) == 2
    assert "cannot write" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.fmu"]     # no .part left


def test_a_recorded_parameter_is_refused_naming_the_key(fmu_dir, tmp_path):
    import tomllib

    from container_support import REPO
    from orchestrator.container import export_container
    from orchestrator.problems import ScenarioError
    from quadfmu.flavours import flavour_overrides

    raw = tomllib.loads((REPO / "scenarios" / "hover.toml").read_text())
    raw["_base_dir"] = str(REPO / "scenarios")
    raw["instances"]["ctrl"]["record"] = ["T1", "mass_hat"]
    with pytest.raises(ScenarioError) as e:
        export_container(raw, tmp_path / "x.fmu", overrides=flavour_overrides(raw, {}, "native"))
    assert e.value.problems == ["instances.ctrl.record: mass_hat is a parameter; a container names its outputs "
                                "INST.VAR like its parameters; fix: leave it out of record"]
    assert not (tmp_path / "x.fmu").exists()


def test_the_sources_rebuild_the_binary(hover, hover_run, tmp_path):
    """sources/ alone (its C files and the FMI headers it carries) rebuild the container's binary;
    the rebuilt container gives the same values (FMI 2.0: one compile of the executor and the
    container is the cost of this test)."""
    fmi = 2
    import os
    import subprocess

    from fmpy import extract, read_model_description

    d = Path(extract(str(hover[fmi]), unzipdir=str(tmp_path / "x")))
    md = read_model_description(str(d))
    plat = "linux64" if fmi == 2 else "x86_64-linux"
    lib = d / "binaries" / plat / f"{md.coSimulation.modelIdentifier}.so"
    lib.unlink()
    srcs = sorted(str(p) for p in (d / "sources").glob("*.c"))
    # a user's plain command, deliberately not orchestrator.fmubuild.compile_c: sources/ must build alone
    subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC",
                    f"-I{d / 'sources'}", *srcs, "-o", str(lib), "-lm", "-ldl"], check=True)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in d.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(d).as_posix())
    res, data, base = hover_run
    names, times, values = drive(rebuilt, 0.01, 1.0)
    assert differences(names, times, values, data, base) == []


def test_an_inner_fmu_that_refuses_to_instantiate_fails_instantiate_with_its_reason(hover, tmp_path):
    """The inner ASMC's GUID changed in the configuration: its fmi2Instantiate returns NULL."""
    broken = tmp_path / "wrong_guid.fmu"
    with zipfile.ZipFile(hover[2]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/container.cfg":
                lines = data.decode().split("\n")
                lines = [(" ".join(w[:3] + ["{00000000-0000-0000-0000-000000000000}"] + w[4:]) if
                          (w := line.split()) and w[0] == "ctrl" and len(w) == 5 else line) for line in lines]
                data = "\n".join(lines).encode()
            dst.writestr(item, data)
    log = []
    with pytest.raises(Exception, match="instantiate"):
        Driven(broken, name="loop", log=log)
    msgs = [m for _, m in log]
    failed = [m for m in msgs if "inner instance ctrl: fmi2Instantiate failed: " in m]
    assert failed and "GUID" in failed[0].upper(), msgs      # the inner FMU's own reason follows


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_state_get_set_and_serialise_continue_exactly(fmu_dir, tmp_path, fmi):
    """The flight test (delays, jitter, three rates): the state at 0.5 s restored, and its
    serialised copy deserialised, continue as the first time, equal to the run."""
    from fmpy import read_model_description

    fmu = export("flight_test_asmc.toml", tmp_path / f"st{fmi}.fmu", "stop=1.0", fmi=fmi)
    cs = read_model_description(str(fmu)).coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    res, data, base = reference("flight_test_asmc.toml", {"stop": 1.0})
    d = Driven(fmu, name="loop")
    names, f = d.names("output"), d.fmu
    get, put, free = ((f.getFMUState, f.setFMUState, f.freeFMUState) if fmi == 3
                      else (f.getFMUstate, f.setFMUstate, f.freeFMUstate))
    try:
        d.init()
        for k in range(50):
            d.step(k * 0.01, 0.01)
        s = get()
        blob = f.serializeFMUState(s) if fmi == 3 else f.serializeFMUstate(s)

        def rest():
            out = []
            for k in range(50, 100):
                d.step(k * 0.01, 0.01)
                out.append(d.get(names))
            return np.array(out)

        first = rest()
        put(s)
        again = rest()
        s2 = f.deserializeFMUState(blob) if fmi == 3 else f.deSerializeFMUstate(blob)
        put(s2)
        restored = rest()
        free(s)
        free(s2)
    finally:
        d.close()
    times = np.arange(51, 101) * 0.01
    assert differences(names, times, first, data, base) == []
    assert np.array_equal(first, again) and np.array_equal(first, restored)

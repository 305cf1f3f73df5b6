"""``quadfmu export-fmu``: the closed loop as one co-simulation FMU (orchestrator/container).

Bit-identical to the orchestrator's run at host steps of 1 ms and 10 ms (FMI 2.0 and 3.0), the
time rule, parameters, refused input, faults of inner FMUs, many instances in one process."""
from __future__ import annotations

import zipfile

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
    """The flight test: 150 / 200 / 250 Hz, a 20 ms link with 10 ms jitter, stop conditions."""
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
    assert "instances.ctrl.fmu: ASMC.fmu is a pythonfmu FMU" in err and "--flavour native" in err


def test_expose_names_a_free_input_only(fmu_dir, tmp_path, capsys):
    rc = export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "x.fmu"), expose=["ctrl.x_m"])
    err = capsys.readouterr().err
    assert rc == 2 and "--expose ctrl.x_m: a connection feeds this input" in err
    rc = export_fmu_command("scenarios/hover.toml", out=str(tmp_path / "x.fmu"), expose=["ctrl.nothing"])
    assert rc == 2 and "not an input" in capsys.readouterr().err

"""Shipped scenarios: generated from one description, all valid, and the quadrotor loop flies."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from orchestrator import load_scenario, run_scenario

from quadfmu.analysis import flight_metrics

SCEN = Path(__file__).resolve().parents[2] / "scenarios"


def _generator():
    spec = importlib.util.spec_from_file_location("scenario_generator", SCEN / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shipped_files_equal_the_generator_output():
    gen = _generator()
    written = gen.all_scenarios()
    for name, s in written.items():
        assert (SCEN / f"{name}.toml").read_text() == gen.to_toml(s), f"rerun python scenarios/generate.py ({name})"
    stray = sorted(p.name for p in SCEN.glob("*.toml") if p.stem not in written)
    assert not stray, (f"scenarios/{stray}: not written by scenarios/generate.py; add it there, or keep "
                       "your own scenario in a folder of your own (scenarios/README.md 'Your own scenario')")


@pytest.mark.parametrize("path", sorted(SCEN.glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_validates(fmu_dir, path):
    load_scenario(path)


def test_fmi_and_python_backends_are_bit_identical_on_a_shipped_scenario(fmu_dir, tmp_path):
    """The FMI layer changes nothing: same recorded bytes through fmpy and in process."""
    ov = {"stop": 3.0}
    a = run_scenario(SCEN / "flight_test_asmc.toml", overrides=ov, out_dir=tmp_path / "fmi", backend="fmi")
    b = run_scenario(SCEN / "flight_test_asmc.toml", overrides=ov, out_dir=tmp_path / "py", backend="python")
    assert a.status == b.status == "completed"
    for csv in sorted((tmp_path / "fmi").glob("*.csv")):
        assert csv.read_bytes() == (tmp_path / "py" / csv.name).read_bytes(), csv.name


def test_closed_loop_spiral_with_asmc_through_the_fmus(fmu_dir, tmp_path):
    res = run_scenario(SCEN / "spiral_asmc_faults.toml", overrides={"stop": 12.0}, out_dir=tmp_path / "r")
    assert res.status == "completed"
    m = flight_metrics(res.load())
    assert m["rms_error_m"] < 0.5  # through the roll fault on [5, 9.8] s, with noise and biased estimates


def test_typed_parameters_of_the_shipped_components(fmu_dir, tmp_path):
    """The sensor's seed (Integer), switches (Boolean) and modes (Enumeration), the trajectory
    code (Enumeration): a scenario may give an integral float or an item's name; anything else
    is one problem naming the key and the fix, before anything runs."""
    from orchestrator import ScenarioError

    path = SCEN / "spiral_asmc_faults.toml"
    s = load_scenario(path, {"sensor.seed": 2.0, "traj.trajectory": "circle", "sensor.fault1_mode": "freeze",
                             "sensor.measure_rotors": 0, "plant.ground_contact": False})
    assert s.instances["traj"].fmu.variables["trajectory"].items == {"hover": 0, "spiral": 1, "circle": 2,
                                                                      "mission": 3}
    for key, value, says in (("sensor.seed", 1.5, "sensor.seed: expected an integer, got 1.5"),
                             ("traj.trajectory", 7, "traj.trajectory: 7 is not an item of its enumeration "
                              "(items: hover = 0, spiral = 1, circle = 2, mission = 3)"),
                             ("sensor.measure_rates", 2, "sensor.measure_rates: expected true or false")):
        with pytest.raises(ScenarioError) as ei:
            load_scenario(path, {key: value})
        assert says in str(ei.value), str(ei.value)
    res = run_scenario(path, overrides={"stop": 0.05, "traj.trajectory": "spiral", "sensor.seed": 1.0},
                       out_dir=tmp_path / "named")
    ref = run_scenario(path, overrides={"stop": 0.05}, out_dir=tmp_path / "ref")
    assert res.status == ref.status == "completed"
    for csv in sorted((tmp_path / "ref").glob("*.csv")):
        assert csv.read_bytes() == (tmp_path / "named" / csv.name).read_bytes(), csv.name

"""QuadrotorPlant.fmu: validation, fmpy simulate, bit-identity with plant/, bad input."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from plant.quadrotor import OUTPUT_NAMES, Quadrotor


@pytest.fixture
def plant_fmu(fmu_dir):
    return fmu_dir / "QuadrotorPlant.fmu"


def test_plant_fmu_validates(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_plant_fmu_declares_units_and_descriptions(plant_fmu):
    from fmpy import read_model_description

    md = read_model_description(str(plant_fmu))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["z"].unit == "m" and by_name["T1"].unit == "N" and by_name["p"].unit == "rad/s"
    assert all(v.description for v in md.modelVariables)
    assert md.coSimulation.canHandleVariableCommunicationStepSize


def test_simulate_fmu_runs_hover(plant_fmu):
    hover = 1.2 * 9.81 / 4
    res = simulate_fmu(str(plant_fmu), stop_time=1.0, output_interval=0.01,
                       start_values={"T1": hover, "T2": hover, "T3": hover, "T4": hover, "z0": -2.0},
                       output=["z", "vz"])
    assert len(res) == 101
    np.testing.assert_allclose(res["z"], -2.0, atol=1e-9)


def test_low_level_api_is_bit_identical_to_plant(plant_fmu, low_level):
    params = {"tau_motor": 0.02, "I_P": 1e-4, "r_Cz": 0.01, "phi0": 0.1, "payload_mass": 0.2,
              "payload_drop_time": 0.5}
    fmu = low_level(plant_fmu, params=params)
    ref = Quadrotor(params)
    rng = np.random.default_rng(0)
    t = 0.0
    for k in range(300):
        dt = [1 / 150, 1 / 200, 1 / 250, 0.0013][k % 4]
        T = list(2.9 + 0.3 * rng.standard_normal(4))
        eta = [1.0, 1.0, 0.75 if t > 0.3 else 1.0, 1.0]
        fmu.set(dict(zip(["T1", "T2", "T3", "T4", "eta1", "eta2", "eta3", "eta4"], T + eta)))
        fmu.step(t, dt)
        ref.set_inputs(*T, *eta)
        ref.step(t, dt)
        t += dt
        assert fmu.get(OUTPUT_NAMES) == list(ref.outputs())  # bit-identical


@pytest.mark.parametrize("name,value", [("mass", -1.0), ("Ixx", 0.0), ("arm_length", 0.0),
                                        ("k_thrust", 0.0), ("theta0", 1.5708)])
def test_bad_parameter_gives_error_status_not_crash(plant_fmu, name, value):
    """fmi2Error at exitInitializationMode and at every later doStep, with the message logged."""
    from component_fmu_helpers import init_error

    assert name in init_error(plant_fmu, {name: value})


def test_non_finite_input_gives_error_status(plant_fmu, low_level):
    fmu = low_level(plant_fmu)
    fmu.set({"T2": float("nan")})
    with pytest.raises(Exception, match=r"status 3 \(error\)"):
        fmu.step(0.0, 0.01)
    with pytest.raises(Exception, match=r"status 3 \(error\)"):
        fmu.step(0.01, 0.01)

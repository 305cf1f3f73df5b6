"""Propeller efficiency schedule (plant/faults.py) and Faults.fmu."""
from __future__ import annotations

import pytest
from component_fmu_helpers import init_error

from plant.faults import RotorFaults

ETA = ["eta1", "eta2", "eta3", "eta4"]


def test_no_fault_by_default():
    f = RotorFaults()
    assert all(f.efficiencies(t) == [1.0] * 4 for t in (0.0, 20.0, 1e6))


def test_step_at_start_time_paper_50_percent_from_20_s():
    """The paper's MRAC/ASMC examples: one propeller at 50 % from t = 20 s, sampled at 200 Hz."""
    f = RotorFaults({"fault1_rotor": 3, "fault1_start": 20.0, "fault1_efficiency": 0.5})
    for k in range(3800, 4200):
        t = k / 200
        assert f.efficiencies(t) == ([1.0, 1.0, 0.5, 1.0] if k >= 4000 else [1.0] * 4), t


def test_linear_ramp():
    f = RotorFaults({"fault1_rotor": 1, "fault1_start": 58.0, "fault1_efficiency": 0.5,
                     "fault1_ramp": 2.0})
    assert f.efficiencies(57.99)[0] == 1.0
    assert f.efficiencies(58.0)[0] == 1.0
    assert f.efficiencies(59.0)[0] == pytest.approx(0.75, abs=1e-15)
    assert f.efficiencies(60.0)[0] == 0.5 and f.efficiencies(100.0)[0] == 0.5


def test_several_faults_multiply():
    f = RotorFaults({"fault1_rotor": 2, "fault1_start": 1.0, "fault1_efficiency": 0.8,
                     "fault2_rotor": 2, "fault2_start": 2.0, "fault2_efficiency": 0.5,
                     "fault3_rotor": 4, "fault3_start": 3.0, "fault3_efficiency": 0.75})
    assert f.efficiencies(1.5) == [1.0, 0.8, 1.0, 1.0]
    assert f.efficiencies(2.5) == [1.0, 0.4, 1.0, 1.0]
    assert f.efficiencies(3.5) == [1.0, 0.4, 1.0, 0.75]


@pytest.mark.parametrize("params, name", [
    ({"fault1_rotor": 5}, "fault1_rotor"),
    ({"fault2_rotor": -1}, "fault2_rotor"),
    ({"fault1_rotor": 1.5}, "fault1_rotor"),
    ({"fault1_rotor": 1, "fault1_efficiency": 1.2}, "fault1_efficiency"),
    ({"fault3_efficiency": -0.1}, "fault3_efficiency"),
    ({"fault1_ramp": -1.0}, "fault1_ramp"),
    ({"fault1_start": float("nan")}, "fault1_start"),
])
def test_bad_parameters_raise_with_name_and_value(params, name):
    with pytest.raises(ValueError, match=name):
        RotorFaults(params)


def test_fmu_equals_direct_calls_and_outputs_eta_at_t(fmu_dir, low_level):
    params = {"fault1_rotor": 2, "fault1_start": 0.1, "fault1_efficiency": 0.6, "fault1_ramp": 0.05,
              "fault2_rotor": 4, "fault2_start": 0.2, "fault2_efficiency": 0.5}
    direct = RotorFaults(params)
    fmu = low_level(fmu_dir / "Faults.fmu", params=params)
    assert fmu.get(ETA) == direct.efficiencies(0.0)
    t = 0.0
    for k in range(100):
        h = 0.001 + 0.004 * (k % 3)
        fmu.step(t, h)
        assert fmu.get(ETA) == direct.efficiencies(t)
        t += h
    assert fmu.get(ETA) == [1.0, 0.6, 1.0, 0.5]


def test_fmu_bad_parameter_is_an_error_naming_it(fmu_dir):
    assert "fault1_rotor = 5" in init_error(fmu_dir / "Faults.fmu", {"fault1_rotor": 5})
    assert "fault2_efficiency = 1.5" in init_error(fmu_dir / "Faults.fmu", {"fault2_efficiency": 1.5})


def test_fmu_validates(fmu_dir):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_dir / "Faults.fmu")) == []

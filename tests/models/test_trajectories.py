"""Reference trajectories (controllers/trajectories.py) and Trajectory.fmu."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_fmu_helpers import init_error

from controllers.trajectories import REF_NAMES, make_trajectory

CASES = {
    "hover": {"trajectory": 0},
    "hover-at-once": {"trajectory": 0, "hover_transition_time": 0.0, "hover_x": 1.0},
    "spiral": {"trajectory": 1},
    "spiral-descending-offset": {"trajectory": 1, "spiral_radius": 2.0, "spiral_climb_rate": -0.3,
                                 "start_x": 1.0, "start_y": -2.0, "start_altitude": 5.0, "yaw": 0.3},
    "circle": {"trajectory": 2},
    "mission": {"trajectory": 3},
}
# position-like groups: (value, its derivative) columns
X, V, A, J, S = (0, 1, 2), (4, 5, 6), (8, 9, 10), (12, 13, 14), (15, 16, 17)
PSI = (3, 7, 11)


def _ref(tr, t):
    return np.array(tr.at(t))


@pytest.mark.parametrize("case", CASES)
def test_derivatives_agree_with_finite_differences(case):
    """v, a, jerk, snap and the yaw rates are the derivatives of position and
    yaw (central differences, h = 1e-5 s, at times off the segment joints:
    there the derivative of snap jumps and a central difference errs by O(h);
    the joints are covered by the continuity test below)."""
    tr = make_trajectory(CASES[case])
    h = 1e-5
    for t in np.concatenate([np.linspace(0.0, 80.0, 401) + 0.0123, [0.7, 1.3, 3.1, 26.9, 31.2]]):
        d = (_ref(tr, t + h) - _ref(tr, t - h)) / (2 * h)
        r = _ref(tr, t)
        for lo, hi in ((X, V), (V, A), (A, J), (J, S)):
            scale = 1.0 + np.max(np.abs(r[list(hi)]))
            assert np.allclose(d[list(lo)], r[list(hi)], atol=1e-5 * scale, rtol=0), (case, t, lo)
        assert np.allclose(d[[PSI[0], PSI[1]]], r[[PSI[1], PSI[2]]], atol=1e-8)


@pytest.mark.parametrize("case", CASES)
def test_everything_continuous_across_segment_joins(case):
    """Position, velocity, acceleration, jerk and snap have no jumps (segment
    ends, speed-ramp ends, start of the circle)."""
    tr = make_trajectory(CASES[case])
    eps = 1e-7
    for tb in (0.0, 2.0, 5.0, 25.0, 30.0, 32.0):
        jump = np.abs(_ref(tr, tb + eps) - _ref(tr, tb - eps))
        assert np.all(jump < 1e-3), (case, tb, dict(zip(REF_NAMES, jump)))


def test_spiral_takes_off_from_origin_at_rest_then_1_m_s_and_climbs_0_15_m_s():
    tr = make_trajectory({"trajectory": 1})
    r0 = tr.at(0.0)
    assert all(v == 0.0 for v in r0)
    for t in np.linspace(2.0, 60.0, 200):
        r = tr.at(t)
        assert math.hypot(r[4], r[5]) == pytest.approx(1.0, abs=1e-12)
        assert r[6] == -0.15                                 # Z down: climbing = vz < 0
        assert math.hypot(r[0], r[1] - 5.0) == pytest.approx(5.0, abs=1e-12)
        assert r[2] == pytest.approx(-0.15 * (t - 1.0), abs=1e-12)   # lag of V T / 2
    speeds = [math.hypot(*tr.at(t)[4:6]) for t in np.linspace(0.0, 2.0, 50)]
    assert all(b >= a for a, b in zip(speeds, speeds[1:]))   # the ramp is monotone


def test_circle_of_the_flight_test():
    tr = make_trajectory({"trajectory": 2})
    for t in np.linspace(2.0, 40.0, 100):
        r = tr.at(t)
        assert math.hypot(r[0], r[1] - 1.5) == pytest.approx(1.5, abs=1e-12)
        assert math.hypot(r[4], r[5]) == pytest.approx(1.0, abs=1e-12)
        assert r[2] == -1.0 and r[6] == 0.0
        assert math.hypot(r[8], r[9]) == pytest.approx(1.0 / 1.5, abs=1e-12)   # V^2 / R


def test_mission_timeline():
    """Take off to 2 m (0-5 s), hold (payload drop at 17 s), descend to 1 m
    (25-30 s), circle of 1.5 m at 1 m/s, at full speed long before 58 s."""
    tr = make_trajectory({"trajectory": 3})
    assert all(v == 0.0 for v in tr.at(0.0))
    for t in (5.0, 10.0, 17.0, 24.999):
        r = tr.at(t)
        assert r[:3] == (0.0, 0.0, -2.0) and all(v == 0.0 for v in r[4:])
    assert tr.at(2.5)[6] < 0.0                               # climbing
    assert tr.at(27.5)[6] > 0.0                              # descending
    assert tr.at(30.0)[:3] == (0.0, 0.0, -1.0)
    for t in np.linspace(32.0, 80.0, 100):
        r = tr.at(t)
        assert r[2] == -1.0
        assert math.hypot(r[0], r[1] - 1.5) == pytest.approx(1.5, abs=1e-12)
        assert math.hypot(r[4], r[5]) == pytest.approx(1.0, abs=1e-12)


def test_hover_reaches_its_point_and_stays():
    tr = make_trajectory({"trajectory": 0, "hover_x": 1.0, "hover_y": -1.0, "hover_altitude": 3.0})
    assert tr.at(0.0)[:3] == (0.0, 0.0, 0.0)
    for t in (5.0, 10.0, 100.0):
        assert tr.at(t)[:3] == (1.0, -1.0, -3.0) and all(v == 0.0 for v in tr.at(t)[4:])


@pytest.mark.parametrize("params, name", [
    ({"trajectory": 4}, "trajectory"),
    ({"trajectory": 1.5}, "trajectory"),
    ({"trajectory": 1, "spiral_radius": 0.0}, "spiral_radius"),
    ({"trajectory": 1, "spiral_speed": -1.0}, "spiral_speed"),
    ({"trajectory": 2, "circle_radius": -1.5}, "circle_radius"),
    ({"trajectory": 3, "circle_speed": 0.0}, "circle_speed"),
    ({"trajectory": 1, "speed_ramp_time": 0.0}, "speed_ramp_time"),
    ({"trajectory": 0, "hover_transition_time": -1.0}, "hover_transition_time"),
    ({"trajectory": 3, "mission_descent_start": 4.0}, "mission_descent_start"),
    ({"trajectory": 3, "mission_takeoff_time": 0.0}, "mission_takeoff_time"),
])
def test_bad_parameters_raise_with_name_and_value(params, name):
    with pytest.raises(ValueError, match=name):
        make_trajectory(params)


@pytest.mark.parametrize("code", [1, 3])
def test_fmu_equals_direct_calls_reference_at_t(fmu_dir, low_level, code):
    tr = make_trajectory({"trajectory": code})
    fmu = low_level(fmu_dir / "Trajectory.fmu", instance_name=f"tr{code}", params={"trajectory": code})
    assert fmu.get(REF_NAMES) == list(tr.at(0.0))           # after initialisation: at t0
    t = 0.0
    for k in range(300):
        h = (0.004, 0.02, 0.3)[k % 3]
        fmu.step(t, h)
        assert fmu.get(REF_NAMES) == list(tr.at(t))          # doStep(t, h): the reference at t
        t += h


def test_fmu_bad_parameter_is_an_error_naming_it(fmu_dir):
    assert "trajectory = 7" in init_error(fmu_dir / "Trajectory.fmu", {"trajectory": 7})
    assert "circle_radius = 0.0" in init_error(fmu_dir / "Trajectory.fmu",
                                               {"trajectory": 2, "circle_radius": 0.0})


def test_fmu_validates(fmu_dir):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_dir / "Trajectory.fmu")) == []


def test_fmu_runs_in_fmpy_simulate_from_a_nonzero_start_time(fmu_dir):
    """After initialisation the outputs are the reference at the start time;
    fmpy records a doStep(t, h)'s outputs at t + h: the reference at t."""
    from fmpy import simulate_fmu

    tr = make_trajectory({"trajectory": 3})
    res = simulate_fmu(str(fmu_dir / "Trajectory.fmu"), start_time=10.0, stop_time=40.0,
                       output_interval=0.5, start_values={"trajectory": 3.0}, output=list(REF_NAMES))
    assert res["time"][0] == 10.0
    assert [float(res[n][0]) for n in REF_NAMES] == list(tr.at(10.0))
    for k in range(1, len(res)):
        assert [float(res[n][k]) for n in REF_NAMES] == list(tr.at(float(res["time"][k - 1])))



def test_output_order():
    assert REF_NAMES == ("x_ref", "y_ref", "z_ref", "psi_ref", "vx_ref", "vy_ref", "vz_ref",
                         "psi_dot_ref", "ax_ref", "ay_ref", "az_ref", "psi_ddot_ref",
                         "jx_ref", "jy_ref", "jz_ref", "sx_ref", "sy_ref", "sz_ref")

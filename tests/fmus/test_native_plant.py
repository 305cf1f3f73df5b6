"""The C twins of the plant (plant/quadrotor.c) and the sensor (plant/sensors.c) against their
Python models, on inputs recorded from real closed-loop runs (quadfmu/closed_loop.py: a
controller of controllers/ flying the Python plant at 200 Hz): every output at every step, bit
for bit, through fmpy (FMI 2.0), and the FMU state get/set/serialise of both.  The generic
native tests (tests/fmus/test_native.py) cover validation, FMI 3.0, bad parameters and the rest."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from plant.quadrotor import INPUTS as PLANT_INPUTS
from plant.sensors import CHANNELS
from plant.vehicles import load_vehicle
from quadfmu.closed_loop import run_closed_loop

from native_support import NAMES, Driven, assert_bit_identical, native_fmu, run

pytestmark = pytest.mark.usefixtures("fmu_dir")
# the sensor's twin (plant/sensors.c) is built once the Python sensor draws from plant/noise.py and
# fmus/sensor_fmu.py names MODEL_MODULE = "plant.sensors" (see plant/README.md): until then skipped


def _native_or_skip(fmu_dir, name):
    if name not in NAMES:
        pytest.skip(f"no native {name}.fmu (the sensor twin is staged: plant/README.md)")
DT = 0.005
IN_NAMES = [n for n, *_ in PLANT_INPUTS]


def _spiral():
    from controllers.trajectories import make_trajectory

    traj = make_trajectory({"trajectory": 1})
    return lambda t: traj.at(t)[:12]


@functools.lru_cache(maxsize=None)
def recorded(kind: str):
    """(times, plant inputs by name, plant parameters, plant outputs x..Omega4 by name at each
    sample) recorded from one closed loop."""
    from controllers.asmc import ASMCController as _ASMC
    from controllers.pid import CascadedPIDController

    def ASMCController(p):   # recorded without projection and reference rates (the shipped defaults change them, and
        # the lag-drag-offset replay, open loop on another plant, then pitches through 90 degrees)
        return _ASMC({**p, "projection": 0.0, "ref_rates": 0.0})

    if kind == "asmc_clipped":   # commands outside [0, T_max], efficiencies outside [0, 1]
        ctrl = _Excursions(ASMCController({"mass_hat": 0.9}))
        eta = lambda t: (1.5 if round(t / DT) % 3 == 0 else 1.0, 1.0,   # noqa: E731
                         -0.25 if round(t / DT) % 41 == 0 else 1.0, 1.0)
        params, ref, duration = {"ground_contact": 1.0, "T_max": 5.0}, _spiral(), 6.0
    elif kind == "asmc_faults":    # the paper's spiral, low mass estimate, rotor 1 at 50 % from 6 s
        ctrl = ASMCController({"mass_hat": 0.9})
        eta = lambda t: (0.5 if t >= 6.0 else 1.0, 1.0, 1.0, 1.0)   # noqa: E731
        params, ref, duration = {"ground_contact": 1.0}, _spiral(), 10.0
    elif kind == "pid_ground":   # PID with a low mass estimate: rests on the ground, then lifts off
        ctrl = CascadedPIDController({"mass_hat": 0.9})
        eta, params, ref, duration = None, {"ground_contact": 1.0}, _spiral(), 6.0
    else:                        # the flight-test vehicle with its payload
        ctrl = ASMCController({"mass_hat": 1.38, "T_max_hat": 9.18})
        params = dict(load_vehicle("flight_test"), payload_drop_time=3.0)
        eta, ref, duration = None, _spiral(), 6.0
    res = run_closed_loop(ctrl, ref, duration, DT, plant_params=params, eta=eta)
    n = len(res["t"])
    assert n == round(duration / DT), f"the closed loop {kind} stopped early"
    cols = {f"T{i + 1}": [float(x) for x in res["ctrl"][:, i]] for i in range(4)}
    e = [eta(t) if eta else (1.0,) * 4 for t in res["t"]]
    cols.update({f"eta{i + 1}": [float(x[i]) for x in e] for i in range(4)})
    plant = {name: [float(x) for x in res["plant"][:, j]] for j, name in enumerate(CHANNELS)}
    return [k * DT for k in range(n + 1)], cols, params, plant


class _Excursions:
    """A controller whose commands make short excursions: rotor 1 negated every 37 samples,
    rotor 4 at -0.0 every 53 (the plant clips them to [0, T_max])."""

    def __init__(self, ctrl):
        self.ctrl, self.k = ctrl, 0

    def step(self, t, dt, y, r):
        u = list(self.ctrl.step(t, dt, y, r))
        if self.k % 37 == 0:
            u[0] = -u[0]
        if self.k % 53 == 0:
            u[3] = -0.0
        self.k += 1
        return u


def _resampled(times, cols, h):
    """The recorded inputs at another step size (zero-order hold), for substeps and drops
    inside a step."""
    t_new = [k * h for k in range(int(times[-1] / h) + 1)]
    idx = [min(int(t / DT), len(times) - 2) for t in t_new]
    return t_new, {n: [c[i] for i in idx] for n, c in cols.items()}


LAG = {"tau_motor": 0.03, "drag_x": 0.1, "drag_y": 0.12, "drag_z": 0.2, "r_Cx": 0.004, "r_Cy": -0.002,
       "r_Cz": 0.01, "payload_mass": 0.2, "payload_Ixx": 0.001, "payload_Iyy": 0.0015,
       "payload_Izz": 0.002, "payload_drop_time": 2.0031, "ground_contact": 0.0,
       "vx0": 0.3, "vy0": -0.2, "vz0": 0.1, "phi0": 0.05, "theta0": -0.04, "psi0": 0.3, "r0": 0.2}

PLANT_CASES = {
    # the shipped vehicle through the fast path (ideal motors, r_C = 0), ground contact on
    "asmc-spiral-rotor-fault": ("asmc_faults", {}, DT),
    "pid-ground-liftoff": ("pid_ground", {}, DT),
    # the flight-test vehicle: payload dropped inside a step, 3 substeps per 0.013 s step
    "flight-test-payload-substeps": ("flight_test", {"payload_drop_time": 3.0007}, 0.013),
    # the reference path: motor lag, drag, centre-of-mass offset (6x6 mass matrix), payload
    # inertia, initial velocity and attitude, no ground; 2 substeps per 0.007 s step
    "lag-drag-offset": ("asmc_faults", LAG, 0.007),
    # commands outside [0, T_max] and efficiencies outside [0, 1] (clipped)
    "clipped": ("asmc_clipped", {}, DT),
}


@pytest.mark.parametrize("case", list(PLANT_CASES))
def test_plant_native_equals_python_on_recorded_inputs(fmu_dir, case):
    kind, extra, h = PLANT_CASES[case]
    times, cols, params, _ = recorded(kind)
    params = {**params, **extra}
    if h != DT:
        times, cols = _resampled(times, cols, h)
    names_py, py = run(fmu_dir / "QuadrotorPlant.fmu", params, times, cols)
    names_c, c = run(native_fmu(fmu_dir, "QuadrotorPlant"), params, times, cols)
    assert names_c == names_py
    assert np.all(np.isfinite(py)) and np.ptp(py[:, 2]) > 0.1, "the case must fly"
    assert_bit_identical(c, py, names_c, f"QuadrotorPlant {case}: native vs python")


@pytest.mark.parametrize("name", ["QuadrotorPlant", "Sensor"])
def test_state_get_set_and_serialise(fmu_dir, name):
    """Get the state at 2 s, run on, restore it (three times, and once from its serialised bytes
    in a fresh instance): the same outputs bit for bit each time, and those of the Python twin
    run straight through.  Plant: the payload drop lies after the saved state; sensor: its noise
    stream, delay line and a freeze window spanning the saved state."""
    _native_or_skip(fmu_dir, name)
    times, cols, params, plant = recorded("flight_test")
    if name == "QuadrotorPlant":
        params = {**params, "payload_drop_time": 2.5}
    else:
        cols, params = plant, {"seed": 5.0, "delay_samples": 4.0, "fault1_channel": 7.0,
                               "fault1_mode": 1.0, "fault1_start": 1.5, "fault1_end": 2.5}
    names = None

    def drive(f, k0, k1):
        rows = []
        for k in range(k0, k1):
            f.set({n: c[k] for n, c in cols.items()})
            f.step(times[k], times[k + 1] - times[k])
            rows.append(f.get(names))
        return np.array(rows)

    k0, k1 = 400, 1000
    f = Driven(native_fmu(fmu_dir, name), params=params)
    g = Driven(native_fmu(fmu_dir, name), name="other", params=params)
    py = Driven(fmu_dir / f"{name}.fmu", name="python", params=params)
    try:
        names = f.names("output")
        for x in (f, g, py):
            x.init()
        drive(f, 0, k0)
        state = f.fmu.getFMUState()
        data = f.fmu.serializeFMUState(state)
        first = drive(f, k0, k1)
        drive(py, 0, k0)
        assert_bit_identical(first, drive(py, k0, k1), names, "native vs python")
        if name == "QuadrotorPlant":
            assert first[-1, names.index("m_total")] < first[0, names.index("m_total")]   # dropped
        for _ in range(3):
            f.fmu.setFMUState(state)
            assert_bit_identical(drive(f, k0, k1), first, names, "restored state")
        g.fmu.setFMUState(g.fmu.deserializeFMUState(data))
        assert_bit_identical(drive(g, k0, k1), first, names, "deserialised state")
        f.fmu.freeFMUState(state)
    finally:
        for x in (f, g, py):
            x.close()


def test_failure_messages_equal_python(fmu_dir):
    """A step that fails (a non-finite input; the plant's pitch reaching +-pi/2) fails with the
    Python twin's message, and every later step fails too."""
    for name, params, inputs, what in (
            ("QuadrotorPlant", {}, {"T3": math.nan}, "T3 = nan: input must be finite"),
            ("QuadrotorPlant", {"ground_contact": 0.0, "theta0": 1.5}, {"T3": 3.0}, "theta = "),
            ("Sensor", {}, {"psi": -math.inf}, "input psi = -inf at t = 0.0 s is not finite")):
        if name not in NAMES:
            continue
        logs = []
        for path in (fmu_dir / f"{name}.fmu", native_fmu(fmu_dir, name)):
            f = Driven(path, name="p", params=params)
            try:
                f.init()
                f.set(inputs)
                t = 0.0
                with pytest.raises(Exception, match="status 3"):
                    for _ in range(200):
                        f.step(t, 0.005)
                        t += 0.005
                with pytest.raises(Exception, match="status 3"):
                    f.step(t, 0.005)
                logs.append([m for s, m in f.log if s == 3])
            finally:
                f.close()
        assert logs[0] == logs[1] and what in logs[0][0], logs


ROLL_FAULT = {"fault1_channel": 6.0, "fault1_mode": 0.0, "fault1_value": 0.0, "fault1_start": 5.0,
              "fault1_end": 9.8}
SENSOR_CASES = {
    # the numerical examples' sensor (scenarios/spiral_*_rollfault.toml): roll forced to 0
    "spiral-roll-fault": ("asmc_faults", {"seed": 1.0, **ROLL_FAULT}, DT),
    # the flight test's two sensors at their rates (250 Hz motion capture, ~150 Hz Pixhawk)
    "mocap-250Hz": ("flight_test", {"seed": 11.0, "measure_attitude": 0.0, "measure_rates": 0.0,
                                    "measure_rotors": 0.0}, 0.004),
    "pixhawk-150Hz": ("flight_test", {"seed": 12.0, "measure_position": 0.0, "measure_velocity": 0.0,
                                      "noise_rates": 0.05, "bias_attitude": 0.01}, 1.0 / 150.0),
    # latency, freeze and dropout windows overlapping on one channel, the largest seed, biases
    "delay-freeze-dropout": ("pid_ground", {
        "seed": 2 ** 31 - 1, "delay_samples": 7, "bias_position": -0.02, "bias_rotors": 3.0,
        "noise_rotors": 0.0, "fault1_channel": 2.0, "fault1_mode": 1.0, "fault1_start": 1.0,
        "fault1_end": 2.5, "fault2_channel": 2.0, "fault2_mode": 2.0, "fault2_start": 2.0,
        "fault2_end": 3.0, "fault3_channel": 9.0, "fault3_mode": 0.0, "fault3_value": 0.5,
        "fault3_start": 0.0, "fault3_end": 0.0}, 0.003),
}


@pytest.mark.parametrize("case", list(SENSOR_CASES))
def test_sensor_native_equals_python_on_recorded_inputs(fmu_dir, case):
    """The sensor on a closed loop's recorded plant outputs: every measurement and valid flag
    bit for bit (the noise stream of plant/noise.py included)."""
    _native_or_skip(fmu_dir, "Sensor")
    kind, params, h = SENSOR_CASES[case]
    times, _, _, plant = recorded(kind)
    if h != DT:
        times, plant = _resampled(times[:-1], plant, h)
    names_py, py = run(fmu_dir / "Sensor.fmu", params, times, plant)
    names_c, c = run(native_fmu(fmu_dir, "Sensor"), params, times, plant)
    assert names_c == names_py
    assert np.all(np.isfinite(py)) and max(len(set(col)) for col in py.T) > len(times) // 2   # noisy
    assert_bit_identical(c, py, names_c, f"Sensor {case}: native vs python")


BAD = {
    "QuadrotorPlant": [
        {"mass": math.nan}, {"theta0": math.inf}, {"k_thrust": 0.0}, {"h_max": -0.001},
        {"drag_y": -0.1}, {"payload_Iyy": 0.0123}, {"theta0": 1.5707955},
        {"payload_mass": 1.2}],
    # seed 1.5, measure_rates 2 or ground_contact 0.5 cannot reach a model any more: the FMI types
    # (Integer, Boolean) carry no such values (tests/models/test_sensors.py: the Python model's check)
    "Sensor": [
        {"seed": -1}, {"delay_samples": 1001}, {"delay_samples": -3},
        {"noise_attitude": -0.1}, {"bias_rotors": math.inf}, {"fault2_channel": 16},
        {"measure_position": False, "fault1_channel": 1}, {"fault1_channel": 3, "fault1_mode": 3},
        {"fault3_channel": 3, "fault3_value": math.nan},
        {"fault1_channel": 0, "fault1_start": 2.0, "fault1_end": 1.0}],
}


@pytest.mark.parametrize("name, params", [(n, p) for n, ps in BAD.items() for p in ps],
                         ids=lambda x: "-".join(x) if isinstance(x, dict) else x)
def test_bad_parameter_messages_equal_python(fmu_dir, name, params):
    """Every check of the Python twin, in its order, with its words."""
    _native_or_skip(fmu_dir, name)
    logs = []
    for path in (fmu_dir / f"{name}.fmu", native_fmu(fmu_dir, name)):
        f = Driven(path, name="bad", params=params)
        try:
            with pytest.raises(Exception, match="status 3"):
                f.init()
            logs.append([m for s, m in f.log if s == 3])
        finally:
            f.close()
    assert logs[0] == logs[1] and len(logs[0]) == 1, logs

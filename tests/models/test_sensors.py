"""Sensor model (plant/sensors.py) and Sensor.fmu: noise statistics,
reproducibility, sample-and-hold, latency, fault windows, bad input."""
from __future__ import annotations

import re
import math

import numpy as np
import pytest
from component_fmu_helpers import init_error

from plant.noise import NormalStream
from plant.sensors import BLOCK, CHANNELS, GROUPS, N_CHANNELS, Sensor

OUT = [f"{c}_m" for c in CHANNELS]
N = 20000      # samples for the statistics
Z = 4.5        # confidence bound in standard errors (two-sided p ~ 7e-6 per check)


def _samples(sensor, n, y=None, t0=0.0, dt=0.005):
    y = [0.0] * N_CHANNELS if y is None else y
    return np.array([sensor.sample(t0 + k * dt, y) for k in range(n)])


def test_the_sensor_draws_one_row_of_the_noise_stream_per_sample():
    """The noise is plant.noise.NormalStream(seed) (its algorithm: tests/models/test_noise.py), one
    row of N_CHANNELS normals per sample in channel order, scaled by each group's std."""
    g = NormalStream(7, N_CHANNELS, BLOCK)
    ref = [g.row() for _ in range(5)]
    m = _samples(Sensor({"seed": 7, "bias_position": 0.0, "measure_rotors": 1}), 5)
    stds = [next(g[3] for g in GROUPS if c in g[1]) for c in range(N_CHANNELS)]
    assert m.tolist() == [[0.0 + 0.0 + stds[c] * ref[k][c] for c in range(N_CHANNELS)]
                          for k in range(5)]


def test_noise_mean_std_and_channel_independence():
    m = _samples(Sensor({"seed": 3}), N)
    std = np.array([next(g[3] for g in GROUPS if c in g[1]) for c in range(N_CHANNELS)])
    mean = m.mean(axis=0)
    assert np.all(np.abs(mean) < Z * std / math.sqrt(N)), mean / std
    # sample std: standard error ~ std / sqrt(2 N)
    assert np.all(np.abs(m.std(axis=0) / std - 1.0) < Z / math.sqrt(2 * N))
    corr = np.corrcoef(m.T)
    off = corr[~np.eye(N_CHANNELS, dtype=bool)]
    assert np.max(np.abs(off)) < Z / math.sqrt(N)
    # whiteness: lag-1 autocorrelation of every channel
    lag1 = [np.corrcoef(m[:-1, c], m[1:, c])[0, 1] for c in range(N_CHANNELS)]
    assert np.max(np.abs(lag1)) < Z / math.sqrt(N)


def test_instances_with_different_seeds_are_independent_and_same_seed_identical():
    a = _samples(Sensor({"seed": 1}), N)
    b = _samples(Sensor({"seed": 2}), N)
    c = _samples(Sensor({"seed": 1}), N)
    assert np.array_equal(a, c)
    r = [np.corrcoef(a[:, k], b[:, k])[0, 1] for k in range(N_CHANNELS)]
    assert np.max(np.abs(r)) < Z / math.sqrt(N)


def test_bias_and_noise_levels_per_group_and_unmeasured_channels_zero():
    p = {"seed": 5, "noise_position": 0.0, "bias_position": 0.25, "measure_rotors": 0,
         "noise_attitude": 0.1, "bias_attitude": -0.5}
    y = [float(c) for c in range(N_CHANNELS)]
    m = _samples(Sensor(p), 4000, y)
    assert np.all(m[:, 0:3] == np.array(y[0:3]) + 0.25)       # no noise: exact
    assert np.all(m[:, 12:16] == 0.0)                          # not measured
    assert np.all(np.abs(m[:, 6:9].mean(axis=0) - (np.array(y[6:9]) - 0.5)) < Z * 0.1 / math.sqrt(4000))


def test_channel_selection_and_noise_level_do_not_change_other_channels_noise():
    full = _samples(Sensor({"seed": 9}), 3000)
    only_att = _samples(Sensor({"seed": 9, "measure_position": 0, "measure_velocity": 0,
                                "measure_rates": 0, "measure_rotors": 0, "noise_rates": 5.0}), 3000)
    assert np.array_equal(full[:, 6:9], only_att[:, 6:9])
    assert np.all(only_att[:, :6] == 0.0) and np.all(only_att[:, 9:] == 0.0)


def test_sample_and_hold_and_whole_sample_latency():
    """Output of sample k = measurement of sample k - d; the initial output
    (inputs at initialisation + bias, no noise) before that."""
    d = 3
    s = Sensor({"seed": 0, "delay_samples": d, "noise_position": 0.0, "noise_velocity": 0.0,
                "noise_attitude": 0.0, "noise_rates": 0.0, "noise_rotors": 0.0, "bias_rates": 0.5})
    init = s.reset([-1.0] * N_CHANNELS)
    assert init[9] == -0.5 and init[0] == -1.0
    for k in range(50):
        out = s.sample(k * 0.005, [float(k)] * N_CHANNELS)
        expect = (k - d) if k >= d else -1.0
        assert out[0] == expect and out[9] == expect + 0.5, k
    # delay of d samples = the measurement stream shifted by d, noise included
    a = _samples(Sensor({"seed": 4}), 500)
    b = _samples(Sensor({"seed": 4, "delay_samples": d}), 500)
    assert np.array_equal(a[:-d], b[d:])


def _roll_window(mode, value=0.0, start=5.0, end=9.8):
    return {"seed": 11, "fault1_channel": 6, "fault1_mode": mode, "fault1_value": value,
            "fault1_start": start, "fault1_end": end}


def test_roll_forced_to_zero_exactly_on_5_to_9_8_s_at_200_Hz():
    """The paper (Figure 7): roll fed back to the inner loop is 0 on [5, 9.8] s."""
    s = Sensor(_roll_window(0))
    clean = Sensor({"seed": 11})
    for k in range(0, 12 * 200 + 1):
        t = k / 200
        out, ref = s.sample(t, [0.1] * N_CHANNELS), clean.sample(t, [0.1] * N_CHANNELS)
        inside = 1000 <= k <= 1960
        assert (out[6] == 0.0) == inside, (k, t)
        if not inside:
            assert out[6] == ref[6] and out[6] != 0.0
        assert out[:6] == ref[:6] and out[7:] == ref[7:]       # other channels untouched


def test_freeze_and_dropout_hold_last_value_dropout_flags_invalid():
    for mode in (1, 2):
        s = Sensor(_roll_window(mode, start=0.02, end=0.04))
        outs, valid = [], []
        for k in range(12):
            outs.append(s.sample(k * 0.005, [0.1] * N_CHANNELS)[6])
            valid.append(s.valid)
        # samples 4..8 (t = 0.02 .. 0.04) hold the value published at sample 3
        assert all(v == outs[3] for v in outs[4:9]) and outs[9] != outs[3]
        assert len(set(outs[:4])) == 4
        assert valid == ([1.0] * 4 + [0.0] * 5 + [1.0] * 3 if mode == 2 else [1.0] * 12)


@pytest.mark.parametrize("params, name", [
    ({"noise_attitude": -0.1}, "noise_attitude"),
    ({"noise_position": math.nan}, "noise_position"),
    ({"seed": 1.5}, "seed"),
    ({"seed": -1}, "seed"),
    ({"delay_samples": 0.5}, "delay_samples"),
    ({"measure_rates": 2}, "measure_rates"),
    ({"fault1_channel": 6, "fault1_start": 9.8, "fault1_end": 5.0}, "fault1_end"),
    ({"fault2_channel": 16}, "fault2_channel"),
    ({"fault1_channel": 12, "measure_rotors": 0}, "fault1_channel"),
    ({"fault3_channel": 6, "fault3_mode": 3}, "fault3_mode"),
])
def test_bad_parameters_raise_with_name_and_value(params, name):
    with pytest.raises(ValueError, match=name):
        Sensor(params)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_raises_naming_it_and_leaves_the_state(value):
    """As the controllers: a non-finite true value is an error naming the input, t and value
    (the FMU reports it as fmi2Error); the sample is not taken."""
    s, ref = Sensor({"seed": 3}), Sensor({"seed": 3})
    y = [0.1 * i for i in range(N_CHANNELS)]
    bad = list(y)
    bad[CHANNELS.index("theta")] = value
    with pytest.raises(ValueError, match=rf"input theta = {value!r} at t = 0.5 s is not finite"):
        s.sample(0.5, bad)
    assert s.sample(0.5, y) == ref.sample(0.5, y) and s.samples == 1


def test_fmu_bad_parameter_is_an_error_naming_it(fmu_dir):
    msg = init_error(fmu_dir / "Sensor.fmu", {"fault1_channel": 6, "fault1_start": 9.8, "fault1_end": 5.0})
    assert "fault1_end = 5.0" in msg


def _true_state(k):
    return [math.sin(0.01 * k + c) for c in range(N_CHANNELS)]


@pytest.mark.parametrize("varying", [False, True])
def test_fmu_equals_direct_calls_bit_for_bit(fmu_dir, low_level, varying):
    """fmpy low-level API vs plant.sensors called directly: identical floats,
    whatever the step sizes (one noise row per doStep)."""
    params = dict(_roll_window(0, start=0.1, end=0.2), seed=42, delay_samples=2, bias_velocity=0.01,
                  fault2_channel=0, fault2_mode=2, fault2_start=0.3, fault2_end=0.35)
    rng = np.random.default_rng(0)
    steps = rng.uniform(0.001, 0.01, 200) if varying else np.full(200, 0.005)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    direct = Sensor(params)
    y0 = _true_state(-1)
    fmu = low_level(fmu_dir / "Sensor.fmu", params=dict(params, **dict(zip(CHANNELS, y0))))
    assert fmu.get(OUT) == direct.reset(y0)
    for k in range(200):
        y = _true_state(k)
        fmu.set(dict(zip(CHANNELS, y)))
        fmu.step(float(times[k]), float(steps[k]))
        expect = direct.sample(float(times[k]), y)
        got = fmu.get(OUT + ["valid"])
        assert got[:-1] == expect and got[-1] == direct.valid, k
        # held: changing the inputs without a step changes nothing
        fmu.set(dict(zip(CHANNELS, [99.0] * N_CHANNELS)))
        assert fmu.get(OUT) == expect


def test_fmu_noise_independent_of_step_sizes(fmu_dir, low_level):
    """The k-th sample has the same noise whatever the step sizes."""
    out = []
    for i, steps in enumerate((np.full(100, 0.004), np.random.default_rng(1).uniform(0.001, 0.02, 100))):
        fmu = low_level(fmu_dir / "Sensor.fmu", instance_name=f"s{i}", params={"seed": 8})
        t, rows = 0.0, []
        for h in steps:
            fmu.step(t, float(h))
            t += float(h)
            rows.append(fmu.get(OUT))
        out.append(rows)
    assert out[0] == out[1]


def test_fmu_validates(fmu_dir):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_dir / "Sensor.fmu")) == []


def test_names_and_units_match_the_plant_outputs_and_controller_inputs(fmu_dir):
    from fmpy import read_model_description

    from controllers.common import MEASUREMENTS
    from plant.quadrotor import OUTPUTS

    md = read_model_description(str(fmu_dir / "Sensor.fmu"))
    var = {v.name: v for v in md.modelVariables}
    plant = {v.name: v.unit for v in OUTPUTS}
    for c, row in zip(CHANNELS, MEASUREMENTS):
        m, unit = row.name, row.unit
        assert m == f"{c}_m" and var[m].causality == "output" and var[c].causality == "input"
        assert var[c].unit == var[m].unit == unit == plant[c]


def test_typed_parameters_of_the_model():
    """The table's types (seed Integer, measure_* Boolean, fault modes Enumeration) hold for the
    Python model too: integral floats and 0 / 1 are taken as those, anything else is refused
    naming the parameter (an FMU cannot even carry such values)."""
    from plant.sensors import PARAMETERS, SensorChannel, SensorFaultMode
    from modelkit.schema import fmi_type

    types = {v.name: fmi_type(v.start) for v in PARAMETERS}
    assert types["seed"] == types["delay_samples"] == "Integer"
    assert types["measure_attitude"] == "Boolean" and types["noise_attitude"] == "Real"
    assert type(next(v.start for v in PARAMETERS if v.name == "fault1_channel")) is SensorChannel
    assert type(next(v.start for v in PARAMETERS if v.name == "fault2_mode")) is SensorFaultMode
    assert Sensor({"seed": 2.0, "measure_rates": 0.0}).seed == Sensor({"seed": 2}).seed == 2
    for params, says in (({"seed": 1.5}, "seed = 1.5: must be an integer"),
                         ({"measure_rates": 2}, "measure_rates = 2: must be true or false"),
                         ({"seed": -1}, "seed = -1: must be an integer in [0, 2147483647]")):
        with pytest.raises(ValueError, match=re.escape(says)):
            Sensor(params)

"""Cascaded PID baseline (controllers/pid.py) and PID.fmu.

Closed loop in process (quadfmu/closed_loop.py, 200 Hz): hover recovery and
spiral tracking with true and biased estimates, noise robustness, integrator
anti-windup, yaw wrap, bad gains; the FMU through fmpy's low-level API,
bit-identical to the Python call, and its error status on bad gains.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.common import default_beliefs
from controllers.metrics import chattering
from controllers.pid import CascadedPIDController
from plant.mixer import thrusts_from_wrench, wrench_from_thrusts
from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop
from tests.controller_fmu_helpers import assert_fmu_matches_python, fmu_init_error, fmu_variables, \
    in_fresh_process
from test_smc import BIASED, DT, HOVER_IC, Noisy, _random_point, spiral_reference


def pid(biased=False, **extra):
    p = dict(BIASED) if biased else {}
    p.update(extra)
    return CascadedPIDController(p)


@pytest.mark.parametrize("biased", [False, True])
def test_hover_recovery(biased):
    res = run_closed_loop(pid(biased), hover_reference(0.0, 0.0, -1.0), 8.0, DT, HOVER_IC)
    assert len(res["t"]) == 1600
    # measured: RMS over [5, 8] s 0.010 m (true) and 0.014 m (biased: the Z integrator has
    # absorbed the 25 % mass error by then)
    assert rms_position_error(res, t_from=5.0) < (0.03 if not biased else 0.05)
    assert np.all(np.abs(res["plant"][-200:, 6:8]) < math.radians(1.0))


@pytest.mark.parametrize("biased,bound", [(False, 0.03), (True, 0.15)])
def test_spiral_tracking(biased, bound):
    # measured over 30 s: 0.012 m (true), 0.062 m (biased, mostly the take-off sag before the
    # integrator has absorbed the mass error; 0.018 m after 10 s)
    res = run_closed_loop(pid(biased), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res) < bound
    assert rms_position_error(res, t_from=10.0) < 0.05


def test_spiral_with_sensor_noise_and_biased_estimates():
    res = run_closed_loop(Noisy(pid(True)), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res, t_from=10.0) < 0.08
    # smooth law: chattering stays far below the sign-law SMC (hundreds of N/s)
    assert chattering(res["t"], res["ctrl"][:, :4]) < 300.0


def test_integrators_are_clamped():
    # a large persistent error: the integrators saturate at their limits (anti-windup)
    ctrl = pid()
    meas = [5.0, -5.0, 3.0] + [0.0] * 9 + [500.0] * 4
    for _ in range(5000):
        ctrl.step(0.0, DT, meas, hover_reference(0.0, 0.0, -1.0)(0.0))
    p = ctrl.p
    assert abs(ctrl.iv[0]) == pytest.approx(p["I_lim_vxy"]) and abs(ctrl.iv[2]) == pytest.approx(p["I_lim_vz"])
    assert max(abs(v) for v in ctrl.iw) <= p["I_lim_rate"]


def test_hover_feedforward_and_yaw_wrap():
    ctrl = pid()
    b = default_beliefs()
    meas = [0.0, 0.0, -1.0] + [0.0] * 9 + [0.0] * 4
    out = ctrl.step(0.0, DT, meas, hover_reference(0.0, 0.0, -1.0)(0.0))
    assert out[4] == pytest.approx(b["mass_hat"] * b["g"], rel=1e-12)   # hover thrust m_hat g
    assert out[5:10] == pytest.approx((0.0,) * 5, abs=1e-12)
    c1, c2 = pid(), pid()
    m1 = [0.0, 0.0, -1.0] + [0.0] * 5 + [0.2 + 2 * math.pi] + [0.0] * 3 + [500.0] * 4
    m2 = list(m1)
    m2[8] = 0.2
    assert c1.step(0.0, DT, m1, hover_reference()(0.0))[7] == pytest.approx(
        c2.step(0.0, DT, m2, hover_reference()(0.0))[7], abs=1e-12)


def test_mixer_inverse_round_trips():
    ctrl = pid()
    p = ctrl.p
    rng = np.random.default_rng(3)
    for _ in range(50):
        meas, ref = _random_point(rng)
        out = ctrl.step(0.0, DT, meas, ref)
        w = wrench_from_thrusts(*out[:4], p["arm_length_hat"], p["c_T_hat"])
        assert out[4:8] == pytest.approx(w, abs=1e-12)
        assert thrusts_from_wrench(*w, p["arm_length_hat"], p["c_T_hat"]) == pytest.approx(out[:4], abs=1e-9)


@pytest.mark.parametrize("name,value", [("Kp_xy", 0.0), ("Kp_rate_rp", -1.0), ("Ki_vz", -0.1),
                                        ("I_lim_rate", -1.0), ("tau_d", 0.0), ("max_tilt", 0.0),
                                        ("T_max_hat", 0.0), ("mass_hat", -1.0)])
def test_ill_posed_gains_raise_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        CascadedPIDController({name: value})


@pytest.fixture
def pid_fmu(fmu_dir):
    return fmu_dir / "PID.fmu"


def test_pid_fmu_validates(pid_fmu):
    by_name = fmu_variables(pid_fmu)
    assert by_name["Kp_rate_rp"].causality == "parameter" and by_name["Ki_vxy"].unit == "1/s2"
    assert all(v.description for v in by_name.values())


def test_pid_fmu_bit_identical_to_python(pid_fmu):
    params = dict(BIASED)
    rng = np.random.default_rng(5)
    inputs, dts = [], []
    for k in range(300):
        meas, ref = _random_point(rng)
        inputs.append(meas + ref)
        dts.append([0.005, 0.004, 0.0025][k % 3])
    assert_fmu_matches_python(pid_fmu, CascadedPIDController, params, inputs, dts)


@pytest.mark.parametrize("name,value", [("Kp_z", 0.0), ("tau_d", -1.0), ("T_max_hat", 0.0)])
def test_pid_fmu_bad_gain_gives_error_status(pid_fmu, name, value):
    msg = in_fresh_process(fmu_init_error, str(pid_fmu), {name: value})
    assert name in msg

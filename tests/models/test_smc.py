"""Sliding mode control (controllers/smc.py) and SMC.fmu.

Closed loop in process (quadfmu/closed_loop.py, 200 Hz): hover recovery, spiral
tracking with true and biased estimates, noise robustness, chattering of the
sign law versus the boundary layer; design identities of (18)-(23); bad
gains; the FMU through fmpy's low-level API, bit-identical to the Python call.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.common import default_beliefs
from controllers.metrics import chattering
from controllers.smc import SlidingModeController, beta, sat, sign
from plant.mixer import thrusts_from_wrench, wrench_from_thrusts
from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop
from tests.controller_fmu_helpers import assert_fmu_matches_python, fmu_init_error, fmu_variables, \
    in_fresh_process

DT = 0.005
HOVER_IC = {"x0": 0.5, "z0": -0.5, "phi0": math.radians(10.0)}   # 0.5 m off in X and Z, 10 deg roll
BIASED = {"mass_hat": 0.75 * 1.2, "Ixx_hat": 1.3 * 0.0123, "Iyy_hat": 1.3 * 0.0123, "Izz_hat": 1.3 * 0.0224}
# sensor noise levels of plant/sensors.py: position, velocity, angles (2 deg), rates (2 deg/s), rotors
NOISE_STD = np.array([0.01] * 3 + [0.02] * 3 + [math.radians(2.0)] * 6 + [1.0] * 4)


def spiral_reference():
    """The paper's spiral (1 m/s forward, 0.15 m/s climb, 5 m radius) from controllers/trajectories."""
    from controllers.trajectories import make_trajectory

    traj = make_trajectory({"trajectory": 1})
    return lambda t: traj.at(t)[:12]


class Noisy:
    """Wrap a controller: seeded white Gaussian noise on the fed-back state (test helper)."""

    def __init__(self, ctrl, seed=0, std=NOISE_STD):
        self.ctrl, self.rng, self.std = ctrl, np.random.default_rng(seed), std

    def step(self, t, dt, meas, ref):
        return self.ctrl.step(t, dt, list(np.asarray(meas) + self.std * self.rng.standard_normal(16)), ref)


def smc(switching=1, biased=False, **extra):
    p = {"switching": float(switching)}
    if biased:
        p.update(BIASED)
    p.update(extra)
    return SlidingModeController(p)


# -- closed loop ---------------------------------------------------------------------------
@pytest.mark.parametrize("switching", [0, 1])
@pytest.mark.parametrize("biased", [False, True])
def test_hover_recovery(switching, biased):
    res = run_closed_loop(smc(switching, biased), hover_reference(0.0, 0.0, -1.0), 8.0, DT, HOVER_IC)
    assert len(res["t"]) == 1600                       # no crash
    # measured: RMS over [5, 8] s 0.004-0.025 m (the biased boundary layer keeps ~2.5 cm in Z)
    assert rms_position_error(res, t_from=5.0) < 0.05
    # the sign law of the outer loop switches phi_ref, theta_ref by +-atan(c) (~6 deg): the attitude
    # then limit-cycles at ~4 deg (measured) around the hover point; the boundary layer settles level
    tilt = math.radians(8.0) if switching == 0 else math.radians(1.0)
    assert np.all(np.abs(res["plant"][-200:, 6:8]) < tilt)


@pytest.mark.parametrize("switching,biased,bound", [(1, False, 0.02), (1, True, 0.05),
                                                    (0, False, 0.03), (0, True, 0.03)])
def test_spiral_tracking(switching, biased, bound):
    # measured over 30 s: 0.002 / 0.025 / 0.009 / 0.010 m (bounds: x2 or more margin)
    res = run_closed_loop(smc(switching, biased), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res) < bound


def test_spiral_with_sensor_noise_and_biased_estimates():
    # measured (seed 0): 0.025 m; the noise (2 deg on the angles) barely adds to the bias error
    res = run_closed_loop(Noisy(smc(1, True)), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res) < 0.08


def test_sign_law_chatters_far_more_than_boundary_layer():
    ref = spiral_reference()
    r_sign = run_closed_loop(smc(0, True), ref, 20.0, DT)
    r_bl = run_closed_loop(smc(1, True), ref, 20.0, DT)
    c_sign = chattering(r_sign["t"], r_sign["ctrl"][:, :4])
    c_bl = chattering(r_bl["t"], r_bl["ctrl"][:, :4])
    # measured: ~450 N/s (sign) versus < 0.1 N/s (boundary layer), per rotor
    assert c_sign > 100.0
    assert c_sign > 100.0 * c_bl


# -- design identities -----------------------------------------------------------------------------
def _random_point(rng):
    meas = [rng.normal(0, 0.5), rng.normal(0, 0.5), -1 + rng.normal(0, 0.5), *rng.normal(0, 0.5, 3),
            *rng.normal(0, 0.15, 3), *rng.normal(0, 0.5, 3), *(520 + rng.normal(0, 20, 4))]
    ref = [*rng.normal(0, 0.5, 3), rng.normal(0, 1), *rng.normal(0, 0.5, 4), *rng.normal(0, 0.3, 4)]
    return meas, ref


def test_switching_gain_satisfies_21():
    ctrl = smc(1, True)
    p = ctrl.p
    c_i = (p["mass_hat"] * p["c"],) * 3 + (p["Ixx_hat"] * p["c"], p["Iyy_hat"] * p["c"], p["Izz_hat"] * p["c"])
    ks = [p[n] for n in ("k_ux", "k_uy", "k_u1", "k_u2", "k_u3", "k_u4")]
    rng = np.random.default_rng(1)
    for _ in range(200):
        meas, ref = _random_point(rng)
        ctrl.step(0.0, DT, meas, ref)
        for b, ci, k in zip(ctrl.last_beta, c_i, ks):
            rho = (b - ci) * (1.0 - k)
            assert rho >= 0.0
            assert b >= min(c_i) + rho / (1.0 - k) - 1e-12     # (21) with the single c = min c_i
    assert beta(0.1, 2.0, 0.5) == pytest.approx(4.1)


def test_sliding_variables_are_error_rate_plus_K_error():
    ctrl = smc(1)
    p = ctrl.p
    rng = np.random.default_rng(2)
    for _ in range(50):
        meas, ref = _random_point(rng)
        u = ctrl.step(0.0, DT, meas, ref)
        sx, sy, sz, sph, sth, sps = ctrl.last_sigma
        assert sx == pytest.approx(meas[3] - ref[4] + p["K_x"] * (meas[0] - ref[0]))
        assert sy == pytest.approx(meas[4] - ref[5] + p["K_y"] * (meas[1] - ref[1]))
        assert sz == pytest.approx(meas[5] - ref[6] + p["K_z"] * (meas[2] - ref[2]))
        assert sph == pytest.approx(meas[9] + p["K_phi"] * (meas[6] - u[8]))
        assert sth == pytest.approx(meas[10] + p["K_theta"] * (meas[7] - u[9]))
        e_psi = (meas[8] - ref[3] + math.pi) % (2 * math.pi) - math.pi
        assert sps == pytest.approx(meas[11] - ref[7] + p["K_psi"] * e_psi)


def test_equivalent_control_on_the_manifold_at_hover():
    # at rest on the reference with exact beliefs: sigma = 0, so u = u_eq = (m g, 0, 0, 0), level
    ctrl = smc(0)
    b = default_beliefs()
    meas = [0.0, 0.0, -1.0] + [0.0] * 9 + [0.0] * 4
    out = ctrl.step(0.0, DT, meas, hover_reference(0.0, 0.0, -1.0)(0.0))
    assert out[4] == pytest.approx(b["mass_hat"] * b["g"], rel=1e-12)
    assert out[5:8] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert out[8:10] == pytest.approx((0.0, 0.0), abs=1e-12)


def test_switching_functions_and_yaw_wrap():
    assert (sign(2.0), sign(-0.1), sign(0.0)) == (1.0, -1.0, 0.0)
    assert (sat(2.0), sat(-3.0), sat(0.25)) == (1.0, -1.0, 0.25)
    # a yaw of psi_ref + 2 pi is no yaw error at all
    ctrl = smc(1)
    meas = [0.0, 0.0, -1.0] + [0.0] * 5 + [2 * math.pi + 0.1] + [0.0] * 3 + [500.0] * 4
    out_far = ctrl.step(0.0, DT, meas, hover_reference(psi=0.1)(0.0))
    meas[8] = 0.1
    out_near = ctrl.step(0.0, DT, meas, hover_reference(psi=0.1)(0.0))
    assert out_far[7] == pytest.approx(out_near[7], abs=1e-12)


def test_mixer_inverse_round_trips():
    ctrl = smc(1)
    p = ctrl.p
    rng = np.random.default_rng(3)
    for _ in range(50):
        meas, ref = _random_point(rng)
        meas[6:8] = [0.02, -0.02]
        out = ctrl.step(0.0, DT, meas, ref)
        T = out[:4]
        w = wrench_from_thrusts(*T, p["arm_length_hat"], p["c_T_hat"])
        assert out[4:8] == pytest.approx(w, abs=1e-12)
        assert thrusts_from_wrench(*w, p["arm_length_hat"], p["c_T_hat"]) == pytest.approx(T, abs=1e-9)
        assert all(0.0 <= Ti <= p["T_max_hat"] for Ti in T)


@pytest.mark.parametrize("name,value", [("boundary_width", 0.0), ("boundary_width", -0.1),
                                        ("boundary_width_att", 0.0), ("c", 0.0), ("c", -1.0),
                                        ("k_u1", 1.0), ("k_ux", -0.1), ("k_u4", 1.5), ("K_z", 0.0),
                                        ("K_phi", -2.0), ("switching", 2.0), ("rho_mass", -0.1),
                                        ("max_tilt", 2.0), ("T_max_hat", 0.0), ("mass_hat", -1.0)])
def test_ill_posed_gains_raise_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        SlidingModeController({name: value})


def test_non_finite_measurement_is_rejected():
    ctrl = smc(1)
    meas = [0.0] * 16
    meas[6] = float("nan")
    with pytest.raises(ValueError, match="phi_m"):
        ctrl.step(0.0, DT, meas, hover_reference()(0.0))


# -- FMU -------------------------------------------------------------------------------------------
@pytest.fixture
def smc_fmu(fmu_dir):
    return fmu_dir / "SMC.fmu"


def test_smc_fmu_validates(smc_fmu):
    by_name = fmu_variables(smc_fmu)
    assert by_name["switching"].causality == "parameter" and by_name["K_phi"].unit == "1/s"
    assert by_name["switching"].type == "Enumeration" and by_name["ref_rates"].type == "Boolean"
    assert by_name["u2"].unit == "N.m" and all(v.description for v in by_name.values())


@pytest.mark.parametrize("switching", [0.0, 1.0])
def test_smc_fmu_bit_identical_to_python(smc_fmu, switching):
    params = dict(BIASED, switching=switching)
    rng = np.random.default_rng(4)
    inputs, dts = [], []
    for k in range(300):
        meas, ref = _random_point(rng)
        inputs.append(meas + ref)
        dts.append([0.005, 0.004, 0.0025][k % 3])
    assert_fmu_matches_python(smc_fmu, SlidingModeController, params, inputs, dts)


@pytest.mark.parametrize("name,value", [("boundary_width", 0.0), ("c", -1.0), ("k_u2", 1.0),
                                        ("T_max_hat", 0.0), ("mass_hat", 0.0)])
def test_smc_fmu_bad_gain_gives_error_status(smc_fmu, name, value):
    # exitInitializationMode logs an fmi2Error naming the parameter; every doStep fails; no crash
    msg = in_fresh_process(fmu_init_error, str(smc_fmu), {name: value})
    assert name in msg

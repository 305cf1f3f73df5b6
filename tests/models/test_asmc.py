"""Adaptive sliding mode control (controllers/asmc.py) and ASMC.fmu.

Design identities (37), (43), (38)-(39); closed loop in process
(quadfmu/closed_loop.py, 200 Hz): hover recovery and spiral tracking with true
and biased estimates; chattering against the classical sign SMC; robustness
check with noise and the paper's faults; bad gains; the FMU through fmpy's
low-level API, bit-identical to the Python call.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.asmc import GAMMA_THETA_PATTERN, ASMCController, gamma_theta, regressor
from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop
from tests.controller_fmu_helpers import fmu_init_error, in_fresh_process
from test_mrac import BIASED, DT, HOVER_IC, Perturbed, check_fmu_bit_identical, spiral_reference

# measured: hover RMS after 5 s 0.013 (true), 0.012 m (biased); 30 s spiral RMS 0.016 (true), 0.027 m (biased)
SPIRAL_BOUND = 0.06


def asmc(biased=False, **extra):
    p = dict(BIASED) if biased else {}
    p.update(extra)
    return ASMCController(p)


# -- design identities -------------------------------------------------------------------------
def test_regressor_37():
    zd, phd, thd, psd, ob = 0.3, -0.2, 0.15, 0.4, 37.0
    phi = regressor(zd, phd, thd, psd, ob)
    assert len(phi) == 9
    assert phi == (zd, ob * phd, ob * thd, thd * psd, phd * psd, phd * thd, phd ** 2, thd ** 2, psd ** 2)


def test_regressor_uses_measured_rotor_speeds():
    """Omega_bar_P = Omega1_m - Omega2_m + Omega3_m - Omega4_m enters Phi_2, Phi_3 (hence u2, u3)."""
    meas = [0, 0, -1, 0, 0, 0, 0, 0, 0, 0.3, -0.2, 0.1, 530.0, 510.0, 525.0, 515.0]
    ref = [0, 0, -1] + [0] * 9
    a = asmc(gamma_2=5.0, gamma_5=5.0, projection=0.0)
    a.step(0.0, DT, meas, ref)
    ob = 530.0 - 510.0 + 525.0 - 515.0
    # after one step Pi_2 entries (2, 3) and (3, 2) moved by -M Gamma sigma Phi dt with Phi = ob * rate
    phd, thd = 0.3 + 0.0, -0.2   # level attitude: Euler rates = body rates for phi, theta
    assert a.y[16 + 9 * 1 + 2] != 0.0 and a.y[16 + 9 * 2 + 1] != 0.0
    s = (None, 0.3 + a.p["K_phi"] * 0.0, -0.2)
    assert a.y[16 + 9 * 1 + 2] == pytest.approx(-5.0 * s[1] * ob * thd * DT, rel=1e-12)
    assert a.y[16 + 9 * 2 + 1] == pytest.approx(-5.0 * s[2] * ob * phd * DT, rel=1e-12)


def test_gamma_theta_43():
    G = np.array(gamma_theta([1, 2, 3, 4, 5, 6, 7, 8, 9]))
    expected = np.zeros((4, 9))
    expected[0, 0] = 1
    expected[1, [2, 3, 6]] = [2, 3, 4]
    expected[2, [1, 4, 7]] = [5, 6, 7]
    expected[3, [5, 8]] = [8, 9]
    np.testing.assert_array_equal(G, expected)
    assert G.shape == (4, 9) and len(GAMMA_THETA_PATTERN) == 9
    np.testing.assert_array_equal(np.array(asmc().Gamma_Theta) != 0, expected != 0)


def test_sliding_surface_38_39():
    """sigma = e' + K e with eta = q_ref' - K (q - q_ref); checked through the adaptive law (41)."""
    a = asmc(Gamma_eta_22=1.0, projection=0.0, ref_rates=0.0)
    y0 = list(a.y)
    meas = [0, 0, -1, 0, 0, 0, 0.1, 0, 0, 0.2, 0, 0, 520.0, 520.0, 520.0, 520.0]
    ref = [0, 0, -1] + [0] * 9
    out = a.step(0.0, DT, meas, ref)
    phi_ref = out[8]
    K = a.p["K_phi"]
    e, ed = 0.1 - phi_ref, 0.2
    sigma = ed + K * e
    w = -K * ed - K * sigma                      # eta' - K sigma, eta' = -K e'
    assert a.y[5] - y0[5] == pytest.approx(-1.0 * sigma * w * DT, rel=1e-12)   # M_22 = +1


def test_gains_are_in_the_papers_ranges_but_the_weight_entry():
    a = asmc()
    assert 1.0 <= np.linalg.norm(np.array(a.Gamma_Theta), 2) <= 10.0
    # the paper's ||Gamma_eta|| in [10, 100] is for its regressor without g; with the weight in the
    # regressor (weight_regressor = 1) Gamma_eta_11 sets the weight integral: Gamma_eta_11 g^2 / m = K_z^2
    # at the F450's 1.2 kg (controllers/gains/asmc.toml), three orders below the paper's range
    assert a.p["weight_regressor"] == 1.0
    assert a.Gamma_eta[0][0] * a.p["g"] ** 2 / 1.2 == pytest.approx(a.p["K_z"] ** 2, rel=0.05)
    assert np.linalg.norm(np.array(a.Gamma_eta), 2) < 10.0


# -- closed loop -------------------------------------------------------------------------------
@pytest.mark.parametrize("biased", [False, True])
def test_hover_recovery(biased):
    res = run_closed_loop(asmc(biased), hover_reference(), 10.0, DT, plant_params=HOVER_IC)
    assert len(res["t"]) == 2000
    final = res["plant"][-1, :3] - np.array([0.0, 0.0, -1.0])
    assert np.max(np.abs(final)) < 0.03
    assert rms_position_error(res, t_from=5.0) < 0.04


@pytest.mark.parametrize("biased", [False, True])
def test_spiral_tracking(biased):
    res = run_closed_loop(asmc(biased), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res) < SPIRAL_BOUND


def test_chatters_far_less_than_the_sign_smc():
    from controllers.metrics import chattering
    from controllers.smc import SlidingModeController

    ref = spiral_reference()
    r_asmc = run_closed_loop(asmc(True), ref, 10.0, DT)
    r_sign = run_closed_loop(SlidingModeController(dict(BIASED, switching=0.0)), ref, 10.0, DT)
    c_asmc = chattering(r_asmc["t"], r_asmc["ctrl"][:, :4])
    c_sign = chattering(r_sign["t"], r_sign["ctrl"][:, :4])
    assert c_asmc * 20.0 < c_sign, (c_asmc, c_sign)


def test_spiral_with_noise_roll_fault_and_weak_rotor():
    """Robustness check with the same gains (not a tuning target): the paper's Figure 9 scenario."""
    eta = lambda t: (0.5, 1.0, 1.0, 1.0) if t >= 20.0 else (1.0, 1.0, 1.0, 1.0)  # noqa: E731
    res = run_closed_loop(Perturbed(asmc(True)), spiral_reference(), 30.0, DT, eta=eta)
    assert len(res["t"]) == 6000
    err = np.linalg.norm(res["plant"][:, :3] - res["ref"][:, :3], axis=1)
    assert err.max() < 1.0 and rms_position_error(res) < 0.4


def test_yaw_wrap_gives_no_2pi_error():
    outs = []
    for psi_m in (-math.pi + 0.01, math.pi + 0.01):
        ctrl = asmc()
        meas = [0, 0, -1, 0, 0, 0, 0, 0, psi_m, 0, 0, 0] + [522.0] * 4
        ref = [0, 0, -1, psi_m - 0.02, 0, 0, 0, 0, 0, 0, 0, 0]
        outs.append(ctrl.step(0.0, DT, meas, ref)[7])
    assert abs(outs[0]) < 0.01 and outs[0] == pytest.approx(outs[1], abs=1e-9)


@pytest.mark.parametrize("name,value", [("K_phi", 0.0), ("Gamma_eta_11", -1.0), ("Gamma_eta_12", 0.5),
                                        ("gamma_4", 0.0), ("gamma_0_z", -1.0), ("T_max_hat", 0.0),
                                        ("mass_hat", -1.0), ("kd_xy", 0.0)])
def test_ill_posed_gains_raise_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        ASMCController({name: value})


def test_non_positive_definite_symmetric_gamma_eta_is_rejected():
    bad = {"Gamma_eta_12": 20.0, "Gamma_eta_21": 20.0}     # symmetric, indefinite with diag (10, 0.005)
    with pytest.raises(ValueError, match="Gamma_eta.*positive definite"):
        ASMCController(bad)


def test_rk4_step_is_exact_for_the_leakage_ode():
    """With leakage the adaptive law is y' = r - lam (y - y0): RK4 matches exp to O(dt^5)."""
    a = asmc(sigma_mod=2.0, Gamma_eta_22=1.0, projection=0.0)
    s, w, Phi, M = (0.0, 0.5, 0.0, 0.0), (0.0, -3.0, 0.0, 0.0), (0.0,) * 9, (-1.0, 1.0, 1.0, 1.0)
    a.y[5] = a.y0[5] + 0.1
    r = -1.0 * 0.5 * -3.0
    dt = 0.01
    exact = a.y0[5] + r / 2.0 + (0.1 - r / 2.0) * math.exp(-2.0 * dt)
    a.adapt(dt, s, w, Phi, M)
    assert a.y[5] == pytest.approx(exact, abs=1e-10)


def test_non_finite_measurement_is_rejected():
    meas = [0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 520.0, float("inf"), 520.0, 520.0]
    with pytest.raises(ValueError, match="Omega2_m"):
        asmc().step(2.0, DT, meas, [0, 0, -1] + [0] * 9)


# -- FMU -------------------------------------------------------------------------------------------
@pytest.fixture
def asmc_fmu(fmu_dir):
    return fmu_dir / "ASMC.fmu"


def test_asmc_fmu_validates(asmc_fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(asmc_fmu)) == []
    by_name = {v.name: v for v in read_model_description(str(asmc_fmu)).modelVariables}
    assert by_name["Gamma_eta_23"].causality == "parameter" and by_name["K_phi"].unit == "1/s"
    assert by_name["gamma_9"].causality == "parameter" and all(v.description for v in by_name.values())


def test_asmc_fmu_bit_identical_to_python(asmc_fmu):
    check_fmu_bit_identical(asmc_fmu, ASMCController, dict(BIASED, sigma_mod=0.05), 5)   # leakage: full RK4


@pytest.mark.parametrize("name,value", [("Gamma_eta_33", -1.0), ("gamma_5", 0.0), ("T_max_hat", 0.0),
                                        ("mass_hat", 0.0)])
def test_asmc_fmu_bad_gain_gives_error_status(asmc_fmu, name, value):
    msg = in_fresh_process(fmu_init_error, str(asmc_fmu), {name: value})
    assert name in msg

"""MRAC with integral feedback (controllers/mrac.py) and MRAC.fmu.

Design identities (31), (34); closed loop in process (quadfmu/closed_loop.py,
200 Hz): hover recovery and spiral tracking with true and biased estimates;
robustness check with noise and the paper's faults; bad gains; the FMU
through fmpy's low-level API, bit-identical to the Python call.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controllers.common import MEASUREMENT_NAMES, OUTPUT_NAMES, REFERENCE_NAMES
from controllers.mrac import CHANNELS, MRACController, lyapunov
from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop
from tests.controller_fmu_helpers import fmu_init_error, fmu_run, in_fresh_process

DT = 0.005
HOVER_IC = {"x0": 0.5, "z0": -0.5, "phi0": math.radians(10.0)}   # 0.5 m off in X and Z, 10 deg roll
BIASED = {"mass_hat": 0.75 * 1.2, "Ixx_hat": 1.3 * 0.0123, "Iyy_hat": 1.3 * 0.0123, "Izz_hat": 1.3 * 0.0224}
# measured: hover RMS after 5 s 0.009 (true), 0.010 m (biased); 30 s spiral RMS 0.008 (true), 0.012 m (biased)
SPIRAL_BOUND = 0.05


def spiral_reference():
    """The paper's spiral (1 m/s forward, 0.15 m/s climb, 5 m radius) from controllers/trajectories."""
    from controllers.trajectories import make_trajectory

    traj = make_trajectory({"trajectory": 1})
    return lambda t: traj.at(t)[:12]


class Perturbed:
    """Test helper: 200 Hz zero-order-hold Gaussian noise on the fed-back state
    (2 deg on angles, 2 deg/s on rates, 2 cm, 5 cm/s) and the roll angle fed to the
    controller forced to 0 on [5, 9.8] s."""

    STD = [0.02] * 3 + [0.05] * 3 + [math.radians(2.0)] * 6 + [0.0] * 4

    def __init__(self, ctrl, seed=1):
        self.ctrl, self.rng, self.t_next, self.n = ctrl, np.random.default_rng(seed), 0.0, [0.0] * 16

    def step(self, t, dt, meas, ref):
        if t >= self.t_next - 1e-12:
            self.n = [s * self.rng.standard_normal() for s in self.STD]
            self.t_next = t + 0.005
        m = [a + b for a, b in zip(meas, self.n)]
        if 5.0 <= t <= 9.8:
            m[6] = 0.0
        return self.ctrl.step(t, dt, m, ref)


def mrac(biased=False, **extra):
    p = dict(BIASED) if biased else {}
    p.update(extra)
    return MRACController(p)


# -- design identities -------------------------------------------------------------------------
def test_reference_model_is_31_and_P_solves_34():
    ctrl = mrac()
    for c, d in zip(CHANNELS, ctrl.design()):
        A, B, Lam, K_x, A_ref, P, Q = (d[k] for k in ("A", "B", "Lambda", "K_x", "A_ref", "P", "Q"))
        assert A.shape == (3, 3) and B.shape == (3, 1) and K_x.shape == (3, 1)
        np.testing.assert_array_equal(A_ref, A + B @ Lam @ K_x.T)                  # (31)
        assert np.all(np.linalg.eigvals(A_ref).real < 0), c                         # Hurwitz
        np.testing.assert_allclose(A_ref.T @ P + P @ A_ref + Q, 0.0, atol=1e-9)     # (34)
        np.testing.assert_allclose(P, P.T, atol=1e-12)
        assert np.linalg.eigvalsh(P).min() > 0.0                                    # positive definite
        # (27): integral of the output error, B_ref = [0, 0, -1]^T, C = [1, 0, 0]
        np.testing.assert_array_equal(d["B_ref"].ravel(), [0.0, 0.0, -1.0])
        np.testing.assert_array_equal(d["C"].ravel(), [1.0, 0.0, 0.0])
        # the per-step constants are plain floats equal to P B
        i = CHANNELS.index(c)
        assert all(type(v) is float for v in ctrl._PB[i])
        np.testing.assert_allclose(ctrl._PB[i], (P @ B).ravel(), rtol=0, atol=0)


def test_lyapunov_solve_agrees_with_scipy_to_rounding():
    """(34) solved in plain Python (no scipy at run time) = scipy's Bartels-Stewart solve."""
    scipy_linalg = pytest.importorskip("scipy.linalg")
    rng = np.random.default_rng(5)
    for _ in range(20):
        ap, ad, ai = rng.uniform(0.5, 50.0), rng.uniform(1.0, 30.0), rng.uniform(0.05, 5.0)
        if ap * ad <= ai:
            continue
        A = np.array([[0.0, 1.0, 0.0], [-ap, -ad, -ai], [1.0, 0.0, 0.0]])
        Q = rng.uniform(0.1, 10.0) * np.eye(3)
        ref = scipy_linalg.solve_continuous_lyapunov(A.T, -Q)
        P = np.array(lyapunov(A.tolist(), Q.tolist()))
        assert np.max(np.abs(P - ref)) <= 1e-12 * np.max(np.abs(ref)), (ap, ad, ai)
        np.testing.assert_array_equal(P, P.T)


def test_mrac_needs_no_scipy():
    """The FMU's MRAC runs where scipy is not installed (scipy hidden from the import)."""
    code = ("import sys; sys.modules['scipy'] = None\n"
            "from controllers.mrac import MRACController\n"
            "MRACController({}).design(); print('ok')")
    import subprocess
    import sys as _sys
    res = subprocess.run([_sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=str(Path(__file__).resolve().parents[2]))
    assert res.stdout.strip() == "ok", res.stderr


def test_gains_are_in_the_papers_ranges():
    p = mrac().p
    gx = max(p["Gamma_x_q"], p["Gamma_x_qd"], p["Gamma_x_xi"])          # ||diag||_2 = largest entry
    gphi = max(p["Gamma_Phi_1"], p["Gamma_Phi_2"], p["Gamma_Phi_3"])
    assert 10.0 <= gx <= 100.0 and 0.5 <= gphi <= 10.0


# -- closed loop -------------------------------------------------------------------------------
@pytest.mark.parametrize("biased", [False, True])
def test_hover_recovery(biased):
    res = run_closed_loop(mrac(biased), hover_reference(), 10.0, DT, plant_params=HOVER_IC)
    assert len(res["t"]) == 2000
    final = res["plant"][-1, :3] - np.array([0.0, 0.0, -1.0])
    assert np.max(np.abs(final)) < 0.02
    assert rms_position_error(res, t_from=5.0) < 0.03


@pytest.mark.parametrize("biased", [False, True])
def test_spiral_tracking(biased):
    res = run_closed_loop(mrac(biased), spiral_reference(), 30.0, DT)
    assert len(res["t"]) == 6000
    assert rms_position_error(res) < SPIRAL_BOUND


def test_spiral_with_noise_roll_fault_and_weak_rotor():
    """Robustness check with the same gains (not a tuning target): the paper's Figure 6 scenario."""
    eta = lambda t: (0.5, 1.0, 1.0, 1.0) if t >= 20.0 else (1.0, 1.0, 1.0, 1.0)  # noqa: E731
    res = run_closed_loop(Perturbed(mrac(True)), spiral_reference(), 30.0, DT, eta=eta)
    assert len(res["t"]) == 6000
    err = np.linalg.norm(res["plant"][:, :3] - res["ref"][:, :3], axis=1)
    assert err.max() < 1.5 and rms_position_error(res) < 0.5


def test_yaw_wrap_gives_no_2pi_error():
    """psi near +-pi: measured -pi + 0.01 against a reference pi - 0.01 is a 0.02 rad error."""
    out = []
    for psi_m in (-math.pi + 0.01, math.pi + 0.01 - 2 * math.pi, 0.01 - 2 * math.pi + 2 * math.pi):
        ctrl = mrac()
        meas = [0, 0, -1, 0, 0, 0, 0, 0, psi_m, 0, 0, 0] + [522.0] * 4
        ref = [0, 0, -1, psi_m - 0.02, 0, 0, 0, 0, 0, 0, 0, 0]
        out.append(ctrl.step(0.0, DT, meas, ref)[7])
    assert abs(out[0]) < 0.05 and out[0] == pytest.approx(out[2], abs=1e-9)


@pytest.mark.parametrize("name,value", [("Aref_phi_i", 1e4), ("Aref_z_d", -1.0), ("Gamma_x_q", 0.0),
                                        ("Gamma_Phi_2", -1.0), ("Q_scale", 0.0), ("T_max_hat", 0.0),
                                        ("mass_hat", -1.0), ("max_tilt", 2.0)])
def test_ill_posed_gains_raise_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        MRACController({name: value})


def test_non_finite_measurement_is_rejected():
    meas = [0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0, float("nan")] + [522.0] * 4
    with pytest.raises(ValueError, match="r_m"):
        mrac().step(1.5, DT, meas, [0, 0, -1] + [0] * 9)


# -- FMU -------------------------------------------------------------------------------------------
@pytest.fixture
def mrac_fmu(fmu_dir):
    return fmu_dir / "MRAC.fmu"


def test_mrac_fmu_validates(mrac_fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(mrac_fmu)) == []
    by_name = {v.name: v for v in read_model_description(str(mrac_fmu)).modelVariables}
    assert by_name["Gamma_x_xi"].causality == "parameter" and by_name["kp_xy"].unit == "1/s2"
    assert by_name["T1"].unit == "N" and all(v.description for v in by_name.values())


def _inputs(k, rng):
    """Slowly varying, noisy measurement and reference (a few hundred steps stay bounded)."""
    s = 0.01 * k
    meas = [0.3 * math.sin(s), 0.2 * math.cos(s), -1 + 0.1 * math.sin(2 * s), 0.1, -0.1, 0.05,
            0.05 * math.sin(3 * s), -0.04 * math.cos(2 * s), 3.1 + 0.1 * s, 0.1 * math.cos(s), 0.05, -0.02,
            *(520 + rng.normal(0, 20, 4))]
    meas = [m + 0.001 * rng.standard_normal() for m in meas[:12]] + meas[12:]
    ref = [0.0, 0.0, -1.0, -3.1, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
    return meas, ref


def check_fmu_bit_identical(path, controller_class, params, seed):
    """300 steps with varying inputs and step sizes through fmpy's low-level API (one
    instance in a fresh interpreter, tests/controller_fmu_helpers.py) against the Python call."""
    rng = np.random.default_rng(seed)
    inputs, dts = [], []
    for k in range(300):
        meas, ref = _inputs(k, rng)
        inputs.append(meas + ref)
        dts.append([0.005, 0.004, 0.0025][k % 3])
    out = in_fresh_process(fmu_run, str(path), params, inputs, dts,
                           MEASUREMENT_NAMES + REFERENCE_NAMES, OUTPUT_NAMES)
    ctrl = controller_class(params)
    t = 0.0
    for u, dt, y in zip(inputs, dts, out):
        expected = list(ctrl.step(t, dt, u[:16], u[16:]))
        assert all(math.isfinite(v) for v in expected)
        assert y == expected   # bit-identical
        t += dt
    assert len(out) == 300


def test_mrac_fmu_bit_identical_to_python(mrac_fmu):
    check_fmu_bit_identical(mrac_fmu, MRACController, dict(BIASED), 4)


@pytest.mark.parametrize("name,value", [("Aref_theta_i", 1e4), ("Gamma_Phi_1", -1.0), ("T_max_hat", 0.0),
                                        ("mass_hat", 0.0)])
def test_mrac_fmu_bad_gain_gives_error_status(mrac_fmu, name, value):
    # exitInitializationMode logs an fmi2Error naming the parameter; every doStep fails; no crash
    msg = in_fresh_process(fmu_init_error, str(mrac_fmu), {name: value})
    assert name in msg

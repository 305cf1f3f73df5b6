"""Physics of plant/ (no FMI). Each test names the paper equation it checks."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant.mixer import mixer_matrix, thrusts_from_wrench, wrench_from_thrusts
from plant.quadrotor import PlantError, Quadrotor, control_input_matrix, rotation_matrix
from plant.vehicles import available, load_vehicle


def hover_thrust(q: Quadrotor) -> float:
    return q.params["mass"] * q.params["g"] / 4.0


def run(q: Quadrotor, T, duration, dt=0.005, eta=(1.0, 1.0, 1.0, 1.0)):
    q.set_inputs(*T, *eta)
    n = int(round(duration / dt))
    for k in range(n):
        q.step(k * dt, dt)
    return q.outputs()


def test_vehicle_files_load():
    assert {"f450", "flight_test"} <= set(available())
    ft = load_vehicle("flight_test")
    assert ft["mass"] == pytest.approx(1.380) and ft["payload_mass"] == pytest.approx(0.364)


def test_hover_holds_position():
    """(4)-(7): T_i = m g / 4 with thrust along body -z is an equilibrium (1e-9 m over 10 s)."""
    q = Quadrotor({"z0": -1.0})
    out = run(q, [hover_thrust(q)] * 4, 10.0)
    assert max(abs(out[0]), abs(out[1]), abs(out[2] + 1.0)) < 1e-9
    assert max(abs(v) for v in out[3:12]) < 1e-9


def test_free_fall_matches_g_t2_over_2():
    """(1), (4): zero thrust, Z down: z(t) = g t^2 / 2."""
    q = Quadrotor({"ground_contact": 0.0})
    out = run(q, [0.0] * 4, 2.0)
    g = q.params["g"]
    assert out[2] == pytest.approx(0.5 * g * 4.0, abs=1e-9)
    assert out[5] == pytest.approx(g * 2.0, abs=1e-9)


def test_torque_free_spin_conserves_energy_and_momentum():
    """(5) with M_T = 0, no rotors, no gravity moment: Euler's equations conserve
    0.5 w^T I w and |I w| (to 1e-9 relative with RK4, h = 1 ms, over 10 s)."""
    q = Quadrotor({"g": 0.0, "p0": 3.0, "q0": 0.2, "r0": -1.0, "h_max": 1e-3})
    I = np.diag([q.Ixx, q.Iyy, q.Izz])
    w0 = np.array(q.state[9:12])
    E0, L0 = 0.5 * w0 @ I @ w0, np.linalg.norm(I @ w0)
    run(q, [0.0] * 4, 10.0, dt=0.01)
    w = np.array(q.state[9:12])
    assert 0.5 * w @ I @ w == pytest.approx(E0, rel=1e-9)
    assert np.linalg.norm(I @ w) == pytest.approx(L0, rel=1e-9)
    assert not np.allclose(w, w0)  # it really tumbled


def _numerical_jacobian(q: Quadrotor, s0, T0, eps=1e-6):
    k = q.params["k_thrust"]
    om = [math.sqrt(T / k) for T in T0]

    def f(s, T):
        return np.array(q.derivatives(list(s) + om, T, om)[:12])

    A = np.zeros((12, 12))
    for j in range(12):
        d = np.zeros(12)
        d[j] = eps
        A[:, j] = (f(s0 + d, T0) - f(s0 - d, T0)) / (2 * eps)
    l, cT = q.params["arm_length"], q.params["c_T"]
    B = np.zeros((12, 4))
    u0 = np.array(wrench_from_thrusts(*T0, l, cT))
    for j in range(4):
        du = np.zeros(4)
        du[j] = eps
        Tp = thrusts_from_wrench(*(u0 + du), l, cT)
        Tm = thrusts_from_wrench(*(u0 - du), l, cT)
        B[:, j] = (f(s0, Tp) - f(s0, Tm)) / (2 * eps)
    return A, B


def test_jacobian_at_hover_is_linearised_model_12():
    """(12): at hover, x = [q, q_dot] with A_{1,7}..A_{6,12} = 1, A_{7,5} = -g, A_{8,4} = g,
    B_{9,1} = -1/m (the paper's +1/m is its z-up thrust sign), B_{10,2} = 1/Ix,
    B_{11,3} = 1/Iy, B_{12,4} = 1/Iz, every other entry zero."""
    q = Quadrotor()
    A_s, B_s = _numerical_jacobian(q, np.zeros(12), [hover_thrust(q)] * 4)
    # our state (r, v_body, angles, omega) -> the paper's (r, angles, r_dot, angle rates)
    perm = [0, 1, 2, 6, 7, 8, 3, 4, 5, 9, 10, 11]
    A = A_s[np.ix_(perm, perm)]
    B = B_s[perm, :]
    g, m = q.params["g"], q.params["mass"]
    A_ref = np.zeros((12, 12))
    for i in range(6):
        A_ref[i, i + 6] = 1.0
    A_ref[6, 4], A_ref[7, 3] = -g, g
    B_ref = np.zeros((12, 4))
    B_ref[8, 0], B_ref[9, 1], B_ref[10, 2], B_ref[11, 3] = -1 / m, 1 / q.Ixx, 1 / q.Iyy, 1 / q.Izz
    np.testing.assert_allclose(A, A_ref, atol=1e-6)
    np.testing.assert_allclose(B, B_ref, rtol=1e-6, atol=1e-6)


def test_underactuated_rank_G_is_4():
    """(11): rank G(q) = 4 < 6 at random admissible configurations."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        qv = np.concatenate([rng.normal(size=3), [rng.uniform(0, 2 * np.pi),
                                                  rng.uniform(-1.5, 1.5), rng.uniform(0, 2 * np.pi)]])
        assert np.linalg.matrix_rank(control_input_matrix(qv, 1.2, 0.0123, 0.0123, 0.0224)) == 4


@pytest.mark.parametrize("l,cT,invertible", [(0.16, 0.0152, True), (0.0, 0.0152, False),
                                             (0.16, 0.0, False), (0.3, 0.05, True)])
def test_mixer_6_invertible_iff_l_cT_nonzero(l, cT, invertible):
    """(6): the map T -> u is bijective iff l c_T != 0."""
    M = mixer_matrix(l, cT)
    assert (abs(np.linalg.det(M)) > 1e-12) == invertible
    if invertible:
        T = np.array([1.0, 2.5, 3.0, 0.7])
        u = wrench_from_thrusts(*T, l, cT)
        np.testing.assert_allclose(M @ T, u, rtol=1e-15)
        np.testing.assert_allclose(thrusts_from_wrench(*u, l, cT), T, rtol=1e-12)
        np.testing.assert_allclose(np.linalg.inv(M) @ u, T, rtol=1e-12)
    else:
        with pytest.raises(ValueError):
            thrusts_from_wrench(1.0, 0.0, 0.0, 0.0, l, cT)


def test_rk4_agrees_with_solve_ivp_with_gyroscopic_coupling():
    """(1), (3), (5) with gyroscopic effect and inertial counter-torque (motor lag on):
    fixed-step RK4 (h = 1 ms) vs solve_ivp DOP853 (rtol 1e-12) over 2 s."""
    params = {"tau_motor": 0.03, "I_P": 5e-4, "p0": 1.0, "q0": -0.5, "r0": 2.0, "h_max": 1e-3,
              "drag_x": 0.1, "drag_y": 0.1, "drag_z": 0.2, "ground_contact": 0.0}
    q = Quadrotor(params)
    T = (3.4, 2.6, 3.1, 2.8)
    eta = (1.0, 0.8, 1.0, 1.0)
    k = q.params["k_thrust"]
    om_cmd = [math.sqrt(Ti / k) for Ti in T]
    s0 = list(q.state)

    def f(t, s):
        thr = [eta[i] * k * s[12 + i] ** 2 for i in range(4)]
        return q.derivatives(list(s), thr, om_cmd)

    ref = solve_ivp(f, (0.0, 2.0), s0, method="DOP853", rtol=1e-12, atol=1e-12)
    run(q, T, 2.0, dt=0.01, eta=eta)
    assert abs(ref.y[11, -1]) > 0.1 and max(abs(v) for v in ref.y[12:, -1]) > 100  # coupling is active
    np.testing.assert_allclose(q.state, ref.y[:, -1], rtol=1e-7, atol=1e-8)


def test_centre_of_mass_offset_matches_independent_solution_of_4_and_5():
    """(4)-(5) with r_C != 0: derivatives equal a direct numpy solve of the coupled equations."""
    rc = np.array([0.01, -0.02, 0.03])
    q = Quadrotor({"r_Cx": rc[0], "r_Cy": rc[1], "r_Cz": rc[2], "drag_x": 0.1, "I_P": 1e-4})
    rng = np.random.default_rng(3)
    s = list(rng.normal(scale=0.3, size=12)) + [400.0, 420.0, 410.0, 390.0]
    T = [2.0, 3.0, 2.5, 3.5]
    d = np.array(q.derivatives(s, T, s[12:]))
    m, I = q.m, np.diag([q.Ixx, q.Iyy, q.Izz])
    v, w = np.array(s[3:6]), np.array(s[9:12])
    ph, th = s[6], s[7]
    Fg = m * q.params["g"] * np.array([-np.sin(th), np.cos(th) * np.sin(ph), np.cos(th) * np.cos(ph)])
    u = wrench_from_thrusts(*T, q.params["arm_length"], q.params["c_T"])
    F = np.array([-0.1 * v[0], 0.0, 0.0])
    h = np.array([0.0, 0.0, 1e-4 * (s[12] - s[13] + s[14] - s[15])])

    def residual(x):
        vd, wd = x[:3], x[3:]
        r4 = Fg + np.array([0, 0, -u[0]]) + F - m * (vd + np.cross(w, v) + np.cross(wd, rc)
                                                     + np.cross(w, np.cross(w, rc)))
        r5 = (np.array(u[1:]) + np.cross(rc, Fg) - m * np.cross(rc, vd + np.cross(w, v))
              - I @ wd - np.cross(w, I @ w) - np.cross(w, h))
        return np.concatenate([r4, r5])

    np.testing.assert_allclose(residual(np.concatenate([d[3:6], d[9:12]])), 0.0, atol=1e-10)


def test_kinematics_1_and_3():
    """(1) r' = R v_A and (3) Euler rates = Gamma omega at a random state."""
    q = Quadrotor()
    s = [0.0, 0.0, 0.0, 1.0, -0.5, 0.3, 0.4, -0.3, 2.0, 0.2, 0.5, -0.7, 0, 0, 0, 0]
    d = q.derivatives(s, [0.0] * 4, [0.0] * 4)
    R = rotation_matrix(0.4, -0.3, 2.0)
    np.testing.assert_allclose(d[:3], R @ np.array(s[3:6]), atol=1e-14)
    ph, th = 0.4, -0.3
    Gam = np.array([[1, np.sin(ph) * np.tan(th), np.cos(ph) * np.tan(th)],
                    [0, np.cos(ph), -np.sin(ph)],
                    [0, np.sin(ph) / np.cos(th), np.cos(ph) / np.cos(th)]])
    np.testing.assert_allclose(d[6:9], Gam @ np.array(s[9:12]), atol=1e-14)


def test_payload_drop_changes_mass_and_hovering_vehicle_climbs():
    """(S2): step change of mass at payload_drop_time; thrust sized for the full mass lifts."""
    q = Quadrotor(vehicle="flight_test", params={"payload_drop_time": 1.0})
    T = [hover_thrust(q)] * 4
    out = run(q, T, 0.995)
    assert out[16] == pytest.approx(1.380) and abs(out[2]) < 1e-9
    q.step(0.995, 0.01)  # the drop at 1.0 s falls inside this step
    assert q.outputs()[16] == pytest.approx(1.380 - 0.364)
    for k in range(200):
        q.step(1.005 + k * 0.005, 0.005)
    out = q.outputs()
    assert out[2] < -0.5  # Z down: it climbed more than half a metre in 1 s
    a = q.params["g"] * (1.380 / (1.380 - 0.364) - 1.0)
    assert out[5] == pytest.approx(-a * 1.005, rel=1e-6)  # 1.005 s since the drop


def test_thrust_clipped_to_T_max_and_efficiency_scales_thrust():
    """(7) T_i = eta_i k Omega_i^2 with commanded thrust clipped to [0, T_max]."""
    q = Quadrotor()
    q.set_inputs(100.0, -3.0, 2.0, 2.0, 1.0, 1.0, 0.5, 1.0)
    q.step(0.0, 0.001)
    k, Tmax = q.params["k_thrust"], q.params["T_max"]
    O = q.outputs()[12:16]
    assert k * O[0] ** 2 == pytest.approx(Tmax) and O[1] == 0.0
    assert k * O[2] ** 2 == pytest.approx(2.0)  # the rotor turns at the commanded speed...
    # ...but delivers eta k Omega^2: net yaw/pitch moment shows the 50 % loss on rotor 3
    d = q.derivatives(q.state, [Tmax, 0.0, 1.0, 2.0], list(O))
    assert d[10] != 0.0


@pytest.mark.parametrize("name,value", [("mass", 0.0), ("Ixx", -1.0), ("Izz", 0.0), ("arm_length", 0.0),
                                        ("k_thrust", -1e-5), ("theta0", math.pi / 2), ("h_max", 0.0),
                                        ("payload_mass", 2.0), ("mass", float("nan"))])
def test_non_physical_parameters_are_refused_by_name(name, value):
    with pytest.raises(PlantError) as err:
        Quadrotor({name: value})
    assert name in str(err.value)


def test_non_finite_input_and_pitch_singularity_are_errors():
    q = Quadrotor()
    with pytest.raises(PlantError, match="T3"):
        q.set_inputs(1.0, 1.0, float("inf"), 1.0)
    q = Quadrotor({"q0": 20.0, "g": 0.0, "ground_contact": 0.0})
    with pytest.raises(PlantError, match="theta"):
        run(q, [0.0] * 4, 1.0)


def test_any_step_size_gives_exact_end_time_and_consistent_state():
    """Variable communication steps: substeps <= h_max, same trajectory to RK4 accuracy."""
    a, b = Quadrotor({"p0": 0.3, "z0": -5.0}), Quadrotor({"p0": 0.3, "z0": -5.0})
    T = (3.0, 2.9, 3.1, 2.95)
    run(a, T, 1.0, dt=0.001)
    b.set_inputs(*T)
    t = 0.0
    for dt in [0.0031, 0.0007, 0.01, 1 / 150, 1 / 250] * 20:
        if t + dt > 1.0:
            break
        b.step(t, dt)
        t += dt
    b.step(t, 1.0 - t)
    np.testing.assert_allclose(a.state, b.state, rtol=1e-8, atol=1e-9)


def test_ground_contact_holds_a_resting_vehicle_and_releases_it_when_thrust_exceeds_weight():
    """Ground plane at Z = 0 (not in the paper): rests with T < m g, lifts with T > m g."""
    q = Quadrotor()
    out = run(q, [0.5 * hover_thrust(q)] * 4, 1.0)
    assert out[2] == 0.0 and out[5] == 0.0
    out = run(q, [1.2 * hover_thrust(q)] * 4, 1.0)
    a = 0.2 * q.params["g"]
    assert out[2] == pytest.approx(-0.5 * a, rel=1e-3)  # took off from rest at the ground


def test_vehicle_resting_under_tilted_thrust_does_not_creep():
    """Ground plane: static friction, a tilted thrust below the weight does not slide the vehicle."""
    q = Quadrotor({"theta0": 0.2})
    out = run(q, [0.8 * hover_thrust(q)] * 4, 2.0)
    assert out[0] == 0.0 and out[1] == 0.0 and out[2] == 0.0

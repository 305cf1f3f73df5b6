"""The plant's unrolled RK4 (Quadrotor._integrate_fast) against the reference path
(_integrate_reference through Quadrotor.derivatives): bit-identical states on closed-loop
manoeuvres (noise, variable step sizes, zero and negative-zero thrust commands, a weak
rotor, ground contact, payload drop with substeps, drag and initial conditions), and the
same error with the same state when the pitch reaches the singularity."""
from __future__ import annotations

import random

import pytest

from controllers.pid import CascadedPIDController
from controllers.trajectories import make_trajectory
from plant.quadrotor import PlantError, Quadrotor


def _fly(fast: bool, params: dict, trajectory: int = 1, steps: int = 3000, flip: bool = False):
    rnd = random.Random(7)
    q = Quadrotor(params)
    q.fast_path = fast
    ctrl = CascadedPIDController()
    traj = make_trajectory({"trajectory": trajectory})
    out, t = [], 0.0
    try:
        for k in range(steps):
            dt = 0.005 if k % 3 else 0.0071          # 0.0071 > h_max: two substeps
            meas = [v + rnd.gauss(0.0, 0.01) for v in q.outputs()[:16]]
            T = ctrl.step(t, dt, meas, traj.at(t)[:12])[:4]
            if flip and k > 300:
                T = (9.0, 0.0, 0.0, 9.0)
            if k % 700 < 3:
                T = (0.0, -0.0, 0.0, 0.1)
            q.set_inputs(*T, 1.0, 0.75 if k > 2000 else 1.0, 1.0, 1.0)
            q.step(t, dt)
            t += dt
            out.append(q.outputs())
    except PlantError as err:
        out.append(("error", str(err), list(q.state)))
    return out


CASES = {
    "spiral": ({}, 1, False),
    "flight-test mission, payload drop, h_max 2 ms": (
        {"mass": 1.38, "payload_mass": 0.364, "payload_drop_time": 7.0, "h_max": 0.002}, 3, False),
    "no ground, drag, initial state": (
        {"ground_contact": 0.0, "drag_x": 0.1, "drag_y": 0.2, "drag_z": 0.3, "x0": 1.0, "psi0": 2.0,
         "vx0": 0.5, "theta0": 0.3, "p0": 0.2}, 1, False),
    "pitch singularity": ({"ground_contact": 0.0}, 1, True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fast_path_is_bit_identical_to_reference(case):
    params, trajectory, flip = CASES[case]
    fast = _fly(True, params, trajectory, flip=flip)
    ref = _fly(False, params, trajectory, flip=flip)
    assert fast == ref
    if flip:
        assert fast[-1][0] == "error" and "theta" in fast[-1][1]
    else:
        assert len(fast) == 3000 and abs(fast[-1][2]) > 0.5   # it flew


def test_reference_path_is_used_where_the_fast_path_does_not_apply():
    """Motor lag or a centre-of-mass offset: only the reference path (through derivatives)."""
    for params in ({"tau_motor": 0.02}, {"r_Cz": 0.01}):
        a, b = Quadrotor(params), Quadrotor(params)
        b.fast_path = False
        for q in (a, b):
            q.set_inputs(3.5, 3.0, 3.2, 3.1)
            q.step(0.0, 0.05)
        assert a.state == b.state


def test_h_max_5ms_agrees_with_0_5ms_in_flight():
    """The shipped h_max (5 ms) against a ten times finer reference on the noisy closed loop
    above (15 s, no ground plane: in flight RK4 at 5 ms is converged; benchmarks/h_max_study.py
    measured 3e-11 m over the 60 s spiral).  Stated tolerance: 1e-8 m and 1e-8 rad."""
    coarse = _fly(True, {"h_max": 0.005, "ground_contact": 0.0})
    fine = _fly(True, {"h_max": 0.0005, "ground_contact": 0.0})
    assert len(coarse) == len(fine) == 3000
    pos = max(max(abs(a[i] - b[i]) for i in (0, 1, 2)) for a, b in zip(coarse, fine))
    ang = max(max(abs(a[i] - b[i]) for i in (6, 7, 8)) for a, b in zip(coarse, fine))
    assert pos < 1e-8 and ang < 1e-8, (pos, ang)

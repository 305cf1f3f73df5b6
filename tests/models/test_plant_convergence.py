"""The plant's integration step: the shipped h_max (5 ms) against a ten times finer reference on a
noisy closed loop (plant/README.md, "Integration step")."""
from __future__ import annotations

import random

from controllers.pid import CascadedPIDController
from controllers.trajectories import make_trajectory
from plant.quadrotor import Quadrotor


def _fly(params: dict, steps: int = 3000):
    rnd = random.Random(7)
    q = Quadrotor(params)
    ctrl = CascadedPIDController()
    traj = make_trajectory({"trajectory": 1})
    out, t = [], 0.0
    for k in range(steps):
        dt = 0.005 if k % 3 else 0.0071          # 0.0071 > h_max: two substeps
        meas = [v + rnd.gauss(0.0, 0.01) for v in q.outputs()[:16]]
        T = ctrl.step(t, dt, meas, traj.at(t)[:12])[:4]
        if k % 700 < 3:
            T = (0.0, -0.0, 0.0, 0.1)
        q.set_inputs(*T, 1.0, 0.75 if k > 2000 else 1.0, 1.0, 1.0)
        q.step(t, dt)
        t += dt
        out.append(q.outputs())
    return out


def test_h_max_5ms_agrees_with_0_5ms_in_flight():
    """15 s, no ground plane: in flight RK4 at 5 ms is converged (benchmarks/h_max_study.py
    measured 3e-11 m over the 60 s spiral).  Stated tolerance: 1e-8 m and 1e-8 rad."""
    coarse = _fly({"h_max": 0.005, "ground_contact": 0.0})
    fine = _fly({"h_max": 0.0005, "ground_contact": 0.0})
    assert len(coarse) == len(fine) == 3000
    pos = max(max(abs(a[i] - b[i]) for i in (0, 1, 2)) for a, b in zip(coarse, fine))
    ang = max(max(abs(a[i] - b[i]) for i in (6, 7, 8)) for a, b in zip(coarse, fine))
    assert pos < 1e-8 and ang < 1e-8, (pos, ang)

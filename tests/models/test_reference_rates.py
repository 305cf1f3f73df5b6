"""phi_ref', theta_ref' from the outer loop (controllers/common.py, outer_example2.py, smc.py).

The chain rule through (S9)-(S10) against finite differences; the reference jerk; and in closed
loop (noise-free spiral, in process) the rates the controllers use against the numerical
derivative of the phi_ref, theta_ref they output.
"""
from __future__ import annotations

import random

import numpy as np
import pytest

from controllers.common import ReferenceJerk, attitude_from_acceleration, attitude_rates_from_acceleration


def test_chain_rule_equals_finite_differences():
    rng = random.Random(4)
    g, tilt = 9.81, 0.6
    for _ in range(300):
        a = [rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(-3.1, 3.1)]
        da = [rng.uniform(-5, 5) for _ in range(4)]
        h = 1e-6
        p0 = attitude_from_acceleration(a[0], a[1], a[2], a[3], 1.0, g, tilt)
        p1 = attitude_from_acceleration(*(x + h * d for x, d in zip(a, da)), 1.0, g, tilt)
        if max(abs(p0[0]), abs(p0[1]), abs(p1[0]), abs(p1[1])) >= tilt:
            continue   # clipped: rate 0 by definition
        dphi, dth = attitude_rates_from_acceleration(a[0], a[1], a[2], a[3], da[0], da[1], da[2], da[3], g, tilt)
        assert dphi == pytest.approx((p1[0] - p0[0]) / h, rel=1e-4, abs=1e-5)
        assert dth == pytest.approx((p1[1] - p0[1]) / h, rel=1e-4, abs=1e-5)


def test_reference_jerk_is_the_backward_difference():
    j = ReferenceJerk()
    ref = [0.0] * 12
    assert j(0.0, ref) == (0.0, 0.0, 0.0)
    ref[8], ref[10] = 0.2, -0.1
    assert j(0.01, ref) == pytest.approx((20.0, 0.0, -10.0))
    assert j(0.01, ref) == (0.0, 0.0, 0.0)      # time did not advance


@pytest.mark.parametrize("name", ["smc", "mrac", "asmc"])
def test_rates_match_the_derivative_of_the_angles_in_closed_loop(name):
    from controllers.asmc import ASMCController
    from controllers.mrac import MRACController
    from controllers.smc import SlidingModeController
    from controllers.trajectories import make_trajectory
    from plant.quadrotor import Quadrotor

    cls = {"smc": SlidingModeController, "mrac": MRACController, "asmc": ASMCController}[name]
    c = cls({"ref_rates": 1.0})
    q = Quadrotor({"ground_contact": 0.0})
    traj = make_trajectory({"trajectory": 2})        # circle: bank angle varies continuously
    dt, t, ang, rates = 0.005, 0.0, [], []
    seen = {}
    import controllers.common as common
    orig = common.attitude_rates_from_acceleration

    def spy(*a):
        r = orig(*a)
        seen["r"] = r
        return r
    mod = __import__(cls.__module__, fromlist=["x"])
    targets = [m for m in (mod, __import__("controllers.outer_example2", fromlist=["x"]))
               if hasattr(m, "attitude_rates_from_acceleration")]
    for m in targets:
        m.attitude_rates_from_acceleration = spy
    try:
        for _ in range(2400):
            o = c.step(t, dt, q.outputs()[:16], traj.at(t)[:12])
            ang.append(o[8:10])
            rates.append(seen["r"])
            q.set_inputs(*o[:4])
            q.step(t, dt)
            t += dt
    finally:
        for m in targets:
            m.attitude_rates_from_acceleration = orig
    ang, rates = np.array(ang)[400:], np.array(rates)[400:]
    num = np.gradient(ang, dt, axis=0)
    err = np.abs(num - rates).max(axis=0)
    assert np.abs(rates).max() > 0.02                 # something to compare
    assert np.all(err < 0.2 * np.abs(num).max(axis=0) + 1e-3)

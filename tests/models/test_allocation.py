"""controllers.common.allocate_prioritised (the gain ``allocation`` = 1 of MRAC and ASMC):
the inverse of (6) wherever no clamp acts; under saturation roll and pitch before thrust before
yaw; always inside [0, T_max]; continuous in the wrench."""
import random

import pytest

from controllers.common import allocate, allocate_prioritised, check_allocation
from plant.mixer import thrusts_from_wrench, wrench_from_thrusts

L, CT, TMAX = 0.16, 0.0152, 9.18


def test_equals_the_inverse_of_6_when_feasible():
    rng = random.Random(3)
    for _ in range(2000):
        w = (rng.uniform(4.0, 30.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.02, 0.02))
        T = thrusts_from_wrench(*w, L, CT)
        a, b, c = w[0] / 4, abs(w[1]) / (2 * L), abs(w[2]) / (2 * L)
        if all(0.0 <= x <= TMAX for x in T) and max(b, c) <= a <= TMAX - max(b, c):
            assert allocate_prioritised(*w, L, CT, TMAX) == T == allocate(*w, L, CT, TMAX)


def test_yaw_is_given_up_before_roll_and_pitch_and_thrust():
    # the roll-fault recovery of the MRAC spiral (controllers/README.md): a yaw demand 10x the authority
    w = (13.2, 0.376, -0.3, 0.63)
    T = allocate_prioritised(*w, L, CT, TMAX)
    u = wrench_from_thrusts(*T, L, CT)
    assert u[0] == pytest.approx(w[0]) and u[1] == pytest.approx(w[1]) and u[2] == pytest.approx(w[2])
    assert 0.0 < u[3] < w[3]
    clipped = wrench_from_thrusts(*allocate(*w, L, CT, TMAX), L, CT)
    assert abs(clipped[1] - w[1]) > 0.3            # the per-rotor clip loses the roll moment
    # thrust yields to roll/pitch: zero collective, full roll demand
    u = wrench_from_thrusts(*allocate_prioritised(0.0, 1.0, 0.0, 0.0, L, CT, TMAX), L, CT)
    assert u[1] == pytest.approx(1.0) and u[0] == pytest.approx(4 * 1.0 / (2 * L))   # a = |b|
    # roll and pitch beyond authority: scaled together, direction kept
    T = allocate_prioritised(20.0, 3.0, -1.5, 0.0, L, CT, TMAX)
    u = wrench_from_thrusts(*T, L, CT)
    assert u[1] / u[2] == pytest.approx(-2.0) and abs(u[1]) == pytest.approx(L * TMAX)


def test_bounds_and_continuity():
    rng = random.Random(5)
    for _ in range(2000):
        w = [rng.uniform(-20.0, 60.0), rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-2.0, 2.0)]
        T = allocate_prioritised(*w, L, CT, TMAX)
        assert all(0.0 <= x <= TMAX for x in T)
        k = rng.randrange(4)
        w2 = list(w)
        w2[k] += 1e-7
        T2 = allocate_prioritised(*w2, L, CT, TMAX)
        assert max(abs(x - y) for x, y in zip(T, T2)) < 1e-4   # thrusts move by O(1e-7 / c_T)


def test_bad_allocation_gain_is_named():
    with pytest.raises(ValueError, match=r"allocation = 2: must be 0"):
        check_allocation({"allocation": 2})

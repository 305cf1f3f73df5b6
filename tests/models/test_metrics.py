"""controllers/metrics.py on synthetic signals with known answers."""
import numpy as np
import pytest

from controllers import metrics


def test_constant_offset():
    t = np.linspace(0, 10, 1001)
    ref = np.stack([np.ones_like(t) * 2.0, np.zeros_like(t), np.zeros_like(t)], axis=1)
    r = ref + np.array([0.0, 0.1, 0.0])
    assert metrics.path_following_error_percent(t, r, ref) == pytest.approx(5.0)
    assert metrics.rms_error(t, r, ref) == pytest.approx(0.1)
    assert metrics.max_error(r, ref) == pytest.approx(0.1)


def test_sine_error_rms_and_total_variation():
    t = np.linspace(0, 10, 100001)
    e = 0.2 * np.sin(2 * np.pi * t)           # 10 full periods
    ref = np.zeros((len(t), 3))
    ref[:, 0] = 1.0
    r = ref.copy()
    r[:, 1] = e
    assert metrics.rms_error(t, r, ref) == pytest.approx(0.2 / np.sqrt(2), rel=1e-4)
    # total variation of a sine of amplitude A per period is 4 A -> 0.8 per second
    assert metrics.total_variation_rate(t, e)[0] == pytest.approx(0.8, rel=1e-4)
    assert metrics.chattering(t, np.stack([e] * 4, axis=1)) == pytest.approx(0.8, rel=1e-4)


def test_peak_variation_and_recovery_time():
    t = np.arange(0, 10, 0.01)
    u = np.where(t < 5, 1.0, 3.0)
    assert metrics.peak_control_variation(u) == pytest.approx(2.0)
    err = np.where(t < 6.0, 0.5, 0.01)
    assert metrics.recovery_time(t, err, t_event=5.0) == pytest.approx(1.0, abs=0.011)
    assert np.isnan(metrics.recovery_time(t, np.ones_like(t), t_event=5.0))


def test_distance_to_the_path_ignores_the_origin_and_a_lag_along_the_path():
    """The origin-invariant path-following error: a vehicle on the circle but 1 s late has distance 0
    (its tracking error is not), a circle 0.1 m wider has 0.1 m, and moving the origin changes
    nothing (while today's percent error changes)."""
    t = np.linspace(0.0, 20.0, 4001)
    ref = np.stack([5 * np.cos(0.2 * t), 5 * np.sin(0.2 * t), -1.0 - 0.1 * t], axis=1)
    late = np.stack([5 * np.cos(0.2 * (t - 1.0)), 5 * np.sin(0.2 * (t - 1.0)), -1.0 - 0.1 * (t - 1.0)], axis=1)
    inside = late[t >= 1.0]
    assert metrics.path_distance(inside, ref).max() < 1e-3
    assert metrics.rms_error(t, late, ref) > 0.9
    wide = ref * np.array([5.1 / 5, 5.1 / 5, 1.0])
    assert metrics.mean_path_distance(t, wide, ref) == pytest.approx(0.1, abs=1e-3)
    shift = np.array([100.0, -50.0, 3.0])
    assert metrics.mean_path_distance(t, wide + shift, ref + shift) == pytest.approx(
        metrics.mean_path_distance(t, wide, ref), rel=1e-9)
    assert metrics.path_following_error_percent(t, wide + shift, ref + shift) != pytest.approx(
        metrics.path_following_error_percent(t, wide, ref), rel=0.1)

"""Outer loop of Example 2, (S6)-(S10), shared by the MRAC and ASMC autopilots.

(S6): [r_x'', r_y''] = (u1/m) [u_x, u_y] with the virtual inputs u_x, u_y of
(S7)-(S8).  The paper leaves the design of u_x, u_y open ("PID, sliding mode,
MRAC, ... or any other design technique"); here they come from a PD law with
acceleration feed-forward on the desired horizontal acceleration

    a_x = ax_ref + kp_xy (x_ref - x) + kd_xy (vx_ref - vx),   (same for y)

and the vertical acceleration az_ref of the reference (the altitude itself is
the inner loop's job).  (S9)-(S10) then give (phi_ref, theta_ref) exactly
(no small-angle assumption) through
:func:`controllers.common.attitude_from_acceleration`, whose u_x = -m_hat a_x
/ u1 makes the angles independent of the mass estimate (m_hat cancels).

Reference rates (phi_ref', theta_ref'), which (39) and the MRAC tracking errors need
(``ref_rates`` = true; false = the rates taken as 0): the time derivative of the
law above, a' = jerk_ref + kp_xy (v_ref - v) + kd_xy (a_ref - a), with the reference jerk
from a backward difference of a_ref (:class:`controllers.common.ReferenceJerk`) and the
vehicle's horizontal acceleration a estimated from the measured attitude
(:func:`controllers.common.horizontal_acceleration_estimate`), then the chain rule through
(S9)-(S10) (:func:`controllers.common.attitude_rates_from_acceleration`).  No filter, no lag.
"""
from __future__ import annotations

from controllers.common import (attitude_from_acceleration, attitude_rates_from_acceleration,
                                horizontal_acceleration_estimate)

OUTER_GAINS = (
    ("kp_xy", "1/s2", "outer loop (Example 2) proportional gain on the horizontal position error"),
    ("kd_xy", "1/s", "outer loop (Example 2) derivative gain on the horizontal velocity error"),
    ("max_tilt", "rad", "clip of phi_ref and theta_ref (0 < max_tilt < pi/2)"),
    ("ref_rates", "1", "true: phi_ref', theta_ref' from the outer loop's derivative (controllers/README.md); "
                       "false: taken as 0", False),
)


def validate_outer(p: dict) -> None:
    """ValueError naming the first ill-posed outer-loop gain."""
    for name in ("kp_xy", "kd_xy"):
        if not p[name] > 0.0:
            raise ValueError(f"{name} = {p[name]!r}: must be > 0 (PD outer loop of Example 2)")
    if not 0.0 < p["max_tilt"] < 1.5707963267948966:
        raise ValueError(f"max_tilt = {p['max_tilt']!r}: must lie in (0, pi/2)")


def outer_loop(meas, ref, kp: float, kd: float, m_hat: float, g: float, max_tilt: float, jerk=None):
    """(phi_ref, theta_ref, phi_ref', theta_ref') from (S9)-(S10) for the PD virtual inputs of
    (S7)-(S8), and their time derivative (module docstring) given the reference ``jerk`` =
    (jx, jy, jz); without ``jerk`` the rates are 0 (``ref_rates`` = false)."""
    ax = ref[8] + kp * (ref[0] - meas[0]) + kd * (ref[4] - meas[3])
    ay = ref[9] + kp * (ref[1] - meas[1]) + kd * (ref[5] - meas[4])
    phi_ref, theta_ref, _ = attitude_from_acceleration(ax, ay, ref[10], ref[3], m_hat, g, max_tilt)
    if jerk is None:
        return phi_ref, theta_ref, 0.0, 0.0
    ahx, ahy = horizontal_acceleration_estimate(meas[6], meas[7], meas[8], ref[10], g)
    dax = jerk[0] + kp * (ref[4] - meas[3]) + kd * (ref[8] - ahx)
    day = jerk[1] + kp * (ref[5] - meas[4]) + kd * (ref[9] - ahy)
    dphi, dth = attitude_rates_from_acceleration(ax, ay, ref[10], ref[3], dax, day, jerk[2], ref[7], g, max_tilt)
    return phi_ref, theta_ref, dphi, dth

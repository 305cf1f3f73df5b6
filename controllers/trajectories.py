"""Reference trajectories: position, yaw and their analytic derivatives.

The controllers track ``[r_X,ref, r_Y,ref, r_Z,ref]`` and ``psi_ref`` (Figure 2,
outer/inner loop); they need velocity and acceleration, and controllers based
on differential flatness also jerk and snap.  Everything here is analytic.

Frame: the plant's (plant.quadrotor): inertial Z down, altitude = -z, so a
climb is a decreasing z (the spiral's vz_ref = -0.15 m/s).  Times are
simulation times: every trajectory starts at t = 0.

Trajectories (parameter ``trajectory``):

0. hover: from the start point (start_x, start_y, -start_altitude) to the
   hover point (hover_x, hover_y, -hover_altitude) by one rest-to-rest
   segment of duration ``hover_transition_time`` (0 = the hover point at once;
   the vehicle should then start there).
1. spiral: the paper's cylindrical spiral (Figures 3, 6, 9): takes off from
   the start point with tangential speed ``spiral_speed`` (1 m/s) and climb
   rate ``spiral_climb_rate`` (0.15 m/s) on a circle of radius
   ``spiral_radius`` centred at (start_x, start_y + radius): it leaves the
   start point along +X and turns towards +Y.  The paper does not print the
   radius; the default 5 m keeps the centripetal acceleration V^2/R at
   0.2 m/s^2 (a bank of about 1.2 degrees, inside the small-angle assumption
   of the paper's inner loops) and gives about two turns (period 31.4 s,
   4.7 m of climb per turn) in a 60 s mission.
2. circle: a circle of radius ``circle_radius`` at altitude ``circle_altitude``
   flown at ``circle_speed`` (the flight test: 1.5 m, 1 m, 1 m/s), entered at
   (start_x, start_y) along +X with the centre at +Y; the vehicle starts there
   at rest.
3. mission: the flight test ("Flight Test", Figures 13-14): take off from the
   start point to ``mission_takeoff_altitude`` (2 m) during
   [0, mission_takeoff_time] (5 s); hold (the plant drops its payload at its
   payload_drop_time, 17 s, while holding); descend to ``circle_altitude``
   (1 m) during [mission_descent_start, + mission_descent_time] ([25, 30] s);
   then fly the circle (as 2, entered at rest at the end of the descent), so
   the circle is at full speed by 32 s, well before the paper's motor fault at
   58 s.  The circle continues until the end of the run (80 s suggested).

Smoothing: nothing jumps.  Rest-to-rest segments use the degree-9 polynomial
h(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 (derivatives 1..4 vanish
at both ends: position, velocity, acceleration, jerk and snap continuous).  On
the spiral and the circle the speed along the path (and the climb rate) rises
from 0 to its final value as V g(s), s = (t - t0)/T over T =
``speed_ramp_time`` (2 s), with g(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7
(derivatives 1..3 vanish at both ends, so jerk and snap of the position stay
continuous).  The arc length then lags the unsmoothed one by V T / 2 (1 m).
With T = 2 s the peak tangential acceleration is 35/16 V/T = 1.09 m/s^2.

Yaw: constant ``yaw`` (default 0) for every trajectory; psi_dot_ref =
psi_ddot_ref = 0.

Interface: ``make_trajectory(params)`` returns an object whose ``at(t)``
returns the 18 floats named by :data:`REF_NAMES`.  To add a trajectory: write
a class with ``at(t)`` returning that tuple, give it a new code in
:class:`TrajectoryKind` (the FMU's Enumeration) and a branch in :func:`make_trajectory`, add its
parameters to :data:`PARAMETERS`, and test its derivatives with finite
differences (tests/models/test_trajectories.py).
"""
from __future__ import annotations

import math

from controllers.common import REFERENCES
from modelkit.schema import Codes, bounded, checked, merged, table

# the controllers' reference inputs (controllers.common.REFERENCES) plus jerk and snap
OUTPUTS = REFERENCES + table(
    ("jx_ref", "m/s3", "reference jerk X"),
    ("jy_ref", "m/s3", "reference jerk Y"),
    ("jz_ref", "m/s3", "reference jerk Z"),
    ("sx_ref", "m/s4", "reference snap X"),
    ("sy_ref", "m/s4", "reference snap Y"),
    ("sz_ref", "m/s4", "reference snap Z"),
)
REF_NAMES = tuple(o.name for o in OUTPUTS)


class TrajectoryKind(Codes):
    """Which reference the Trajectory component outputs."""
    hover = 0
    spiral = 1
    circle = 2
    mission = 3


TRAJECTORY_CODES = {k.value: k.name for k in TrajectoryKind}

PARAMETERS = bounded(table(   # (name, unit, description, default)
    ("trajectory", "1", "0 = hover, 1 = cylindrical spiral, 2 = circle, 3 = flight-test mission "
     "(take-off, hold, descent, circle)", TrajectoryKind.spiral),   # an Enumeration
    ("yaw", "rad", "constant reference yaw psi_ref", 0.0),
    ("start_x", "m", "start point X (take-off point; entry point of spiral and circle)", 0.0),
    ("start_y", "m", "start point Y", 0.0),
    ("start_altitude", "m", "start altitude (-z) of hover, spiral and mission", 0.0),
    ("hover_x", "m", "hover point X", 0.0),
    ("hover_y", "m", "hover point Y", 0.0),
    ("hover_altitude", "m", "hover altitude (-z)", 1.0),
    ("hover_transition_time", "s", "duration of the smooth move from the start point to the "
     "hover point; 0 = hover point from t = 0", 5.0),
    ("spiral_radius", "m", "spiral radius > 0 (not printed in the paper; 5 m: 0.2 m/s2 "
     "centripetal at 1 m/s)", 5.0),
    ("spiral_speed", "m/s", "spiral tangential (horizontal) speed > 0 (paper: 1 m/s)", 1.0),
    ("spiral_climb_rate", "m/s", "spiral climb rate, altitude per second (paper: 0.15 m/s; "
     "vz_ref = -rate)", 0.15),
    ("circle_radius", "m", "circle radius > 0 (flight test: 1.5 m)", 1.5),
    ("circle_speed", "m/s", "circle speed > 0 (flight test: 1 m/s)", 1.0),
    ("circle_altitude", "m", "circle altitude (-z) (flight test: 1 m)", 1.0),
    ("speed_ramp_time", "s", "smoothing time > 0: spiral and circle speeds rise from 0 over "
     "this time (degree-7 blend)", 2.0),
    ("mission_takeoff_altitude", "m", "mission: take-off and hold altitude (flight test: 2 m)", 2.0),
    ("mission_takeoff_time", "s", "mission: take-off duration from t = 0 (> 0)", 5.0),
    ("mission_descent_start", "s", "mission: descent start (>= take-off time); the circle "
     "starts at the end of the descent", 25.0),
    ("mission_descent_time", "s", "mission: descent duration (> 0)", 5.0),
), {n: (0.0, None) for n in ("hover_transition_time", "spiral_radius", "spiral_speed", "circle_radius",
                             "circle_speed", "speed_ramp_time", "mission_takeoff_time", "mission_descent_time")})


def default_parameters() -> dict[str, float]:
    return {v.name: v.start for v in PARAMETERS}


def _derivatives(coeffs):
    """coefficients (low order first) of a polynomial and its derivatives."""
    out = [tuple(float(c) for c in coeffs)]
    for _ in range(4):
        c = out[-1]
        out.append(tuple(float(k * c[k]) for k in range(1, len(c))) or (0.0,))
    return tuple(out)


def _horner(c, s):
    v = 0.0
    for a in reversed(c):
        v = v * s + a
    return v


# rest-to-rest position blend h (degree 9) and speed blend g (degree 7) with
# G = integral of g (G(1) = 1/2), low order first
_H = _derivatives((0, 0, 0, 0, 0, 126, -420, 540, -315, 70))
_G = _derivatives((0, 0, 0, 0, 0, 7, -14, 10, -2.5))   # G, g, g', g'', g'''


def _blend(polys, s, scale, dt):
    """Value and first four time derivatives of scale * h((t - t0) / dt)."""
    return (scale * _horner(polys[0], s),
            scale * _horner(polys[1], s) / dt,
            scale * _horner(polys[2], s) / dt ** 2,
            scale * _horner(polys[3], s) / dt ** 3,
            scale * _horner(polys[4], s) / dt ** 4)


class RestToRest:
    """Move from point a to point b during [t0, t0 + duration], at rest at
    both ends (degree-9 blend); before t0 at a, after the end at b."""

    def __init__(self, a, b, t0, duration, yaw=0.0):
        self.a, self.d = tuple(a), tuple(bi - ai for ai, bi in zip(a, b))
        self.t0, self.T, self.yaw = t0, duration, yaw
        rest = (0.0,) * 14
        self._before = tuple(a) + (yaw,) + rest
        self._after = tuple(b) + (yaw,) + rest

    def at(self, t):
        s = (t - self.t0) / self.T
        if s <= 0.0:
            return self._before
        if s >= 1.0:
            return self._after
        h0, h1, h2, h3, h4 = _blend(_H, s, 1.0, self.T)
        (ax, ay, az), (dx, dy, dz) = self.a, self.d
        return (ax + dx * h0, ay + dy * h0, az + dz * h0, self.yaw,
                dx * h1, dy * h1, dz * h1, 0.0,
                dx * h2, dy * h2, dz * h2, 0.0,
                dx * h3, dy * h3, dz * h3,
                dx * h4, dy * h4, dz * h4)


class Helix:
    """Circle (climb_rate = 0) or cylindrical spiral, entered at (x0, y0,
    altitude0) along +X at rest at t0, centre at (x0, y0 + radius); speed
    and climb rate blended from 0 over ramp_time (module docstring).

    With arc length s(t) and theta = s / R, the horizontal position is
    P = c - i R exp(i theta) (complex x + i y) and
    P'    = s' E,                       E = exp(i theta)
    P''   = (s'' + i s'^2 / R) E
    P'''  = (s''' - s'^3/R^2 + i 3 s' s''/R) E
    P'''' = (s'''' - 6 s'^2 s''/R^2 + i (3 s''^2/R + 4 s' s'''/R - s'^4/R^3)) E
    """

    def __init__(self, x0, y0, altitude0, radius, speed, climb_rate, ramp_time, t0=0.0, yaw=0.0):
        self.cx, self.cy, self.a0 = x0, y0 + radius, altitude0
        self.R, self.V, self.W, self.T, self.t0, self.yaw = radius, speed, climb_rate, ramp_time, t0, yaw

    def at(self, t):
        tau = t - self.t0
        T = self.T
        if tau <= 0.0:
            u0 = u1 = u2 = u3 = u4 = 0.0
        elif tau < T:
            s = tau / T
            G = _G
            u0 = T * _horner(G[0], s)
            u1 = _horner(G[1], s)
            u2 = _horner(G[2], s) / T
            u3 = _horner(G[3], s) / (T * T)
            u4 = _horner(G[4], s) / (T * T * T)
        else:
            u0, u1, u2, u3, u4 = tau - 0.5 * T, 1.0, 0.0, 0.0, 0.0
        R, V, W = self.R, self.V, self.W
        s0, s1, s2, s3, s4 = V * u0, V * u1, V * u2, V * u3, V * u4
        th = s0 / R
        c, sn = math.cos(th), math.sin(th)
        ir = 1.0 / R
        # (re, im) coefficients of E for each derivative order
        r2, i2 = s2, s1 * s1 * ir
        r3, i3 = s3 - s1 ** 3 * ir * ir, 3.0 * s1 * s2 * ir
        r4 = s4 - 6.0 * s1 * s1 * s2 * ir * ir
        i4 = (3.0 * s2 * s2 + 4.0 * s1 * s3) * ir - s1 ** 4 * ir ** 3
        return (self.cx + R * sn, self.cy - R * c, -(self.a0 + W * u0), self.yaw,
                s1 * c, s1 * sn, -W * u1, 0.0,
                r2 * c - i2 * sn, r2 * sn + i2 * c, -W * u2, 0.0,
                r3 * c - i3 * sn, r3 * sn + i3 * c, -W * u3,
                r4 * c - i4 * sn, r4 * sn + i4 * c, -W * u4)


class Mission:
    """The flight-test mission: take-off, hold, descent, circle (module docstring)."""

    def __init__(self, takeoff, descent, circle):
        self.takeoff, self.descent, self.circle = takeoff, descent, circle
        self.t_descent, self.t_circle = descent.t0, circle.t0

    def at(self, t):
        if t < self.t_descent:
            return self.takeoff.at(t)
        if t < self.t_circle:
            return self.descent.at(t)
        return self.circle.at(t)


def make_trajectory(params: dict | None = None):
    """The trajectory selected by ``params['trajectory']``; ValueError naming
    the parameter and value on bad input."""
    p = merged(PARAMETERS, params, "trajectory")
    code = p["trajectory"]
    if code not in TRAJECTORY_CODES:
        raise ValueError(f"trajectory = {code!r}: unknown trajectory code; use "
                         + ", ".join(f"{k} = {v}" for k, v in TRAJECTORY_CODES.items()))
    kind = TRAJECTORY_CODES[int(code)]
    yaw = checked(p, "yaw")
    x0, y0, a0 = checked(p, "start_x"), checked(p, "start_y"), checked(p, "start_altitude")
    ramp = checked(p, "speed_ramp_time", positive=True)
    if kind == "hover":
        goal = (checked(p, "hover_x"), checked(p, "hover_y"), -checked(p, "hover_altitude"))
        d = checked(p, "hover_transition_time", nonneg=True)
        if d == 0.0:
            return RestToRest(goal, goal, 0.0, 1.0, yaw)
        return RestToRest((x0, y0, -a0), goal, 0.0, d, yaw)
    if kind == "spiral":
        return Helix(x0, y0, a0, checked(p, "spiral_radius", positive=True),
                     checked(p, "spiral_speed", positive=True), checked(p, "spiral_climb_rate"),
                     ramp, 0.0, yaw)
    circle = (checked(p, "circle_radius", positive=True), checked(p, "circle_speed", positive=True))
    a_c = checked(p, "circle_altitude")
    if kind == "circle":
        return Helix(x0, y0, a_c, *circle, 0.0, ramp, 0.0, yaw)
    a_t = checked(p, "mission_takeoff_altitude")
    t_t = checked(p, "mission_takeoff_time", positive=True)
    t_d = checked(p, "mission_descent_start")
    d_d = checked(p, "mission_descent_time", positive=True)
    if t_d < t_t:
        raise ValueError(f"mission_descent_start = {t_d!r}: must be >= mission_takeoff_time = {t_t!r}")
    takeoff = RestToRest((x0, y0, -a0), (x0, y0, -a_t), 0.0, t_t, yaw)
    descent = RestToRest((x0, y0, -a_t), (x0, y0, -a_c), t_d, d_d, yaw)
    return Mission(takeoff, descent, Helix(x0, y0, a_c, *circle, 0.0, ramp, t_d + d_d, yaw))

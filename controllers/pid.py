"""Cascaded PID autopilot: the baseline of the kind PX4 and ArduPilot ship.

Four cascaded loops, outer to inner (errors are setpoint - measurement):

1. position P with velocity feedforward:
   v_sp = v_ref + Kp_xy (r_ref - r) (X, Y), Kp_z (Z);
2. velocity PID with acceleration feedforward:
   a_sp = a_ref + Kp_v e_v + Ki_v int(e_v) - Kd_v d/dt(v)_filtered,
   e_v = v_sp - v (gains *_vxy for X, Y and *_vz for Z); the derivative acts
   on the measured velocity (no setpoint kick), low-pass filtered with time
   constant tau_d; integrators clamped to +-I_lim_vxy, +-I_lim_vz (anti-windup);
3. thrust and attitude from the desired acceleration by the geometry of
   Example 2 (S9)-(S10) (:func:`controllers.common.attitude_from_acceleration`,
   tilt clipped to max_tilt); the collective thrust is the desired thrust
   vector m_hat (g e3 - a_sp) projected on the measured body thrust axis R e3
   (hover-thrust feedforward m_hat g), floored at 10 % of hover;
4. attitude P to Euler-rate setpoints, yaw with the wrapped error and the
   yaw-rate feedforward: eta_dot_sp = (Kp_att e_phi, Kp_att e_theta,
   psi_dot_ref + Kp_yaw wrap(psi_ref - psi)), mapped to body rates by the
   inverse of (3), omega_sp = Gamma^-1(phi, theta) eta_dot_sp;
5. rate PID to moments, scaled by the believed inertia:
   u_j = I_hat_jj (Kp_rate e_w + Ki_rate int(e_w) - Kd_rate d/dt(w)_filtered)
   (roll/pitch gains *_rate_rp, yaw gains *_rate_yaw), integrators clamped
   to +-I_lim_rate.

The integrators are integrated across [t, t + dt] after the command at t is
computed (forward Euler, exact for the errors held over the step); the
derivative filters are updated at t from the sample before.
"""
from __future__ import annotations

import math

from controllers.common import (ALLOCATION_GAIN, Controller, attitude_from_acceleration, check_allocation,
                                wrap_angle)


def _clamp(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class CascadedPIDController(Controller):
    """Cascaded PID autopilot (PX4/ArduPilot style baseline).

    Position P -> velocity PID -> attitude via the Example 2 geometry
    (S9)-(S10) -> attitude P -> body-rate PID -> moments; collective thrust
    from the desired acceleration with hover-thrust feedforward m_hat g;
    clamped integrators (anti-windup), filtered derivative on measurements.
    """

    NAME = "pid"
    GAINS = (
        ("Kp_xy", "1/s", "position P gain, X and Y: v_sp = v_ref + Kp_xy (r_ref - r)"),
        ("Kp_z", "1/s", "position P gain, Z"),
        ("Kp_vxy", "1/s", "velocity P gain, X and Y (to acceleration)"),
        ("Ki_vxy", "1/s2", "velocity I gain, X and Y"),
        ("Kd_vxy", "1", "velocity D gain, X and Y (on the filtered measured acceleration)"),
        ("Kp_vz", "1/s", "velocity P gain, Z"),
        ("Ki_vz", "1/s2", "velocity I gain, Z"),
        ("Kd_vz", "1", "velocity D gain, Z"),
        ("I_lim_vxy", "m/s2", "clamp of the X, Y velocity integrator contribution (anti-windup), >= 0"),
        ("I_lim_vz", "m/s2", "clamp of the Z velocity integrator contribution (anti-windup), >= 0"),
        ("max_tilt", "rad", "limit on |phi_ref| and |theta_ref|, in (0, pi/2)"),
        ("Kp_att", "1/s", "attitude P gain, roll and pitch: Euler-rate setpoint per rad of error"),
        ("Kp_yaw", "1/s", "yaw P gain (wrapped yaw error)"),
        ("Kp_rate_rp", "1/s", "rate P gain, roll and pitch (angular acceleration per rad/s of error)"),
        ("Ki_rate_rp", "1/s2", "rate I gain, roll and pitch"),
        ("Kd_rate_rp", "1", "rate D gain, roll and pitch (on the filtered measured angular acceleration)"),
        ("Kp_rate_yaw", "1/s", "rate P gain, yaw"),
        ("Ki_rate_yaw", "1/s2", "rate I gain, yaw"),
        ("Kd_rate_yaw", "1", "rate D gain, yaw"),
        ("I_lim_rate", "rad/s2", "clamp of the rate integrator contributions (anti-windup), >= 0"),
        ("tau_d", "s", "time constant of the first-order filter on the derivative terms, > 0"),
        ALLOCATION_GAIN,
    )

    PROPORTIONAL = ("Kp_xy", "Kp_z", "Kp_vxy", "Kp_vz", "Kp_att", "Kp_yaw", "Kp_rate_rp", "Kp_rate_yaw")   # > 0
    NONNEGATIVE = ("Ki_vxy", "Kd_vxy", "Ki_vz", "Kd_vz", "Ki_rate_rp", "Kd_rate_rp", "Ki_rate_yaw",
                   "Kd_rate_yaw", "I_lim_vxy", "I_lim_vz", "I_lim_rate")
    GAIN_RANGES = {**{n: (0.0, None) for n in PROPORTIONAL + NONNEGATIVE + ("tau_d",)},
                   "max_tilt": (0.0, 0.5 * math.pi)}

    def validate(self) -> None:
        p = self.p
        for name in self.PROPORTIONAL:
            if p[name] <= 0.0:
                raise ValueError(f"{name} = {p[name]!r}: a proportional gain must be > 0")
        for name in self.NONNEGATIVE:
            if p[name] < 0.0:
                raise ValueError(f"{name} = {p[name]!r}: must be >= 0")
        if p["tau_d"] <= 0.0:
            raise ValueError(f"tau_d = {p['tau_d']!r}: the derivative filter time constant must be > 0")
        if not 0.0 < p["max_tilt"] < 0.5 * math.pi:
            raise ValueError(f"max_tilt = {p['max_tilt']!r}: must lie in (0, pi/2)")
        check_allocation(p)

    def reset(self) -> None:
        p = self.p
        # integrator states (in acceleration units: Ki * int(e), clamped)
        self.iv = [0.0, 0.0, 0.0]
        self.iw = [0.0, 0.0, 0.0]
        # filtered derivatives of the measured velocity and body rates, and previous samples
        self.dv = [0.0, 0.0, 0.0]
        self.dw = [0.0, 0.0, 0.0]
        self._prev = None
        self._prev_dt = 0.0
        self._I = (p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"])
        self._kiv = (p["Ki_vxy"], p["Ki_vxy"], p["Ki_vz"])
        self._limv = (p["I_lim_vxy"], p["I_lim_vxy"], p["I_lim_vz"])
        self._kiw = (p["Ki_rate_rp"], p["Ki_rate_rp"], p["Ki_rate_yaw"])
        self._hover_min = 0.1 * p["mass_hat"] * p["g"]
        self._k = tuple(p[n] for n in (
            "Kp_xy", "Kp_z", "Kp_vxy", "Kd_vxy", "Kp_vz", "Kd_vz", "Kp_att", "Kp_yaw",
            "Kp_rate_rp", "Kd_rate_rp", "Kp_rate_yaw", "Kd_rate_yaw", "I_lim_rate", "tau_d", "max_tilt"))

    def compute(self, t, dt, meas, ref):
        p = self.p
        m, g = p["mass_hat"], p["g"]
        kxy, kz, kpv, kdv, kpvz, kdvz, ka, kyaw, kpr, kdr, kpry, kdry, lim_w, tau_d, max_tilt = self._k
        x, y, z, vx, vy, vz, ph, th, ps, wp, wq, wr = meas[:12]
        xr, yr, zr, psr, vxr, vyr, vzr, psdr, axr, ayr, azr, psddr = ref
        iv, iw, dv, dw = self.iv, self.iw, self.dv, self.dw
        # derivative terms: first-order low-pass of the finite differences of the measurements
        # since the previous sample (taken self._prev_dt earlier)
        prev, pdt = self._prev, self._prev_dt
        if prev is not None and pdt > 0.0:
            a = pdt / (tau_d + pdt)
            ipdt = 1.0 / pdt
            dv[0] += a * ((vx - prev[0]) * ipdt - dv[0])
            dv[1] += a * ((vy - prev[1]) * ipdt - dv[1])
            dv[2] += a * ((vz - prev[2]) * ipdt - dv[2])
            dw[0] += a * ((wp - prev[3]) * ipdt - dw[0])
            dw[1] += a * ((wq - prev[4]) * ipdt - dw[1])
            dw[2] += a * ((wr - prev[5]) * ipdt - dw[2])
        self._prev = (vx, vy, vz, wp, wq, wr)
        self._prev_dt = dt

        # 1. position P + velocity feedforward
        evx = vxr + kxy * (xr - x) - vx
        evy = vyr + kxy * (yr - y) - vy
        evz = vzr + kz * (zr - z) - vz
        # 2. velocity PID + acceleration feedforward (D on the measured velocity)
        ax = axr + kpv * evx + iv[0] - kdv * dv[0]
        ay = ayr + kpv * evy + iv[1] - kdv * dv[1]
        az = azr + kpvz * evz + iv[2] - kdvz * dv[2]
        # 3. attitude from the acceleration (S9)-(S10); thrust projected on the body axis
        phr, thr, _ = attitude_from_acceleration(ax, ay, az, psr, m, g, max_tilt)
        cph, sph, cth, sth = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th)
        cps, sps = math.cos(ps), math.sin(ps)
        # R e3 (body z axis in the inertial frame); thrust vector m (g e3 - a) = u1 R e3
        u1 = m * (-ax * (cps * sth * cph + sps * sph) - ay * (sps * sth * cph - cps * sph)
                  + (g - az) * cth * cph)
        if u1 < self._hover_min:
            u1 = self._hover_min
        # 4. attitude P -> Euler-rate setpoints -> body rates (inverse of (3))
        phd = ka * (phr - ph)
        thd = ka * (thr - th)
        psd = psdr + kyaw * wrap_angle(psr - ps)
        ewp = phd - sth * psd - wp
        ewq = cph * thd + sph * cth * psd - wq
        ewr = -sph * thd + cph * cth * psd - wr
        # 5. rate PID -> moments (scaled by the believed inertia)
        Ixx, Iyy, Izz = self._I
        u2 = Ixx * (kpr * ewp + iw[0] - kdr * dw[0])
        u3 = Iyy * (kpr * ewq + iw[1] - kdr * dw[1])
        u4 = Izz * (kpry * ewr + iw[2] - kdry * dw[2] + psddr)

        # integrate the integrators across [t, t + dt] (clamped: anti-windup)
        kiv, limv, kiw = self._kiv, self._limv, self._kiw
        iv[0] = _clamp(iv[0] + kiv[0] * evx * dt, limv[0])
        iv[1] = _clamp(iv[1] + kiv[1] * evy * dt, limv[1])
        iv[2] = _clamp(iv[2] + kiv[2] * evz * dt, limv[2])
        iw[0] = _clamp(iw[0] + kiw[0] * ewp * dt, lim_w)
        iw[1] = _clamp(iw[1] + kiw[1] * ewq * dt, lim_w)
        iw[2] = _clamp(iw[2] + kiw[2] * ewr * dt, lim_w)
        return u1, u2, u3, u4, phr, thr

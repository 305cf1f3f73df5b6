"""Sliding mode control (SMC) autopilot: equations (13)-(23), Examples 3 and 4.

Both loops are instances of the plant (13)-(14),

    x1' = f1(t, x1, x2),   x2' = f2(t, x1, x2) + G(x1, x2) E(t, x1, x2) u + delta,

with the linear sliding manifold sigma = x2 - alpha(x1), alpha(x1) = -K x1
(K diagonal, positive), written on the *tracking errors* e = x - x_ref so that
a time-varying reference is tracked: sigma = e_dot + K e.  The control (23) is

    u = u_eq + E^-1 gamma,
    u_eq = -E^-1 G_hat^-1 [f2 - d alpha/d x1 f1 - x2_ref']            (18)
    gamma_i = -sw(sigma_i) beta_i,  beta_i = c_i + rho_i / (1 - k_i)    (20), (21)

where ``sw`` is sign (``switching`` = sign (0), the classical law (20) that chatters,
Figure 5) or the boundary layer sat(sigma_i / boundary_width) (``switching``
= boundary_layer (1)).  beta_i is taken equal to the lower bound of (21) (the weakest
admissible switching action), with c_i = G_hat_i^-1 c (c_i = m_hat c for the
force channels, I_hat_jj c for the moments): c is the reaching acceleration
|sigma_i'| >= c (1 - k_i) G_i / G_hat_i off the manifold, and (21) holds with
the single constant min_i c_i > 0 of the paper.  rho_i bounds |[G^-1 Delta]_i| in (22): with a
relative mass error |m - m_hat| <= rho_mass m_hat and relative inertia error
|I_jj - I_hat_jj| <= rho_inertia I_hat_jj, (19) gives
|[G^-1 Delta]_i| <= rho_rel |G_hat^-1 [f2 - d alpha f1 - x2_ref']_i| + d_i,
with d_i a constant bound on the unmodelled force/moment delta: a rotor
thrust error of at most ``d_rotor`` (a weakened propeller) gives d_1 =
d_rotor, d_2 = d_3 = l_hat d_rotor, d_4 = c_T_hat d_rotor (mixer (6)); this
generalises the
paper's rho_i = m_hat/4 ||K|| ||x2|| of Example 3 (rho_mass = 1/4, x_ref'' = 0)
and the "omitted for brevity" rho_i of Example 4.

Outer loop (Example 3, horizontal position): x1 = (X, Y) - ref, x2 = their
rates, G = m^-1 1_2, f2 = 0, delta = 0, k_ux, k_uy (the paper: k_i = 0).  The
loop produces the horizontal force E u = m_hat (a_ref - K e_dot) + gamma;
instead of inverting the small-angle E of (S4) (whose matrix is the transpose
of the one implied by (S6)-(S10), see controllers/README.md), the force is
turned into (phi_ref, theta_ref) through the exact geometry (S9)-(S10) of
Example 2 (:func:`controllers.common.attitude_from_acceleration`), which
coincides with E^-1 of (S11) to first order in the angles and stays valid for
large tilts.

Inner loop (Example 4, altitude and attitude): x1 = (Z, phi, theta, psi) -
refs, x2 = (Z_dot, p, q, r) - refs (the paper's small-angle kinematics
(phi, theta, psi)' = omega, "Facts on Angular Position and Velocity"),
u = (u1, u2, u3, u4), G = diag(m^-1, I^-1), and in the project's frames (thrust
along body -z) Z'' = g - cos(phi) cos(theta) u1 / m, so E = diag(-cos phi cos
theta, 1, 1, 1) (the paper's E = 1_4 with its z-up thrust sign and small
angles).  f2 = (g, -I^-1 (omega x I omega + omega x h)) with the rotor angular
momentum h = I_P sum s_i Omega_i e3 from the measured rotor speeds (the
inertial counter-torque I_P sum s_i Omega_i' is not measured: it is in
delta).  Reference rates: Z_dot_ref, psi_dot_ref from the reference; p_ref,
q_ref = phi_ref', theta_ref' (``ref_rates`` = true): the time derivative of the outer
loop's F / m_hat (reference jerk by backward difference, the vehicle's horizontal
acceleration from the measured attitude, beta_x, beta_y held, the boundary layer's
slope inside the layer), through the chain rule of (S9)-(S10); ``ref_rates`` = false
takes them as 0 (as in Example 4, where phi_ref = theta_ref = 0); omega_ref' is 0.
Yaw errors are wrapped.
"""
from __future__ import annotations

import math

from controllers.common import (ALLOCATION_GAIN, Controller, ReferenceJerk, attitude_from_acceleration, check_allocation,
                                attitude_rates_from_acceleration, horizontal_acceleration_estimate, wrap_angle)

from modelkit.schema import Codes


class Switching(Codes):
    """The switching function of (20): sign (the classical law, Figure 5) or the boundary layer
    sat(sigma / width)."""
    sign = 0
    boundary_layer = 1


def sign(s: float) -> float:
    """The signum function of (20) (sign(0) = 0)."""
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


def sat(s: float) -> float:
    """Saturation: the boundary-layer approximation of sign (sat(s) = s on [-1, 1])."""
    return 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)


def beta(c: float, rho: float, k: float) -> float:
    """Switching gain (21) at its lower bound: beta = c + rho / (1 - k)."""
    return c + rho / (1.0 - k)


class SlidingModeController(Controller):
    """Sliding mode control autopilot, equations (13)-(23) of the paper.

    Outer loop as in Example 3 (sliding mode on the horizontal position
    errors, force turned into phi_ref, theta_ref by the geometry (S9)-(S10) of
    Example 2), inner loop as in Example 4 (sliding mode on altitude, roll,
    pitch and yaw).  Linear manifolds sigma = e_dot + K e on the tracking
    errors, equivalent control (18) from the believed mass and inertia with
    the reference acceleration feedforward, switching term (20) with beta_i of
    (21)-(22); switching = sign (classical) or boundary_layer
    sat(sigma / boundary_width).
    """

    NAME = "smc"
    GAINS = (
        ("switching", "1", "switching function of (20): sign (0, classical SMC) or boundary_layer (1, sat(sigma/width))",
         Switching.boundary_layer),
        ("boundary_width", "m/s", "boundary-layer width for the translational manifolds sigma_x, sigma_y, sigma_z (> 0)"),
        ("boundary_width_att", "rad/s", "boundary-layer width for the attitude manifolds sigma_phi, sigma_theta, sigma_psi (> 0)"),
        ("c", "1", "c > 0 of (21) as a reaching acceleration: beta_i >= G_hat_i^-1 c + rho_i/(1-k_i), "
               "c in m/s2 for x, y, z and rad/s2 for phi, theta, psi"),
        ("K_x", "1/s", "sliding manifold slope of X: sigma_x = e_vx + K_x e_x (Example 3, K_x1 diagonal)"),
        ("K_y", "1/s", "sliding manifold slope of Y (Example 3)"),
        ("K_z", "1/s", "sliding manifold slope of Z: sigma_z = e_vz + K_z e_z (Example 4, K_x diagonal)"),
        ("K_phi", "1/s", "sliding manifold slope of roll: sigma_phi = p + K_phi (phi - phi_ref)"),
        ("K_theta", "1/s", "sliding manifold slope of pitch: sigma_theta = q + K_theta (theta - theta_ref)"),
        ("K_psi", "1/s", "sliding manifold slope of yaw: sigma_psi = (r - psi_dot_ref) + K_psi wrap(psi - psi_ref)"),
        ("k_ux", "1", "k_i of (21)-(22) for the outer-loop X channel, in [0, 1)"),
        ("k_uy", "1", "k_i of (21)-(22) for the outer-loop Y channel, in [0, 1)"),
        ("k_u1", "1", "k_i of (21)-(22) for u1 (altitude), in [0, 1)"),
        ("k_u2", "1", "k_i of (21)-(22) for u2 (roll), in [0, 1)"),
        ("k_u3", "1", "k_i of (21)-(22) for u3 (pitch), in [0, 1)"),
        ("k_u4", "1", "k_i of (21)-(22) for u4 (yaw), in [0, 1)"),
        ("rho_mass", "1", "bound on the relative mass error |m - m_hat| / m_hat used in rho_i (22), >= 0"),
        ("rho_inertia", "1", "bound on the relative inertia error |I - I_hat| / I_hat used in rho_i (22), >= 0"),
        ("d_rotor", "N", "bound on the unmodelled thrust error of a rotor in rho_1..rho_4 (22) "
                         "(d_rotor, l_hat d_rotor, l_hat d_rotor, c_T_hat d_rotor), >= 0"),
        ("max_tilt", "rad", "limit on |phi_ref| and |theta_ref| from the outer loop, in (0, pi/2)"),
        ("min_tilt_cos", "1", "lower clamp of cos(phi) cos(theta) in E_11 (keeps E invertible), in (0, 1]"),
        ("ref_rates", "1", "true: p_ref, q_ref = phi_ref', theta_ref' from the outer loop's derivative "
                           "(controllers/README.md); false: taken as 0 (Example 4)", False),
        ALLOCATION_GAIN,
    )

    POSITIVE = ("boundary_width", "boundary_width_att", "c", "K_x", "K_y", "K_z", "K_phi", "K_theta", "K_psi")
    FRACTIONS = ("k_ux", "k_uy", "k_u1", "k_u2", "k_u3", "k_u4")   # in [0, 1)
    BOUNDS = ("rho_mass", "rho_inertia", "d_rotor")                # >= 0
    GAIN_RANGES = {**{n: (0.0, None) for n in POSITIVE + BOUNDS}, **{n: (0.0, 1.0) for n in FRACTIONS},
                   "max_tilt": (0.0, 0.5 * math.pi), "min_tilt_cos": (0.0, 1.0)}

    def validate(self) -> None:
        p = self.p
        if p["switching"] not in (0, 1):   # an Enumeration: an FMU's setInteger may give any integer
            raise ValueError(f"switching = {p['switching']!r}: must be 0 (sign) or 1 (boundary layer)")
        for name in ("boundary_width", "boundary_width_att"):
            if p[name] <= 0.0:
                raise ValueError(f"{name} = {p[name]!r}: the boundary layer width must be > 0")
        if p["c"] <= 0.0:
            raise ValueError(f"c = {p['c']!r}: (21) needs c > 0")
        for name in ("K_x", "K_y", "K_z", "K_phi", "K_theta", "K_psi"):
            if p[name] <= 0.0:
                raise ValueError(f"{name} = {p[name]!r}: the manifold slope must be > 0 "
                                 "(alpha(x1) = -K x1 must stabilise (13), (15)-(16))")
        for name in self.FRACTIONS:
            if not 0.0 <= p[name] < 1.0:
                raise ValueError(f"{name} = {p[name]!r}: (21)-(22) need k_i in [0, 1)")
        for name in self.BOUNDS:
            if p[name] < 0.0:
                raise ValueError(f"{name} = {p[name]!r}: an uncertainty bound must be >= 0")
        if not 0.0 < p["max_tilt"] < 0.5 * math.pi:
            raise ValueError(f"max_tilt = {p['max_tilt']!r}: must lie in (0, pi/2)")
        if not 0.0 < p["min_tilt_cos"] <= 1.0:
            raise ValueError(f"min_tilt_cos = {p['min_tilt_cos']!r}: must lie in (0, 1]")
        check_allocation(p)

    def reset(self) -> None:
        # precomputed constants of the per-step law (no allocation per step)
        p = self.p
        self._sw = sign if p["switching"] == Switching.sign else sat
        self._inv_bw = 1.0 if p["switching"] == Switching.sign else 1.0 / p["boundary_width"]
        self._inv_bwa = 1.0 if p["switching"] == Switching.sign else 1.0 / p["boundary_width_att"]
        self._gains = (p["K_x"], p["K_y"], p["K_z"], p["K_phi"], p["K_theta"], p["K_psi"])
        # 1 / (1 - k_i) of (21)
        self._ik = tuple(1.0 / (1.0 - p[n]) for n in ("k_ux", "k_uy", "k_u1", "k_u2", "k_u3", "k_u4"))
        self._m, self._g = p["mass_hat"], p["g"]
        self._I = (p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"])
        # c_i = G_hat_i^-1 c (21); d_i of (22) from the rotor thrust error bound (mixer (6))
        m, I = p["mass_hat"], (p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"])
        self._c = (m * p["c"], I[0] * p["c"], I[1] * p["c"], I[2] * p["c"])
        d = p["d_rotor"]
        self._d = (d, p["arm_length_hat"] * d, p["c_T_hat"] * d)
        self._IP = p["I_P_hat"]  # h = I_P sum s_i Omega_i, s = SPIN_SIGNS = (+1, -1, +1, -1)
        self.last_sigma = (0.0,) * 6
        self.last_beta = (0.0,) * 6
        self._ref_rates = p["ref_rates"]
        self._jerk = ReferenceJerk()

    def compute(self, t, dt, meas, ref):
        p = self.p
        rm, ri = p["rho_mass"], p["rho_inertia"]
        cm, cx, cy, cz = self._c
        d1, d23, d4 = self._d
        Kx, Ky, Kz, Kph, Kth, Kps = self._gains
        ikx, iky, ik1, ik2, ik3, ik4 = self._ik
        m, g = self._m, self._g
        Ixx, Iyy, Izz = self._I
        sw, ibw, iba = self._sw, self._inv_bw, self._inv_bwa
        x, y, z, vx, vy, vz, ph, th, ps, wp, wq, wr, O1, O2, O3, O4 = meas
        xr, yr, zr, psr, vxr, vyr, vzr, psdr, axr, ayr, azr, psddr = ref

        # ---- outer loop, Example 3: sigma = e_dot + K e, E u = m_hat (a_ref - K e_dot) + gamma
        evx, evy = vx - vxr, vy - vyr
        sx = evx + Kx * (x - xr)
        sy = evy + Ky * (y - yr)
        anx = axr - Kx * evx          # -(f2 - d alpha/dx1 f1 - x_ref'') with f2 = 0
        any_ = ayr - Ky * evy
        bx = cm + rm * m * abs(anx) * ikx      # (21) with rho = rho_mass m_hat |.| (22)
        by = cm + rm * m * abs(any_) * iky
        fx = m * anx - bx * sw(sx * ibw)      # (18) + (20): desired horizontal force
        fy = m * any_ - by * sw(sy * ibw)
        phr, thr, _ = attitude_from_acceleration(fx / m, fy / m, azr, psr, m, g, p["max_tilt"])
        if self._ref_rates:
            # phi_ref', theta_ref': derivative of the desired acceleration F/m_hat (beta held; the
            # boundary layer's slope inside the layer, 0 for sign), chain rule through (S9)-(S10)
            jx, jy, jz = self._jerk(t, ref)
            ahx, ahy = horizontal_acceleration_estimate(ph, th, ps, azr, g)
            dsx, dsy = ahx - axr + Kx * evx, ahy - ayr + Ky * evy
            dax = jx - Kx * (ahx - axr)
            day = jy - Ky * (ahy - ayr)
            if sw is sat:
                if abs(sx * ibw) < 1.0:
                    dax -= bx / m * ibw * dsx
                if abs(sy * ibw) < 1.0:
                    day -= by / m * ibw * dsy
            dphr, dthr = attitude_rates_from_acceleration(fx / m, fy / m, azr, psr, dax, day, jz, psdr, g,
                                                          p["max_tilt"])
        else:
            dphr = dthr = 0.0

        # ---- inner loop, Example 4
        # altitude: Z'' = g + m^-1 E_11 u1, E_11 = -cos(phi) cos(theta)
        cc = math.cos(ph) * math.cos(th)
        if cc < p["min_tilt_cos"]:
            cc = p["min_tilt_cos"]
        evz = vz - vzr
        sz = evz + Kz * (z - zr)
        anz = g - azr + Kz * evz               # f2_1 - d alpha/dx1 f1 - z_ref''
        b1 = cm + (rm * m * abs(anz) + d1) * ik1
        u1 = (m * anz + b1 * sw(sz * ibw)) / cc  # (23): -E^-1 G_hat^-1 [.] + E^-1 gamma

        # attitude: omega' = I^-1 (u - omega x I omega - omega x h) + delta
        h = self._IP * (O1 - O2 + O3 - O4)     # sum s_i Omega_i, s = SPIN_SIGNS
        er = wr - psdr
        ep, eq = wp - dphr, wq - dthr           # e_omega: p_ref, q_ref = phi_ref', theta_ref' (small angles)
        sph = ep + Kph * (ph - phr)
        sth = eq + Kth * (th - thr)
        sps = er + Kps * wrap_angle(ps - psr)
        # u_eq (18): omega x I_hat omega + omega x h - I_hat (K e_omega - omega_ref')
        n2 = (Izz - Iyy) * wq * wr + wq * h - Ixx * Kph * ep
        n3 = (Ixx - Izz) * wp * wr - wp * h - Iyy * Kth * eq
        n4 = (Iyy - Ixx) * wp * wq + Izz * (psddr - Kps * er)
        b2 = cx + (ri * abs(n2) + d23) * ik2
        b3 = cy + (ri * abs(n3) + d23) * ik3
        b4 = cz + (ri * abs(n4) + d4) * ik4
        u2 = n2 - b2 * sw(sph * iba)
        u3 = n3 - b3 * sw(sth * iba)
        u4 = n4 - b4 * sw(sps * iba)
        self.last_sigma = (sx, sy, sz, sph, sth, sps)
        self.last_beta = (bx, by, b1, b2, b3, b4)
        return u1, u2, u3, u4, phr, thr

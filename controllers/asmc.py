"""Adaptive sliding mode control (ASMC): (36)-(43), outer loop of Example 2.

Inner loop on q_3..q_6 = (z, phi, theta, psi) (indices i = 1..4 below):

* regressor (37): Phi = [z', Ob phi', Ob theta', theta' psi', phi' psi', phi' theta',
  phi'^2, theta'^2, psi'^2], Ob = Omega_bar_P = Omega1_m - Omega2_m + Omega3_m - Omega4_m
  from the MEASURED rotor speeds; (phi', theta', psi') = Gamma(phi, theta) omega (3)
  (the paper's small-angle assumption sets them equal to omega; (3) is exact and cheap).
* sliding surface (38)-(39): e = q - q_ref (yaw error wrapped), eta = q_ref' - K e,
  sigma = q' - eta = e' + K e, K = diag(K_z, K_phi, K_theta, K_psi) > 0.
  (39) is printed "q_ref' - K q - q_ref"; the bracket belongs around q - q_ref.
  q_ref' = (vz_ref, phi_ref', theta_ref', psi_dot_ref) (deviation 8; 0 for roll and pitch
  with ref_rates = 0), q_ref'' = (az_ref, 0, 0, psi_ddot_ref).
  eta' = q_ref'' - K e'.
* control law (40): a = Pi_1 w + Pi_2 Phi (+ d, deviation 3), w = eta' - K sigma, with the weight
  in the regressor (``weight_regressor`` = 1, the default, deviation 9): w_1 = eta'_1 - K_z sigma_1 - g
  and u1 = a_1 / (cos phi cos theta); (u2, u3, u4) = (a_2, a_3, a_4).  Only with
  ``weight_regressor`` = 0 is the weight fed forward instead: u1 = (mass_hat g + a_1) / (cos phi cos theta).
  In the project's frames r_z'' = g - cos(phi) cos(theta) u1 / m, so G_31 < 0:
  M_11 = sign(G_31) = -1 (the paper's M_11 = 1 is its z-up thrust sign) and the
  ideal Pi_1 is diag(-m, I_x, I_y, I_z) either way (deviation 2).
* adaptive laws (41)-(42), with M = diag(sign G_31, sign G_42, sign G_53, sign G_64):
      Pi_1,ij' = -M_ii Gamma_eta,ij sigma_i (eta' - K sigma)_j        (41)
      Pi_2,ij' = -M_ii Gamma_Theta,ij sigma_i Phi_j                   (42)
  Gamma_eta symmetric positive definite (16 flat parameters Gamma_eta_ij),
  Gamma_Theta with the pattern (43) (gamma_1..gamma_9 at the printed positions).
  As printed, (41)-(42) contain no sigma (Pi_1' = -M Gamma_eta o (e_4 (x) eta')),
  so they would not be driven by the tracking error at all, and (42) carries the
  opposite sign of (41); the laws above are the ones for which the Lyapunov
  function 1/2 sigma^T M G^-1 sigma + sum Pi~_ij^2 / (2 Gamma_ij) decreases
  (the factor multiplying Pi_1 in (40) is eta' - K sigma).  Entries whose
  Gamma is zero keep their initial value.
* Pi_1(t0) = diag(-mass_hat, Ixx_hat, Iyy_hat, Izz_hat) if init_beliefs = 1 (the
  paper: Pi_1(t0) = 0, init_beliefs = 0); Pi_2(t0) = 0.

Deviations / safeguards (off = the paper's law, all parameters), numbered as in controllers/README.md
("ASMC", **Deviations**), the one list:

1. sigma in (41)-(42), sign of (42) (above).
2. M_11 = -1 (above); with ``weight_regressor`` = 0 the weight fed forward with mass_hat.
3. constant regressor: d_i' = -M_ii gamma_0_<c> sigma_i, a_i += d_i: the
   regressor (37) has no constant, so a mass error (and the payload drop, and a
   weak rotor) leaves a steady error; gamma_0_<c> = 0 is the paper's law.
4. init_beliefs (above).
5. leakage: -sigma_mod (Pi - Pi(t0)) in (41)-(42) (0 = off).
6. (39) printed "q_ref' - K q - q_ref", read as q_ref' - K (q - q_ref) (above).
7. projection (``projection`` = 1, controllers/adaptation.py): every adapted entry
   theta' = Proj(theta, raw law) stays in an interval from physical bounds:
   Pi_1,11 in [-mass_factor mass_hat, -mass_hat / mass_factor], Pi_1,jj in
   [I_hat / inertia_factor, inertia_factor I_hat], |Pi_1,ij| <= Pi_1_cross_max (i != j),
   |Pi_2,1j| <= Pi_2_max_z, |Pi_2,ij| <= Pi_2_max_att (i > 1), |d_1| <= d_max_z,
   |d_i| <= d_max_att (i > 1).  Inside the intervals shrunk by 1/sqrt(1 + proj_eps) the
   law is the raw one.  Without it the regressor (eta' - K sigma) of (41), which holds
   -K sigma, drives the diagonal of Pi_1 one way on every transient and noise sample
   (controllers/README.md).
8. reference rates (``ref_rates`` = 1): q_ref' = (vz_ref, phi_ref', theta_ref', psi_dot_ref)
   with phi_ref', theta_ref' the derivative of the outer loop (controllers/outer_example2.py);
   q_ref'' keeps 0 for roll and pitch.
9. weight in the regressor (``weight_regressor`` = 1): the first entry of the regressor of Pi_1 is
   eta'_1 - K_z sigma_1 - g and u1 = a_1 / (cos phi cos theta), no mass_hat g fed forward; the
   ideal Pi_1,11 is still -m.  (41) keeps its form on the augmented regressor, so its update gains
   a term: Pi_1,11' = Gamma_eta_11 sigma_1 (w_1 - g) holds -Gamma_eta_11 g sigma_1, an integral of
   sigma_1 = e_z' + K_z e_z, i.e. integral action on the altitude error (the role d_1 has with the weight fed forward).
   With the weight fed forward (0) the mass error is absorbed by d_1 and Pi_1,11 only sees
   eta'_1 - K_z sigma_1, which in hover is noise times gain: its -K_z sigma_1 part makes
   Pi_1,11' = -Gamma K_z sigma_1^2 + ... on average, a drift to the bound of the projection
   (controllers/README.md).  With g in the regressor the weight identifies the mass: g sigma_1 has
   zero mean under zero-mean noise and outweighs that bias, so Pi_1,11 settles at -m (before and
   after the payload drop).
10. allocation (``allocation`` = 1): prioritised when the rotors saturate (controllers/common.py).

Integration: the command at t uses the states at t; then (41)-(42) (and d) are
advanced across [t, t + dt] by one classical RK4 step with the measurement held
(zero-order hold, like the plant's input), :func:`controllers.adaptation.rk4_proj`.
With sigma_mod = 0 and every stage inside the projection's untouched interval the
right-hand side is constant over the step and RK4 equals the Euler step exactly.  The
per-step path is plain floats; the active entries (nonzero gains) are listed
once at initialisation.
"""
from __future__ import annotations

import math

from controllers.adaptation import check_bound_parameters, interval, rk4_proj
from controllers.common import ALLOCATION_GAIN, Controller, ReferenceJerk, check_allocation, wrap_angle
from controllers.outer_example2 import OUTER_GAINS, outer_loop, validate_outer

CHANNELS = ("z", "phi", "theta", "psi")

# (43): positions (row, column), 0-based, of gamma_1..gamma_9 in Gamma_Theta (4 x 9)
GAMMA_THETA_PATTERN = ((0, 0), (1, 2), (1, 3), (1, 6), (2, 1), (2, 4), (2, 7), (3, 5), (3, 8))


def regressor(zd, phd, thd, psd, om_bar):
    """Phi of (37) (9 entries)."""
    return (zd, om_bar * phd, om_bar * thd, thd * psd, phd * psd, phd * thd, phd * phd, thd * thd, psd * psd)


def cholesky_pivot(G):
    """(j, d) of the first Cholesky pivot d <= 0 of the symmetric G (list of lists), None if G is
    positive definite (every pivot > 0).  Plain floats, the C twin's operations (no numpy)."""
    n = len(G)
    L = [[0.0] * n for _ in range(n)]
    for j in range(n):
        d = G[j][j]
        for k in range(j):
            d -= L[j][k] * L[j][k]
        if not d > 0.0:
            return j, d
        L[j][j] = math.sqrt(d)
        for i in range(j + 1, n):
            acc = G[i][j]
            for k in range(j):
                acc -= L[i][k] * L[j][k]
            L[i][j] = acc / L[j][j]
    return None


def gamma_theta(gammas):
    """Gamma_Theta of (43) as a 4 x 9 list of lists."""
    G = [[0.0] * 9 for _ in range(4)]
    for g, (i, j) in zip(gammas, GAMMA_THETA_PATTERN):
        G[i][j] = g
    return G


class ASMCController(Controller):
    """Adaptive sliding mode control (36)-(43) on (z, phi, theta, psi), regressor (37)
    with the measured Omega_bar_P, outer loop of Example 2 (S6)-(S10). Gains: K of (39),
    Gamma_eta (41) as 16 flat entries Gamma_eta_ij, Gamma_Theta (43) as gamma_1..gamma_9."""

    NAME = "asmc"
    GAINS = (tuple((f"K_{c}", "1/s", f"(39) K diagonal entry of channel {c}; > 0") for c in CHANNELS)
             + tuple((f"Gamma_eta_{i}{j}", "1", f"(41) Gamma_eta entry ({i}, {j}); symmetric positive definite")
                     for i in range(1, 5) for j in range(1, 5))
             + tuple((f"gamma_{k}", "1", f"(43) Gamma_Theta entry gamma_{k} at row {r + 1}, column {c + 1}; > 0")
                     for k, (r, c) in enumerate(GAMMA_THETA_PATTERN, start=1))
             + tuple((f"gamma_0_{c}", "1", f"constant-regressor gain of channel {c} (deviation 3); 0 = paper")
                     for c in CHANNELS)
             + (("sigma_mod", "1/s", "leakage -sigma_mod (Pi - Pi(t0)) in (41)-(42); 0 = the paper's law"),
                ("init_beliefs", "1", "true: Pi_1(t0) = diag(-mass_hat, Ixx_hat, Iyy_hat, Izz_hat); "
                                      "false: Pi_1(t0) = 0", False),
                ("weight_regressor", "1", "true: the weight in the regressor of Pi_1: its first entry eta'_1 - K_z sigma_1 - g, "
                                          "no mass_hat g fed forward, so Pi_1,11 estimates the mass from the weight "
                                          "(deviation 9, controllers/README.md); false: mass_hat g fed forward (deviation 2)",
                 False),
                ("projection", "1", "true: smooth projection keeps every adapted entry in its interval (deviation 7); "
                                    "false: unbounded, the paper's laws", False),
                ("proj_eps", "1", "projection boundary layer: the law is untouched inside each interval shrunk by "
                                  "1/sqrt(1 + proj_eps); > 0"),
                ("mass_factor", "1", "Pi_1,11 (= -mass) kept in [-mass_factor mass_hat, -mass_hat/mass_factor]; > 1"),
                ("inertia_factor", "1", "Pi_1,jj (= inertia) kept in [I_hat/inertia_factor, inertia_factor I_hat]; > 1"),
                ("Pi_1_cross_max", "1", "bound on |Pi_1,ij|, i != j (SI unit of the entry); > 0"),
                ("Pi_2_max_z", "N.s/m", "bound on |Pi_2,1j| (altitude row, ideal: drag coefficient); > 0"),
                ("Pi_2_max_att", "kg.m2", "bound on |Pi_2,ij|, i > 1 (attitude rows: inertia differences, I_P); > 0"),
                ("d_max_z", "N", "bound on |d_1| (constant force: mass error and rotor loss); > 0"),
                ("d_max_att", "N.m", "bound on |d_i|, i > 1 (constant moments: rotor loss, offsets); > 0"))
             + OUTER_GAINS + (ALLOCATION_GAIN,))
    ADAPTED = (("Pi1_11", "kg", "adapted Pi_1,11 of (41) (ideal: -mass)"),
                ("Pi1_22", "kg.m2", "adapted Pi_1,22 (ideal: Ixx)"),
                ("Pi1_33", "kg.m2", "adapted Pi_1,33 (ideal: Iyy)"),
                ("Pi1_44", "kg.m2", "adapted Pi_1,44 (ideal: Izz)"),
                ("mass_est", "kg", "mass implied by the adaptation, -Pi_1,11"),
                ("d_z", "N", "adapted constant force d_1 (deviation 3)"),
                ("d_phi", "N.m", "adapted constant roll moment d_2"),
                ("d_theta", "N.m", "adapted constant pitch moment d_3"),
                ("d_psi", "N.m", "adapted constant yaw moment d_4"))

    # what validate() refuses outside: K, gamma_j, Gamma_eta's diagonal > 0; gamma_0, sigma_mod >= 0
    GAIN_RANGES = {n: (0.0, None) for n in (*(f"K_{c}" for c in CHANNELS), *(f"gamma_{k}" for k in range(1, 10)),
                                            *(f"gamma_0_{c}" for c in CHANNELS),
                                            *(f"Gamma_eta_{i}{i}" for i in range(1, 5)), "sigma_mod")}

    def validate(self):
        p = self.p
        for c in CHANNELS:
            if not p[f"K_{c}"] > 0.0:
                raise ValueError(f"K_{c} = {p[f'K_{c}']!r}: K of (39) must be positive definite")
        G = [[p[f"Gamma_eta_{i}{j}"] for j in range(1, 5)] for i in range(1, 5)]
        for i in range(4):
            for j in range(i + 1, 4):
                if abs(G[i][j] - G[j][i]) > 1e-12 * max(1.0, abs(G[i][j])):
                    raise ValueError(f"Gamma_eta_{i + 1}{j + 1} = {G[i][j]!r}: Gamma_eta must be symmetric "
                                     f"(Gamma_eta_{j + 1}{i + 1} = {G[j][i]!r})")
        for i in range(4):
            if not G[i][i] > 0.0:
                raise ValueError(f"Gamma_eta_{i + 1}{i + 1} = {G[i][i]!r}: Gamma_eta of (41) must be positive "
                                 f"definite (diagonal entries > 0)")
        bad = cholesky_pivot(G)
        if bad is not None:
            raise ValueError(f"Gamma_eta_11..Gamma_eta_44: Gamma_eta is not positive definite "
                             f"(Cholesky pivot {bad[0] + 1} = {bad[1]!r} <= 0)")
        for k in range(1, 10):
            if not p[f"gamma_{k}"] > 0.0:
                raise ValueError(f"gamma_{k} = {p[f'gamma_{k}']!r}: (43) needs gamma_j > 0")
        for c in CHANNELS:
            if p[f"gamma_0_{c}"] < 0.0:
                raise ValueError(f"gamma_0_{c} = {p[f'gamma_0_{c}']!r}: must be >= 0")
        if p["sigma_mod"] < 0.0:
            raise ValueError(f"sigma_mod = {p['sigma_mod']!r}: leakage must be >= 0")
        validate_outer(p)
        check_allocation(p)
        check_bound_parameters(p, ("mass_factor", "inertia_factor"),
                               ("Pi_1_cross_max", "Pi_2_max_z", "Pi_2_max_att", "d_max_z", "d_max_att"), "init_beliefs")
        self._bounds = self.projection_bounds() if p["projection"] else None
        # constants of the per-step path (plain floats)
        self._K = tuple(float(p[f"K_{c}"]) for c in CHANNELS)
        self.Gamma_eta = [[float(v) for v in row] for row in G]
        self.Gamma_Theta = gamma_theta([float(p[f"gamma_{k}"]) for k in range(1, 10)])
        # active entries: (state index, gain, row i, kind, column j); kind 0: Pi_1 (w_j), 1: Pi_2 (Phi_j), 2: d_i
        act = []
        for i in range(4):
            for j in range(4):
                if self.Gamma_eta[i][j] != 0.0:
                    act.append((4 * i + j, self.Gamma_eta[i][j], i, 0, j))
            for j in range(9):
                if self.Gamma_Theta[i][j] != 0.0:
                    act.append((16 + 9 * i + j, self.Gamma_Theta[i][j], i, 1, j))
            g0 = float(p[f"gamma_0_{CHANNELS[i]}"])
            if g0 != 0.0:
                act.append((52 + i, g0, i, 2, i))
        if self._bounds is not None:
            act = [a + (self._bounds[a[0]],) for a in act]
        self._active = tuple(act)
        self._lam = float(p["sigma_mod"])
        self._weight = p["weight_regressor"]
        self._mg = 0.0 if self._weight else p["mass_hat"] * p["g"]
        self._ref_rates = p["ref_rates"]

    def projection_bounds(self):
        """Interval of every state entry (Pi_1 16, Pi_2 36, d 4) from the physical bounds
        (deviation 7), as :func:`controllers.adaptation.interval` constants (parameters checked by
        :func:`controllers.adaptation.check_bound_parameters`)."""
        p = self.p
        eps, mf, jf = p["proj_eps"], p["mass_factor"], p["inertia_factor"]
        m, I = p["mass_hat"], (p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"])
        b = []
        for i in range(4):
            for j in range(4):
                if i != j:
                    lo, hi = -p["Pi_1_cross_max"], p["Pi_1_cross_max"]
                elif i == 0:
                    lo, hi = -mf * m, -m / mf
                else:
                    lo, hi = I[i - 1] / jf, jf * I[i - 1]
                b.append(interval(lo, hi, eps))
        for i in range(4):
            bound = p["Pi_2_max_z"] if i == 0 else p["Pi_2_max_att"]
            b += [interval(-bound, bound, eps)] * 9
        for i in range(4):
            bound = p["d_max_z"] if i == 0 else p["d_max_att"]
            b.append(interval(-bound, bound, eps))
        return tuple(b)

    def adapted(self):
        """Values of ``ADAPTED`` (the FMU's adaptation outputs)."""
        y = self.y
        return (y[0], y[5], y[10], y[15], -y[0], y[52], y[53], y[54], y[55])

    def reset(self):
        p = self.p
        # state: Pi_1 (16, row-major), Pi_2 (36, row-major), d (4)
        y = [0.0] * 56
        if p["init_beliefs"]:
            y[0], y[5], y[10], y[15] = -p["mass_hat"], p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"]
        self.y = y
        self.y0 = list(y)
        self._jerk = ReferenceJerk()

    # -- per step ------------------------------------------------------------------
    def compute(self, t, dt, meas, ref):
        p = self.p
        phi, theta = meas[6], meas[7]
        pr, qr, rr = meas[9], meas[10], meas[11]
        sph, cph = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        phd = pr + (sph * qr + cph * rr) * sth / cth          # (3)
        thd = cph * qr - sph * rr
        psd = (sph * qr + cph * rr) / cth
        zd = meas[5]
        om_bar = meas[12] - meas[13] + meas[14] - meas[15]   # Omega_bar_P, measured
        phi_ref, theta_ref, dphr, dthr = outer_loop(meas, ref, p["kp_xy"], p["kd_xy"], p["mass_hat"], p["g"],
                                                    p["max_tilt"], self._jerk(t, ref) if self._ref_rates else None)
        K1, K2, K3, K4 = self._K
        e1, e2, e3, e4 = meas[2] - ref[2], phi - phi_ref, theta - theta_ref, wrap_angle(meas[8] - ref[3])
        ed1, ed2, ed3, ed4 = zd - ref[6], phd - dphr, thd - dthr, psd - ref[7]
        s = (ed1 + K1 * e1, ed2 + K2 * e2, ed3 + K3 * e3, ed4 + K4 * e4)            # (38)-(39)
        # w = eta' - K sigma, eta' = q_ref'' - K e' (weight_regressor: minus g in the first entry)
        w1 = ref[10] - K1 * ed1 - K1 * s[0]
        if self._weight:
            w1 -= p["g"]
        w = (w1, -K2 * ed2 - K2 * s[1], -K3 * ed3 - K3 * s[2], ref[11] - K4 * ed4 - K4 * s[3])
        Phi = regressor(zd, phd, thd, psd, om_bar)                                 # (37)
        y = self.y
        a = [0.0, 0.0, 0.0, 0.0]
        for i in range(4):                                                         # (40)
            b = 4 * i
            c = 16 + 9 * i
            a[i] = (y[b] * w[0] + y[b + 1] * w[1] + y[b + 2] * w[2] + y[b + 3] * w[3]
                    + y[c] * Phi[0] + y[c + 1] * Phi[1] + y[c + 2] * Phi[2] + y[c + 3] * Phi[3]
                    + y[c + 4] * Phi[4] + y[c + 5] * Phi[5] + y[c + 6] * Phi[6] + y[c + 7] * Phi[7]
                    + y[c + 8] * Phi[8] + y[52 + i])
        cc = cph * cth
        M = (-1.0 if cc > 0.0 else 1.0, 1.0, 1.0 if cph > 0.0 else -1.0, 1.0 if cph / cth > 0.0 else -1.0)
        self.adapt(dt, s, w, Phi, M)
        u1 = (self._mg + a[0]) / cc
        return u1, a[1], a[2], a[3], phi_ref, theta_ref

    def adapt(self, dt, s, w, Phi, M):
        """One RK4 step of (41)-(42) (and d) across dt with sigma, w, Phi, M held."""
        y, y0, lam = self.y, self.y0, self._lam
        if self._bounds is not None:
            for k, g, i, kind, j, b in self._active:
                r = -M[i] * g * s[i] * (w[j] if kind == 0 else Phi[j] if kind == 1 else 1.0)
                y[k] = rk4_proj(y[k], (r, r, r, r), lam if kind != 2 else 0.0, y0[k], b, dt)
            return
        h2, h6 = 0.5 * dt, dt / 6.0
        for k, g, i, kind, j in self._active:
            r = -M[i] * g * s[i] * (w[j] if kind == 0 else Phi[j] if kind == 1 else 1.0)
            if lam and kind != 2:
                yk, yr = y[k], y0[k]
                k1 = r - lam * (yk - yr)
                k2 = r - lam * (yk + h2 * k1 - yr)
                k3 = r - lam * (yk + h2 * k2 - yr)
                k4 = r - lam * (yk + dt * k3 - yr)
                y[k] = yk + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            else:  # constant right-hand side: RK4 reduces to this exactly
                y[k] += dt * r

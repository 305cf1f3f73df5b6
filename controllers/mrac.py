"""Model reference adaptive control with integral feedback (MRAC): (24)-(35), Example 6.

Inner loop: Example 6 (feedback linearisation, then MRAC), not Example 5.
Example 5 rests on the small-angle linearisation (12) (a 12-state plant with
N = 17 regressors, 132 adaptive states); Example 6 removes the small-angle
assumption, which matters for the tilts of the outer loop of Example 2 and for
the roll-measurement fault, and leaves four decoupled double integrators.

Feedback linearisation with the controller's beliefs (hats), in the project's
frames (Z down, thrust along body -z, so r_z'' = g - cos(phi) cos(theta) u1/m):

    u1 = m_hat (g - v_z) / (cos phi cos theta)                     (Example 6, eta_1)
    [u2, u3, u4] = I_hat Gamma^-1(phi, theta) (v_att - Gamma_dot omega)
                   + omega x I_hat omega + omega x I_P_hat Omega_bar_P e3

so that each channel c in (z, phi, theta, psi) is q_c'' = Lambda_c [v_c + Theta_c^T Phi_c]
with Lambda_c = 1 when the beliefs are exact (Lambda and Theta absorb the
estimation errors: this is (24) with x_p = [q_c, q_c'], A_p = [[0, 1], [0, 0]],
B_p = [0, 1]^T, C_p = [1, 0]).

MRAC with integral feedback per channel (four SISO designs, n_p = 2, m = 1,
n = 3, N = 3; together the block-diagonal (24)-(35) with n = 12, m = 4):

* augmented state (27): x = [y, y', xi], xi' = y - y_cmd, so
  A = [[0, 1, 0], [0, 0, 0], [1, 0, 0]], B = [0, 1, 0]^T, B_ref = [0, 0, -1]^T,
  written in tracking-error coordinates (note 4): y = q - q_cmd with q_cmd =
  (z_ref, phi_ref, theta_ref, psi_ref) (yaw error wrapped), y' = q' - q_cmd'
  with q_cmd' = (vz_ref, 0, 0, psi_dot_ref), so the command of (27) is y_cmd = 0.
* reference model (29)-(30): x_ref' = A_ref x_ref + B_ref y_cmd, x_ref(t0) = x(t0),
  with A_ref = A + B Lambda K_x^T (31), Lambda = 1 (nominal), K_x^T = [-a_p, -a_d, -a_i]:
  A_ref = [[0, 1, 0], [-a_p, -a_d, -a_i], [1, 0, 0]], characteristic polynomial
  s^3 + a_d s^2 + a_p s + a_i (gains Aref_<c>_p, _d, _i; must be Hurwitz).
  (35): y_ref = a_i / (s^3 + a_d s^2 + a_p s + a_i) y_cmd, unit DC gain.
* P from the Lyapunov equation (34) 0 = A_ref^T P + P A_ref + Q, Q = Q_scale 1_3,
  solved once at initialisation by :func:`lyapunov` (the 6 unknowns of the symmetric P,
  Gaussian elimination in plain floats: no scipy at run time, and a libm-only C twin
  can do the same operations; agrees with scipy.linalg.solve_continuous_lyapunov to
  rounding, tests/models/test_mrac.py).
* control law (32): v = q_cmd'' + Pi_x^T x - Pi_Phi^T Phi(x)  (notes 1 and 4),
  q_cmd'' = (az_ref, 0, 0, psi_ddot_ref).
* adaptive laws (33): Pi_x' = -Gamma_x x e^T P B, Pi_Phi' = Gamma_Phi Phi e^T P B,
  e = x - x_ref, Gamma_x = diag(Gamma_x_q, Gamma_x_qd, Gamma_x_xi) (same for every
  channel), Gamma_Phi = diag(Gamma_Phi_1..3).
* regressors Phi_c (N = 3, "conveniently chosen" in Example 6):
  z: [1, z', z'|z'|]; phi: [1, theta' psi', Omega_bar_P theta'];
  theta: [1, phi' psi', Omega_bar_P phi']; psi: [1, phi' theta', psi'];
  the constant captures gravity/mass mismatch (mass_hat error, payload drop,
  lost rotor efficiency), the products the Euler and gyroscopic terms of (5).

Integration: at each call the command is computed from the states at t, then
the 40 controller states (per channel x_ref (3), xi (1), Pi (6)) are advanced
across [t, t + dt] by one classical RK4 step, with the measurement and y_cmd
held (zero-order hold, the plant's thrust is held too).

Deviations from the paper (all documented in controllers/README.md):

1. Sign of the Phi term in (32): with Pi_Phi' = +Gamma_Phi Phi e^T P B as in
   (33), the Lyapunov argument needs v = Pi_x^T x - Pi_Phi^T Phi (Lavretsky and
   Wise's u = K_x^T x - Theta^T Phi); (32) prints "+" for the whole Pi.
2. Pi_x(t0) = K_x (nominal design) when init_nominal = 1 (default); the paper's
   Pi(t0) = 0 is init_nominal = 0 (then the loop is open at t0).
3. Optional sigma-modification leakage -sigma_mod (Pi - Pi(t0)) in (33)
   (sigma_mod = 0, the default, is the paper's law).
4. Tracking-error coordinates: (27) is written for a constant y_cmd and an
   absolute state; with absolute coordinates the regressor x of (33) would grow
   with the altitude of the spiral (and with the yaw angle), and with
   xi(t0) = 0 the loop commands a_p q(t0) at t0.  Writing x in the errors
   q - q_cmd (y_cmd = 0) and adding the commanded acceleration q_cmd'' to v
   keeps (27)-(35) unchanged otherwise; yaw errors use wrap_angle (no 2 pi jump).
5. Projection (``projection`` = 1, controllers/adaptation.py) in (33): every entry
   of Pi stays in an interval from physical bounds.  With the beliefs in the
   feedback linearisation, Lambda_c = belief / true value (z: mass_hat / m; roll,
   pitch, yaw: I_hat / I), so the ideal Pi_x = K_x / Lambda lies in
   [mass_factor K_x, K_x / mass_factor] (z) and [inertia_factor K_x, K_x /
   inertia_factor] (attitude); |Pi_Phi,1| <= Pi_Phi_1_max_z (m/s2, the constant
   acceleration: mass error g (m/m_hat - 1), a weak rotor) or Pi_Phi_1_max_att
   (rad/s2); |Pi_Phi,2|, |Pi_Phi,3| <= Pi_Phi_max.
6. Reference rates (``ref_rates`` = 1): y' = q' - q_cmd' with q_cmd' = (vz_ref,
   phi_ref', theta_ref', psi_dot_ref), phi_ref', theta_ref' the derivative of the
   outer loop (controllers/outer_example2.py); q_cmd'' keeps 0 for roll and pitch.
7. Allocation (``allocation`` = 1): when the rotors saturate, roll and pitch before thrust
   before yaw (controllers.common.allocate_prioritised), not the per-rotor clip of the
   inverse of (6): the clip zeroed the roll moment when the roll measurement returned after
   the roll fault (controllers/README.md, "Allocation under saturation").
"""
from __future__ import annotations

import math

from controllers.adaptation import check_bound_parameters, interval, proj1, rk4_proj
from controllers.common import ALLOCATION_GAIN, Controller, ReferenceJerk, check_allocation, wrap_angle
from controllers.outer_example2 import OUTER_GAINS, outer_loop, validate_outer

CHANNELS = ("z", "phi", "theta", "psi")


def _channel_gains():
    rows = []
    for c in CHANNELS:
        rows += [
            (f"Aref_{c}_p", "1", f"(31) A_ref row 2 of channel {c}: -K_x,1 = a_p (s^3 + a_d s^2 + a_p s + a_i)"),
            (f"Aref_{c}_d", "1", f"(31) A_ref row 2 of channel {c}: -K_x,2 = a_d"),
            (f"Aref_{c}_i", "1", f"(31) A_ref row 2 of channel {c}: -K_x,3 = a_i (integral feedback)"),
        ]
    return tuple(rows)


def _regressor(c, zd, phd, thd, psd, om_bar):
    """Phi_c of channel c (0 z, 1 phi, 2 theta, 3 psi)."""
    if c == 0:
        return (1.0, zd, zd * abs(zd))
    if c == 1:
        return (1.0, thd * psd, om_bar * thd)
    if c == 2:
        return (1.0, phd * psd, om_bar * phd)
    return (1.0, phd * thd, psd)


def lyapunov(A, Q):
    """P solving the Lyapunov equation (34) A^T P + P A + Q = 0 (A n x n, Q symmetric).

    The unknowns are the n (n + 1) / 2 entries p_ij, i <= j, of the symmetric P, in
    row order (p11, p12, p13, p22, p23, p33 for n = 3); row (i, j) of the linear system
    is the (i, j) entry of A^T P + P A = -Q.  Solved by Gaussian elimination with
    partial pivoting (the first largest |pivot|), then back substitution, all in
    Python floats.  A unique solution exists when A is Hurwitz (checked before).
    Returns P as a list of n lists.
    """
    n = len(A)
    idx = [(i, j) for i in range(n) for j in range(i, n)]
    pos = {ij: k for k, ij in enumerate(idx)}
    m = len(idx)
    M = [[0.0] * m for _ in range(m)]
    rhs = [0.0] * m
    for r, (i, j) in enumerate(idx):
        for k in range(n):
            M[r][pos[(k, j) if k <= j else (j, k)]] += A[k][i]   # (A^T P)_ij = sum_k A_ki P_kj
            M[r][pos[(i, k) if i <= k else (k, i)]] += A[k][j]   # (P A)_ij = sum_k P_ik A_kj
        rhs[r] = -Q[i][j]
    for c in range(m):
        piv = max(range(c, m), key=lambda r: abs(M[r][c]))
        if M[piv][c] == 0.0:
            raise ValueError("the Lyapunov equation (34) has no unique solution (A_ref not Hurwitz)")
        if piv != c:
            M[c], M[piv] = M[piv], M[c]
            rhs[c], rhs[piv] = rhs[piv], rhs[c]
        for r in range(c + 1, m):
            f = M[r][c] / M[c][c]
            if f != 0.0:
                row, prow = M[r], M[c]
                for k in range(c, m):
                    row[k] -= f * prow[k]
                rhs[r] -= f * rhs[c]
    x = [0.0] * m
    for c in range(m - 1, -1, -1):
        acc = rhs[c]
        for k in range(c + 1, m):
            acc -= M[c][k] * x[k]
        x[c] = acc / M[c][c]
    return [[x[pos[(i, j) if i <= j else (j, i)]] for j in range(n)] for i in range(n)]


class MRACController(Controller):
    """MRAC with integral feedback (24)-(35), inner loop of Example 6 (feedback
    linearisation), outer loop of Example 2 (S6)-(S10). Gains: reference model
    A_ref rows (31) per channel, adaptation Gamma_x = diag(Gamma_x_q, Gamma_x_qd,
    Gamma_x_xi), Gamma_Phi = diag(Gamma_Phi_1..3), Q = Q_scale * identity."""

    NAME = "mrac"
    GAINS = _channel_gains() + (
        ("Gamma_x_q", "1", "(33) Gamma_x diagonal entry on q (every channel); > 0"),
        ("Gamma_x_qd", "1", "(33) Gamma_x diagonal entry on q' (every channel); > 0"),
        ("Gamma_x_xi", "1", "(33) Gamma_x diagonal entry on the output-error integral xi; > 0"),
        ("Gamma_Phi_1", "1", "(33) Gamma_Phi diagonal entry on Phi_1 = 1 (every channel); > 0"),
        ("Gamma_Phi_2", "1", "(33) Gamma_Phi diagonal entry on Phi_2; > 0"),
        ("Gamma_Phi_3", "1", "(33) Gamma_Phi diagonal entry on Phi_3; > 0"),
        ("Q_scale", "1", "(34) Q = Q_scale * identity (every channel); > 0 (P scales with it)"),
        ("sigma_mod", "1/s", "leakage -sigma_mod (Pi - Pi(t0)) added to (33); 0 = the paper's law"),
        ("init_nominal", "1", "true: Pi_x(t0) = K_x (nominal design); false: Pi(t0) = 0 as in (33)", False),
        ("projection", "1", "true: smooth projection keeps every entry of Pi in its interval (deviation 5); "
                            "false: unbounded, the paper's law (33)", False),
        ("proj_eps", "1", "projection boundary layer: (33) untouched inside each interval shrunk by "
                          "1/sqrt(1 + proj_eps); > 0"),
        ("mass_factor", "1", "Pi_x of z kept in [mass_factor K_x, K_x/mass_factor] (m/m_hat within the factor); > 1"),
        ("inertia_factor", "1", "Pi_x of roll, pitch, yaw kept in [inertia_factor K_x, K_x/inertia_factor]; > 1"),
        ("Pi_Phi_1_max_z", "m/s2", "bound on |Pi_Phi,1| of z (constant acceleration: mass error, rotor loss); > 0"),
        ("Pi_Phi_1_max_att", "rad/s2", "bound on |Pi_Phi,1| of roll, pitch, yaw (constant angular acceleration); > 0"),
        ("Pi_Phi_max", "1", "bound on |Pi_Phi,2|, |Pi_Phi,3| of every channel (SI unit of the entry); > 0"),
    ) + OUTER_GAINS + (ALLOCATION_GAIN,)
    ADAPTED = (tuple((f"Pix_{c}_{k}", "1", f"adapted Pi_x entry on {v} of channel {c} (33) (ideal K_x / Lambda)")
                     for c in CHANNELS for k, v in (("p", "y"), ("d", "y'"), ("i", "xi")))
               + tuple((f"PiPhi_{c}_{k}", "1", f"adapted Pi_Phi,{k} of channel {c} (33)")
                       for c in CHANNELS for k in (1, 2, 3))
               + (("mass_est", "kg", "mass implied by the adaptation: mass_hat Pi_x,z,p / K_x,z,p"),
                  ("Ixx_est", "kg.m2", "Ixx implied by the adaptation: Ixx_hat Pi_x,phi,p / K_x,phi,p"),
                  ("Iyy_est", "kg.m2", "Iyy implied: Iyy_hat Pi_x,theta,p / K_x,theta,p"),
                  ("Izz_est", "kg.m2", "Izz implied: Izz_hat Pi_x,psi,p / K_x,psi,p")))

    # -- design ------------------------------------------------------------------
    def design(self):
        """Per channel: dict(A, B, B_ref, C, A_ref, K_x, Lambda, Q, P) as numpy arrays."""
        import numpy as np

        out = []
        for c in CHANNELS:
            ap, ad, ai = (self.p[f"Aref_{c}_{k}"] for k in ("p", "d", "i"))
            A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
            B = np.array([[0.0], [1.0], [0.0]])
            B_ref = np.array([[0.0], [0.0], [-1.0]])
            C = np.array([[1.0, 0.0, 0.0]])
            Lam = np.eye(1)
            K_x = np.array([[-ap], [-ad], [-ai]])
            A_ref = A + B @ Lam @ K_x.T                      # (31)
            Q = self.p["Q_scale"] * np.eye(3)
            # Routh-Hurwitz for s^3 + a_d s^2 + a_p s + a_i (exact, plain floats: the C twin's test)
            if not (ad > 0.0 and ai > 0.0 and ap * ad > ai):
                raise ValueError(f"Aref_{c}_p, Aref_{c}_d, Aref_{c}_i = ({ap!r}, {ad!r}, {ai!r}): A_ref of channel {c} "
                                 f"is not Hurwitz; need a_d > 0, a_i > 0, a_p a_d > a_i")
            P = np.array(lyapunov(A_ref.tolist(), Q.tolist()))   # (34)
            out.append(dict(A=A, B=B, B_ref=B_ref, C=C, A_ref=A_ref, K_x=K_x, Lambda=Lam, Q=Q, P=P))
        return out

    ADAPTATION_GAINS = ("Gamma_x_q", "Gamma_x_qd", "Gamma_x_xi", "Gamma_Phi_1", "Gamma_Phi_2", "Gamma_Phi_3")  # > 0
    GAIN_RANGES = {n: (0.0, None) for n in ADAPTATION_GAINS + ("Q_scale", "sigma_mod")}

    def validate(self):
        p = self.p
        for name in self.ADAPTATION_GAINS:
            if not p[name] > 0.0:
                raise ValueError(f"{name} = {p[name]!r}: Gamma_x and Gamma_Phi of (33) must be "
                                 f"positive definite (diagonal entries > 0)")
        if not p["Q_scale"] > 0.0:
            raise ValueError(f"Q_scale = {p['Q_scale']!r}: Q of (34) must be positive definite")
        if p["sigma_mod"] < 0.0:
            raise ValueError(f"sigma_mod = {p['sigma_mod']!r}: leakage must be >= 0")
        validate_outer(p)
        check_allocation(p)
        des = self.design()
        # plain floats for the per-step path (computed once)
        self._Aref = tuple(tuple(float(v) for v in d["A_ref"][1]) for d in des)   # row 2: -a_p, -a_d, -a_i
        self._PB = tuple(tuple(float(v) for v in (d["P"] @ d["B"]).ravel()) for d in des)
        self._Kx = tuple(tuple(float(v) for v in d["K_x"].ravel()) for d in des)
        self._gx = (p["Gamma_x_q"], p["Gamma_x_qd"], p["Gamma_x_xi"])
        self._gphi = (p["Gamma_Phi_1"], p["Gamma_Phi_2"], p["Gamma_Phi_3"])
        check_bound_parameters(p, ("mass_factor", "inertia_factor"),
                               ("Pi_Phi_1_max_z", "Pi_Phi_1_max_att", "Pi_Phi_max"), "init_nominal")
        self._bounds = self.projection_bounds() if p["projection"] else None
        self._ref_rates = p["ref_rates"]

    def projection_bounds(self):
        """Per channel the intervals of the six entries of Pi (Pi_x, Pi_Phi), deviation 5
        (parameters checked by :func:`controllers.adaptation.check_bound_parameters`)."""
        p = self.p
        eps = p["proj_eps"]
        out = []
        for c in range(4):
            f = p["mass_factor"] if c == 0 else p["inertia_factor"]
            b = [interval(f * k, k / f, eps) for k in self._Kx[c]]
            c1 = p["Pi_Phi_1_max_z"] if c == 0 else p["Pi_Phi_1_max_att"]
            b += [interval(-c1, c1, eps), interval(-p["Pi_Phi_max"], p["Pi_Phi_max"], eps),
                  interval(-p["Pi_Phi_max"], p["Pi_Phi_max"], eps)]
            out.append(tuple(b))
        return tuple(out)

    def adapted(self):
        """Values of ``ADAPTED``: Pi_x and Pi_Phi of every channel, then the implied mass and inertias."""
        s, p, K = self.s, self.p, self._Kx
        return (tuple(st[k] for st in s for k in (4, 5, 6)) + tuple(st[k] for st in s for k in (7, 8, 9))
                + (p["mass_hat"] * s[0][4] / K[0][0], p["Ixx_hat"] * s[1][4] / K[1][0],
                   p["Iyy_hat"] * s[2][4] / K[2][0], p["Izz_hat"] * s[3][4] / K[3][0]))

    def reset(self):
        self.started = False
        # per channel: [xr0, xr1, xr2, xi, Pi_x0, Pi_x1, Pi_x2, Pi_Phi0, Pi_Phi1, Pi_Phi2]
        self.s = [[0.0] * 10 for _ in CHANNELS]
        self.s0 = [[0.0] * 10 for _ in CHANNELS]
        self._jerk = ReferenceJerk()
        if self.p["init_nominal"]:   # Pi_x(t0) = K_x also before the first step (adapted())
            for c in range(4):
                self.s[c][4:7] = self._Kx[c]

    # -- per step ------------------------------------------------------------------
    def compute(self, t, dt, meas, ref):
        p = self.p
        phi, theta = meas[6], meas[7]
        pr, qr, rr = meas[9], meas[10], meas[11]
        sph, cph = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        tth = sth / cth
        # Euler rates (3): (phi', theta', psi') = Gamma(phi, theta) omega
        phd = pr + sph * tth * qr + cph * tth * rr
        thd = cph * qr - sph * rr
        psd = (sph * qr + cph * rr) / cth
        om_bar = meas[12] - meas[13] + meas[14] - meas[15]
        phi_ref, theta_ref, dphr, dthr = outer_loop(meas, ref, p["kp_xy"], p["kd_xy"], p["mass_hat"], p["g"],
                                                    p["max_tilt"], self._jerk(t, ref) if self._ref_rates else None)
        # tracking-error coordinates (note 4): y = q - y_cmd, commanded rates (note 6) and accelerations
        # (phi_ref, theta_ref: accelerations taken as 0)
        ex = (meas[2] - ref[2], phi - phi_ref, theta - theta_ref, wrap_angle(meas[8] - ref[3]))
        exd = (meas[5] - ref[6], phd - dphr, thd - dthr, psd - ref[7])
        ff = (ref[10], 0.0, 0.0, ref[11])

        if not self.started:
            self.started = True
            for c in range(4):
                st = self.s[c]
                st[0], st[1], st[2], st[3] = ex[c], exd[c], 0.0, 0.0        # x_ref(t0) = x(t0)
                if p["init_nominal"]:
                    st[4], st[5], st[6] = self._Kx[c]
                self.s0[c] = list(st)

        v = [0.0, 0.0, 0.0, 0.0]
        for c in range(4):
            st = self.s[c]
            ph = _regressor(c, meas[5], phd, thd, psd, om_bar)
            x0, x1, x2 = ex[c], exd[c], st[3]
            # (32) with the sign of note 1, plus the commanded acceleration (note 4)
            v[c] = ff[c] + (st[4] * x0 + st[5] * x1 + st[6] * x2
                            - st[7] * ph[0] - st[8] * ph[1] - st[9] * ph[2])
            self.s[c] = self._rk4(c, st, x0, x1, ph, dt)

        # Example 6 feedback linearisation with the beliefs
        u1 = p["mass_hat"] * (p["g"] - v[0]) / (cph * cth)
        # Gamma_dot omega  (d/dt of (3) at fixed omega)
        c2 = cth * cth
        gd0 = (cph * phd * tth + sph * thd / c2) * qr + (-sph * phd * tth + cph * thd / c2) * rr
        gd1 = -sph * phd * qr - cph * phd * rr
        gd2 = ((cph * phd * cth + sph * sth * thd) * qr + (-sph * phd * cth + cph * sth * thd) * rr) / c2
        a0, a1, a2 = v[1] - gd0, v[2] - gd1, v[3] - gd2
        # omega_dot_des = Gamma^-1 (v - Gamma_dot omega)
        w0 = a0 - sth * a2
        w1 = cph * a1 + sph * cth * a2
        w2 = -sph * a1 + cph * cth * a2
        Ix, Iy, Iz = p["Ixx_hat"], p["Iyy_hat"], p["Izz_hat"]
        h = p["I_P_hat"] * om_bar
        u2 = Ix * w0 + (Iz - Iy) * qr * rr + qr * h
        u3 = Iy * w1 + (Ix - Iz) * pr * rr - pr * h
        u4 = Iz * w2 + (Iy - Ix) * pr * qr
        return u1, u2, u3, u4, phi_ref, theta_ref

    def _rhs(self, c, y, x0, x1, ph):
        """d/dt of [x_ref (29), xi (27), Pi_x, Pi_Phi (33)] of channel c; x0, x1, Phi held, y_cmd = 0."""
        r1 = self._Aref[c]
        pb = self._PB[c]
        gx, gp = self._gx, self._gphi
        x2 = y[3]
        s = pb[0] * (x0 - y[0]) + pb[1] * (x1 - y[1]) + pb[2] * (x2 - y[2])    # e^T P B
        d = [y[1],
             r1[0] * y[0] + r1[1] * y[1] + r1[2] * y[2],
             y[0],
             x0,
             -gx[0] * x0 * s, -gx[1] * x1 * s, -gx[2] * x2 * s,
             gp[0] * ph[0] * s, gp[1] * ph[1] * s, gp[2] * ph[2] * s]
        lam = self.p["sigma_mod"]
        if lam:
            y0 = self.s0[c]
            for k in range(4, 10):
                d[k] -= lam * (y[k] - y0[k])
        if self._bounds is not None:
            b = self._bounds[c]
            for k in range(4, 10):
                d[k] = proj1(y[k], d[k], b[k - 4])
        return d

    def _rk4(self, c, y, x0, x1, ph, dt):
        f = self._rhs
        k1 = f(c, y, x0, x1, ph)
        h2 = 0.5 * dt
        k2 = f(c, [a + h2 * b for a, b in zip(y, k1)], x0, x1, ph)
        k3 = f(c, [a + h2 * b for a, b in zip(y, k2)], x0, x1, ph)
        k4 = f(c, [a + dt * b for a, b in zip(y, k3)], x0, x1, ph)
        h6 = dt / 6.0
        out = [a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
        if self._bounds is not None:   # the discrete-time clip of controllers.adaptation.rk4_proj
            b = self._bounds[c]
            for k in range(4, 10):
                lo, hi = b[k - 4][5], b[k - 4][6]
                out[k] = lo if out[k] < lo else (hi if out[k] > hi else out[k])
        return out

"""Rigid quadrotor with thin-disc propellers: the paper's equations of motion.

Conventions (the paper is inconsistent in places; these are the project's):

* Frames: aeronautical.  Inertial frame I = {O; X, Y, Z} with Z pointing down
  (gravity is +m g Z); body frame J = {A; x, y, z} with x forward, y right,
  z down.  Altitude is -z.
* Attitude: 3-2-1 Euler angles (phi, theta, psi), rotation matrix (2)
  R = Rz(psi) Ry(theta) Rx(phi) maps body components to inertial ones.
* Thrust acts along the body's -z axis: the thrust force in J is
  [0, 0, -u1] with u1 = T1 + T2 + T3 + T4, so that hover is T_i = m g / 4.
  The paper writes -F_T = [0, 0, u1] in (4) and +u1 in (S1) and B_{9,1} of
  (12); those signs belong to a z-up thrust convention and are not used.
* Rotors and spin directions: see :mod:`plant.mixer` (mixer (6)).
* Angles are the integrated states; psi is reported unwrapped (continuous,
  not reduced to [0, 2 pi)), and so are phi and theta.

Equations implemented (state s = r_A^I, v_A (body), (phi, theta, psi),
omega = (p, q, r) (body), Omega_1..4):

* (1)  r_A^I' = R(phi, theta, psi) v_A
* (3)  (phi, theta, psi)' = Gamma(phi, theta) omega   (singular at theta = +-pi/2)
* (4)  F_g - F_T + F = m [v_A' + omega x v_A + omega' x r_C + omega x (omega x r_C)]
       with a constant centre-of-mass offset r_C (so r_C' = r_C'' = 0),
       F_g = m g [-sin th, cos th sin ph, cos th cos ph], F = -diag(drag) v_A.
* (5)  M_T + M_g + M = m r_C x (v_A' + omega x v_A) + I omega' + omega x I omega
                        + I_P sum [0,0,s_i Omega_i'] + omega x I_P sum [0,0,s_i Omega_i]
       (inertial counter-torque and gyroscopic effect), M_g = r_C x F_g, M = 0.
  (4) and (5) are solved together for (v_A', omega') with the constant 6x6
  mass matrix [[m 1, -m r_C^x], [m r_C^x, I]], inverted once per mass change.
* (6)  mixer, (7) T_i = eta_i k Omega_i^2.  Commanded thrusts are clipped to
  [0, T_max]; the rotor is driven to the speed that gives the commanded
  thrust when healthy, Omega_cmd = sqrt(T_cmd / k), and delivers
  eta_i k Omega_i^2 (eta < 1 = loss of propeller efficiency at the same speed).
  With tau_motor > 0 the speed follows Omega' = (Omega_cmd - Omega)/tau_motor;
  with tau_motor = 0 (ideal motors) Omega = Omega_cmd at once and the
  impulsive counter-torque of a speed jump is neglected.
* (S2)/(S3) payload drop: a step change of mass and inertia at
  payload_drop_time (mass -> mass - payload_mass, I -> I - I_payload),
  velocities continuous (the payload leaves with the vehicle's velocity, so
  the thrust of the expelled mass F_T-hat is zero), J and h terms impulsive
  and neglected.

Integration: fixed-step classical RK4 inside :meth:`Quadrotor.step`, with
n = ceil(dt / h_max) equal substeps so that any communication step size is
accepted and the end time is exact; the payload drop splits the step exactly.
The per-step path uses plain floats (no numpy on 3-vectors).  This model is the
readable reference; the fast flavour is its C twin (plant/quadrotor.c).  h_max: see
plant/README.md, "Integration step" (convergence study).
"""
from __future__ import annotations

import math

import numpy as np

from plant.mixer import wrench_from_thrusts
from modelkit.schema import Var, bounded, calculated, table
from plant.vehicles import load_vehicle


class PlantError(ValueError):
    """A non-physical parameter, input or state: names the variable and value."""

    def __init__(self, name: str, value, why: str):
        self.name, self.value, self.why = name, value, why
        super().__init__(f"{name} = {value!r}: {why}")


# the checks of validate_parameters, also the parameters' declared ranges (FMI min)
POSITIVE = ("mass", "Ixx", "Iyy", "Izz", "arm_length", "k_thrust", "T_max", "h_max")
NONNEGATIVE = ("c_T", "I_P", "tau_motor", "drag_x", "drag_y", "drag_z",
               "payload_mass", "payload_Ixx", "payload_Iyy", "payload_Izz")

# name, unit, description  (defaults of vehicle parameters: plant/vehicles/f450.toml)
VEHICLE_PARAMETERS = bounded(table(
    ("mass", "kg", "total mass m of (4) at t0, including any payload; > 0"),
    ("Ixx", "kg.m2", "moment of inertia I_xx of (5) about body x through A (propellers excluded); > 0"),
    ("Iyy", "kg.m2", "moment of inertia I_yy of (5) about body y through A (propellers excluded); > 0"),
    ("Izz", "kg.m2", "moment of inertia I_zz of (5) about body z through A (propellers excluded); > 0"),
    ("arm_length", "m", "distance l of each rotor from A, rotors on the body axes, mixer (6); > 0"),
    ("k_thrust", "N.s2/rad2", "thrust coefficient k of (7), T = eta k Omega^2; > 0"),
    ("c_T", "m", "torque-to-thrust ratio c_T of the mixer (6)"),
    ("I_P", "kg.m2", "propeller inertia about its spin axis (thin disc), gyroscopic term of (5)"),
    ("r_Cx", "m", "centre of mass C relative to A, body x (constant r_C of (4)-(5))"),
    ("r_Cy", "m", "centre of mass C relative to A, body y (constant)"),
    ("r_Cz", "m", "centre of mass C relative to A, body z (constant)"),
    ("T_max", "N", "maximum thrust per rotor; commanded thrust is clipped to [0, T_max]; > 0"),
    ("tau_motor", "s", "rotor-speed first-order lag time constant; 0 = ideal motors"),
    ("drag_x", "N.s/m", "linear aerodynamic drag coefficient along body x (F = -diag(drag) v_A in (4))"),
    ("drag_y", "N.s/m", "linear aerodynamic drag coefficient along body y"),
    ("drag_z", "N.s/m", "linear aerodynamic drag coefficient along body z"),
    ("g", "m/s2", "gravitational acceleration of F_g in (4) (along inertial +Z, down)"),
    ("payload_mass", "kg", "part of mass released at payload_drop_time (S2); < mass"),
    ("payload_Ixx", "kg.m2", "part of Ixx released with the payload (S3) (0: point mass at A); < Ixx"),
    ("payload_Iyy", "kg.m2", "part of Iyy released with the payload (S3); < Iyy"),
    ("payload_Izz", "kg.m2", "part of Izz released with the payload (S3); < Izz"),
    ("payload_drop_time", "s", "time of the payload drop (S2); never when negative"),
    ("h_max", "s", "largest RK4 substep inside one communication step; > 0"),
    ("ground_contact", "1", "true (1): inelastic, frictional ground plane at Z = 0 (the vehicle rests on "
     "it until the thrust lifts it); false (0): no ground", True),   # a bool start: Boolean
), {name: (0.0, None) for name in POSITIVE + NONNEGATIVE})

INITIAL_CONDITIONS = bounded(table(
    ("x0", "m", "initial position X of A (inertial, Z down)"),
    ("y0", "m", "initial position Y of A"),
    ("z0", "m", "initial position Z of A (altitude is -z)"),
    ("phi0", "rad", "initial roll angle"),
    ("theta0", "rad", "initial pitch angle, inside (-pi/2, pi/2) where (3) is regular"),
    ("psi0", "rad", "initial yaw angle"),
    ("vx0", "m/s", "initial inertial velocity along X"),
    ("vy0", "m/s", "initial inertial velocity along Y"),
    ("vz0", "m/s", "initial inertial velocity along Z"),
    ("p0", "rad/s", "initial body roll rate"),
    ("q0", "rad/s", "initial body pitch rate"),
    ("r0", "rad/s", "initial body yaw rate"),
), {"theta0": (-0.5 * math.pi, 0.5 * math.pi)})   # (3) is singular at +-pi/2 (validate_parameters)

INPUTS = table(
    ("T1", "N", "commanded thrust of rotor 1 (on +x), clipped to [0, T_max]; mixer (6), (7)", 0.0),
    ("T2", "N", "commanded thrust of rotor 2 (on +y), clipped to [0, T_max]", 0.0),
    ("T3", "N", "commanded thrust of rotor 3 (on -x), clipped to [0, T_max]", 0.0),
    ("T4", "N", "commanded thrust of rotor 4 (on -y), clipped to [0, T_max]", 0.0),
    ("eta1", "1", "efficiency eta_1 of rotor 1 in (7) (1 = healthy), clamped to [0, 1]", 1.0),
    ("eta2", "1", "efficiency eta_2 of rotor 2 in (7), clamped to [0, 1]", 1.0),
    ("eta3", "1", "efficiency eta_3 of rotor 3 in (7), clamped to [0, 1]", 1.0),
    ("eta4", "1", "efficiency eta_4 of rotor 4 in (7), clamped to [0, 1]", 1.0),
)

# after initialisation the outputs are the initial conditions and the mass (calculated); the
# rotor speeds start at rest (exact 0: there is no initial rotor speed)
OUTPUTS = bounded(calculated(table(
    ("x", "m", "position X of A in the inertial frame (Z down), r_A^I of (1)"),
    ("y", "m", "position Y of A in the inertial frame"),
    ("z", "m", "position Z of A in the inertial frame (altitude = -z)"),
    ("vx", "m/s", "inertial velocity of A along X, R v_A of (1)"),
    ("vy", "m/s", "inertial velocity of A along Y"),
    ("vz", "m/s", "inertial velocity of A along Z"),
    ("phi", "rad", "roll angle (3-2-1 Euler) of (3), integrated, not wrapped"),
    ("theta", "rad", "pitch angle (3-2-1 Euler) of (3); the step fails at +-pi/2, where (3) is singular"),
    ("psi", "rad", "yaw angle (3-2-1 Euler) of (3), unwrapped (continuous)"),
    ("p", "rad/s", "body angular velocity about x, omega of (5)"),
    ("q", "rad/s", "body angular velocity about y"),
    ("r", "rad/s", "body angular velocity about z"),
    *(Var(f"Omega{i}", "rad/s", f"rotor {i} speed magnitude (T_{i} = eta_{i} k Omega_{i}^2, (7))",
          display_unit="rpm") for i in range(1, 5)),
    ("m_total", "kg", "current total mass: mass, less payload_mass after the payload drop (S2)"),
), ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r", "m_total")),
    {"theta": (-0.5 * math.pi, 0.5 * math.pi), "m_total": (0.0, None),
     **{f"Omega{i}": (0.0, None) for i in range(1, 5)}})

OUTPUT_NAMES = tuple(o.name for o in OUTPUTS)
THETA_LIMIT = 0.5 * math.pi - 1e-6  # |theta| beyond this: Gamma of (3) singular


def default_parameters(vehicle: str = "f450") -> dict[str, float]:
    """Vehicle parameters from the vehicle file plus zero initial conditions."""
    params = load_vehicle(vehicle)
    params.update({v.name: v.start for v in INITIAL_CONDITIONS})
    return params


def validate_parameters(p: dict[str, float]) -> None:
    """Raise PlantError naming the first non-physical parameter."""
    for name in (v.name for v in VEHICLE_PARAMETERS + INITIAL_CONDITIONS):
        if name not in p:
            raise PlantError(name, None, "missing parameter")
        v = p[name]
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise PlantError(name, v, "must be a finite number")
    for name in POSITIVE:
        if p[name] <= 0.0:
            raise PlantError(name, p[name], "must be > 0")
    for name in NONNEGATIVE:
        if p[name] < 0.0:
            raise PlantError(name, p[name], "must be >= 0")
    if p["payload_mass"] >= p["mass"]:
        raise PlantError("payload_mass", p["payload_mass"], f"must be < mass = {p['mass']}")
    for axis in ("xx", "yy", "zz"):
        if p["payload_I" + axis] >= p["I" + axis]:
            raise PlantError("payload_I" + axis, p["payload_I" + axis],
                             f"must be < I{axis} = {p['I' + axis]}")
    if p["ground_contact"] not in (0.0, 1.0):
        raise PlantError("ground_contact", p["ground_contact"], "must be 0 or 1")
    if abs(p["theta0"]) >= THETA_LIMIT:
        raise PlantError("theta0", p["theta0"], "pitch must lie in (-pi/2, pi/2): (3) is singular there")


class Quadrotor:
    """The plant: state, parameters and a fixed-step RK4 integrator.

    ``params`` overrides :func:`default_parameters` (the F450 vehicle file).
    Use :meth:`step` to advance and :meth:`outputs` to read the 17 outputs in
    the order of :data:`OUTPUT_NAMES`.
    """

    def __init__(self, params: dict[str, float] | None = None, vehicle: str = "f450"):
        p = default_parameters(vehicle)
        if params:
            unknown = set(params) - set(p)
            if unknown:
                raise PlantError(sorted(unknown)[0], params[sorted(unknown)[0]], "unknown plant parameter")
            p.update(params)
        validate_parameters(p)
        self.params = p
        self.reset()

    # -- set-up ---------------------------------------------------------------
    def reset(self) -> None:
        """Initial state from the parameters; mass properties before the drop."""
        p = self.params
        self.t = 0.0
        self.dropped = False
        self._set_mass(p["mass"], p["Ixx"], p["Iyy"], p["Izz"])
        ph, th, ps = p["phi0"], p["theta0"], p["psi0"]
        # body velocity from the inertial initial velocity: v_A = R^T v^I, R of (2) written out
        # as in derivatives() (plain floats: the C twin computes the same)
        cph, sph = math.cos(ph), math.sin(ph)
        cth, sth = math.cos(th), math.sin(th)
        cps, sps = math.cos(ps), math.sin(ps)
        vx, vy, vz = p["vx0"], p["vy0"], p["vz0"]
        u = cps * cth * vx + sps * cth * vy + -sth * vz
        v = (cps * sth * sph - sps * cph) * vx + (sps * sth * sph + cps * cph) * vy + cth * sph * vz
        w = (cps * sth * cph + sps * sph) * vx + (sps * sth * cph - cps * sph) * vy + cth * cph * vz
        self.state = [p["x0"], p["y0"], p["z0"], u, v, w,
                      ph, th, ps, p["p0"], p["q0"], p["r0"], 0.0, 0.0, 0.0, 0.0]
        self._thrust_cmd = (0.0, 0.0, 0.0, 0.0)
        self._eta = (1.0, 1.0, 1.0, 1.0)

    def _set_mass(self, m: float, Ixx: float, Iyy: float, Izz: float) -> None:
        p = self.params
        self.m, self.Ixx, self.Iyy, self.Izz = m, Ixx, Iyy, Izz
        rc = (p["r_Cx"], p["r_Cy"], p["r_Cz"])
        self._has_rc = any(c != 0.0 for c in rc)
        if self._has_rc:
            # constant mass matrix of (4)-(5) in the unknowns (v_A', omega'), inverted once
            rx = ((0.0, -rc[2], rc[1]), (rc[2], 0.0, -rc[0]), (-rc[1], rc[0], 0.0))
            M = [[m if i == j else 0.0 for j in range(3)] + [-m * rx[i][j] for j in range(3)]
                 for i in range(3)]
            M += [[m * rx[i][j] for j in range(3)] + [(Ixx, Iyy, Izz)[i] if i == j else 0.0
                                                      for j in range(3)] for i in range(3)]
            self._minv = _inverse(M)
            if self._minv is None:
                raise PlantError("r_Cx", rc[0], "makes the mass matrix of (4)-(5) singular (inertia "
                                 "about A too small for the centre-of-mass offset)")

    # -- the equations of motion ---------------------------------------------
    def derivatives(self, s, thrusts, omega_cmd):
        """Time derivative of the 16-state s for actual rotor thrusts (T1..T4).

        ``thrusts`` are the delivered thrusts eta_i k Omega_i^2 (7); ``omega_cmd``
        the commanded rotor speeds (only used when tau_motor > 0).
        Implements (1), (3), (4), (5) and the mixer (6).
        """
        p = self.params
        m, Ixx, Iyy, Izz, g = self.m, self.Ixx, self.Iyy, self.Izz, p["g"]
        _, _, _, u, v, w, ph, th, ps, wp, wq, wr, O1, O2, O3, O4 = s
        cph, sph = math.cos(ph), math.sin(ph)
        cth, sth = math.cos(th), math.sin(th)
        cps, sps = math.cos(ps), math.sin(ps)
        # (1) with R of (2)
        dx = cps * cth * u + (cps * sth * sph - sps * cph) * v + (cps * sth * cph + sps * sph) * w
        dy = sps * cth * u + (sps * sth * sph + cps * cph) * v + (sps * sth * cph - cps * sph) * w
        dz = -sth * u + cth * sph * v + cth * cph * w
        # (3)
        dph = wp + (sph * wq + cph * wr) * sth / cth
        dth = cph * wq - sph * wr
        dps = (sph * wq + cph * wr) / cth
        # rotors
        tau = p["tau_motor"]
        if tau > 0.0:
            dO = [(omega_cmd[i] - s[12 + i]) / tau for i in range(4)]
        else:
            dO = [0.0, 0.0, 0.0, 0.0]
        I_P = p["I_P"]
        h = I_P * (O1 - O2 + O3 - O4)                      # angular momentum of the rotors about z
        hdot = I_P * (dO[0] - dO[1] + dO[2] - dO[3])       # inertial counter-torque
        u1, u2, u3, u4 = wrench_from_thrusts(thrusts[0], thrusts[1], thrusts[2], thrusts[3],
                                             p["arm_length"], p["c_T"])
        # forces in J: gravity, thrust along -z, linear drag
        mg = m * g
        Fgx, Fgy, Fgz = -mg * sth, mg * cth * sph, mg * cth * cph
        Fx = Fgx - p["drag_x"] * u
        Fy = Fgy - p["drag_y"] * v
        Fz = Fgz - u1 - p["drag_z"] * w
        # omega x v_A
        cx, cy, cz = wq * w - wr * v, wr * u - wp * w, wp * v - wq * u
        # moments: M_T - omega x I omega - hdot z - omega x h z
        Mx = u2 - (Izz - Iyy) * wq * wr - wq * h
        My = u3 - (Ixx - Izz) * wp * wr + wp * h
        Mz = u4 - (Iyy - Ixx) * wp * wq - hdot
        if not self._has_rc:
            du, dv, dw = Fx / m - cx, Fy / m - cy, Fz / m - cz
            dp, dq, dr = Mx / Ixx, My / Iyy, Mz / Izz
        else:
            rx, ry, rz = p["r_Cx"], p["r_Cy"], p["r_Cz"]
            # omega x (omega x r_C)
            ax, ay, az = wq * rz - wr * ry, wr * rx - wp * rz, wp * ry - wq * rx
            wwx, wwy, wwz = wq * az - wr * ay, wr * ax - wp * az, wp * ay - wq * ax
            b = (Fx - m * (cx + wwx), Fy - m * (cy + wwy), Fz - m * (cz + wwz),
                 # + M_g = r_C x F_g  - m r_C x (omega x v)
                 Mx + ry * Fgz - rz * Fgy - m * (ry * cz - rz * cy),
                 My + rz * Fgx - rx * Fgz - m * (rz * cx - rx * cz),
                 Mz + rx * Fgy - ry * Fgx - m * (rx * cy - ry * cx))
            Mi = self._minv
            du, dv, dw, dp, dq, dr = (Mi[i][0] * b[0] + Mi[i][1] * b[1] + Mi[i][2] * b[2] + Mi[i][3] * b[3]
                                      + Mi[i][4] * b[4] + Mi[i][5] * b[5] for i in range(6))
        return [dx, dy, dz, du, dv, dw, dph, dth, dps, dp, dq, dr, dO[0], dO[1], dO[2], dO[3]]

    # -- integration ------------------------------------------------------------
    def set_inputs(self, T1, T2, T3, T4, eta1=1.0, eta2=1.0, eta3=1.0, eta4=1.0) -> None:
        """Hold commanded thrusts (N) and efficiencies until the next call."""
        tot = T1 + T2 + T3 + T4 + eta1 + eta2 + eta3 + eta4
        if tot - tot != 0.0:   # a non-finite input (or an overflowing sum: then none is)
            for i, v in enumerate((T1, T2, T3, T4, eta1, eta2, eta3, eta4)):
                if not math.isfinite(v):
                    raise PlantError(INPUTS[i].name, v, "input must be finite")
        # min(max(v, lo), hi) written out (what the builtins return, signed zeros included)
        Tmax = self.params["T_max"]
        T1, T2, T3, T4 = (0.0 if 0.0 > T1 else T1, 0.0 if 0.0 > T2 else T2,
                          0.0 if 0.0 > T3 else T3, 0.0 if 0.0 > T4 else T4)
        self._thrust_cmd = (Tmax if Tmax < T1 else T1, Tmax if Tmax < T2 else T2,
                            Tmax if Tmax < T3 else T3, Tmax if Tmax < T4 else T4)
        e1, e2, e3, e4 = (0.0 if 0.0 > eta1 else eta1, 0.0 if 0.0 > eta2 else eta2,
                          0.0 if 0.0 > eta3 else eta3, 0.0 if 0.0 > eta4 else eta4)
        self._eta = (1.0 if 1.0 < e1 else e1, 1.0 if 1.0 < e2 else e2,
                     1.0 if 1.0 < e3 else e3, 1.0 if 1.0 < e4 else e4)

    def step(self, t: float, dt: float) -> None:
        """Advance from t to t + dt with the held inputs (RK4, substeps <= h_max)."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise PlantError("step_size", dt, "communication step must be finite and > 0")
        p = self.params
        t_end = t + dt
        td = p["payload_drop_time"]
        if td >= 0.0 and not self.dropped and t < td <= t_end:
            if td > t:
                self._integrate(td - t)
            self._drop_payload()
            if t_end > td:
                self._integrate(t_end - td)
        else:
            self._integrate(dt)
            if td >= 0.0 and not self.dropped and td <= t:  # drop time before the first step
                self._drop_payload()
        self.t = t_end

    def _drop_payload(self) -> None:
        p = self.params
        self.dropped = True
        self._set_mass(p["mass"] - p["payload_mass"], p["Ixx"] - p["payload_Ixx"],
                       p["Iyy"] - p["payload_Iyy"], p["Izz"] - p["payload_Izz"])

    def _integrate(self, dt: float) -> None:
        """RK4 over dt through :meth:`derivatives`: every case (motor lag, r_C offset)."""
        p = self.params
        n = max(1, math.ceil(dt / p["h_max"] - 1e-9))
        h = dt / n
        k = p["k_thrust"]
        omega_cmd = [math.sqrt(T / k) for T in self._thrust_cmd]
        eta = self._eta
        s = self.state
        ideal = p["tau_motor"] == 0.0
        ground = p["ground_contact"] == 1.0
        if ideal:
            s[12:16] = omega_cmd
            thr = [eta[i] * k * omega_cmd[i] * omega_cmd[i] for i in range(4)]
        f = self.derivatives
        for _ in range(n):
            s0 = s
            if ideal:
                k1 = f(s, thr, omega_cmd)
                s2 = [a + 0.5 * h * b for a, b in zip(s, k1)]
                k2 = f(s2, thr, omega_cmd)
                s3 = [a + 0.5 * h * b for a, b in zip(s, k2)]
                k3 = f(s3, thr, omega_cmd)
                s4 = [a + h * b for a, b in zip(s, k3)]
                k4 = f(s4, thr, omega_cmd)
            else:
                def fl(x):
                    return f(x, [eta[i] * k * x[12 + i] * x[12 + i] for i in range(4)], omega_cmd)
                k1 = fl(s)
                k2 = fl([a + 0.5 * h * b for a, b in zip(s, k1)])
                k3 = fl([a + 0.5 * h * b for a, b in zip(s, k2)])
                k4 = fl([a + h * b for a, b in zip(s, k3)])
            h6 = h / 6.0
            s = [a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
            if abs(s[7]) >= THETA_LIMIT:
                self.state = s
                raise PlantError("theta", s[7], "pitch reached +-pi/2, where the Euler kinematics (3) is singular")
            if s[2] > 0.0 and ground:
                s = self._ground_contact(s, s0)
        for i, v in enumerate(s):
            if not math.isfinite(v):
                raise PlantError(STATE_NAMES[i], v, "state became non-finite")
        self.state = s

    @staticmethod
    def _ground_contact(s, s0):
        """The vehicle reached the ground plane Z = 0: an inelastic contact without sliding.

        Position is projected back to Z = 0 and the velocity of A is set to zero
        (no bounce); a vehicle that was already resting on the ground at the start
        of the substep (``s0``) also keeps its horizontal position (static friction:
        without it, a tilted thrust below the weight made it creep by a h / 2 per
        substep). Attitude and body rates are left to (3) and (5).
        Not one of the paper's equations: the paper's vehicle takes off from the
        origin, and without a ground a controller whose mass estimate is low sinks
        below Z = 0 before its thrust builds up.
        """
        s = list(s)
        if s0[2] >= 0.0:
            s[0], s[1] = s0[0], s0[1]
        s[2] = 0.0
        s[3] = s[4] = s[5] = 0.0
        return s

    # -- outputs ---------------------------------------------------------------
    def outputs(self) -> tuple:
        """The 17 outputs in the order of OUTPUT_NAMES (inertial velocity = R v_A)."""
        s = self.state
        ph, th, ps = s[6], s[7], s[8]
        u, v, w = s[3], s[4], s[5]
        cph, sph = math.cos(ph), math.sin(ph)
        cth, sth = math.cos(th), math.sin(th)
        cps, sps = math.cos(ps), math.sin(ps)
        vx = cps * cth * u + (cps * sth * sph - sps * cph) * v + (cps * sth * cph + sps * sph) * w
        vy = sps * cth * u + (sps * sth * sph + cps * cph) * v + (sps * sth * cph - cps * sph) * w
        vz = -sth * u + cth * sph * v + cth * cph * w
        return (s[0], s[1], s[2], vx, vy, vz, ph, th, ps, s[9], s[10], s[11],
                s[12], s[13], s[14], s[15], self.m)


def _inverse(M):
    """Inverse of the square matrix M (list of rows) by Gauss-Jordan elimination with partial
    pivoting (the first row of largest |pivot|), in plain floats so that the C twin
    (plant/quadrotor.c, inverse()) computes the same bits; None if a pivot is 0."""
    n = len(M)
    a = [list(row) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(M)]
    for c in range(n):
        piv, best = c, abs(a[c][c])
        for r in range(c + 1, n):
            if abs(a[r][c]) > best:
                piv, best = r, abs(a[r][c])
        if best == 0.0:
            return None
        a[c], a[piv] = a[piv], a[c]
        d = a[c][c]
        a[c] = [x / d for x in a[c]]
        for r in range(n):
            if r != c:
                f = a[r][c]
                a[r] = [x - f * y for x, y in zip(a[r], a[c])]
    return tuple(tuple(row[n:]) for row in a)


STATE_NAMES = ("x", "y", "z", "u_body", "v_body", "w_body", "phi", "theta", "psi",
               "p", "q", "r", "Omega1", "Omega2", "Omega3", "Omega4")


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R of (2): body -> inertial, 3-2-1 sequence."""
    cph, sph, cth, sth, cps, sps = (math.cos(phi), math.sin(phi), math.cos(theta),
                                    math.sin(theta), math.cos(psi), math.sin(psi))
    Rz = np.array([[cps, -sps, 0.0], [sps, cps, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cth, 0.0, sth], [0.0, 1.0, 0.0], [-sth, 0.0, cth]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cph, -sph], [0.0, sph, cph]])
    return Rz @ Ry @ Rx


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """Gamma of (3)."""
    cph, sph, cth, tth = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sph * tth, cph * tth], [0.0, cph, -sph], [0.0, sph / cth, cph / cth]])


def control_input_matrix(q: np.ndarray, m: float, Ixx: float, Iyy: float, Izz: float) -> np.ndarray:
    """G(q) of (11) (6x4) at generalized coordinates q = (r_A, phi, theta, psi).

    Written in the project's thrust convention (thrust along body -z), so the
    first column is -R e_3 / m; the rank is unaffected by that sign.
    """
    R = rotation_matrix(q[3], q[4], q[5])
    G = np.zeros((6, 4))
    G[:3, 0] = -R[:, 2] / m
    G[3:, 1:] = euler_rate_matrix(q[3], q[4]) @ np.diag([1.0 / Ixx, 1.0 / Iyy, 1.0 / Izz])
    return G

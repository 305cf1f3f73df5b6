"""What every autopilot shares: the interface, beliefs, allocation, outer-loop geometry.

The common controller interface (the FMU variable names):

* inputs: the measured state ``MEASUREMENTS`` (x_m ... Omega4_m) and the
  reference ``REFERENCES`` (x_ref ... psi_ddot_ref);
* outputs: ``OUTPUTS`` = T1..T4 (N, commanded rotor thrusts), u1..u4 (the
  wrench after saturation, N and N m), phi_ref, theta_ref (rad, from the
  outer loop);
* parameters: the controller's beliefs ``BELIEFS`` (mass_hat, ...) and its
  gains (declared by each controller, values in ``controllers/gains/<name>.toml``).

Timing: ``step(t, dt, meas, ref)`` computes the command at t from the
measurement and reference at t, returns it (held by the plant over
[t, t + dt)), and integrates any adaptive law across [t, t + dt] for the next
call (RK4, as the paper does).

Frames as in :mod:`plant.quadrotor`: Z down, thrust along body -z.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from plant.mixer import thrusts_from_wrench, wrench_from_thrusts
from modelkit.schema import Codes, Var, bounded, finite_inputs, table, typed
from plant.vehicles import load_vehicle

GAINS_DIR = Path(__file__).parent / "gains"

MEASUREMENTS = table(
    ("x_m", "m", "measured position X (inertial, Z down)"),
    ("y_m", "m", "measured position Y"),
    ("z_m", "m", "measured position Z (altitude = -z)"),
    ("vx_m", "m/s", "measured inertial velocity X"),
    ("vy_m", "m/s", "measured inertial velocity Y"),
    ("vz_m", "m/s", "measured inertial velocity Z"),
    ("phi_m", "rad", "measured roll angle"),
    ("theta_m", "rad", "measured pitch angle"),
    ("psi_m", "rad", "measured yaw angle (any branch: errors are wrapped)"),
    ("p_m", "rad/s", "measured body rate p"),
    ("q_m", "rad/s", "measured body rate q"),
    ("r_m", "rad/s", "measured body rate r"),
    *(Var(f"Omega{i}_m", "rad/s", f"measured speed of rotor {i}", display_unit="rpm") for i in range(1, 5)),
)

REFERENCES = table(
    ("x_ref", "m", "reference position X"),
    ("y_ref", "m", "reference position Y"),
    ("z_ref", "m", "reference position Z (Z down)"),
    ("psi_ref", "rad", "reference yaw"),
    ("vx_ref", "m/s", "reference velocity X"),
    ("vy_ref", "m/s", "reference velocity Y"),
    ("vz_ref", "m/s", "reference velocity Z"),
    ("psi_dot_ref", "rad/s", "reference yaw rate"),
    ("ax_ref", "m/s2", "reference acceleration X"),
    ("ay_ref", "m/s2", "reference acceleration Y"),
    ("az_ref", "m/s2", "reference acceleration Z"),
    ("psi_ddot_ref", "rad/s2", "reference yaw acceleration"),
)

OUTPUTS = bounded(table(
    ("T1", "N", "commanded thrust of rotor 1, clipped to [0, T_max_hat]; 0 until the first step"),
    ("T2", "N", "commanded thrust of rotor 2"),
    ("T3", "N", "commanded thrust of rotor 3"),
    ("T4", "N", "commanded thrust of rotor 4"),
    ("u1", "N", "total thrust after saturation, mixer (6)"),
    ("u2", "N.m", "roll moment after saturation"),
    ("u3", "N.m", "pitch moment after saturation"),
    ("u4", "N.m", "yaw moment after saturation"),
    ("phi_ref", "rad", "reference roll from the outer loop"),
    ("theta_ref", "rad", "reference pitch from the outer loop"),
), {"T1": (0.0, None), "T2": (0.0, None), "T3": (0.0, None), "T4": (0.0, None), "u1": (0.0, None)})

# the beliefs: NAME_hat estimates the vehicle file's NAME (g: g itself); defaults from the F450 file
BELIEFS = bounded(table(
    ("mass_hat", "kg", "controller's estimate of the mass"),
    ("Ixx_hat", "kg.m2", "estimate of Ixx"),
    ("Iyy_hat", "kg.m2", "estimate of Iyy"),
    ("Izz_hat", "kg.m2", "estimate of Izz"),
    ("arm_length_hat", "m", "estimate of the arm length (mixer inverse)"),
    ("c_T_hat", "m", "estimate of the torque-to-thrust ratio (mixer inverse)"),
    ("k_thrust_hat", "N.s2/rad2", "estimate of the thrust coefficient"),
    ("T_max_hat", "N", "thrust limit per rotor used to clip the command"),
    ("I_P_hat", "kg.m2", "estimate of the propeller inertia"),
    ("g", "m/s2", "gravitational acceleration"),
), {n: (0.0, None) for n in ("mass_hat", "Ixx_hat", "Iyy_hat", "Izz_hat", "arm_length_hat", "c_T_hat",
                             "k_thrust_hat", "T_max_hat", "g")})   # each > 0 (Controller.__init__)

MEASUREMENT_NAMES = tuple(m.name for m in MEASUREMENTS)
REFERENCE_NAMES = tuple(r.name for r in REFERENCES)
OUTPUT_NAMES = tuple(o.name for o in OUTPUTS)
BELIEF_NAMES = tuple(b.name for b in BELIEFS)
TWO_PI = 2.0 * math.pi


def default_beliefs(vehicle: str = "f450") -> dict[str, float]:
    """Beliefs equal to a vehicle file's values (scenarios bias them)."""
    v = load_vehicle(vehicle)
    return {name: v[name.removesuffix("_hat")] for name in BELIEF_NAMES}


def load_gains(controller: str) -> dict:
    """The gain set of a controller: ``controllers/gains/<controller>.toml``, each value as
    written: numbers as floats, a switch's true / false as a bool, an Enumeration gain's item
    name (``allocation = "prioritised"``) as a str; the controller's table types them
    (:class:`Controller`, ``Var.with_start``)."""
    path = GAINS_DIR / f"{controller}.toml"
    with open(path, "rb") as f:
        data = tomllib.load(f)
    return {k: v if isinstance(v, (bool, str)) else float(v)
            for k, v in data.get("gains", data).items() if not isinstance(v, dict)}


def wrap_angle(a: float) -> float:
    """a reduced to [-pi, pi): yaw errors never produce a 2 pi jump."""
    return (a + math.pi) % TWO_PI - math.pi


class Controller:
    """Base of every autopilot.

    Subclasses set ``NAME`` (the gains file stem) and ``GAINS`` (a table of
    ``modelkit.schema.Var(name, unit, description[, start])`` rows; the values come from
    ``controllers/gains/<NAME>.toml``; a row's start gives only its type, as in every table:
    a float (the default) a Real gain, a bool a switch (Boolean), a ``Codes`` member a choice
    among named laws (Enumeration)), implement :meth:`validate` (raise
    ValueError naming a parameter) and :meth:`compute` returning the wrench
    and the outer-loop angles.  :meth:`step` is the per-step entry point.
    """

    NAME = ""
    GAINS: tuple = ()
    # declared ranges of gains (name -> (min, max), inclusive; the FMU's min / max): the names
    # validate() refuses outside them (its strict "> 0" declares min 0)
    GAIN_RANGES: dict = {}
    # adapted quantities a user may watch: table (name, unit, description), values from adapted()
    ADAPTED: tuple = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # the one table shape (modelkit.schema.Var), whatever was written, with the declared ranges
        cls.GAINS = bounded(table(*cls.GAINS), cls.GAIN_RANGES)
        cls.ADAPTED = table(*cls.ADAPTED)

    def __init__(self, params: dict[str, float] | None = None):
        p = default_beliefs()
        p.update(load_gains(self.NAME))
        if params:
            unknown = sorted(set(params) - set(p))
            if unknown:
                raise ValueError(f"{unknown[0]} = {params[unknown[0]]!r}: unknown parameter of {self.NAME}")
            p.update(params)
        p = self.typed_values(p)
        for k, v in p.items():
            if not math.isfinite(v):
                raise ValueError(f"{k} = {v!r}: must be finite")
        for name in ("mass_hat", "Ixx_hat", "Iyy_hat", "Izz_hat", "arm_length_hat", "k_thrust_hat",
                     "T_max_hat", "g"):
            if p[name] <= 0.0:
                raise ValueError(f"{name} = {p[name]!r}: must be > 0")
        if p["c_T_hat"] <= 0.0:
            raise ValueError(f"c_T_hat = {p['c_T_hat']!r}: must be > 0 (mixer (6) invertible iff l c_T != 0)")
        self.p = p
        self.validate()
        # the gain ALLOCATION_GAIN of the laws that have it (checked by check_allocation in validate())
        self._prioritised = p.get("allocation", Allocation.clip) == Allocation.prioritised
        self.reset()

    @classmethod
    def parameter_table(cls) -> tuple:
        """Every parameter with its default as the row's start: the beliefs (the default
        vehicle's values, :func:`default_beliefs`), then the gains (``controllers/gains/<NAME>.toml``,
        :func:`load_gains`). The FMU's parameters are these rows (``fmus/quadfmu_slave.controller_tables``)."""
        beliefs, gains = default_beliefs(), load_gains(cls.NAME)
        return (tuple(b.with_start(beliefs[b.name]) for b in BELIEFS)
                + tuple(g.with_start(gains[g.name]) for g in cls.GAINS))

    @classmethod
    def typed_values(cls, values: dict) -> dict:
        """``values`` (beliefs and gains, e.g. a gains file's :func:`load_gains`) each as its row's
        type (``modelkit.schema.typed``: floats, bools, ints); names not in the tables as given."""
        rows = {v.name: v for v in BELIEFS + cls.GAINS}
        return {k: typed(rows[k].start, v, k) if k in rows else v for k, v in values.items()}

    # -- to override ---------------------------------------------------------------
    def validate(self) -> None:
        """Raise ValueError naming the gain that makes the design ill-posed."""

    def reset(self) -> None:
        """Reset internal (adaptive, integral) states."""

    def adapted(self) -> tuple:
        """Current values of ``ADAPTED`` (after the last :meth:`step`: the states at t + dt)."""
        return ()

    def compute(self, t: float, dt: float, meas, ref):
        """Return (u1, u2, u3, u4, phi_ref, theta_ref) at t; integrate states over dt."""
        raise NotImplementedError

    # -- the per-step entry point ---------------------------------------------------------
    def step(self, t: float, dt: float, meas, ref) -> tuple:
        """Command at t: (T1..T4, u1..u4 after saturation, phi_ref, theta_ref)."""
        finite_inputs(MEASUREMENT_NAMES, meas, t)
        finite_inputs(REFERENCE_NAMES, ref, t)
        u1, u2, u3, u4, phi_ref, theta_ref = self.compute(t, dt, meas, ref)
        p = self.p
        l, cT = p["arm_length_hat"], p["c_T_hat"]
        T1, T2, T3, T4 = (allocate_prioritised if self._prioritised else allocate)(u1, u2, u3, u4, l, cT,
                                                                                p["T_max_hat"])
        w1, w2, w3, w4 = wrench_from_thrusts(T1, T2, T3, T4, l, cT)
        return (T1, T2, T3, T4, w1, w2, w3, w4, phi_ref, theta_ref)


def allocate(u1, u2, u3, u4, arm_length, c_T, T_max):
    """Rotor thrusts from the wrench: inverse of (6), clipped to [0, T_max]."""
    T1, T2, T3, T4 = thrusts_from_wrench(u1, u2, u3, u4, arm_length, c_T)
    # min(max(T, 0), T_max) written out (what the builtins return, signed zeros and NaN included)
    T1, T2, T3, T4 = (0.0 if 0.0 > T1 else T1, 0.0 if 0.0 > T2 else T2,
                      0.0 if 0.0 > T3 else T3, 0.0 if 0.0 > T4 else T4)
    return (T_max if T_max < T1 else T1, T_max if T_max < T2 else T2,
            T_max if T_max < T3 else T3, T_max if T_max < T4 else T4)


class Allocation(Codes):
    """How the rotor thrusts are found from the wrench: the inverse of (6) clipped per rotor, or
    prioritised (roll and pitch, then thrust, then yaw) when the rotors saturate."""
    clip = 0
    prioritised = 1


# the gain of a law that chooses its allocation (every shipped law); a law without it clips per rotor
ALLOCATION_GAIN = ("allocation", "1", "clip (0): inverse of (6) clipped per rotor to [0, T_max_hat]; prioritised "
                                      "(1): roll and pitch, then thrust, then yaw (controllers/README.md)",
                   Allocation.prioritised)


def check_allocation(p: dict) -> None:
    """ValueError unless the gain ``allocation`` is an item of :class:`Allocation` (an FMU's
    setInteger may give any integer)."""
    if p["allocation"] not in (0, 1):
        raise ValueError(f"allocation = {p['allocation']!r}: must be 0 (inverse of (6) clipped per rotor) or 1 "
                         f"(prioritised: roll and pitch, then thrust, then yaw)")


def allocate_prioritised(u1, u2, u3, u4, arm_length, c_T, T_max):
    """Rotor thrusts from the wrench with priorities when the rotors saturate: roll and pitch
    first, then the collective thrust, then yaw (what flight stacks do; controllers/README.md).

    With a = u1/4, b = u2/(2l), c = u3/(2l), d = u4/(4 c_T) the inverse of (6) is
    (a + c - d, a - b + d, a - c - d, a + b + d).  1. roll and pitch: if max(|b|, |c|) > T_max/2
    both are scaled by the same factor (the moment's direction kept); 2. thrust: a clamped to
    [m, T_max - m], m = max(|b|, |c|), so that a +- b, a +- c lie in [0, T_max]; 3. yaw: d clamped
    to what the four rotors have left.  Continuous in the wrench, and the inverse of (6) itself
    whenever no clamp acts (in particular wherever (6) is feasible with a in [m, T_max - m]: every
    unsaturated flight here).  The result is clipped to [0, T_max] (rounding)."""
    a = 0.25 * u1
    b = u2 / (2.0 * arm_length)
    c = u3 / (2.0 * arm_length)
    d = u4 / (4.0 * c_T)
    h = 0.5 * T_max
    ab, ac = abs(b), abs(c)
    m = ac if ac > ab else ab
    if m > h:
        k = h / m
        b, c, m = b * k, c * k, h
    hi = T_max - m
    a = m if a < m else (hi if a > hi else a)
    T1, T2, T3, T4 = a + c, a - b, a - c, a + b
    d_hi = min(T_max - T2, T_max - T4, T1, T3)
    d_lo = -min(T2, T4, T_max - T1, T_max - T3)
    d = d_lo if d < d_lo else (d_hi if d > d_hi else d)
    T1, T2, T3, T4 = T1 - d, T2 + d, T3 - d, T4 + d
    T1, T2, T3, T4 = (0.0 if 0.0 > T1 else T1, 0.0 if 0.0 > T2 else T2,
                      0.0 if 0.0 > T3 else T3, 0.0 if 0.0 > T4 else T4)
    return (T_max if T_max < T1 else T1, T_max if T_max < T2 else T2,
            T_max if T_max < T3 else T3, T_max if T_max < T4 else T4)


def attitude_from_acceleration(ax: float, ay: float, az: float, psi_ref: float,
                               m_hat: float, g: float, max_tilt: float):
    """Outer loop geometry of Example 2, (S6)-(S10), in the project's frames.

    Given a desired inertial acceleration (ax, ay, az) (Z down), the thrust
    vector must be -u1 R e3 = m (a - g e3), so u1 = m |g e3 - a| and the
    virtual inputs of (S7)-(S8) are u_x = -m ax / u1, u_y = -m ay / u1 (the
    minus sign: thrust along body -z).  (S9)-(S10) then give

        sin phi_ref = u_x sin psi_ref - u_y cos psi_ref,
        sin theta_ref cos phi_ref = u_x cos psi_ref + u_y sin psi_ref.

    Angles are clipped to +-max_tilt.  Returns (phi_ref, theta_ref, u1).
    """
    fz = g - az
    if fz < 0.1 * g:  # never ask for thrust pointing down: keep a vertical component
        fz = 0.1 * g
    u1 = m_hat * math.sqrt(ax * ax + ay * ay + fz * fz)
    ux = -m_hat * ax / u1
    uy = -m_hat * ay / u1
    sps, cps = math.sin(psi_ref), math.cos(psi_ref)
    s_phi = ux * sps - uy * cps
    phi = math.asin(min(max(s_phi, -1.0), 1.0))
    s_th = (ux * cps + uy * sps) / math.cos(phi)
    theta = math.asin(min(max(s_th, -1.0), 1.0))
    phi = min(max(phi, -max_tilt), max_tilt)
    theta = min(max(theta, -max_tilt), max_tilt)
    return phi, theta, u1


def attitude_rates_from_acceleration(ax: float, ay: float, az: float, psi_ref: float,
                                     dax: float, day: float, daz: float, psi_dot_ref: float,
                                     g: float, max_tilt: float):
    """Time derivatives (phi_ref', theta_ref') of :func:`attitude_from_acceleration` along
    (ax', ay', az', psi_ref'): the chain rule through (S9)-(S10), analytic (tested against finite
    differences).  A clipped angle (|angle| at max_tilt) has rate 0; so has the vertical component
    where it is floored at 0.1 g.  m_hat cancels as in the angles themselves."""
    fz, dfz = g - az, -daz
    if fz < 0.1 * g:
        fz, dfz = 0.1 * g, 0.0
    n = math.sqrt(ax * ax + ay * ay + fz * fz)
    dn = (ax * dax + ay * day + fz * dfz) / n
    ux, uy = -ax / n, -ay / n
    dux = -(dax * n - ax * dn) / (n * n)
    duy = -(day * n - ay * dn) / (n * n)
    sps, cps = math.sin(psi_ref), math.cos(psi_ref)
    s_phi = min(max(ux * sps - uy * cps, -1.0), 1.0)
    ds_phi = dux * sps - duy * cps + (ux * cps + uy * sps) * psi_dot_ref
    phi = math.asin(s_phi)
    cphi = math.cos(phi)
    dphi = ds_phi / cphi if cphi > 1e-9 else 0.0
    q = ux * cps + uy * sps
    dq = dux * cps + duy * sps + (-ux * sps + uy * cps) * psi_dot_ref
    s_th = q / cphi
    ds_th = (dq * cphi + q * math.sin(phi) * dphi) / (cphi * cphi)
    s_th_c = min(max(s_th, -1.0), 1.0)
    cth = math.sqrt(max(1.0 - s_th_c * s_th_c, 0.0))
    dth = ds_th / cth if cth > 1e-9 else 0.0
    if abs(phi) >= max_tilt:
        dphi = 0.0
    if abs(math.asin(s_th_c)) >= max_tilt:
        dth = 0.0
    return dphi, dth


def horizontal_acceleration_estimate(phi: float, theta: float, psi: float, az_ref: float, g: float):
    """Inertial horizontal acceleration (ax, ay) implied by the measured attitude if the altitude loop
    tracks its reference (vertical acceleration az_ref): the thrust per unit mass is
    (g - az_ref) / (cos phi cos theta) along -R e3, so a_xy = -(g - az_ref) (R e3)_xy / (R e3)_z
    with R of (2).  Independent of the mass estimate."""
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    sps, cps = math.sin(psi), math.cos(psi)
    k = -(g - az_ref) / (cph * cth)
    return k * (cph * sth * cps + sph * sps), k * (cph * sth * sps - sph * cps)


class ReferenceJerk:
    """Backward difference of the reference acceleration (ax_ref, ay_ref, az_ref) between two
    controller calls: the reference jerk the attitude-reference rates need (the common interface
    carries the reference up to the acceleration).  0 at the first call and whenever time does not
    advance."""

    __slots__ = ("t", "a")

    def __init__(self):
        self.t = None
        self.a = (0.0, 0.0, 0.0)

    def __call__(self, t: float, ref) -> tuple:
        a = (ref[8], ref[9], ref[10])
        if self.t is None or not t > self.t:
            j = (0.0, 0.0, 0.0)
        else:
            h = 1.0 / (t - self.t)
            j = ((a[0] - self.a[0]) * h, (a[1] - self.a[1]) * h, (a[2] - self.a[2]) * h)
        self.t, self.a = t, a
        return j


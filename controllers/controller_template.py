"""Template of a controller: copy this file to start a new autopilot.

A working, deliberately simple law (PD position loop with an altitude integrator, through the exact attitude geometry of
Example 2, PD attitude loop) that shows every part of the contract; it flies a hover and is
checked like the shipped controllers by ``tests/fmus/test_components.py``.  It is not one of the
project's controllers: ``quadfmu.components`` skips ``*_template.py`` modules, so it has no FMU
and no scenarios.

To add a controller ``my_law`` (controllers/README.md "How to add a controller"):

1. ``cp controllers/controller_template.py controllers/my_law.py``; rename the class, set
   ``NAME = "my_law"``, declare your gains in ``GAINS`` and write ``validate``, ``reset`` and
   ``compute`` (cite the paper's equations in the docstrings).
2. ``cp controllers/gains/template.toml controllers/gains/my_law.toml``: ``[gains]`` with
   exactly the names of ``GAINS`` (the conformance test checks it), a comment per gain on how
   it was chosen; one set for every scenario.
3. The FMU script: write :data:`FMU_SCRIPT` (with your names) to ``fmus/my_law_fmu.py``.
4. The C twin ``controllers/my_law.c`` (fmus/c/README.md "How to add a model"; start from
   ``controllers/pid.c``: the shared ``common.c`` does the base's checks, the mixer and the
   Example 2 outer loop) and its twin cases in ``tests/native_controller_cases.py``.
5. Tests: ``quadfmu.closed_loop.run_closed_loop`` flies it in process; ``tests/fmus/test_components.py`` picks it up
   by itself (gains file, FMU script, C twin, units, finite outputs at hover).
6. ``python scenarios/generate.py`` writes its scenarios (``table1_my_law.toml``, ...): commit them.

Interface (``controllers.common``): ``compute(t, dt, meas, ref)`` gets the measurement
(``MEASUREMENT_NAMES``: x_m .. Omega4_m, inertial Z down) and the reference
(``REFERENCE_NAMES``: x_ref .. psi_ddot_ref) at t and returns the wrench
(u1 [N], u2, u3, u4 [N m]) and the outer loop's (phi_ref, theta_ref); the base allocates the
rotor thrusts with the beliefs (``self.p["mass_hat"]``, ...), clips them and checks the inputs
are finite.  Internal states (integrators, adaptive laws) advance across [t, t + dt] inside
``compute``; ``reset`` sets them to their initial values.
"""
from __future__ import annotations

from controllers.common import Controller, attitude_from_acceleration, wrap_angle
from modelkit.schema import Var

# What to write to fmus/<NAME>_fmu.py (tests/fmus/test_components.py runs this very text).
FMU_SCRIPT = '''\
"""Template.fmu: the template controller (controllers.controller_template), common interface."""
from quadfmu_slave import ControllerSlave, controller_tables

from controllers.controller_template import TemplateController


class Template(ControllerSlave):
    CONTROLLER = TemplateController
    PARAMETERS, INPUTS, OUTPUTS = controller_tables(TemplateController)
'''


class TemplateController(Controller):
    """Template PD autopilot: PD position loop (plus an altitude integrator) through the exact
    geometry (S9)-(S10) of Example 2, PD attitude loop on the Euler angles (small-angle moments)."""

    NAME = "template"
    GAINS = (
        Var("kp_pos", "1/s2", "position P gain (desired acceleration per m of error)"),
        Var("kd_pos", "1/s", "position D gain (per m/s of velocity error)"),
        Var("ki_z", "1/s3", "altitude I gain: removes the steady error of a wrong mass belief (>= 0)"),
        Var("kp_att", "1/s2", "roll and pitch P gain (angular acceleration per rad)"),
        Var("kd_att", "1/s", "roll and pitch D gain (per rad/s)"),
        Var("kp_yaw", "1/s2", "yaw P gain (wrapped yaw error)"),
        Var("kd_yaw", "1/s", "yaw D gain"),
        Var("max_tilt", "rad", "clip of phi_ref and theta_ref (0 < max_tilt < pi/2)"),
    )

    def validate(self) -> None:
        p = self.p
        for name in ("kp_pos", "kd_pos", "kp_att", "kd_att", "kp_yaw", "kd_yaw"):
            if not p[name] > 0.0:
                raise ValueError(f"{name} = {p[name]!r}: must be > 0")
        if not p["ki_z"] >= 0.0:
            raise ValueError(f"ki_z = {p['ki_z']!r}: must be >= 0")
        if not 0.0 < p["max_tilt"] < 1.5707963267948966:
            raise ValueError(f"max_tilt = {p['max_tilt']!r}: must lie in (0, pi/2)")

    def reset(self) -> None:
        self.xi_z = 0.0   # the altitude integrator: its value at the start of the next step

    def compute(self, t, dt, meas, ref):
        p = self.p
        kp, kd = p["kp_pos"], p["kd_pos"]
        ax = ref[8] + kp * (ref[0] - meas[0]) + kd * (ref[4] - meas[3])
        ay = ref[9] + kp * (ref[1] - meas[1]) + kd * (ref[5] - meas[4])
        ez = ref[2] - meas[2]
        az = ref[10] + kp * ez + kd * (ref[6] - meas[5]) + p["ki_z"] * self.xi_z
        self.xi_z += ez * dt   # across [t, t + dt], the measurement held (Euler: exact for a held input)
        phi_ref, theta_ref, u1 = attitude_from_acceleration(ax, ay, az, ref[3], p["mass_hat"], p["g"],
                                                            p["max_tilt"])
        phi, theta, psi, rp, rq, rr = meas[6], meas[7], meas[8], meas[9], meas[10], meas[11]
        u2 = p["Ixx_hat"] * (p["kp_att"] * (phi_ref - phi) - p["kd_att"] * rp)
        u3 = p["Iyy_hat"] * (p["kp_att"] * (theta_ref - theta) - p["kd_att"] * rq)
        u4 = p["Izz_hat"] * (p["kp_yaw"] * wrap_angle(ref[3] - psi) + p["kd_yaw"] * (ref[7] - rr))
        return u1, u2, u3, u4, phi_ref, theta_ref

"""Template of a reference trajectory: copy this file to start a new one.

A working, deliberately small trajectory (a back-and-forth along X at constant altitude,
x_ref = A (1 - cos(2 pi t / T))) with the contract every trajectory meets: ``at(t)`` returns
the 18 floats named by ``controllers.trajectories.REF_NAMES`` (position, yaw and their
analytic derivatives up to snap; inertial Z down, altitude = -z_ref).  The controllers read
the first 12.  ``tests/fmus/test_components.py`` checks the derivatives by finite differences and
runs :data:`FMU_SCRIPT` against the adapter contract.  Not one of the project's FMUs.

Two ways to ship a trajectory ``my_path``:

* in ``Trajectory.fmu`` (what scenarios select with ``trajectory = CODE`` or ``"my_path"``): put
  the class in ``controllers/trajectories.py``, give it a member of ``TrajectoryKind`` (the FMU's
  Enumeration items) and a branch in ``make_trajectory``, add its parameters to ``PARAMETERS``
  there, the same branch to the C twin ``controllers/trajectories.c`` (same operations in the
  same order), a case to ``tests/models/test_trajectories.py`` (finite differences, continuity) and a
  twin case to ``tests/fmus/test_native.py``;
* as an FMU of its own: ``cp controllers/trajectory_template.py controllers/my_path.py``,
  write :data:`FMU_SCRIPT` (with your names and ``MODEL_MODULE = "controllers.my_path"``) to
  ``fmus/my_path_fmu.py`` and its C twin ``controllers/my_path.c`` (fmus/c/README.md "How to
  add a model"; ``tests/fmus/test_components.py`` fails for an FMU without one).

Nothing may jump: a reference handed to a controller should be smooth (this template starts
with a step in acceleration, A w^2 at t = 0, which its docstring says; the shipped trajectories
blend their starts, see controllers/trajectories.py).  Yaw here is constant.
"""
from __future__ import annotations

import math

from modelkit.schema import Var, checked, merged

PARAMETERS = (
    Var("amplitude", "m", "half the excursion A along X: x_ref = A (1 - cos(2 pi t / T))", 1.0),
    Var("period", "s", "period T of the back-and-forth, > 0", 10.0),
    Var("altitude", "m", "constant altitude (-z_ref)", 1.0),
    Var("yaw", "rad", "constant reference yaw", 0.0),
)

# What to write to fmus/<name>_fmu.py (tests/fmus/test_components.py runs this very text).
FMU_SCRIPT = '''\
"""BackAndForth.fmu: thin adapter over controllers.trajectory_template.TemplateTrajectory."""
from quadfmu_slave import TimeSignalSlave

from controllers.trajectory_template import PARAMETERS, TemplateTrajectory
from controllers.trajectories import OUTPUTS


class BackAndForth(TimeSignalSlave):
    """Back-and-forth along X at constant altitude with analytic derivatives;
    doStep(t, h) outputs the reference at t, held over [t, t + h)."""

    description = " ".join(__doc__.split())
    PARAMETERS = PARAMETERS
    OUTPUTS = OUTPUTS

    def make_model(self, params):
        return TemplateTrajectory(params)

    def signal(self, t):
        return self.model.at(t)
'''

class TemplateTrajectory:
    """x_ref = A (1 - cos w t), w = 2 pi / T; y_ref = 0, z_ref = -altitude; yaw constant."""

    def __init__(self, params: dict | None = None):
        p = merged(PARAMETERS, params, "trajectory")
        self.a = checked(p, "amplitude")
        self.w = 2.0 * math.pi / checked(p, "period", positive=True)
        self.z = -checked(p, "altitude")
        self.yaw = checked(p, "yaw")

    def at(self, t: float) -> tuple:
        """The 18 values of controllers.trajectories.REF_NAMES at t."""
        a, w = self.a, self.w
        c, s = math.cos(w * t), math.sin(w * t)
        x, vx, ax = a * (1.0 - c), a * w * s, a * w * w * c
        jx, sx = -a * w ** 3 * s, -a * w ** 4 * c
        return (x, 0.0, self.z, self.yaw,          # x_ref y_ref z_ref psi_ref
                vx, 0.0, 0.0, 0.0,                 # vx_ref vy_ref vz_ref psi_dot_ref
                ax, 0.0, 0.0, 0.0,                 # ax_ref ay_ref az_ref psi_ddot_ref
                jx, 0.0, 0.0,                      # jerk
                sx, 0.0, 0.0)                      # snap

"""Trajectory.fmu: thin adapter over controllers.trajectories (reference and derivatives)."""
from quadfmu_slave import TimeSignalSlave

from controllers.trajectories import OUTPUTS, PARAMETERS, make_trajectory


class Trajectory(TimeSignalSlave):
    """Reference trajectory with analytic derivatives (velocity, acceleration,
    jerk, snap; yaw and its rates): 0 hover, 1 the paper's cylindrical spiral
    (1 m/s, climb 0.15 m/s), 2 circle, 3 the flight-test mission (take-off to
    2 m, hold, descent to 1 m, circle of 1.5 m at 1 m/s).  Inertial Z down
    (altitude = -z_ref).  doStep(t, h) outputs the reference at t, held over
    [t, t + h); after initialisation, the reference at the start time.  See
    controllers/trajectories.py.
    """

    description = " ".join(__doc__.split())
    MODEL_MODULE = "controllers.trajectories"   # the C twin: controllers/trajectories.c
    PARAMETERS = PARAMETERS
    OUTPUTS = OUTPUTS

    def make_model(self, params):
        return make_trajectory(params)

    def signal(self, t):
        return self.model.at(t)

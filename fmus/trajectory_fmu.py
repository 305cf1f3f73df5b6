"""Trajectory.fmu: thin adapter over controllers.trajectories (reference and derivatives)."""
from quadfmu_slave import ModelSlave

from controllers.trajectories import OUTPUTS, PARAMETERS, REF_NAMES, make_trajectory


class Trajectory(ModelSlave):
    """Reference trajectory with analytic derivatives (velocity, acceleration,
    jerk, snap; yaw and its rates): 0 hover, 1 the paper's cylindrical spiral
    (1 m/s, climb 0.15 m/s), 2 circle, 3 the flight-test mission (take-off to
    2 m, hold, descent to 1 m, circle of 1.5 m at 1 m/s).  Inertial Z down
    (altitude = -z_ref).  doStep(t, h) outputs the reference at t, held over
    [t, t + h); after initialisation, the reference at the start time.  See
    controllers/trajectories.py.
    """

    description = " ".join(__doc__.split())
    PARAMETERS = PARAMETERS
    OUTPUTS = tuple((n, u, d, 0.0) for n, u, d in OUTPUTS)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start_time = float(start_time)

    def setup(self):
        self.model = make_trajectory(self.parameter_values())
        self._publish(getattr(self, "_start_time", 0.0))

    def step(self, t, dt):
        self._publish(t)

    def _publish(self, t):
        self.__dict__.update(zip(REF_NAMES, self.model.at(t)))

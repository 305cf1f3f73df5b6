"""QuadrotorPlant.fmu: thin adapter over plant.quadrotor.Quadrotor."""
from quadfmu_slave import ModelSlave

from plant.quadrotor import INITIAL_CONDITIONS, INPUTS, OUTPUT_NAMES, OUTPUTS, VEHICLE_PARAMETERS, \
    Quadrotor, default_parameters

_DEFAULTS = default_parameters("f450")


class QuadrotorPlant(ModelSlave):
    """Rigid quadrotor with thin-disc propellers, equations (1)-(7) of the paper.

    Frames: inertial Z down, body z down, 3-2-1 Euler angles; thrust along
    body -z (hover: T_i = m g / 4).  Fixed-step RK4 with substeps <= h_max;
    any communication step size.  psi is reported unwrapped.
    """

    description = " ".join(__doc__.split())
    MODEL_MODULE = "plant.quadrotor"   # the C twin: plant/quadrotor.c
    PARAMETERS = tuple(v.with_start(_DEFAULTS[v.name]) for v in VEHICLE_PARAMETERS + INITIAL_CONDITIONS)
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS

    def setup(self):
        self.model = Quadrotor(self.parameter_values())
        self._publish()

    def step(self, t, dt):
        m = self.model
        m.set_inputs(self.T1, self.T2, self.T3, self.T4, self.eta1, self.eta2, self.eta3, self.eta4)
        m.step(t, dt)
        self._publish()

    def _publish(self):
        self.__dict__.update(zip(OUTPUT_NAMES, self.model.outputs()))

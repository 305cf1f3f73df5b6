"""Faults.fmu: thin adapter over plant.faults.RotorFaults (propeller efficiency schedule)."""
from quadfmu_slave import ModelSlave

from plant.faults import OUTPUTS, PARAMETERS, RotorFaults

_NAMES = tuple(o[0] for o in OUTPUTS)


class Faults(ModelSlave):
    """Loss of propeller efficiency: outputs eta1..eta4 for the plant's
    efficiency inputs.  Up to 3 faults (rotor 1..4, start time, final
    efficiency, ramp time or step); faults on the same rotor multiply.
    doStep(t, h) outputs eta at t, held over [t, t + h).  See plant/faults.py.
    """

    description = " ".join(__doc__.split())
    PARAMETERS = PARAMETERS
    OUTPUTS = OUTPUTS

    def setup(self):
        self.model = RotorFaults(self.parameter_values())
        self._publish(getattr(self, "_start_time", 0.0))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start_time = float(start_time)

    def step(self, t, dt):
        self._publish(t)

    def _publish(self, t):
        self.__dict__.update(zip(_NAMES, self.model.efficiencies(t)))

"""Faults.fmu: thin adapter over plant.faults.RotorFaults (propeller efficiency schedule)."""
from quadfmu_slave import TimeSignalSlave

from plant.faults import OUTPUTS, PARAMETERS, RotorFaults


class Faults(TimeSignalSlave):
    """Loss of propeller efficiency: outputs eta1..eta4 for the plant's
    efficiency inputs.  Up to 3 faults (rotor 1..4, start time, final
    efficiency, ramp time or step); faults on the same rotor multiply.
    doStep(t, h) outputs eta at t, held over [t, t + h).  See plant/faults.py.
    """

    description = " ".join(__doc__.split())
    MODEL_MODULE = "plant.faults"   # the C twin: plant/faults.c
    PARAMETERS = PARAMETERS
    OUTPUTS = OUTPUTS

    def make_model(self, params):
        return RotorFaults(params)

    def signal(self, t):
        return self.model.efficiencies(t)

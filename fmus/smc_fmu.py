"""SMC.fmu: the sliding mode control autopilot (controllers.smc), common controller interface."""
from quadfmu_slave import ControllerSlave, controller_tables

from controllers.smc import SlidingModeController


class SMC(ControllerSlave):
    CONTROLLER = SlidingModeController
    PARAMETERS, INPUTS, OUTPUTS = controller_tables(SlidingModeController)

"""PID.fmu: the cascaded PID baseline autopilot (controllers.pid), common controller interface."""
from quadfmu_slave import ControllerSlave, controller_tables

from controllers.pid import CascadedPIDController


class PID(ControllerSlave):
    CONTROLLER = CascadedPIDController
    PARAMETERS, INPUTS, OUTPUTS = controller_tables(CascadedPIDController)

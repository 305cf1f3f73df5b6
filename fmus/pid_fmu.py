"""PID.fmu: the cascaded PID baseline autopilot (controllers.pid), common controller interface."""
from quadfmu_slave import ControllerSlave

from controllers.pid import CascadedPIDController


class PID(ControllerSlave):
    CONTROLLER = CascadedPIDController

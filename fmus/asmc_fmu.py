"""ASMC.fmu: adaptive sliding mode control, (36)-(43) (controllers/asmc.py),
with the common controller interface."""
from quadfmu_slave import ControllerSlave, controller_tables

from controllers.asmc import ASMCController


class ASMC(ControllerSlave):
    CONTROLLER = ASMCController
    PARAMETERS, INPUTS, OUTPUTS = controller_tables(ASMCController)

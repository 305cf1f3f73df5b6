"""MRAC.fmu: model reference adaptive control with integral feedback, (24)-(35)
(controllers/mrac.py), with the common controller interface."""
from quadfmu_slave import ControllerSlave, controller_tables

from controllers.mrac import MRACController


class MRAC(ControllerSlave):
    CONTROLLER = MRACController
    PARAMETERS, INPUTS, OUTPUTS = controller_tables(MRACController)

"""Generic orchestrator test FMU: logs an error in exitInitializationMode, returns OK
(as pythonfmu-based FMUs do for bad parameters), and fails every step."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status


class InitLog(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Logs an error at initialization"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="output"))

    def exit_initialization_mode(self):
        self.log("bad parameter: deliberately", Fmi2Status.error)

    def do_step(self, current_time, step_size):
        self.log("instance failed earlier", Fmi2Status.error)
        return False

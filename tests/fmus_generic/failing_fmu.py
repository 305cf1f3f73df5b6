"""Generic orchestrator test FMU that fails on purpose at t >= fail_at.

mode 0: logs an error and returns False from do_step (fmi2Error)
mode 1: raises inside do_step (fmi2Fatal)
mode 2: outputs NaN
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class Failing(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Fails on purpose"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.fail_at = 1.0
        self.mode = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="t of the step"))
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable, description="failure time"))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable, description="failure kind"))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at:
            if self.mode == 0:
                self.log(f"deliberate failure at t={current_time}", Fmi2Status.error)
                return False
            if self.mode == 1:
                raise RuntimeError(f"deliberate exception at t={current_time}")
            self.y = float("nan")
            return True
        self.y = current_time
        return True

"""Generic orchestrator test FMU: outputs its own communication time.

Discrete convention: doStep(t, h) sets ``time = t + offset`` (valid over [t, t+h)).
Before the first step (after initialization) ``time`` is -1.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class ClockSource(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Outputs the time of its last communication point"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = -1.0
        self.offset = 0.0
        self.register_variable(Real("time", causality=Fmi2Causality.output,
                                    description="t of the last doStep plus offset"))
        self.register_variable(Real("offset", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable,
                                    description="added to t"))

    def do_step(self, current_time, step_size):
        self.time = current_time + self.offset
        return True

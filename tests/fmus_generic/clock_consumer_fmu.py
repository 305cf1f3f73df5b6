"""Generic orchestrator test FMU: samples its input at each communication point.

doStep(t, h): y = u (as set at t), t_step = t, n = number of steps so far.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ClockConsumer(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Samples its input"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.t_step = -1.0
        self.n = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="sampled input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="u as seen at t"))
        self.register_variable(Real("t_step", causality=Fmi2Causality.output, description="t of the last doStep"))
        self.register_variable(Real("n", causality=Fmi2Causality.output, description="steps taken"))

    def do_step(self, current_time, step_size):
        self.y = self.u
        self.t_step = current_time
        self.n += 1.0
        return True

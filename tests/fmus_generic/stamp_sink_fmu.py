"""Generic orchestrator test FMU: the sink of the exact-timing probe of the link models.

doStep(t, h): y = u and age_y = age (both as set at t), t_step = t. Fed by a ClockSource's
``time`` (the stamp: the send time of the sample it holds) and by a connection's ``age_to``.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class StampSink(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Samples a stamp and its age"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = -1.0
        self.age = -1.0
        self.y = -1.0
        self.age_y = -1.0
        self.t_step = -1.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="the stamp received"))
        self.register_variable(Real("age", causality=Fmi2Causality.input, description="its age (age_to)"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="u as seen at t"))
        self.register_variable(Real("age_y", causality=Fmi2Causality.output, description="age as seen at t"))
        self.register_variable(Real("t_step", causality=Fmi2Causality.output, description="t of the last doStep"))

    def do_step(self, current_time, step_size):
        self.y = self.u
        self.age_y = self.age
        self.t_step = current_time
        return True

"""Generic orchestrator test FMU, continuous-time: dx/dt = u (u held over the step).

After exitInitializationMode x = x0 and t_now = start time; after doStep(t, h)
x is the state at t + h and t_now = t + h.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Integrator(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Integrator dx/dt = u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.x = 0.0
        self.x0 = 0.0
        self.t_now = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="derivative"))
        self.register_variable(Real("x", causality=Fmi2Causality.output, description="state"))
        self.register_variable(Real("t_now", causality=Fmi2Causality.output, description="time of the state"))
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description="initial state"))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.t_now = start_time

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        self.x += self.u * step_size
        self.t_now = current_time + step_size
        return True

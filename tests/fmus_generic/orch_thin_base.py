"""Base class for thin_fmu.py (bundled as a project file): the FMU module itself then
defines no function, which is what triggers pythonfmu 0.7.0's findClass refcount bug."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ThinBase(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Counts its steps"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = 0.0
        self.register_variable(Real("n", causality=Fmi2Causality.output, description="steps"))

    def do_step(self, current_time, step_size):
        self.n += 1.0
        return True

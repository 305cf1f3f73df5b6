"""Generic orchestrator test FMU with typed and unit-carrying variables (units are
added to modelDescription.xml by the test fixture: pos [m], in_m [m], in_s [s])."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class TypedIO(Fmi2Slave):
    author = "quadfmu orchestrator tests"
    description = "Typed inputs and outputs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.pos = 0.0
        self.in_m = 0.0
        self.in_s = 0.0
        self.count = 0
        self.k_in = 0
        self.gain = 1.0
        self.word = "a,\"b\""
        self.register_variable(Real("pos", causality=Fmi2Causality.output, description="position"))
        self.register_variable(Real("in_m", causality=Fmi2Causality.input, description="a length"))
        self.register_variable(Real("in_s", causality=Fmi2Causality.input, description="a duration"))
        self.register_variable(Integer("count", causality=Fmi2Causality.output, description="steps"))
        self.register_variable(Integer("k_in", causality=Fmi2Causality.input, description="integer input"))
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable, description="gain"))
        self.register_variable(String("word", causality=Fmi2Causality.output, description="a String output"))

    def do_step(self, current_time, step_size):
        self.pos = self.gain * (self.in_m + self.in_s)
        self.count += 1
        self.word = f"a,\"b\" {self.count}"
        return True

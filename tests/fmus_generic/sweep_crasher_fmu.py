"""Generic test FMU for `quadfmu sweep` isolation: misbehaves on purpose at t >= crash_at.

mode 0: well behaved (y = t)
mode 1: raises inside do_step (the run ends failed: fmi2Fatal)
mode 2: os._exit(3): the host process dies at once
mode 3: segmentation fault (reads address 0 through ctypes)
sleep: wall-clock seconds every step takes (a slow run: tests that interrupt or kill one)
"""
import os
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class SweepCrasher(Fmi2Slave):
    author = "quadfmu sweep tests"
    description = "Kills or fails its host on purpose"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.crash_at = 0.5
        self.mode = 0
        self.sleep = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="t of the step"))
        self.register_variable(Real("crash_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable, description="time of misbehaviour"))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable, description="0 ok, 1 raise, 2 exit, 3 segfault"))
        self.register_variable(Real("sleep", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable, description="wall seconds per step"))

    def do_step(self, current_time, step_size):
        if self.sleep > 0:
            time.sleep(self.sleep)
        if current_time >= self.crash_at:
            if self.mode == 1:
                raise RuntimeError(f"deliberate exception at t={current_time}")
            if self.mode == 2:
                os._exit(3)
            if self.mode == 3:
                import ctypes

                ctypes.string_at(0)
        self.y = current_time
        return True

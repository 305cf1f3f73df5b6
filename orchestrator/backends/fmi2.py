"""FMI 2.0 co-simulation through fmpy's FMU2Slave: instantiation with the shared logger,
and the hot path (SetReal, DoStep, GetReal through prebuilt ctypes arguments)."""
from __future__ import annotations

import ctypes
from pathlib import Path

from . import pythonfmu_fixes
from .fmi import FmiInstance, slave_class
from .fmilog import SINKS, shared_fmi2_logger


# SetReal / DoStep / GetReal through prototypes without argtypes, called with ctypes objects
# built once (raw_prototype; for pythonfmu FMUs the GIL-keeping one): ctypes' per-argument
# conversion is the larger part of a call's cost (benchmarks/run.py, "FMI calls").
# RunOptions.raw_calls False: fmpy's prototypes (``_step``, the reference path
# tests/orchestrator/test_fast_paths.py compares with).


def raw_prototype(f):
    """The same C function as a CFUNCTYPE without argtypes (ctypes still releases the GIL
    around the call: a C FMU does not block the host's other threads)."""
    return ctypes.CFUNCTYPE(f.restype)(ctypes.cast(f, ctypes.c_void_p).value)


class Fmi2Instance(FmiInstance):
    SET_CALLS = {"real": "fmi2SetReal", "int": "fmi2SetInteger", "bool": "fmi2SetBoolean",
                 "str": "fmi2SetString"}
    EXIT_INIT, TERMINATE, FREE, GET_REAL = ("fmi2ExitInitializationMode", "fmi2Terminate",
                                            "fmi2FreeInstance", "fmi2GetReal")
    DO_STEP = "fmi2DoStep"
    ACCESSORS = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
                 "String": "String"}

    def _instantiate(self, start: float) -> None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions)

        info = self.info
        self.fmu = slave_class(FMU2Slave, self.options.cache_function_tables)(guid=info.guid, unzipDirectory=self.unzip_dir,
                                          modelIdentifier=info.model_identifier, instanceName=self.name)
        cb = fmi2CallbackFunctions()
        SINKS[self.name.encode("utf-8")] = self
        cb.logger = shared_fmi2_logger()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # noqa: BLE001 - proxy only formats varargs
            pass
        self._callbacks = cb
        self.failed_call = "fmi2Instantiate"
        if info.is_pythonfmu:
            pythonfmu_fixes.compensate_pythonfmu_findclass(Path(self.unzip_dir) / "resources")
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.instantiated = True
        self.failed_call = "fmi2SetupExperiment"
        self.fmu.setupExperiment(startTime=start)
        self.failed_call = "fmi2EnterInitializationMode"
        self.fmu.enterInitializationMode()

    def _setters(self) -> dict:
        f = self.fmu
        return {"real": f.setReal, "int": f.setInteger, "bool": f.setBoolean, "str": f.setString}

    def _bind(self, fn: dict, n_in: int, n_out: int) -> None:
        self._set = fn["fmi2SetReal"]
        self._get = fn["fmi2GetReal"]
        self._do = fn["fmi2DoStep"]
        # arguments as ctypes objects built once: valid for both kinds of prototype
        self._c_arg = ctypes.c_void_p(self.fmu.component)
        self._n_in_arg, self._n_out_arg = ctypes.c_size_t(n_in), ctypes.c_size_t(n_out)
        self._fn_addr = {n: ctypes.cast(fn[n], ctypes.c_void_p).value
                         for n in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")}
        opts = self.options
        if not opts.raw_calls:
            self.step = self._step
            self._own_step = self.step
            return
        self.keep_gil = self.info.is_pythonfmu and opts.keep_gil_for_pythonfmu
        proto = pythonfmu_fixes.keep_gil if self.keep_gil else raw_prototype
        self._set, self._get, self._do = (proto(f) for f in (self._set, self._get, self._do))
        self.step = self._raw_step()
        self._own_step = self.step   # a step replaced later (a wrapper, a test hook) must run

    def call_failed(self, call: str, st: int, t: float, h: float, t_end: float | None = None) -> int:
        """The Python path's answer to a hot call made outside it (the C executor) that returned ``st`` > Warning: the same handler as ``_raw_step``'s (the
        failed call, fmi2Terminated after a Discard of fmi2DoStep); the status to hand on."""
        if call == "fmi2DoStep":
            return self._step_failed(call, st, t, h)
        return self._bad(call, st)

    def _step_failed(self, call: str, st: int, t: float, h: float) -> int:
        """Discard from fmi2DoStep with fmi2Terminated true: the FMU asks to end the
        simulation (its outputs valid at fmi2LastSuccessfulTime, as fmpy's master reads them).
        Not for an FMU that logged an error (a failed step), nor for a pythonfmu FMU (pythonfmu
        0.7.0 answers fmi2Terminated true after any do_step() that returned False)."""
        if call == "fmi2DoStep" and st == 2 and not self.n_errors and not self.info.is_pythonfmu:
            from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
            try:
                if self.fmu.getBooleanStatus(fmi2Terminated):
                    return self._terminated(self.fmu.getRealStatus(fmi2LastSuccessfulTime))
            except Exception:  # noqa: BLE001 - the status query is optional: a failed step
                pass
        return self._bad(call, st)

    def _read_outputs(self) -> int:
        return self._get(self._c_arg, self._out_vr, self._n_out_arg, self._out_buf)

    def _step(self, t: float, h: float) -> int:
        c = self.fmu.component
        worst = 0
        if self._n_in:
            st = self._set(c, self._in_vr, self._n_in, self.in_buf)
            if st > 1:
                return self._bad("fmi2SetReal", st)
            worst = st
        st = self._do(c, t, h, 1)
        if st > 1:
            return self._step_failed("fmi2DoStep", st, t, h)
        if st > worst:
            worst = st
        st = self._get(c, self._out_vr, self._n_out, self._out_buf)
        if st > 1:
            return self._bad("fmi2GetReal", st)
        self.vals = self._out_buf[:]
        return st if st > worst else worst

    def _raw_step(self):
        """``_step`` through the prototypes without argtypes (every argument a ctypes object
        built once, bound with the functions as closure names: no attribute lookup per call)."""
        set_, do, get, bad, failed = self._set, self._do, self._get, self._bad, self._step_failed
        c, in_vr, n_in, buf = self._c_arg, self._in_vr, self._n_in_arg, self.in_buf
        out_vr, n_out, out = self._out_vr, self._n_out_arg, self._out_buf
        has_inputs, dbl, inst = bool(self._n_in), ctypes.c_double, self

        def step(t: float, h: float) -> int:
            worst = 0
            if has_inputs:
                st = set_(c, in_vr, n_in, buf)
                if st > 1:
                    return bad("fmi2SetReal", st)
                worst = st
            st = do(c, dbl(t), dbl(h), 1)
            if st > 1:
                return failed("fmi2DoStep", st, t, h)
            if st > worst:
                worst = st
            st = get(c, out_vr, n_out, out)
            if st > 1:
                return bad("fmi2GetReal", st)
            inst.vals = out[:]
            return st if st > worst else worst
        return step


FmiInstance.VERSIONS[2] = Fmi2Instance

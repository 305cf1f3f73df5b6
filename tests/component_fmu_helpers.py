"""Helper for the sensor, fault and trajectory FMU tests: bad parameters at
initialisation through fmpy's low-level API, with the FMU's log captured
(the conftest's ``low_level`` fixture prints the log instead)."""
from __future__ import annotations

import shutil
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)



def _capturing_callbacks(log: list):
    def logger(component, instance, status, category, message):
        log.append((status, message.decode("utf-8", "replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


FMI2_ERROR = 3


def set_typed(fmu, md, values: dict) -> None:
    """FMI 2.0 set of each value with its variable's declared type (Real, Integer and
    Enumeration (fmi2SetInteger), Boolean)."""
    var = {v.name: v for v in md.modelVariables}
    by_type: dict = {}
    for n, x in values.items():
        by_type.setdefault(var[n].type, []).append((var[n].valueReference, x))
    for t, items in by_type.items():
        vrs, xs = [i[0] for i in items], [i[1] for i in items]
        if t == "Real":
            fmu.setReal(vrs, [float(x) for x in xs])
        elif t in ("Integer", "Enumeration"):
            assert all(x == int(x) for x in xs), f"integer variables set to {xs}"
            fmu.setInteger(vrs, [int(x) for x in xs])
        else:
            fmu.setBoolean(vrs, [bool(x) for x in xs])


def get_typed(fmu, md, names) -> list:
    """FMI 2.0 get of each variable with its declared type: floats, ints, bools."""
    var = {v.name: v for v in md.modelVariables}
    get = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Enumeration": fmu.getInteger,
           "Boolean": fmu.getBoolean}
    return [get[var[n].type]([var[n].valueReference])[0] for n in names]


def init_error(path, params: dict) -> str:
    """Initialise with bad parameters and try one doStep.

    The shared base (fmus/quadfmu_slave.py) logs bad parameters with fmi2Error
    at exitInitializationMode and fails every doStep; the FMU binary's wrapper
    (fmus/native/quadfmu_pyboot.c) turns that into an fmi2Error status of
    exitInitializationMode and of every later doStep.  Asserts exactly that
    and returns the error messages logged at initialisation."""
    path = str(path)
    name = Path(path).stem
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(path)
    log: list = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bad")
    cb = _capturing_callbacks(log)
    fmu.instantiate(loggingOn=True, callbacks=cb)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        set_typed(fmu, md, params)
        try:
            fmu.exitInitializationMode()
        except Exception as err:  # noqa: BLE001 - fmpy raises on a non-OK status
            assert "status 3" in str(err), f"{name}: {err}"
        else:
            raise AssertionError(f"{name}: exitInitializationMode returned OK for {params}")
        at_init = [m for status, m in log if status == FMI2_ERROR]
        assert at_init, f"{name}: no error logged at initialisation for {params}"
        for _ in range(2):  # a host that keeps calling gets errors, not a crash
            try:
                fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
            except Exception as err:  # noqa: BLE001
                assert "status 3" in str(err), f"{name}: {err}"
            else:
                raise AssertionError(f"{name}: doStep succeeded after bad parameters {params}")
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    return " ".join(at_init)

"""Helpers for the controller FMU tests (SMC.fmu, PID.fmu): every FMU instance
runs in its own fresh interpreter (multiprocessing, spawn).

Why: in one process, a *second* instantiation of SMC.fmu (pythonfmu 0.7.0,
fmpy's FMU2Slave) after a first instance was freed segfaults inside
pythonfmu's PySlaveInstance constructor (whether or not the extracted
directory is kept), which would take a pytest(-xdist) worker down with it.
One instance per spawned process avoids it and keeps the test isolated.
"""
from __future__ import annotations

import multiprocessing
import shutil
from concurrent.futures import ProcessPoolExecutor


def in_fresh_process(func, *args):
    """Run ``func(*args)`` (a module-level function) in a new spawned interpreter."""
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as ex:
        return ex.submit(func, *args).result(timeout=120)


def fmu_run(path, params, inputs, dts, input_names, output_names):
    """Instantiate once, set ``params`` (each with its declared type), then for each k: setReal(inputs[k]), doStep(t, dts[k]), getReal(outputs)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = str(path)
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="ctrl")
    fmu.instantiate(loggingOn=False)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if params:
            from component_fmu_helpers import set_typed

            set_typed(fmu, md, params)   # switches Boolean, choices Enumeration, the rest Real
        fmu.exitInitializationMode()
        in_vr = [vr[n] for n in input_names]
        out_vr = [vr[n] for n in output_names]
        out, t = [], 0.0
        for u, dt in zip(inputs, dts):
            fmu.setReal(in_vr, [float(v) for v in u])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            out.append(list(fmu.getReal(out_vr)))
            t += dt
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    return out


def fmu_init_error(path, params):
    """Bad parameters: the error logged at exitInitializationMode (doStep must fail too)."""
    from component_fmu_helpers import init_error

    return init_error(path, params)


def fmu_variables(path) -> dict:
    """Validate the FMU with fmpy (no problems allowed) and return its variables by name."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(path)) == []
    return {v.name: v for v in read_model_description(str(path)).modelVariables}


def assert_fmu_matches_python(path, controller_cls, params, inputs, dts) -> None:
    """The FMU (fresh process, low-level API) gives bit-identical outputs to the Python call."""
    from controllers.common import MEASUREMENT_NAMES, OUTPUT_NAMES, REFERENCE_NAMES

    out = in_fresh_process(fmu_run, str(path), params, inputs, dts,
                           MEASUREMENT_NAMES + REFERENCE_NAMES, OUTPUT_NAMES)
    ctrl = controller_cls(params)
    t = 0.0
    assert len(out) == len(inputs)
    for u, dt, y in zip(inputs, dts, out):
        assert y == list(ctrl.step(t, dt, u[:16], u[16:]))   # bit-identical
        t += dt

"""canGetAndSetFMUstate really covers the whole internal state of every FMU:
get the state, step, restore, step again -> identical outputs (twice)."""
from __future__ import annotations

import pytest

from interop_support import DT, SCRIPTS, fmpy_instance, fmu_path, input_rows, variables


@pytest.mark.parametrize("script", SCRIPTS)
def test_get_set_fmu_state_restores_everything(fmu_dir, script):
    from fmpy import read_model_description

    path = fmu_path(fmu_dir, script)
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate, f"{path.name}: canGetAndSetFMUstate not declared"
    _, inputs, outputs = variables(md)
    in_vr = [v.valueReference for v in inputs]
    out_vr = [v.valueReference for v in outputs]
    rows = input_rows(md, inputs, 30)
    with fmpy_instance(path, md, "state") as fmu:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                if in_vr:
                    fmu.setReal(in_vr, rows[k])
                fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
                out.append(fmu.getReal(out_vr))
            return out

        run(0, 10)
        state = fmu.getFMUstate()
        first = run(10, 30)
        fmu.setFMUstate(state)
        second = run(10, 30)
        fmu.setFMUstate(state)  # the same state restores again
        third = run(10, 30)
        fmu.freeFMUstate(state)
        assert first == second == third, f"{path.name}: outputs after restoring the state differ"
        if in_vr:  # (an FMU without inputs may be idle at its defaults, e.g. Faults with no fault)
            assert first[0] != first[-1], f"{path.name}: outputs constant: the test would prove nothing"
        fmu.terminate()


def test_pythonfmu_default_state_would_not_be_enough(fmu_dir):
    """Why the override in fmus/quadfmu_slave.py exists: with pythonfmu's default
    (registered variables only) the plant's integrator state is not restored."""
    import sys

    from pythonfmu import Fmi2Slave

    from quadfmu.build import FMU_SOURCES

    sys.path.insert(0, str(FMU_SOURCES))
    try:
        from quadrotor_plant_fmu import QuadrotorPlant
    finally:
        sys.path.remove(str(FMU_SOURCES))
    outs = [v.name for v in QuadrotorPlant.OUTPUTS]

    def trajectory(get, put):
        s = QuadrotorPlant(instance_name="p")
        s.exit_initialization_mode()
        for name in ("T1", "T2", "T3", "T4"):
            setattr(s, name, 4.0)  # above hover (the plant rests on the ground at z = 0)
        s.do_step(0.0, 0.01)
        state = get(s)
        s.do_step(0.01, 0.01)
        a = [getattr(s, n) for n in outs]
        put(s, state)
        s.do_step(0.01, 0.01)
        return a, [getattr(s, n) for n in outs]

    a, b = trajectory(QuadrotorPlant._get_fmu_state, QuadrotorPlant._set_fmu_state)
    assert a == b
    a, b = trajectory(Fmi2Slave._get_fmu_state, Fmi2Slave._set_fmu_state)
    assert a != b

"""Every FMU runs in libcosim (the Open Simulation Platform's master, through
libcosimpy, in a subprocess) and gives fmpy's outputs bit-identically for the
same constant inputs and the same times.  libcosim counts time in integer
nanoseconds; measured: its calls are reproduced bit for bit by
doStep(t_k, t_{k+1} - t_k) with t_k = k * 10**7 / 1e9, a step size that can
differ from 0.01 in the last bit, which shows in the plant's outputs; with
k * 0.01 and 0.01 the plant differed in the last bit from step 2 on.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from interop_support import DT, NSTEPS, SCRIPTS, fmpy_instance, fmu_path, input_rows, variables

RUNNER = Path(__file__).parents[1] / "libcosim_run.py"


def _fmpy_constant_inputs(path, md, initial, out_vr):
    with fmpy_instance(path, md) as fmu:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal(list(initial), list(initial.values()))
        fmu.exitInitializationMode()
        rows = []
        ns = round(DT * 1e9)
        for k in range(NSTEPS):
            t = k * ns / 1e9  # libcosim's times (see the module docstring)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * ns / 1e9 - t)
            rows.append(fmu.getReal(out_vr))
        fmu.terminate()
    return rows


@pytest.mark.parametrize("script", SCRIPTS)
def test_libcosim_matches_fmpy(fmu_dir, script):
    from fmpy import read_model_description

    path = fmu_path(fmu_dir, script)
    md = read_model_description(str(path))
    params, inputs, outputs = variables(md)
    initial = {v.valueReference: float(v.start) for v in params}
    initial.update(zip((v.valueReference for v in inputs), input_rows(md, inputs, 1)[0]))
    out_vr = [v.valueReference for v in outputs]
    spec = {"dt": DT, "nsteps": NSTEPS, "initial": initial, "outputs": out_vr}
    res = subprocess.run([sys.executable, str(RUNNER), str(path)], input=json.dumps(spec),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, f"{path.name}: libcosim run failed:\n{res.stderr[-3000:]}"
    cosim = json.loads(res.stdout.strip().splitlines()[-1])
    ref = _fmpy_constant_inputs(path, md, initial, out_vr)
    assert len(cosim) == len(ref) and "step failed" not in cosim, cosim[-1]
    for k, (a, b) in enumerate(zip(cosim, ref)):
        for name, x, y in zip((v.name for v in outputs), a, b):
            assert x == y or (math.isnan(x) and math.isnan(y)), f"{path.name} step {k} {name}: {x!r} != {y!r}"

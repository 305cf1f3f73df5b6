"""FMUs surviving a careless host: a second free and a call after free
on our FMUs (native FMI 2.0 and 3.0, pythonfmu) through fmpy, and calls out of order, answer
with an error status (a message where the instance can still log), never a crash."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hostile_support import NATIVE, ROOT, _limits

HOST = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

path, kind = sys.argv[1], sys.argv[2]
md = read_model_description(path)
unzip = extract(path)
vr = {v.name: v.valueReference for v in md.modelVariables}

def make():
    cls = FMU3Slave if kind == "fmi3" else FMU2Slave
    f = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="careless")
    if kind == "fmi3":
        f.instantiate(loggingOn=True, logMessage=lambda *a: print(a[-1].decode() if isinstance(a[-1], bytes)
                                                                  else a[-1]))
        f.enterInitializationMode(startTime=0.0)
    else:
        f.instantiate(loggingOn=True, callbacks=None)
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
    f.exitInitializationMode()
    return f

def status(call):
    try:
        call()
        return 0
    except Exception as e:
        return getattr(e, "status", repr(e))

def set_real(f, vrs, values):
    return (f.setFloat64 if kind == "fmi3" else f.setReal)(vrs, values)

def free(f):
    (f.fmi3FreeInstance if kind == "fmi3" else f.fmi2FreeInstance)(f.component)

out = {}
f = make()
free(f)
free(f)                      # a second free: must not abort ("double free") nor crash
out["double_free"] = "survived"
g = make()
free(g)
out["step_after_free"] = status(lambda: g.doStep(0.0, 0.01))
out["set_after_free"] = status(lambda: set_real(g, [vr["yaw"]], [0.5]))
h = make()                   # each rule on an instance of its own (an error state is sticky)
out["step_ok"] = status(lambda: h.doStep(0.0, 0.01))
out["set_parameter_after_init"] = status(lambda: set_real(h, [vr["yaw"]], [1.0]))
k = make()
out["set_output"] = status(lambda: set_real(k, [vr["x_ref"]], [1.0]))
m = make()
m.doStep(0.0, 0.01)
m.terminate()
out["step_after_terminate"] = status(lambda: m.doStep(0.01, 0.01))
for x in (h, k, m):
    free(x)
print(json.dumps(out))
"""

KINDS = {"native-fmi2": (NATIVE / "Trajectory.fmu", "fmi2"),
         "native-fmi3": (NATIVE / "fmi3" / "Trajectory.fmu", "fmi3"),
         "pythonfmu": (ROOT / "build" / "fmus" / "Trajectory.fmu", "fmi2")}


@pytest.mark.parametrize("kind", list(KINDS))
def test_row15_16_careless_host_gets_error_statuses_never_a_crash(kind, fmu_dir, tmp_path):
    path, version = KINDS[kind]
    res = subprocess.run([sys.executable, "-c", HOST, str(path), version], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path, preexec_fn=_limits(None))
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    out = json.loads(res.stdout.strip().splitlines()[-1])
    error = 3   # fmi2Error == fmi3Error
    assert out["double_free"] == "survived"
    assert out["step_ok"] == 0, out
    for call in ("step_after_free", "set_after_free", "set_output", "set_parameter_after_init",
                 "step_after_terminate"):
        assert out[call] == error, (kind, call, out)
    assert "x_ref is an output and cannot be set" in res.stdout, res.stdout   # the live ones log why

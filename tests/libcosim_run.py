"""Run one FMU in libcosim (libcosimpy) and print its outputs after every step as JSON.

    python libcosim_run.py FMU < spec.json
spec: {"dt": s, "nsteps": n, "initial": {vr: value}, "outputs": [vr, ...]}; the
initial values (parameters and inputs) are set as libcosim initial values, so the
inputs are constant.  Run in a subprocess by tests/fmus/test_interop_libcosim.py."""
import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

spec = json.load(sys.stdin)
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(step_size=round(spec["dt"] * 1e9))
idx = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="inst"))
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
for vr, value in spec["initial"].items():
    ex.real_initial_value(idx, int(vr), float(value))
rows = []
for _ in range(spec["nsteps"]):
    if not ex.step(step_count=1):
        rows.append("step failed")
        break
    rows.append(obs.last_real_values(idx, spec["outputs"]))
print(json.dumps(rows))

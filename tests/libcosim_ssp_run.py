"""Run an SSP archive in libcosim (libcosimpy) and print the outputs after every step as JSON.

    python libcosim_ssp_run.py < spec.json
spec: {"ssp": path, "nsteps": n, "outputs": {instance: [vr, ...]}}; prints
{instance: [[value per vr] per step]}.  libcosim reads the archive itself (components,
parameter values, connections, the osp:FixedStepAlgorithm / osp:StepSizeHint annotations).
Run in a subprocess by tests/orchestrator/test_interop_libcosim_loop.py."""
import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

spec = json.load(sys.stdin)
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(spec["ssp"])
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
index = {name: ex.slave_index_from_instance_name(name) for name in spec["outputs"]}
rows = {name: [] for name in spec["outputs"]}
for _ in range(spec["nsteps"]):
    if not ex.step(step_count=1):
        print(json.dumps({"error": "step failed"}))
        sys.exit(1)
    for name, vrs in spec["outputs"].items():
        rows[name].append(obs.last_real_values(index[name], vrs))
print(json.dumps(rows))

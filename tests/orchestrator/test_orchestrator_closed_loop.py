"""A closed loop of the project's FMUs (build/fmus, built by `quadfmu build`) through the
orchestrator: plant (continuous) + sensor + trajectory + controller + faults at 200 Hz.
Skipped when the FMUs have not been built."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator import load_run, run_scenario

FMUS = Path(__file__).resolve().parents[2] / "build" / "fmus"
NEEDED = ("QuadrotorPlant", "Sensor", "Trajectory", "PID", "Faults")

pytestmark = pytest.mark.skipif(not all((FMUS / f"{n}.fmu").exists() for n in NEEDED),
                                reason="project FMUs not built (quadfmu build)")

LOOP = """
name = "closed-loop-smoke"
stop = 3.0
seed = 1
[instances.plant]
fmu = "{d}/QuadrotorPlant.fmu"
continuous = true
record = ["x", "y", "z", "phi", "theta", "psi"]
[instances.sensor]
fmu = "{d}/Sensor.fmu"
rate = 150
[instances.traj]
fmu = "{d}/Trajectory.fmu"
rate = 200
parameters = {{ trajectory = 0 }}
[instances.ctrl]
fmu = "{d}/PID.fmu"
rate = 200
[instances.faults]
fmu = "{d}/Faults.fmu"
rate = 200
[[connections]]
from = "plant"
to = "sensor"
vars = "*"
[[connections]]
from = "sensor"
to = "ctrl"
vars = "*"
delay = 0.004
[[connections]]
from = "traj"
to = "ctrl"
vars = "*"
[[connections]]
from = "ctrl"
to = "plant"
vars = "*"
[[connections]]
from = "faults"
to = "plant"
vars = "*"
[[stop_when]]
expr = "abs(plant.phi) > 1.396 or abs(plant.theta) > 1.396"
status = "crashed"
"""


def test_closed_loop_of_project_fmus_runs_and_backends_agree(tmp_path):
    scen = tmp_path / "loop.toml"
    scen.write_text(LOOP.format(d=FMUS))
    # the fmi run goes through the CLI in a fresh process (the command line end to end, and
    # independent of what other tests of this worker loaded into the shared interpreter)
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(scen), "--out",
                           str(tmp_path / "fmi"), "--quiet"], capture_output=True, text=True, timeout=300,
                          cwd=Path(__file__).resolve().parents[2])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "COMPLETED" in proc.stdout
    b = run_scenario(scen, out_dir=tmp_path / "py", backend="python")
    assert b.status == "completed", b.message
    for name in ("plant", "sensor", "traj", "ctrl", "faults"):
        fa = (tmp_path / "fmi" / f"{name}.csv").read_bytes()
        assert fa == (tmp_path / "py" / f"{name}.csv").read_bytes(), name
    d = load_run(tmp_path / "fmi")
    # the plant was advanced to every 150 Hz and 200 Hz point
    assert set(d["sensor"]["time"]) <= set(d["plant"]["time"])
    assert set(d["ctrl"]["time"]) <= set(d["plant"]["time"])
    assert len(d["plant"]["time"]) == 1 + len(set(d["sensor"]["time"]) | set(d["ctrl"]["time"])
                                              | set(d["faults"]["time"]))
    assert np.all(np.isfinite(d["plant"]["z"]))

"""A container FMU (quadfmu export-fmu) in other hosts: fmpy's simulate_fmu three times in one
process, the plain C host of tests/c_host, libcosim (libcosimpy) with the container as its one
slave, and fmu_manipulation_toolbox's FMUContainer holding the container beside another FMU.
Each host's outputs equal the orchestrator's run at the host's times, bit for bit.
(The FMU Compliance Checker is not installable here: no test.)"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from container_support import differences, export, reference

STOP = 1.0


@pytest.fixture(scope="module")
def loop(fmu_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("container_hosts")
    return export("hover.toml", d / "loop.fmu", f"stop={STOP}")


@pytest.fixture(scope="module")
def run(fmu_dir):
    return reference("hover.toml", {"stop": STOP})


def _outputs(path):
    from fmpy import read_model_description

    return [v for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def test_fmpy_simulate_fmu_three_times_in_one_process(loop, run):
    from fmpy import simulate_fmu

    _, data, base = run
    names = [v.name for v in _outputs(loop)]
    results = [simulate_fmu(str(loop), output_interval=0.01, output=names) for _ in range(3)]
    for r in results:
        values = np.column_stack([r[n] for n in names])
        assert r["time"][-1] == pytest.approx(STOP)
        assert differences(names, r["time"], values, data, base) == []
    assert all(np.array_equal(results[0], r) for r in results[1:])


def _c_host(tmp_path) -> Path:
    from interop_support import compile_c_host

    return compile_c_host(tmp_path)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_plain_c_host_with_no_python(loop, run, tmp_path, fmi):
    _, data, base = run
    fmu = loop if fmi == 2 else export("hover.toml", tmp_path / "loop3.fmu", f"stop={STOP}", fmi=3)
    outs = _outputs(fmu)
    spec = tmp_path / "spec.txt"
    n = round(STOP / 0.01)
    spec.write_text(f"0.01 {n}\n0\n0\n{len(outs)} " + " ".join(str(v.valueReference) for v in outs) + "\n"
                    + "\n" * n)
    p = subprocess.run([str(_c_host(tmp_path)), str(fmu), str(spec)], env={}, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    rows = [line.split() for line in p.stdout.splitlines() if line.startswith("0 ")]
    values = np.array([[float(x) for x in (r[2:] if r[1] == "init" else r[3:])] for r in rows])
    times = np.array([0.0] + [int(r[2]) * 0.01 + 0.01 for r in rows[1:]])
    assert len(times) == n + 1
    assert differences([v.name for v in outs], times, values, data, base) == []


LIBCOSIM = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
log_output_level(CosimLogLevel.ERROR)
vrs, n = json.loads(sys.argv[2]), int(sys.argv[3])
ex = CosimExecution.from_step_size(step_size=10_000_000)
idx = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="loop"))
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
rows = []
for _ in range(n):
    assert ex.step(step_count=1)
    rows.append(obs.last_real_values(idx, vrs))
print(json.dumps(rows))
"""


def test_libcosim_with_the_container_as_its_one_slave(loop, run):
    _, data, base = run
    outs = _outputs(loop)
    n = round(STOP / 0.01)
    p = subprocess.run([sys.executable, "-c", LIBCOSIM, str(loop), json.dumps([v.valueReference for v in outs]),
                        str(n)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    values = np.array(json.loads(p.stdout.splitlines()[-1]))
    times = np.arange(1, n + 1) * 0.01
    assert differences([v.name for v in outs], times, values, data, base) == []


def test_fmu_manipulation_toolbox_container_holding_ours_beside_another_fmu(loop, run, fmu_dir, tmp_path):
    fmt = pytest.importorskip("fmu_manipulation_toolbox.assembly")
    import shutil

    from fmpy import simulate_fmu

    _, data, base = run
    other = fmu_dir / "native" / "Trajectory.fmu"
    shutil.copy(loop, tmp_path / "loop.fmu")
    shutil.copy(other, tmp_path / "Trajectory.fmu")
    node = fmt.AssemblyNode("outer.fmu", step_size=0.01, auto_link=False)
    node.add_fmu("loop.fmu")
    node.add_fmu("Trajectory.fmu")
    names = [v.name for v in _outputs(loop)]
    for name in names:
        node.add_output("loop.fmu", name, name)
    node.add_output("Trajectory.fmu", "x_ref", "other.x_ref")
    node.make_fmu(tmp_path)
    r = simulate_fmu(str(tmp_path / "outer.fmu"), stop_time=STOP, output_interval=0.01,
                     output=names + ["other.x_ref"])
    values = np.column_stack([r[n] for n in names])
    assert differences(names, r["time"], values, data, base) == []
    assert len(r["time"]) == round(STOP / 0.01) + 1 and np.isfinite(r["other.x_ref"]).all()

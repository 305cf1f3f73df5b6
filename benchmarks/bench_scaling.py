"""``run.py`` section 5: one mission at several lengths, each in a fresh subprocess (wall time,
loop cost per simulated second, peak resident memory, the traced Python peak)."""
from __future__ import annotations

import json
import subprocess
import sys

from bench_common import ROOT

_CHILD = r"""
import json, resource, sys, tempfile, time, tracemalloc
sys.path.insert(0, {root!r})
from orchestrator import run_scenario


def hwm():
    # peak RSS of this process image: VmHWM (ru_maxrss can carry the forking parent's peak)
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


with tempfile.TemporaryDirectory() as d:
    r = run_scenario({sc!r}, overrides={{"stop": {stop}}}, out_dir=d, backend={be!r})
    out = {{"status": r.status, "wall_s": r.wall_time, "loop_s": r.info["timing"].get("loop_s"),
           "simulated_s": r.info["simulated_s"],
           "maxrss_kib": hwm()}}
with tempfile.TemporaryDirectory() as d:   # again under tracemalloc: the run's own Python allocations
    tracemalloc.start()
    r = run_scenario({sc!r}, overrides={{"stop": {stop}}}, out_dir=d, backend={be!r})
    out["traced_peak_kib"] = tracemalloc.get_traced_memory()[1] / 1024
    tracemalloc.stop()
print(json.dumps(out))
"""


def bench_scaling(lengths, log, backend="fmi") -> dict:
    sc = str(ROOT / "scenarios" / "table1_asmc.toml")
    out = {}
    for stop in lengths:
        code = _CHILD.format(root=str(ROOT), sc=sc, stop=stop, be=backend)
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=False)
        if p.returncode != 0:
            raise RuntimeError(f"scaling run stop={stop}: {p.stderr[-2000:]}")
        r = json.loads(p.stdout.strip().splitlines()[-1])
        r["wall_per_sim_s_ms"] = 1e3 * r["wall_s"] / r["simulated_s"]
        r["loop_per_sim_s_ms"] = 1e3 * r["loop_s"] / r["simulated_s"]
        out[str(stop)] = r
        log(f"  stop {stop:4d} s: wall {r['wall_s']:7.2f} s, {r['loop_per_sim_s_ms']:.2f} ms loop per simulated s, "
            f"maxrss {r['maxrss_kib'] / 1024:.1f} MiB, traced peak of a second run {r['traced_peak_kib'] / 1024:.2f} MiB")
    return out

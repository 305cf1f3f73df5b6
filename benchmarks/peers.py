"""The ASMC spiral (scenarios/table1_asmc.toml) against its peers, in one process tree with
alternating repetitions (issue 17); imported by benchmarks/run.py (section "peers").

Variants, each timed as wall time and CPU time of the process (of the child for libcosim):

* ``fmi python``: the orchestrator, fmi backend, the pythonfmu FMUs, recording as shipped;
* ``fmi python, nothing recorded``: the same with ``record = []`` on every instance (the
  recording's share is 1 - this / the shipped run);
* ``fmi native``: the orchestrator, fmi backend, each instance's native C twin
  (build/fmus/native/) where one exists; the instances without a twin keep their pythonfmu FMU
  (on main today: the Sensor, so this is a mixed flavour, named ``native*``);
* ``libcosim native``: libcosimpy on the SSP archive of the same closed loop exported with the
  same FMUs (``quadfmu export-ssp``: the plant discrete at 200 Hz, libcosim's fixed-step Jacobi
  master), 12 000 steps, no observer reading values, in a subprocess (its CPU time from
  ``os.wait4``);
* ``plain-Python loop``: ``quadfmu.closed_loop.run_closed_loop`` with the same models (ASMC with
  the shipped beliefs, the spiral, the Sensor with seed 1, rotor 1 at 75 % from 20 s) at
  5 ms: no FMI, no orchestrator, no CSV (the arrays stay in memory), no links; the plant's
  ground contact off; the same sampling order (plant outputs, reference, sensor,
  controller, faults, plant step).

Not measured here: a C single loop (the C twins each define ``qf_setup``/``qf_step`` with
their own generated variable tables; linking them into one program needs per-model symbol
prefixes) -- see benchmarks/README.md, next steps.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "table1_asmc.toml"
LIBCOSIM_RUN = r"""
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(sys.argv[1])
n = int(sys.argv[2])
import time
t0 = time.perf_counter()
ok = ex.step(step_count=n)
print(time.perf_counter() - t0, ok)
"""


def _instances(scenario: Path) -> dict:
    import tomllib

    with open(scenario, "rb") as f:
        return tomllib.load(f)["instances"]


def native_overrides(scenario: Path) -> tuple[dict, list[str]]:
    """{"INST.fmu": native twin} for every instance with a twin; and the instances without."""
    native = ROOT / "build" / "fmus" / "native"
    ov, missing = {}, []
    for name, inst in _instances(scenario).items():
        twin = native / Path(inst["fmu"]).name
        if twin.exists():
            ov[f"{name}.fmu"] = str(twin)
        else:
            missing.append(name)
    return ov, missing


def _orchestrator(scenario, overrides):
    def run():
        from orchestrator import run_scenario

        with tempfile.TemporaryDirectory(prefix="bench-") as d:
            res = run_scenario(str(scenario), overrides=overrides, out_dir=d, backend="fmi", progress=False)
        if res.status != "completed":
            raise RuntimeError(f"{scenario.name}: {res.status}: {res.message}")
    return run


def _plain_python():
    from controllers.asmc import ASMCController
    from controllers.trajectories import make_trajectory
    from plant.faults import RotorFaults
    from plant.sensors import Sensor
    from quadfmu.closed_loop import run_closed_loop

    inst = _instances(SCENARIO)
    beliefs = dict(inst["ctrl"]["parameters"])
    traj = make_trajectory(dict(inst["traj"]["parameters"]))
    flt = RotorFaults(dict(inst["faults"]["parameters"]))

    def run():
        run_closed_loop(ASMCController(dict(beliefs)), lambda t: traj.at(t)[:12], 60.0, dt=0.005,
                        eta=flt.efficiencies, sensor=Sensor(dict(inst["sensor"]["parameters"])))
    return run


def _export_ssp(overrides: dict, out: Path) -> Path:
    cmd = [str(Path(sys.executable).with_name("quadfmu")), "export-ssp", str(SCENARIO), "-o", str(out)]
    for k, v in overrides.items():
        cmd += ["--set", f"{k}={v}"]
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
    return out


def _libcosim(ssp: Path, nsteps: int):
    def run():
        p = subprocess.Popen([sys.executable, "-c", LIBCOSIM_RUN, str(ssp), str(nsteps)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        out = p.stdout.read()
        _, status, ru = os.wait4(p.pid, 0)
        p.returncode = 0
        if status != 0 or b"True" not in out:
            raise RuntimeError(f"libcosim on {ssp}: exit {status}, {out[-200:]!r}")
        return ru.ru_utime + ru.ru_stime
    return run


def bench_peers(reps: int, log) -> dict:
    ov, missing = native_overrides(SCENARIO)
    lean = {f"{n}.record": [] for n in _instances(SCENARIO)}
    tmp = tempfile.mkdtemp(prefix="bench-peers-")
    variants = {"fmi python": _orchestrator(SCENARIO, {}),
                "fmi python, nothing recorded": _orchestrator(SCENARIO, lean),
                "fmi native*": _orchestrator(SCENARIO, ov),
                "plain-Python loop": _plain_python()}
    try:
        ssp = _export_ssp(ov, Path(tmp) / "table1_asmc_native.ssp")
        variants["libcosim native*"] = _libcosim(ssp, 12000)
    except (subprocess.CalledProcessError, OSError) as e:
        log(f"  libcosim skipped: {e}")
    for name, fn in variants.items():      # warm-up
        fn()
    runs = {k: {"wall_s": [], "cpu_s": []} for k in variants}
    names = list(variants)
    for r in range(reps):
        for name in (names if r % 2 == 0 else names[::-1]):
            c0, w0 = time.process_time(), time.perf_counter()
            child_cpu = variants[name]()
            w = time.perf_counter() - w0
            c = child_cpu if isinstance(child_cpu, float) else time.process_time() - c0
            runs[name]["wall_s"].append(w)
            runs[name]["cpu_s"].append(c)
    out = {"scenario": SCENARIO.name, "native_missing": missing, "variants": {}}
    for name, v in runs.items():
        out["variants"][name] = {k: {"median": statistics.median(x), "min": min(x), "max": max(x)}
                                 for k, x in v.items()}
        m = out["variants"][name]
        log(f"  {name:30s} wall {m['wall_s']['median']:7.3f} s  CPU {m['cpu_s']['median']:7.3f} s")
    return out


def peer_goals(p: dict) -> dict:
    """Issue 17's goals from the peers' medians: {goal: {measured, goal, met, note}}."""
    v = p["variants"]
    g = {}

    def ratio(a, b, key):
        return v[a][key]["median"] / v[b][key]["median"]

    for key in ("cpu_s", "wall_s"):
        k = key.split("_")[0]
        g[f"python flavour fmi / plain-Python loop ({k})"] = (ratio("fmi python", "plain-Python loop", key), 3.0)
        if "libcosim native*" in v:
            g[f"native* fmi / libcosim native* ({k})"] = (ratio("fmi native*", "libcosim native*", key), 0.5)
        rec = 1.0 - ratio("fmi python, nothing recorded", "fmi python", key)
        g[f"recording share of the shipped run ({k})"] = (rec, 0.10)
    out = {k: {"measured": m, "goal": lim, "met": m <= lim} for k, (m, lim) in g.items()}
    note = (f"mixed flavour: {', '.join(p['native_missing'])} without a native twin" if p["native_missing"] else "")
    for k in out:
        if "native" in k and note:
            out[k]["note"] = note
    out["native fmi / C single loop"] = {"measured": None, "goal": 15.0, "met": None,
                                         "note": "no C single loop yet (benchmarks/README.md, next steps)"}
    return out

"""The ASMC spiral (scenarios/table1_asmc.toml) against its peers, in one process tree with
alternating repetitions, and the performance goals; imported by benchmarks/run.py (section "peers").

Variants, each timed as wall time and CPU time:

* ``fmi python``: the orchestrator (``run_scenario``: load, setup, loop, run folder), fmi
  backend, the pythonfmu FMUs, recording as shipped; ``fmi python, nothing recorded``: the same
  with ``record = []`` on every instance (the recording's share is 1 - this / the shipped run);
  ``fmi python, reference wrapper``: the shipped run with ``QUADFMU_PYBOOT_REFERENCE=1`` (every
  FMI call of the pythonfmu FMUs through pythonfmu, fmus/native/quadfmu_pyboot.c's fast
  SetReal / GetReal / DoStep off: their effect, measured in the same run);
* ``fmi native``, ``fmi native, nothing recorded``: the same with the native C twins
  (``--flavour native``: build/fmus/native/); an instance without a twin would keep its
  pythonfmu FMU (named ``native*`` then); ``fmi native, compiled points``: the native flavour
  with ``RunOptions(executor="compiled")`` (the Python fast path instead of the C executor:
  the executor's effect, measured in the same run);
  ``fmi native, rows kept, no CSV text``: recording as shipped but no text made
  (``results.block_parts`` returning nothing): the recording's share split into keeping the
  rows (this against nothing recorded) and their CSV text (the shipped run against this);
* ``libcosim native``: libcosimpy on the SSP archive of the same closed loop exported with the
  same native FMUs (``quadfmu export-ssp``: the plant discrete at 200 Hz, libcosim's fixed-step
  Jacobi master), 12 000 steps, no observer; in a subprocess, timed inside it from loading the
  archive to the last step (the interpreter's start and imports left out, as for the
  orchestrator, which is timed from ``run_scenario``'s call), its voluntary context switches
  counted.  libcosim as it configures itself steps the slaves on a pool of
  hardware_concurrency() - 1 worker threads (1 here), whose hand-offs cost more CPU the quieter
  the machine is (benchmarks/README.md); ``libcosim native, sequential`` is the same
  run with no worker thread (``libcosim/one_cpu.c`` preloaded: the child sees one CPU), libcosim's
  own work, and the peer of the libcosim goal;
* ``plain-Python loop``: ``quadfmu.closed_loop.run_closed_loop`` with the same models (ASMC with
  the shipped beliefs, the spiral, the Sensor with seed 1, rotor 1 at 75 % from 20 s) at
  5 ms: no FMI, no orchestrator, no CSV (the arrays stay in memory), no links; the plant's
  ground contact off; the same sampling order;
* ``C single loop``: ``benchmarks/c_loop.py``: the C twins of the same five components linked
  into one program, the scenario's instances, start values, connections and step order; no FMI,
  no recording, no stop conditions (what it leaves out: c_loop.py's docstring); its loop's CPU
  time as the program measures it (wall = CPU: it runs alone on one core); its final plant
  state is checked against the native flavour's last CSV row (equal to the last bit).

The goals are printed from the medians' CPU-time ratios (and wall-time ratios,
which under load are noise) with met / NOT MET / NOT MEASURED.  The sweep and reproduce goals
come from ``benchmarks/sweep_throughput.py``'s JSON (``SWEEP_JSON``), format ``quadfmu-sweep-benchmark/1``::

    {"format": "quadfmu-sweep-benchmark/1",
     "machine": {"commit": ..., "date_utc": ..., "loadavg_at_start": [..], "loadavg_at_end": [..]},
     "goals": {"<goal text>": {"measured": 17.2 | null, "limit": 20.0, "op": "<=" | ">=",
                               "unit": "s" | "x", "met": true | false | null, "note": "..."}}}

printed with the commit, date and load they were measured at.

Alone: ``.venv/bin/python benchmarks/peers.py --reps 7 --only "fmi native" "fmi native, compiled
points" "C single loop"`` (the variants named, and the goals they give).
"""
from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "table1_asmc.toml"
SWEEP_JSON = ROOT / "benchmarks" / "results" / "sweep_throughput.json"
SWEEP_FORMAT = "quadfmu-sweep-benchmark/1"
LIBCOSIM_RUN = r"""
import os, resource, sys, time
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
c0, w0, v0 = time.process_time(), time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF).ru_nvcsw
ex = CosimExecution.from_ssp_file(sys.argv[1])
ok = ex.step(step_count=int(sys.argv[2]))
print(time.process_time() - c0, time.perf_counter() - w0, ok, os.cpu_count(),
      resource.getrusage(resource.RUSAGE_SELF).ru_nvcsw - v0)
"""
ONE_CPU = ROOT / "benchmarks" / "libcosim" / "one_cpu.c"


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


def _timed(fn):
    """A variant timed in this process: (wall s, CPU s, the loop's CPU s ``fn`` returns, or None)."""
    def run():
        c0, w0 = time.process_time(), time.perf_counter()
        loop = fn()
        return time.perf_counter() - w0, time.process_time() - c0, loop
    return run


def _orchestrator(scenario, overrides, executor="auto", text=True, reference_wrapper=False):
    """``text=False``: the rows kept as shipped but no CSV text made (``results.block_parts``
    replaced for the run): the recording's cost split into keeping the rows and their text.
    ``reference_wrapper``: the pythonfmu FMUs' binary without its fast paths (every FMI call
    through pythonfmu: ``QUADFMU_PYBOOT_REFERENCE``, fmus/native/quadfmu_pyboot.c)."""
    def run():
        import os

        from orchestrator import results, run_scenario
        from orchestrator import RunOptions
        fmt = results.block_parts
        if not text:
            results.block_parts = lambda a: []
        if reference_wrapper:
            os.environ["QUADFMU_PYBOOT_REFERENCE"] = "1"
        try:
            with tempfile.TemporaryDirectory(prefix="bench-") as d:
                res = run_scenario(str(scenario), overrides=overrides, out_dir=d, backend="fmi", progress=False,
                                   options=RunOptions(executor=executor))
        finally:
            results.block_parts = fmt
            os.environ.pop("QUADFMU_PYBOOT_REFERENCE", None)
        if res.status != "completed":
            raise RuntimeError(f"{scenario.name}: {res.status}: {res.message}")
        return res.info["timing"]["loop_cpu_s"]
    return _timed(run)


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
    return _timed(run)


def _c_loop(tmp: Path, log):
    """The C single loop built once; each call runs it once (its loop's CPU time)."""
    import c_loop

    p = c_loop.plan(SCENARIO)
    exe = c_loop.build(p, tmp)
    _, final = c_loop.run(exe, p, 1)
    bad = c_loop.check(p, final)
    log("  C single loop: final plant state " + ("equal to the native flavour's last CSV row (bit for bit)"
                                                if not bad else "DIFFERS from the native flavour: " + "; ".join(bad)))

    def run():
        cpu, _ = c_loop.run(exe, p, 1)
        return cpu[0], cpu[0]
    return run, not bad


def _export_ssp(overrides: dict, out: Path) -> Path:
    cmd = [str(Path(sys.executable).with_name("quadfmu")), "export-ssp", str(SCENARIO), "-o", str(out)]
    for k, v in overrides.items():
        cmd += ["--set", f"{k}={v}"]
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
    return out


def _one_cpu(tmp: Path) -> Path:
    """libcosim/one_cpu.c compiled (the LD_PRELOAD shim of the sequential libcosim run)."""
    from orchestrator import fmubuild

    so = tmp / "one_cpu.so"
    fmubuild.compile_c(fmubuild.LINUX64, [ONE_CPU], so, flags=("-O2", "-fPIC"), libs=("dl",))
    return so


def _libcosim(ssp: Path, nsteps: int, log, preload: Path | None = None):
    """libcosim on ``ssp`` in a child (with ``preload``: one_cpu.so, no worker thread)."""
    import os

    env = dict(os.environ)
    if preload is not None:
        env["LD_PRELOAD"] = f"{preload} {env['LD_PRELOAD']}" if env.get("LD_PRELOAD") else str(preload)
    switches = []

    def run():
        p = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(ssp), str(nsteps)],
                           capture_output=True, text=True, check=False, env=env)
        out = p.stdout.split()
        if p.returncode != 0 or len(out) != 5 or out[2] != "True":
            raise RuntimeError(f"libcosim on {ssp}: exit {p.returncode}, {p.stdout[-200:]!r} {p.stderr[-300:]!r}")
        if preload is not None and out[3] != "1":
            raise RuntimeError(f"libcosim with {preload.name}: the child sees {out[3]} CPUs, not 1")
        if not switches:
            log(f"  libcosim{' sequential' if preload else ''}: {out[4]} voluntary context switches "
                f"in {nsteps} steps ({out[3]} CPUs seen)")
        switches.append(int(out[4]))
        return float(out[1]), float(out[0])
    return run


def bench_peers(reps: int, log, only=None) -> dict:
    """The peers' medians; ``only``: the names of the variants to run (default all)."""
    ov, missing = native_overrides(SCENARIO)
    star = "*" if missing else ""
    lean = {f"{n}.record": [] for n in _instances(SCENARIO)}
    tmp = Path(tempfile.mkdtemp(prefix="bench-peers-"))
    variants = {"fmi python": _orchestrator(SCENARIO, {}),
                # the pythonfmu FMUs with every call through pythonfmu (the wrapper's fast paths off)
                "fmi python, reference wrapper": _orchestrator(SCENARIO, {}, reference_wrapper=True),
                "fmi python, nothing recorded": _orchestrator(SCENARIO, lean),
                f"fmi native{star}": _orchestrator(SCENARIO, ov),
                f"fmi native{star}, nothing recorded": _orchestrator(SCENARIO, {**ov, **lean}),
                # the native flavour without the C executor (orchestrator/cexec/): its effect
                f"fmi native{star}, compiled points": _orchestrator(SCENARIO, ov, executor="compiled"),
                f"fmi native{star}, rows kept, no CSV text": _orchestrator(SCENARIO, ov, text=False),
                "plain-Python loop": _plain_python()}
    want = (lambda name: True) if not only else (lambda name: name.rstrip("*") in only or name in only)
    variants = {k: v for k, v in variants.items() if want(k)}
    c_same = None
    if want("C single loop"):
        try:
            variants["C single loop"], c_same = _c_loop(tmp / "c_loop", log)
        except (SystemExit, RuntimeError, OSError) as e:
            log(f"  C single loop skipped: {e}")
    if want(f"libcosim native{star}") or want(f"libcosim native{star}, sequential"):
        try:
            ssp = _export_ssp(ov, tmp / "table1_asmc_native.ssp")
            if want(f"libcosim native{star}"):
                variants[f"libcosim native{star}"] = _libcosim(ssp, 12000, log)
            if want(f"libcosim native{star}, sequential"):
                variants[f"libcosim native{star}, sequential"] = _libcosim(ssp, 12000, log, _one_cpu(tmp))
        except (subprocess.CalledProcessError, OSError, RuntimeError) as e:   # RuntimeError: fmubuild.BuildError
            log(f"  libcosim skipped: {e}")
    for name, fn in variants.items():      # warm-up
        fn()
    runs = {k: {"wall_s": [], "cpu_s": [], "loop_cpu_s": []} for k in variants}
    names = list(variants)
    for r in range(reps):
        for name in (names if r % 2 == 0 else names[::-1]):
            w, c, *loop = variants[name]()
            runs[name]["wall_s"].append(w)
            runs[name]["cpu_s"].append(c)
            # the loop's CPU time: run.json's timing.loop_cpu_s; a peer timed as a whole loop
            # (the C single loop) is all loop
            runs[name]["loop_cpu_s"].append(loop[0] if loop and loop[0] is not None else c)
    out = {"scenario": SCENARIO.name, "native_missing": missing, "c_loop_same_state": c_same, "variants": {}}
    for name, v in runs.items():
        out["variants"][name] = {k: {"median": statistics.median(x), "min": min(x), "max": max(x)}
                                 for k, x in v.items() if x}
        m = out["variants"][name]
        log(f"  {name:34s} wall {m['wall_s']['median']:7.3f} s  CPU {m['cpu_s']['median']:7.3f} s")
    return out


def _goal(measured, limit, op="<=", note=""):
    met = None if measured is None else (measured <= limit if op == "<=" else measured >= limit)
    return {"measured": measured, "limit": limit, "op": op, "met": met, "note": note}


def peer_goals(p: dict) -> dict:
    """The C executor's goals from the peers' medians: {goal: {measured, limit, op, met, note}}:
    the native flavour's loop (the C executor) within 2x of the C single loop (loop CPU
    time), the native run at most 0.5x libcosim sequential (CPU), recording at most 10 % of
    a run (loop CPU: 1 - nothing recorded / shipped); the python flavour's ratio to the
    plain-Python loop for comparison."""
    v = p["variants"]
    star = "*" if p["native_missing"] else ""
    note = f"mixed flavour: {', '.join(p['native_missing'])} without a native twin" if star else ""
    nat, cosim = f"fmi native{star}", f"libcosim native{star}, sequential"
    g = {}

    def ratio(a, b, key):
        if a not in v or b not in v or key not in v[a] or key not in v[b]:
            return None
        return v[a][key]["median"] / v[b][key]["median"]

    g["native flavour loop (C executor) / C single loop (loop CPU)"] = _goal(
        ratio(nat, "C single loop", "loop_cpu_s"), 2.0,
        note=note if "C single loop" in v else "the C single loop did not build or run (see the log)")
    g["native flavour loop, nothing recorded / C single loop (loop CPU)"] = _goal(
        ratio(f"{nat}, nothing recorded", "C single loop", "loop_cpu_s"), 2.0, note="the same without recording")
    g["native flavour, C executor / compiled points (loop CPU)"] = _goal(
        ratio(nat, f"{nat}, compiled points", "loop_cpu_s"), 1.0, note="the executor against the Python fast path")
    for key in ("cpu_s", "wall_s"):
        k = key.split("_")[0]
        g[f"python flavour / plain-Python loop ({k})"] = _goal(ratio("fmi python", "plain-Python loop", key), 3.0)
        g[f"native flavour / libcosim, same archive and FMUs ({k})"] = _goal(
            ratio(nat, cosim, key), 0.5,
            note=(note or "against libcosim with no worker thread") if cosim in v
            else "libcosim sequential did not run (see the log)")
    for flav, name in (("python", "fmi python"), ("native", nat)):
        r = ratio(f"{name}, nothing recorded", name, "loop_cpu_s")
        g[f"recording share, {flav} flavour (loop CPU)"] = _goal(None if r is None else 1.0 - r, 0.10)
    return g


def sweep_goals(path: Path = SWEEP_JSON) -> tuple[dict, str]:
    """The sweep / reproduce goals from sweep_throughput.py's JSON (format ``SWEEP_FORMAT``:
    {"format", "machine": {"commit", "date_utc", "loadavg_at_start", "loadavg_at_end"},
    "goals": {goal: {"measured", "limit", "op", "unit", "met", "note"}}}), and where they come from."""
    name = "sweeps and reproduce --flavour native (benchmarks/sweep_throughput.py)"
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return {name: _goal(None, 0, note=f"no result in {path.relative_to(ROOT)} ({e.__class__.__name__}); "
                                          "run benchmarks/sweep_throughput.py")}, ""
    if d.get("format") != SWEEP_FORMAT:
        return {name: _goal(None, 0, note=f"{path.name}: format {d.get('format')!r}, expected {SWEEP_FORMAT!r}")}, ""
    m = d.get("machine", {})
    la0, la1 = m.get("loadavg_at_start"), m.get("loadavg_at_end")
    load = (f", load {la0[0]:.1f}" + (f" -> {la1[0]:.1f}" if la1 else "")) if la0 else ""
    src = f"{path.relative_to(ROOT)}: commit {m.get('commit', '?')}, {m.get('date_utc', '?')} UTC{load}"
    goals = {}
    for k, x in d.get("goals", {}).items():
        goals[k] = _goal(x.get("measured"), x.get("limit"), x.get("op", "<="), x.get("note", ""))
        goals[k]["unit"] = x.get("unit", "")
    return goals, src


if __name__ == "__main__":
    import argparse
    import os

    ap = argparse.ArgumentParser(description="the ASMC spiral against its peers (alternating repetitions)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--only", nargs="*", help='variant names, e.g. "fmi native" "C single loop"')
    a = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    print("load average at start", os.getloadavg())
    p = bench_peers(a.reps, print, a.only)
    print("load average at end", os.getloadavg())
    for goal, x in peer_goals(p).items():
        if x["measured"] is not None:
            print(f"  {goal}: {x['measured']:.3g} (limit {x['op']} {x['limit']})")

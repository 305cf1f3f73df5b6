"""Benchmark of the whole co-simulation: one command, one table, one JSON file.

    .venv/bin/python benchmarks/run.py            # or: make bench   (about 4 minutes on 2 cores)
    .venv/bin/python benchmarks/run.py --reps 5 --json benchmarks/results/latest.json
    .venv/bin/python benchmarks/run.py --quick     # 1 repetition, no 600 s run (a smoke test)

What it measures, in one process (so the figures are comparable):

1. missions: for each controller (SMC with boundary layer, MRAC, ASMC, PID) the shipped
   ``scenarios/table1_<c>.toml`` (60 s spiral, noise, rotor 1 at 75 % from 20 s, everything at
   200 Hz) and ``scenarios/flight_test_<c>.toml`` (80 s, mocap 250 Hz over a delayed link,
   attitude 150 Hz), through the ``fmi`` and ``python`` backends, alternating (the order flips
   every repetition), after one discarded warm-up run of each; median and spread (min..max) of
   the wall time of ``run_scenario`` (setup + loop + run directory), its process CPU time (less
   sensitive to other work on the machine), real-time factor (simulated s / wall s) and the
   ratio fmi / python of the medians; plus the ``fmi`` run recording only the plant (every other
   instance ``record = []``: the sweep configuration; the shipped scenarios record every
   output of the sensor, trajectory, controller and faults, 49 more values per point);
2. direct costs: one controller step (``Controller.step``, the whole law with allocation) and, for
   ASMC, its adaptive-law RK4 step (``adapt``) alone; one plant step (``Quadrotor.step`` over one
   5 ms communication step); the sensor, trajectory and fault models' per-sample calls; in
   microseconds, median of 5 timing loops on inputs taken from a real run;
3. FMI calls per simulated second (SetReal + DoStep + GetReal per instance step, from the steps
   of a run), and the FMI cost per call estimated as (fmi - python) / calls;
4. where the time goes: the python-backend loop of the ASMC spiral split into each instance's
   set_real / do_step / get_real, the CSV rows and the master's own loop (instrumented run);
5. scaling: the ASMC table-1 scenario with stop = 10, 60 and 600 s through ``fmi``, each in a
   fresh subprocess: wall time, wall per simulated second, and peak resident memory
   (VmHWM of the child from /proc/self/status: ``ru_maxrss`` can carry the forking parent's
   peak; ``ru_maxrss`` where /proc is missing) -- memory is flat when the
   600 s run needs no more than the 10 s run; the same run again under ``tracemalloc`` gives the
   peak of the run's own Python allocations (less noisy than the RSS, which imports dominate).

6. peers (``benchmarks/peers.py``): the ASMC spiral through ``fmi`` with the
   pythonfmu FMUs and with the native C twins (the C executor; also through the compiled
   points), each also recording nothing, libcosim on the exported SSP
   archive with the same native FMUs, a plain-Python single loop of the same models and the C
   single loop of the same twins (``benchmarks/c_loop.py``); wall and CPU time, alternating;
   the performance goals printed from their ratios with met / NOT MET, with the load average at the
   start and the end (the machine is shared: the CPU-time ratios are the less load-sensitive
   ones), and the sweep / reproduce goals from ``benchmarks/sweep_throughput.py``'s JSON
   (``peers.SWEEP_JSON``, with the commit, date and load it was measured at).

3b. FMI calls: the per-call cost of fmi2SetReal / fmi2DoStep / fmi2GetReal for a pythonfmu FMU
   and native FMUs, through the fmi backend's own prototypes and through fmpy's.

Not part of the test suite (timings are not asserted anywhere).  The FMUs must be built
(``quadfmu build``); they are rebuilt here only if missing.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _controllers() -> tuple[str, ...]:
    """Every controller of controllers/ (quadfmu.components): each has table1_<c> and flight_test_<c>."""
    from quadfmu.components import controller_classes

    return tuple(controller_classes())


MISSIONS = (("spiral60", "table1_{c}.toml", "60 s spiral, 200 Hz, noise, rotor 75 % at 20 s"),
            ("flight80", "flight_test_{c}.toml", "80 s flight test, mocap 250 Hz + 20..30 ms link, "
                                                  "attitude 150 Hz"))
GOALS = {"spiral60_fmi_wall_s": 1.0, "fmi_over_python": 1.5, "asmc_adapt_us": 33.0}


# ----------------------------------------------------------------------------- helpers

def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=False).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                    capture_output=True, text=True, check=False).stdout.strip())
    except OSError:
        commit, dirty = "", False
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "commit": commit, "dirty": dirty, "loadavg_at_start": load,
            "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}


def spread(xs):
    xs = sorted(xs)
    return {"median": statistics.median(xs), "min": xs[0], "max": xs[-1], "n": len(xs), "all": xs}


def ensure_fmus():
    fmus = ROOT / "build" / "fmus"
    from quadfmu.components import adapters

    need = [cls.__name__ for cls in adapters().values()]   # every FMU script of fmus/
    if not all((fmus / f"{n}.fmu").exists() for n in need):
        from quadfmu.build import build_all
        build_all()


def _instances(scenario: Path) -> list[str]:
    import tomllib

    with open(scenario, "rb") as f:
        return list(tomllib.load(f)["instances"])


def run_once(scenario: Path, backend: str, overrides=None) -> dict:
    from orchestrator import run_scenario

    with tempfile.TemporaryDirectory(prefix="bench-") as d:
        c0 = time.process_time()
        res = run_scenario(str(scenario), overrides=overrides, out_dir=d, backend=backend)
        cpu = time.process_time() - c0
    if res.status in ("failed", "interrupted"):   # a crash (stop condition) is a result: SMC's flight test
        raise RuntimeError(f"{scenario.name} ({backend}): {res.status}: {res.message}")
    info = res.info
    sim = info["simulated_s"]
    n_in = {}
    for c in info["connections"]:
        n_in[c["to"].split(".")[0]] = True
    steps = {k: v["steps"] for k, v in info["instances"].items()}
    calls = sum(s * (3 if n_in.get(k) else 2) for k, s in steps.items())
    setup = info["timing"].get("setup_s", 0.0)
    loop = info["timing"].get("loop_s", res.wall_time - setup)   # a crashed run has no loop_s
    return {"status": res.status, "wall_s": res.wall_time, "cpu_s": cpu, "loop_s": loop,
            "setup_s": setup, "simulated_s": sim,
            "instance_steps": sum(steps.values()), "fmi_calls": calls}


# ----------------------------------------------------------------------------- 1. missions

def bench_missions(reps: int, log) -> dict:
    out = {}
    for key, pattern, _ in MISSIONS:
        for c in _controllers():
            sc = ROOT / "scenarios" / pattern.format(c=c)
            lean = {f"{n}.record": [] for n in _instances(sc) if n != "plant"}
            for be in ("fmi", "python"):      # warm-up: unzip, imports, caches
                run_once(sc, be)
            runs = {"fmi": [], "python": [], "fmi_plant_only": []}
            for r in range(reps):
                order = ("fmi", "python") if r % 2 == 0 else ("python", "fmi")
                for be in order:
                    runs[be].append(run_once(sc, be))
                runs["fmi_plant_only"].append(run_once(sc, "fmi", lean))
            row = {"scenario": sc.name}
            first = runs["fmi"][0]
            row["simulated_s"] = first["simulated_s"]
            row["status"] = first["status"]
            row["instance_steps"] = first["instance_steps"]
            row["fmi_calls_per_sim_s"] = first["fmi_calls"] / first["simulated_s"]
            for be in ("fmi", "python"):
                row[be] = {"wall_s": spread([x["wall_s"] for x in runs[be]]),
                           "cpu_s": spread([x["cpu_s"] for x in runs[be]]),
                           "loop_s": spread([x["loop_s"] for x in runs[be]]),
                           "setup_s": spread([x["setup_s"] for x in runs[be]])}
                row[be]["rtf"] = row["simulated_s"] / row[be]["wall_s"]["median"]
                row[be]["us_per_instance_step"] = 1e6 * row[be]["loop_s"]["median"] / row["instance_steps"]
            row["fmi_plant_only"] = {"wall_s": spread([x["wall_s"] for x in runs["fmi_plant_only"]]),
                                     "cpu_s": spread([x["cpu_s"] for x in runs["fmi_plant_only"]])}
            fm, pm = row["fmi"]["wall_s"]["median"], row["python"]["wall_s"]["median"]
            row["fmi_over_python"] = fm / pm
            row["fmi_us_per_call"] = 1e6 * (row["fmi"]["loop_s"]["median"] - row["python"]["loop_s"]["median"]) \
                / first["fmi_calls"]
            out[f"{key}_{c}"] = row
            log(f"  {key:9s} {c:5s} fmi {fm:6.3f} s  python {pm:6.3f} s  ratio {fm / pm:4.2f}  "
                f"fmi recording the plant only {row['fmi_plant_only']['wall_s']['median']:6.3f} s")
    return out


# ----------------------------------------------------------------------------- where the time goes

def bench_breakdown(scenario: Path, reps: int, log) -> dict:
    """The python-backend loop of one mission split into its parts: per instance set_real,
    do_step and get_real (the adapter and model code), the CSV rows, and the master's own loop
    (the rest); timed with perf_counter around each call (adds ~0.1 us per call), fastest of
    ``reps`` runs.  The FMI layer is the fmi loop minus the python loop of the missions table."""
    from orchestrator import backends, results

    perf = time.perf_counter
    acc: dict = {}
    orig_write, orig_format = results.CsvWriter.write, results.format_rows

    def step(self, t, h):
        n = self.name
        t0 = perf()
        if self._in_vr:
            self._set(self._in_vr, self.in_buf)
        t1 = perf()
        ok = self._do(t, h)
        t2 = perf()
        self.vals = self._get(self._out_vr)
        t3 = perf()
        acc[n + ".set_real"] = acc.get(n + ".set_real", 0.0) + t1 - t0
        acc[n + ".do_step"] = acc.get(n + ".do_step", 0.0) + t2 - t1
        acc[n + ".get_real"] = acc.get(n + ".get_real", 0.0) + t3 - t2
        return 0 if ok else 2

    def write(self, t, values):
        t0 = perf()
        orig_write(self, t, values)
        acc["csv rows"] = acc.get("csv rows", 0.0) + perf() - t0

    def format_rows(ts, vs):
        t0 = perf()
        text = orig_format(ts, vs)
        acc["csv text"] = acc.get("csv text", 0.0) + perf() - t0
        return text

    best = None
    saved = backends.PythonInstance.step, results.CsvWriter.write, results.format_rows
    backends.PythonInstance.step, results.CsvWriter.write, results.format_rows = step, write, format_rows
    try:
        for _ in range(reps):
            acc.clear()
            r = run_once(scenario, "python")
            if best is None or r["loop_s"] < best[0]:
                best = (r["loop_s"], dict(acc), r)
    finally:
        backends.PythonInstance.step, results.CsvWriter.write, results.format_rows = saved
    loop, parts, r = best
    parts["master loop (rest)"] = loop - sum(parts.values())
    ticks = r["simulated_s"] * 200.0
    out = {"scenario": scenario.name, "loop_s": loop,
           "parts": {k: {"s": v, "us_per_200Hz_tick": 1e6 * v / ticks, "share": v / loop}
                     for k, v in sorted(parts.items(), key=lambda kv: -kv[1])}}
    for k, v in out["parts"].items():
        log(f"  {k:22s} {v['s']:6.3f} s  {v['us_per_200Hz_tick']:5.1f} us/tick  {100 * v['share']:4.1f} %")
    return out


# ----------------------------------------------------------------------------- 2. direct costs

def _time_calls(fn, n: int, repeat: int = 5) -> dict:
    per = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        per.append(1e6 * (time.perf_counter() - t0) / n)
    return spread(per)


def _recorded_inputs():
    """A realistic measurement and reference: the state of a closed loop at t = 30 s."""
    from controllers.pid import CascadedPIDController
    from controllers.trajectories import make_trajectory
    from quadfmu.closed_loop import run_closed_loop

    traj = make_trajectory({"trajectory": 1})
    res = run_closed_loop(CascadedPIDController(), lambda t: traj.at(t)[:12], 30.0, dt=0.005)
    t = float(res["t"][-1])
    return t, tuple(res["final"][:16]), tuple(traj.at(t)[:12]), tuple(res["ctrl"][-1][:4].tolist())


def bench_direct(n: int, log) -> dict:
    from controllers.asmc import ASMCController
    from controllers.trajectories import make_trajectory
    from plant.faults import RotorFaults
    from plant.quadrotor import Quadrotor
    from plant.sensors import Sensor
    from quadfmu.components import controller_classes

    t, meas, ref, thrust = _recorded_inputs()
    beliefs = {"mass_hat": 0.9, "Ixx_hat": 0.01599, "Iyy_hat": 0.01599, "Izz_hat": 0.02912}
    dt = 0.005
    out = {}
    for name, cls in controller_classes().items():
        ctrl = cls(dict(beliefs))
        ctrl.step(t, dt, meas, ref)
        out[f"{name}_step_us"] = _time_calls(lambda c=ctrl: c.step(t, dt, meas, ref), n)
    a = ASMCController(dict(beliefs))
    a.step(t, dt, meas, ref)
    s_, w_, Phi_, M_ = (0.1, 0.05, -0.02, 0.01), (0.3, -0.2, 0.1, 0.05), tuple(0.01 * k for k in range(9)), \
        (-1.0, 1.0, 1.0, 1.0)
    out["asmc_adapt_us"] = _time_calls(lambda: a.adapt(dt, s_, w_, Phi_, M_), n)
    plant = Quadrotor()
    plant.set_inputs(*thrust)
    plant.state = list(plant.state)
    out["plant_step_us"] = _time_calls(lambda: (plant.set_inputs(*thrust), plant.step(t, dt)), n)
    plant2 = Quadrotor()
    out["plant_outputs_us"] = _time_calls(plant2.outputs, n)
    sen = Sensor({"seed": 1})
    out["sensor_sample_us"] = _time_calls(lambda: sen.sample(t, meas), n)
    traj = make_trajectory({"trajectory": 1})
    out["trajectory_at_us"] = _time_calls(lambda: traj.at(t), n)
    flt = RotorFaults({"fault1_rotor": 1, "fault1_start": 20.0, "fault1_efficiency": 0.75})
    out["faults_us"] = _time_calls(lambda: flt.efficiencies(t), n)
    for k, v in out.items():
        log(f"  {k:22s} {v['median']:7.2f} us  ({v['min']:.2f}..{v['max']:.2f})")
    return out


# ----------------------------------------------------------------------------- 3b. FMI calls

CALL_FMUS = (("pythonfmu", "Sensor.fmu"), ("pythonfmu, reference wrapper", "Sensor.fmu"),
             ("native", "native/Sensor.fmu"), ("native", "native/QuadrotorPlant.fmu"))


def bench_calls(n: int, log) -> dict:
    """Per-call cost of fmi2SetReal (every input), fmi2DoStep (5 ms) and fmi2GetReal (every
    output) of one instance through the fmi backend's own bound functions and arguments (the
    prototypes without argtypes, ``fmi2.RAW_CALLS``) and through fmpy's prototypes (the reference
    path); us per call, CPU time, median of 3 loops of n calls.  DoStep includes the model's step.
    ``pythonfmu, reference wrapper``: the same pythonfmu FMU with every call through pythonfmu
    (QUADFMU_PYBOOT_REFERENCE at instantiation: fmus/native/quadfmu_pyboot.c's fast paths off)."""
    import ctypes

    from orchestrator.backends import make_instance
    from orchestrator.fmuinfo import read_fmu_info

    out = {}
    for flavour, rel in CALL_FMUS:
        path = ROOT / "build" / "fmus" / rel
        info = read_fmu_info(path)
        if "reference wrapper" in flavour:
            os.environ["QUADFMU_PYBOOT_REFERENCE"] = "1"
        try:
            b = make_instance("fmi", "calls", info)
            b.setup(0.0, {})
        finally:
            os.environ.pop("QUADFMU_PYBOOT_REFERENCE", None)
        real = ("Real", "Float64")   # the all-Real path (an Integer output would take the typed one)
        ins = [v for v in info.variables.values() if v.causality == "input" and v.type in real]
        outs = [v for v in info.variables.values() if v.causality == "output" and v.type in real]
        b.configure([v.vr for v in ins], [v.vr for v in outs], [v.type for v in ins], [v.type for v in outs])
        for j, v in enumerate(ins):
            b.in_buf[j] = float(v.start or 0.0)
        f, comp = b.fmu._functions, b.fmu.component
        t = [0.0]
        h, ch = 0.005, ctypes.c_double(0.005)

        def do_raw():
            t[0] += h
            return b._do(b._c_arg, ctypes.c_double(t[0] - h), ch, 1)

        def do_fmpy():
            t[0] += h
            return f["fmi2DoStep"](comp, t[0] - h, h, 1)

        paths = {
            "raw": (lambda: b._set(b._c_arg, b._in_vr, b._n_in_arg, b.in_buf), do_raw,
                    lambda: b._get(b._c_arg, b._out_vr, b._n_out_arg, b._out_buf)),
            "fmpy": (lambda: f["fmi2SetReal"](comp, b._in_vr, len(ins), b.in_buf), do_fmpy,
                     lambda: f["fmi2GetReal"](comp, b._out_vr, len(outs), b._out_buf))}
        row = {"fmu": rel, "flavour": flavour, "inputs": len(ins), "outputs": len(outs)}
        for pname, fns in paths.items():
            for call, fn in zip(("SetReal", "DoStep", "GetReal"), fns):
                per = []
                for _ in range(3):
                    c0 = time.process_time()
                    for _ in range(n):
                        st = fn()
                    per.append(1e6 * (time.process_time() - c0) / n)
                    if st > 1:
                        raise RuntimeError(f"{rel}: {call} returned {st}")
                row[f"{call}_{pname}_us"] = statistics.median(per)
        b.close()
        key = f"{rel}, reference wrapper" if "reference wrapper" in flavour else rel
        out[key] = row
        log(f"  {key:28s} ({len(ins):2d} in, {len(outs):2d} out)  "
            + "  ".join(f"{c} {row[f'{c}_raw_us']:.2f} us (fmpy {row[f'{c}_fmpy_us']:.2f})"
                        for c in ("SetReal", "DoStep", "GetReal")))
    return out


# ----------------------------------------------------------------------------- 4. scaling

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


# ----------------------------------------------------------------------------- table

def table(res: dict) -> str:
    m = res["machine"]
    lines = [f"quadfmu benchmark  {m['date_utc']} UTC  commit {m['commit']}{' (dirty)' if m['dirty'] else ''}",
             f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}; "
             f"{res['config']['reps']} repetitions per backend, median (min..max)", ""]
    if res.get("missions"):
        lines += _missions_table(res)
    if res.get("calls"):
        lines.append("| FMI call, us per call (CPU) | inputs / outputs | SetReal | DoStep (incl. the model) | GetReal "
                     "| SetReal, fmpy's prototypes | DoStep, fmpy's | GetReal, fmpy's |")
        lines.append("|---|---|---|---|---|---|---|---|")
        for k, r in res["calls"].items():
            lines.append(f"| {r['flavour'].split(',')[0]} {k} | {r['inputs']} / {r['outputs']} | {r['SetReal_raw_us']:.2f} "
                         f"| {r['DoStep_raw_us']:.2f} | {r['GetReal_raw_us']:.2f} | {r['SetReal_fmpy_us']:.2f} "
                         f"| {r['DoStep_fmpy_us']:.2f} | {r['GetReal_fmpy_us']:.2f} |")
        lines.append("")
    lines += _rest_table(res)
    return "\n".join(lines)


def _missions_table(res: dict) -> list[str]:
    lines = []
    lines.append("| mission | ctrl | fmi wall s | python wall s | fmi / python | RTF fmi | RTF python | "
                 "fmi CPU s | python CPU s | fmi, plant recorded only: wall s | FMI calls / sim s |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for key, row in res["missions"].items():
        mission, c = key.rsplit("_", 1)
        f, p = row["fmi"], row["python"]
        lines.append(f"| {mission} | {c.upper()} | {f['wall_s']['median']:.3f} ({f['wall_s']['min']:.3f}..{f['wall_s']['max']:.3f}) "
                     f"| {p['wall_s']['median']:.3f} ({p['wall_s']['min']:.3f}..{p['wall_s']['max']:.3f}) "
                     f"| {row['fmi_over_python']:.2f} | {f['rtf']:.0f}x | {p['rtf']:.0f}x "
                     f"| {f['cpu_s']['median']:.3f} | {p['cpu_s']['median']:.3f} "
                     f"| {row['fmi_plant_only']['wall_s']['median']:.3f} | {row['fmi_calls_per_sim_s']:.0f} |")
    lines.append("")
    return lines


def _rest_table(res: dict) -> list[str]:
    m = res["machine"]
    lines = []
    d = res["direct"]
    lines.append("| direct call | us median (min..max) |")
    lines.append("|---|---|")
    for k, v in d.items():
        lines.append(f"| {k[:-3]} | {v['median']:.2f} ({v['min']:.2f}..{v['max']:.2f}) |")
    lines.append("")
    if res.get("breakdown"):
        b = res["breakdown"]
        lines.append(f"| where the time goes: {b['scenario']}, python backend, loop {b['loop_s']:.3f} s "
                     f"| s | us per 200 Hz point | share |")
        lines.append("|---|---|---|---|")
        for k, v in b["parts"].items():
            lines.append(f"| {k} | {v['s']:.3f} | {v['us_per_200Hz_tick']:.1f} | {100 * v['share']:.0f} % |")
        row = res["missions"].get("spiral60_asmc")
        if row:
            fmi_layer = row["fmi"]["loop_s"]["median"] - row["python"]["loop_s"]["median"]
            lines.append(f"| FMI layer (fmi loop - python loop, medians) | {fmi_layer:.3f} | "
                         f"{1e6 * fmi_layer / (row['simulated_s'] * 200):.1f} | "
                         f"{row['fmi_us_per_call']:.2f} us per call |")
        lines.append("")
    if res.get("scaling"):
        lines.append("| mission length (ASMC spiral, fmi) | wall s | loop ms per sim s | peak RSS MiB "
                     "| traced Python peak of a second run, MiB |")
        lines.append("|---|---|---|---|---|")
        for k, v in res["scaling"].items():
            lines.append(f"| {k} s | {v['wall_s']:.2f} | {v['loop_per_sim_s_ms']:.2f} | {v['maxrss_kib'] / 1024:.1f} "
                         f"| {v['traced_peak_kib'] / 1024:.2f} |")
        lines.append("")
    if res.get("peers"):
        pv = res["peers"]["variants"]
        lines.append(f"| peers: {res['peers']['scenario']} (60 s) | wall s median (min..max) | CPU s median (min..max) |")
        lines.append("|---|---|---|")
        for k, v in pv.items():
            w, c = v["wall_s"], v["cpu_s"]
            lines.append(f"| {k} | {w['median']:.3f} ({w['min']:.3f}..{w['max']:.3f}) "
                         f"| {c['median']:.3f} ({c['min']:.3f}..{c['max']:.3f}) |")
        if res["peers"]["native_missing"]:
            lines.append(f"(native*: {', '.join(res['peers']['native_missing'])} without a native twin, "
                         "kept as pythonfmu FMU)")
        same = res["peers"].get("c_loop_same_state")
        if same is not None:
            lines.append("(C single loop: final plant state " + ("equal to the native flavour's last CSV row, bit for bit)"
                                                               if same else "DIFFERS from the native flavour's)"))
        lines.append("")
    la0, la1 = m.get("loadavg_at_start"), m.get("loadavg_at_end")
    if la0:
        lines.append(f"load average (1, 5, 15 min) at start {', '.join(f'{x:.1f}' for x in la0)}"
                     + (f", at end {', '.join(f'{x:.1f}' for x in la1)}" if la1 else "")
                     + f" on {m['cores']} cores")
        lines.append("")
    g = res["goals"]
    lines.append("| goal | measured | limit | |")
    lines.append("|---|---|---|---|")
    for k, v in g.items():
        lim = f"{v['op']} {v['limit']:g}" if v.get("limit") else ""
        if v["measured"] is None:
            lines.append(f"| {k} | - | {lim} | NOT MEASURED: {v.get('note', '')} |")
        else:
            verdict = "met" if v["met"] else "NOT MET"
            note = f" ({v['note']})" if v.get("note") else ""
            lines.append(f"| {k} | {v['measured']:.3g}{v.get('unit', '')} | {lim} | {verdict}{note} |")
    if res.get("sweep_source"):
        lines.append(f"(sweep and reproduce goals: {res['sweep_source']})")
    return lines


def goals(res: dict) -> dict:
    """{goal: {measured, limit, op, met, note}}: the peers' goals, the container's, the sweep
    benchmark's, then the missions' (wall time, FMI overhead, ASMC step, scaling) where the
    missions were measured."""
    from peers import _goal, peer_goals, sweep_goals

    out = {}
    if res.get("peers"):
        out.update(peer_goals(res["peers"]))
    if res.get("container"):
        from container_bench import container_goals

        out.update(container_goals(res["container"]))
    sg, res["sweep_source"] = sweep_goals()
    out.update(sg)
    if not res.get("missions") or "direct" not in res:
        return out
    spiral = [r for k, r in res["missions"].items() if k.startswith("spiral60")]
    worst = max(r["fmi"]["wall_s"]["median"] for r in spiral) if spiral else float("nan")
    ratio = max(r["fmi_over_python"] for r in res["missions"].values()) if res["missions"] else float("nan")
    adapt = res["direct"]["asmc_adapt_us"]["median"]
    out["spiral60_fmi_wall_s (worst controller)"] = _goal(worst, GOALS["spiral60_fmi_wall_s"])
    out["fmi_over_python (worst)"] = _goal(ratio, GOALS["fmi_over_python"])
    out["asmc_adapt_us"] = _goal(adapt, GOALS["asmc_adapt_us"])
    sc = res.get("scaling") or {}
    if "10" in sc and "600" in sc:
        out["loop cost per sim s, 600 s / 60 s (linear = 1)"] = _goal(
            sc["600"]["loop_per_sim_s_ms"] / sc["60"]["loop_per_sim_s_ms"], 1.1)
        out["peak RSS 600 s / 10 s (flat = 1)"] = _goal(sc["600"]["maxrss_kib"] / sc["10"]["maxrss_kib"], 1.1)
        out["traced Python peak 600 s / 10 s (flat = 1)"] = _goal(
            sc["600"]["traced_peak_kib"] / sc["10"]["traced_peak_kib"], 1.1)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3, help="repetitions per scenario and backend (default 3)")
    ap.add_argument("--quick", action="store_true", help="1 repetition, no 600 s run, fewer direct calls")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "latest.json"),
                    help="where to write the JSON (default benchmarks/results/latest.json)")
    ap.add_argument("--skip", action="append", default=[],
                    choices=["missions", "breakdown", "calls", "scaling", "peers", "container"],
                    help="skip a part (repeatable)")
    args = ap.parse_args(argv)
    os.chdir(ROOT)
    sys.path.insert(0, str(ROOT))
    reps = 1 if args.quick else args.reps

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    ensure_fmus()
    res = {"format": "quadfmu-benchmark/1", "machine": machine(),
           "config": {"reps": reps, "quick": args.quick, "argv": sys.argv[1:]}, "missions": {}}
    t0 = time.perf_counter()
    if "missions" not in args.skip:
        log("missions (fmi and python alternating):")
        res["missions"] = bench_missions(reps, log)
    if "breakdown" not in args.skip:
        log("where the time goes (python backend, ASMC spiral):")
        res["breakdown"] = bench_breakdown(ROOT / "scenarios" / "table1_asmc.toml", reps, log)
    log("direct calls:")
    res["direct"] = bench_direct(2000 if args.quick else 20000, log)
    if "calls" not in args.skip:
        log("FMI calls (SetReal / DoStep / GetReal, pythonfmu and native):")
        res["calls"] = bench_calls(2000 if args.quick else 20000, log)
    if "scaling" not in args.skip:
        log("scaling (fresh subprocess per length):")
        res["scaling"] = bench_scaling((10, 60) if args.quick else (10, 60, 600), log)
    if "peers" not in args.skip:
        log("peers (ASMC spiral: fmi python / native, libcosim, plain-Python loop; alternating):")
        from peers import bench_peers

        res["peers"] = bench_peers(reps, log)
    if "container" not in args.skip:
        log("the closed-loop container FMU (C host, h = 10 ms) vs the C single loop and fmu_manipulation_toolbox:")
        from container_bench import bench_container

        res["container"] = bench_container(reps, log, cycles=2000 if args.quick else 10_000)
    res["goals"] = goals(res)
    try:
        res["machine"]["loadavg_at_end"] = os.getloadavg()
    except OSError:
        pass
    res["elapsed_s"] = time.perf_counter() - t0
    text = table(res)
    res["table"] = text
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    print(text)
    print(f"\nJSON: {out}  ({res['elapsed_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

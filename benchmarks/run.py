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

This file is the command (the options, the order of the parts, the JSON); the parts are
``bench_missions.py`` (1 and 4), ``bench_calls.py`` (2 and 3b), ``bench_scaling.py`` (5),
``peers.py`` (6) and ``container_bench.py``, sharing ``bench_common.py`` (the machine, one
run, the spread of a sample); ``bench_report.py`` writes the table and the goals.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from bench_calls import bench_calls, bench_direct
from bench_common import ROOT, ensure_fmus, machine
from bench_missions import bench_breakdown, bench_missions
from bench_report import goals, table
from bench_scaling import bench_scaling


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

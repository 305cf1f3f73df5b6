"""Sweep throughput on Dask with 1 and 2 local worker processes, on the same runs (issue 9).

    .venv/bin/python benchmarks/sweep_throughput.py [--runs 12] [--stop 30] [--reps 2]

The runs: the flight test (all four controllers, cycling) cut at --stop seconds, with
distinct mocap delays so that every run is a distinct scenario. For each worker
count a LocalCluster is started first (its start-up is printed separately), one
warm-up run per worker extracts the FMUs, then the timed part is from submitting
the runs to the last result (results.csv written, as in `quadfmu sweep`).
Prints runs/s for each and the speed-up of the best times (the worker counts alternate over
--reps repetitions); the goal on a 2-core machine is >= 1.7x.
Not a test: numbers depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from quadfmu import sweep as S  # noqa: E402

from quadfmu.components import controller_classes  # noqa: E402

CONTROLLERS = tuple(controller_classes())   # every controller of controllers/, cycling


def make_sweep(tmp: Path, n: int, stop: float) -> S.Sweep:
    bases = ", ".join(f'"{REPO / "scenarios" / f"flight_test_{c}.toml"}"' for c in CONTROLLERS)
    per = -(-n // len(CONTROLLERS))
    delays = ", ".join(repr(round(0.005 * k, 3)) for k in range(per))
    p = tmp / "throughput.toml"
    p.write_text(f'name = "throughput"\nbase = [{bases}]\n[set]\nstop = {stop}\n'
                 f'[axes]\n"connections[mocap->ctrl].delay" = [{delays}]\n')
    sw = S.load_sweep(p, fmu_store=tmp / "fmus")
    sw.runs = sw.runs[:n]
    return sw


def measure(sw: S.Sweep, workers: int, tmp: Path) -> tuple[float, float]:
    from dask.distributed import wait

    t0 = time.perf_counter()
    client, cluster = S.open_client(workers=workers)
    client.wait_for_workers(workers)
    startup = time.perf_counter() - t0
    try:  # warm-up: one short run on every worker (FMU extraction, imports)
        r = sw.runs[0]
        spec = {"key": "warm", "check": None, "scenario": r.scenario, "overrides": {**r.overrides, "stop": 1.0}}
        wait([client.submit(S.run_task, spec, pure=False, workers=[w]) for w in client.scheduler_info()["workers"]])
        out = tmp / f"w{workers}"
        t1 = time.perf_counter()
        stats = S.execute(sw, out, progress=False, client=client)
        wall = time.perf_counter() - t1
        assert stats["completed"] == len(sw.runs), stats
    finally:
        client.close()
        cluster.close()
    return startup, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--stop", type=float, default=30.0, help="simulated seconds per run")
    ap.add_argument("--reps", type=int, default=2, help="alternating repetitions; the best of each is compared")
    a = ap.parse_args()
    from quadfmu.build import DEFAULT_OUT, build_all

    build_all(DEFAULT_OUT, verbose=False)
    load0 = os.getloadavg()[0]
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-sweep-bench-"))
    try:
        sw = make_sweep(tmp, a.runs, a.stop)
        res: dict[int, list[float]] = {1: [], 2: []}
        for rep in range(a.reps):  # alternating, so that load from other work hits both alike
            for w in (1, 2):
                startup, wall = measure(sw, w, tmp / f"rep{rep}")
                res[w].append(wall)
                print(f"{w} worker(s): {len(sw.runs)} runs of {a.stop:g} s in {wall:.1f} s "
                      f"({len(sw.runs) / wall:.2f} runs/s; cluster start-up {startup:.1f} s, not counted)")
        sp = min(res[1]) / min(res[2])
        print(f"best of {a.reps}: 1 worker {min(res[1]):.1f} s, 2 workers {min(res[2]):.1f} s")
        print(f"speed-up 2 vs 1 worker: {sp:.2f}x (goal >= 1.7x on 2 cores); {os.cpu_count()} cores, "
              f"load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after (other work shares the cores)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

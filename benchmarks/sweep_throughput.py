"""The sweep and reproduce goals, measured on this machine (not a test).

    .venv/bin/python benchmarks/sweep_throughput.py [--runs 24] [--reps 2] [--skip latency|throughput|reproduce]
        [--flavour native] [--json benchmarks/results/sweep_throughput.json]

Three measurements, each with its goal, printed as a table and written as JSON:

* ``latency``: ``quadfmu sweep scenarios/sweeps/latency_study.toml --fmus native --workers 2``
  (the 48 flight-test runs, 50 s each) as a user runs it, in a subprocess into a fresh folder:
  its wall time from start to exit (FMU build check, resolving the 48 runs, starting the local
  cluster, the runs, the summary and plots), and the runs' part alone (``execute``'s wall time,
  the command's "(N s)"); goal: the whole command under 10 s.
* ``throughput``: the first ``--runs`` runs of the same study on 1 and on 2 local workers (the
  worker counts alternate over ``--reps`` repetitions; each cluster is started first and warmed
  by one short run per worker, not timed); runs/s of the best repetition of each, and their
  ratio; goal: 2 workers >= 1.8x 1 worker.
* ``reproduce``: ``quadfmu reproduce --fmus native --seeds 1`` into a fresh folder, in a subprocess:
  wall time and the CPU time of the process tree; goal: under 15 s (for one seed;
  the default of 10 seeds runs every experiment ten times and adds the ablations).

The load average before and after each is printed and kept: on a shared machine the wall
times are only results in a quiet slot (the ratio of throughput is less sensitive). The JSON's
``format``, ``machine`` and ``goals`` are those ``benchmarks/peers.py`` reads (``sweep_goals``,
format ``quadfmu-sweep-benchmark/1``: each goal's measured value, limit, ``op`` "<=" or ">=",
unit, met, note); :func:`goals` is the adapter.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

STUDY = REPO / "scenarios" / "sweeps" / "latency_study.toml"
QUADFMU = Path(sys.executable).with_name("quadfmu")
GOALS = {"latency_s": 10.0, "speedup": 1.8, "reproduce_s": 15.0}   # the latency study under 10 s
DEFAULT_JSON = REPO / "benchmarks" / "results" / "sweep_throughput.json"
FORMAT = "quadfmu-sweep-benchmark/1"   # what benchmarks/peers.py (sweep_goals) reads


def machine() -> dict:
    cpu = platform.processor()
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                   if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                            text=True, check=False).stdout.strip()
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "commit": commit,
            "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _timed(cmd: list, cwd: Path) -> dict:
    """Wall and CPU time (the process tree, as far as it is waited for) of one command."""
    load0 = os.getloadavg()
    c0, w0 = _children_cpu(), time.perf_counter()
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - w0, _children_cpu() - c0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: exit {p.returncode}\n{p.stderr[-2000:]}")
    return {"wall_s": wall, "cpu_s": cpu, "load_before": load0, "load_after": os.getloadavg(),
            "stdout": p.stdout[-500:]}


def latency(flavour: str, tmp: Path) -> dict:
    r = _timed([QUADFMU, "sweep", STUDY, "--fmus", flavour, "--workers", "2", "--out", tmp / "latency"], REPO)
    m = re.search(r"(\d+) ran, (\d+) failed, (\d+) already done \((\d+) s\)", r["stdout"])
    r["runs"] = int(m.group(1)) + int(m.group(2)) if m else None
    r["runs_s_reported"] = int(m.group(4)) if m else None     # execute's wall time, whole seconds
    from quadfmu import sweep as S

    rows = S.read_results(tmp / "latency")
    r["statuses"] = {s: sum(1 for x in rows if x["status"] == s) for s in sorted({x["status"] for x in rows})}
    r.pop("stdout")
    return r


def _measure(sw, workers: int, out: Path) -> tuple[float, float]:
    from dask.distributed import wait

    from quadfmu import sweep as S

    t0 = time.perf_counter()
    client, cluster = S.open_client(workers=workers)
    client.wait_for_workers(workers)
    startup = time.perf_counter() - t0
    try:  # warm-up: one short run on every worker (imports, FMU extraction), not timed
        from quadfmu.sweep.cluster import prepare_workers

        fmus = prepare_workers(client, [r.overrides for r in sw.runs], "native")
        r = sw.runs[0]
        spec = {"key": "warm", "check": None, "fmus": fmus, "scenario": r.scenario,
                "overrides": {**r.overrides, "stop": 1.0}}
        wait([client.submit(S.run_task, spec, pure=False, workers=[w]) for w in client.scheduler_info()["workers"]])
        t1 = time.perf_counter()
        stats = S.execute(sw, out, progress=False, client=client, flavour="native")
        wall = time.perf_counter() - t1
        if stats["completed"] != len(sw.runs):
            raise RuntimeError(f"{workers} worker(s): {stats}")
    finally:
        client.close()
        cluster.close()
    return startup, wall


def throughput(flavour: str, n: int, reps: int, tmp: Path, log) -> dict:
    from quadfmu import sweep as S

    sw = S.resolve(S.parse_sweep(STUDY), fmu_store=tmp / "fmus", flavour=flavour)
    sw.runs = sw.runs[:n]
    walls: dict[int, list[float]] = {1: [], 2: []}
    load0 = os.getloadavg()
    for rep in range(reps):   # alternating, so that load from other work hits both alike
        for w in ((1, 2) if rep % 2 == 0 else (2, 1)):
            startup, wall = _measure(sw, w, tmp / f"tp-{rep}-{w}")
            walls[w].append(wall)
            log(f"  {w} worker(s): {n} runs in {wall:.2f} s ({n / wall:.2f} runs/s; cluster start-up "
                f"{startup:.1f} s, not counted)")
    best = {w: min(v) for w, v in walls.items()}
    return {"runs": n, "reps": reps, "walls_s": walls, "runs_per_s": {w: n / best[w] for w in best},
            "speedup": best[1] / best[2], "load_before": load0, "load_after": os.getloadavg()}


def reproduce(flavour: str, tmp: Path) -> dict:
    r = _timed([QUADFMU, "reproduce", "--fmus", flavour, "--seeds", "1", "--out", tmp / "reproduce"], REPO)
    r.pop("stdout")
    return r


def _goal(measured, limit: float, op: str, unit: str, note: str = "") -> dict:
    """One goal in benchmarks/peers.py's format (``quadfmu-sweep-benchmark/1``)."""
    if measured is None:
        return {"measured": None, "limit": limit, "op": op, "unit": unit, "met": None,
                "note": "not measured in this run (--skip)"}
    return {"measured": measured, "limit": limit, "op": op, "unit": unit,
            "met": measured <= limit if op == "<=" else measured >= limit, "note": note}


def goals(res: dict) -> dict:
    """The adapter to benchmarks/peers.py: {goal: {"measured", "limit", "op", "unit", "met",
    "note"}} of what ``res`` holds (the JSON's "goals", which peers.sweep_goals reads)."""
    lat, tp, rep = res.get("latency"), res.get("throughput"), res.get("reproduce")
    return {
        "latency study (48 runs), 2 local workers, native: wall s of quadfmu sweep": _goal(
            lat and lat["wall_s"], GOALS["latency_s"], "<=", "s",
            lat and f"the runs alone {lat['runs_s_reported']} s, {lat['cpu_s']:.1f} s CPU"),
        "sweep 1 -> 2 local workers, native: speed-up": _goal(
            tp and tp["speedup"], GOALS["speedup"], ">=", "x",
            tp and f"{tp['runs_per_s'][1]:.2f} -> {tp['runs_per_s'][2]:.2f} runs/s, {tp['runs']} runs, "
                   f"best of {tp['reps']}"),
        "quadfmu reproduce --flavour native: wall s": _goal(
            rep and rep["wall_s"], GOALS["reproduce_s"], "<=", "s", rep and f"{rep['cpu_s']:.1f} s CPU"),
    }


def table(res: dict) -> str:
    lines = ["| goal | measured | limit | |", "|---|---|---|---|"]
    for k, v in res["goals"].items():
        lim = f"{v['op']} {v['limit']:g}"
        if v["measured"] is None:
            lines.append(f"| {k} | - | {lim} | NOT MEASURED: {v['note']} |")
        else:
            lines.append(f"| {k} | {v['measured']:.3g} | {lim} | {'met' if v['met'] else 'NOT MET'} ({v['note']}) |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=24, help="runs of the throughput measurement")
    ap.add_argument("--reps", type=int, default=2, help="alternating repetitions of the throughput measurement")
    ap.add_argument("--flavour", default="native")
    ap.add_argument("--skip", action="append", default=[], choices=("latency", "throughput", "reproduce"))
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    a = ap.parse_args()
    from quadfmu.build import DEFAULT_OUT, build_all

    build_all(DEFAULT_OUT, verbose=False)
    res = {"format": FORMAT, "machine": machine(), "flavour": a.flavour}
    res["machine"]["loadavg_at_start"] = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-sweep-bench-"))

    def log(msg):
        print(msg, flush=True)
    try:
        if "latency" not in a.skip:
            res["latency"] = latency(a.flavour, tmp)
            log(f"latency study: {res['latency']['wall_s']:.1f} s wall ({res['latency']['cpu_s']:.1f} s CPU), "
                f"runs {res['latency']['runs_s_reported']} s, {res['latency']['statuses']}")
        if "throughput" not in a.skip:
            res["throughput"] = throughput(a.flavour, a.runs, a.reps, tmp, log)
        if "reproduce" not in a.skip:
            res["reproduce"] = reproduce(a.flavour, tmp)
            log(f"reproduce: {res['reproduce']['wall_s']:.1f} s wall ({res['reproduce']['cpu_s']:.1f} s CPU)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res["machine"]["loadavg_at_end"] = os.getloadavg()
    res["goals"] = goals(res)
    m = res["machine"]
    print(f"\n{m['cpu']}, {m['cores']} cores, Python {m['python']}, commit {m['commit']}, {m['date_utc']} UTC; "
          f"load average {', '.join(f'{x:.1f}' for x in m['loadavg_at_start'])} at start, "
          f"{', '.join(f'{x:.1f}' for x in m['loadavg_at_end'])} at end")
    print(table(res))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

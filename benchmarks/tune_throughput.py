"""Tuning throughput: a short `quadfmu tune` study on the local cluster, in runs per second.

    .venv/bin/python benchmarks/tune_throughput.py [--tuning scenarios/tuning/asmc.toml] [--trials 20]
                                                    [--workers 2] [--flavour native]

Runs the tuning file's study (its training runs: 3 runs of 30 s for the shipped files) for --trials
trials into a fresh folder, pruning off (every trial runs all its runs), no held-out runs, and prints
the wall time (cluster start-up separately), runs/s and the projected time of the issue's target, a
study of 200 trials x 3 runs (goal: under 15 minutes on the 2-core machine), with the machine's load,
and the CPU time per run (the workers' and the client's, from getrusage: usable under load, where the
wall time is not). Not a test: numbers depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def _cpu() -> float:
    """CPU seconds (user + system) of this process."""
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tuning", default=str(REPO / "scenarios" / "tuning" / "asmc.toml"))
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--flavour", default=None, help="python | native | native-fmi3 (default: the tuner's)")
    ap.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    a = ap.parse_args()
    from quadfmu.build import DEFAULT_OUT, build_all
    from quadfmu.execution import open_service
    from quadfmu.tune import parse_tuning
    from quadfmu.tune.study import DEFAULT_FLAVOUR, open_study, resolve_runs, run_trials
    from quadfmu.sweep.cluster import prepare_workers

    build_all(DEFAULT_OUT, verbose=False)
    tu = parse_tuning(a.tuning)
    tu.pruning = False
    out = Path(tempfile.mkdtemp(prefix="quadfmu-tune-bench-"))
    flavour = a.flavour or DEFAULT_FLAVOUR
    train, _ = resolve_runs(tu, out / "fmus", flavour)
    study = open_study(tu, out)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with open_service(workers=a.workers) as service:
        client = service.client
        t_start = time.perf_counter() - t0
        fmus = prepare_workers(client, [r.spec["overrides"] for r in train], flavour)
        for r in train:
            r.spec["fmus"] = fmus
        w0 = sum(client.run(_cpu).values())
        c0 = _cpu()
        st = run_trials(tu, study, train, a.trials, service, progress=False)
        c_client = _cpu() - c0
        c_workers = sum(client.run(_cpu).values()) - w0
    rate = st["runs"] / st["wall_s"]
    print(f"{tu.name} ({flavour}): {a.trials} trials x {len(train)} runs on {a.workers} workers: {st['runs']} runs in "
          f"{st['wall_s']:.1f} s ({rate:.2f} runs/s), cluster start {t_start:.1f} s; load average "
          f"{load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    print(f"CPU per run: workers {c_workers / st['runs']:.3f} s, client {c_client / st['runs']:.3f} s; "
          f"at 2 cores fully used: {2 * st['runs'] / (c_workers + c_client):.2f} runs/s")
    projected = (600 / rate + t_start) / 60
    print(f"projected 200 trials x 3 runs: {projected:.1f} min with the cluster's start-up: goal 15 min "
          f"{'met' if projected < 15 else 'not met'}")
    if a.json:
        import json
        import platform

        Path(a.json).write_text(json.dumps({
            "benchmark": "tune_throughput", "tuning": Path(a.tuning).name, "flavour": flavour,
            "trials": a.trials, "runs_per_trial": len(train), "workers": a.workers, "runs": st["runs"],
            "wall_s": st["wall_s"], "runs_per_s": rate, "cluster_start_s": t_start,
            "cpu_per_run_workers_s": c_workers / st["runs"], "cpu_per_run_client_s": c_client / st["runs"],
            "projected_200x3_min": projected, "goal_min": 15.0, "met": projected < 15,
            "load_start": load0, "load_end": os.getloadavg()[0], "cpus": os.cpu_count(),
            "python": platform.python_version(), "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
            indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

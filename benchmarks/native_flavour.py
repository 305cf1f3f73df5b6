"""The native flavour against the pythonfmu flavour, measured in one run (issue 12; issue 17's
fast path).  Not a test: timings depend on the machine and its load; compare the ratios.

1. Per component with a C twin: one instance of each flavour through fmpy's low-level FMI 2.0
   API, N steps of (set every input, doStep, get every output) at 200 Hz; microseconds per step
   (median of 5 loops) and the ratio python / native.  Inputs: their start values (the plant's
   thrusts at hover, so it flies).
2. Per shipped scenario whose every component has a twin: `run_scenario` wall time through the
   `python` and the `native` flavour (one warm-up, then median of 3), ratio.

    .venv/bin/python benchmarks/native_flavour.py [--steps 2000] [--skip-scenarios]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOVER = {"QuadrotorPlant": {f"T{i}": 1.2 * 9.81 / 4 for i in range(1, 5)}}


def _loop_us(path: Path, steps: int, reps: int = 5) -> float:
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    d = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    base = HOVER.get(md.modelName, {})
    in_vr = [v.valueReference for v in ins]
    in_val = [base.get(v.name, float(v.start or 0.0)) for v in ins]
    times = []
    try:
        for _ in range(reps):
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            h, t0 = 0.005, time.perf_counter()
            for k in range(steps):
                if in_vr:
                    fmu.setReal(in_vr, in_val)
                fmu.doStep(k * h, h)
                fmu.getReal(outs)
            times.append((time.perf_counter() - t0) / steps * 1e6)
            fmu.terminate()
            fmu.freeInstance()
    finally:
        shutil.rmtree(d, ignore_errors=True)
    return statistics.median(times)


def components(steps: int) -> list[dict]:
    from quadfmu import native
    from quadfmu.build import DEFAULT_OUT, adapter_classes

    rows = []
    for _, cls, _ in native.twins(adapter_classes()):
        name = cls.__name__
        py = _loop_us(DEFAULT_OUT / f"{name}.fmu", steps)
        c = _loop_us(native.out_dir_of(DEFAULT_OUT, 2) / f"{name}.fmu", steps)
        rows.append({"component": name, "python_us": py, "native_us": c, "ratio": py / c})
        print(f"{name:16s} python {py:8.2f} us/step  native {c:7.2f} us/step  python/native {py / c:6.1f}x",
              flush=True)
    return rows


def scenarios() -> list[dict]:
    from orchestrator import run_scenario
    from orchestrator.problems import ScenarioError

    from quadfmu.native import flavour_overrides

    rows = []
    for scen in sorted((ROOT / "scenarios").glob("*.toml")):
        try:
            ov = {"python": {}, "native": flavour_overrides(scen, {}, "native")}
        except ScenarioError as e:
            print(f"{scen.stem:28s} skipped: {e.problems[0].split(' (')[0]}")
            continue
        walls = {}
        with tempfile.TemporaryDirectory() as tmp:
            for flavour in ("python", "native"):
                run_scenario(scen, overrides=ov[flavour], out_dir=Path(tmp) / f"w{flavour}", progress=False)
            for flavour in ("python", "native"):
                w = []
                for k in range(3):
                    t0 = time.perf_counter()
                    run_scenario(scen, overrides=ov[flavour], out_dir=Path(tmp) / f"{flavour}{k}", progress=False)
                    w.append(time.perf_counter() - t0)
                walls[flavour] = statistics.median(w)
        rows.append({"scenario": scen.stem, "python_s": walls["python"], "native_s": walls["native"],
                     "ratio": walls["python"] / walls["native"]})
        print(f"{scen.stem:28s} python {walls['python']:6.3f} s  native {walls['native']:6.3f} s  "
              f"python/native {walls['python'] / walls['native']:5.2f}x", flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--skip-scenarios", action="store_true")
    args = ap.parse_args(argv)
    from quadfmu.build import build_all

    build_all(verbose=False)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    print(f"commit {commit}, load average {os.getloadavg()[0]:.1f}, Python {sys.version.split()[0]}")
    result = {"commit": commit, "load": os.getloadavg()[0], "components": components(args.steps)}
    if not args.skip_scenarios:
        result["scenarios"] = scenarios()
    out = ROOT / "benchmarks" / "results" / "native_flavour.json"
    out.write_text(json.dumps(result, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

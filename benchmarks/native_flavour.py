"""The native flavour against the pythonfmu flavour, measured in one run (the
native FMUs and their fast path).  Not a test: timings depend on the machine and its load; compare the ratios.

1. Per component with a C twin: one instance of each flavour, N steps of (set every input,
   doStep, get every output) at 200 Hz; microseconds per step (median of 5 loops) and the ratio
   python / native, through fmpy's FMU2Slave methods and through the raw FMI functions (ctypes,
   argument arrays built once: the FMU's own cost).  Inputs: their start values (the plant's
   thrusts at hover, so it flies).
2. Per shipped scenario whose every component has a twin: `run_scenario` wall time through the
   `python` and the `native` flavour (one warm-up, then median of 3), ratio.

    .venv/bin/python benchmarks/native_flavour.py [--steps 2000] [--skip-scenarios] [--scenarios table1,flight]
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


def _loop_us(path: Path, steps: int, reps: int = 5, raw: bool = False) -> float:
    """Median microseconds per step; raw: the FMI functions called directly through ctypes with
    the argument arrays built once (the FMU's own cost plus ctypes), else fmpy's methods."""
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
            h = 0.005
            if raw:
                import ctypes

                n_in, n_out = len(in_vr), len(outs)
                a_in_vr, a_in = (ctypes.c_uint * n_in)(*in_vr), (ctypes.c_double * n_in)(*in_val)
                a_out_vr, a_out = (ctypes.c_uint * n_out)(*outs), (ctypes.c_double * n_out)()
                c, set_real, do_step, get_real = fmu.component, fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal
                t0 = time.perf_counter()
                for k in range(steps):
                    if n_in:
                        set_real(c, a_in_vr, n_in, a_in)
                    do_step(c, k * h, h, 1)
                    get_real(c, a_out_vr, n_out, a_out)
            else:
                t0 = time.perf_counter()
                for k in range(steps):
                    if in_vr:
                        fmu.setReal(in_vr, in_val)
                    fmu.doStep(k * h, h)
                    fmu.getReal(outs)
            times.append((time.perf_counter() - t0) / steps * 1e6)
            fmu.terminate()
            fmu.fmi2FreeInstance(fmu.component)   # freeInstance() would also unload the library
    finally:
        fmu.freeLibrary()
        shutil.rmtree(d, ignore_errors=True)
    return statistics.median(times)


def components(steps: int) -> list[dict]:
    from quadfmu import native
    from quadfmu.build import DEFAULT_OUT, adapter_classes

    rows = []
    for _, cls, _ in native.twins(adapter_classes()):
        name = cls.__name__
        paths = (DEFAULT_OUT / f"{name}.fmu", native.out_dir_of(DEFAULT_OUT, 2) / f"{name}.fmu")
        py, c = (_loop_us(p, steps) for p in paths)
        py_raw, c_raw = (_loop_us(p, steps, raw=True) for p in paths)
        rows.append({"component": name, "python_us": py, "native_us": c, "ratio": py / c,
                     "python_raw_us": py_raw, "native_raw_us": c_raw, "raw_ratio": py_raw / c_raw})
        print(f"{name:16s} through fmpy: python {py:7.1f} native {c:6.1f} us/step ({py / c:4.1f}x);  "
              f"raw ctypes: python {py_raw:7.1f} native {c_raw:6.2f} us/step ({py_raw / c_raw:5.1f}x)",
              flush=True)
    return rows


def scenarios(only: str | None = None) -> list[dict]:
    from orchestrator import run_scenario
    from orchestrator.problems import ScenarioError

    from quadfmu.flavours import flavour_overrides

    rows = []
    for scen in sorted((ROOT / "scenarios").glob("*.toml")):
        if only and not any(w in scen.stem for w in only.split(",")):
            continue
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
    ap.add_argument("--scenarios", default=None, help="only scenarios whose names contain one of these "
                    "comma-separated texts")
    args = ap.parse_args(argv)
    from quadfmu.build import build_all

    build_all(verbose=False)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    print(f"commit {commit}, load average {os.getloadavg()[0]:.1f}, Python {sys.version.split()[0]}")
    result = {"commit": commit, "load": os.getloadavg()[0], "components": components(args.steps)}
    if not args.skip_scenarios:
        result["scenarios"] = scenarios(args.scenarios)
    out = ROOT / "benchmarks" / "results" / "native_flavour.json"
    out.write_text(json.dumps(result, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

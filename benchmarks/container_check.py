"""Every shipped scenario as a container FMU (FMI 2.0 and 3.0), driven at h = 1 ms and 10 ms, against
``quadfmu run --flavour native`` of the same scenario: each output at each host time must equal the
latest recorded row at or before it, to the last bit.  A check, not a timing: prints one line per
scenario and container, and the scenarios the C executor cannot plan (the reason).

    .venv/bin/python benchmarks/container_check.py [--only NAME] [--stop S]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default=None, help="one scenario (file stem)")
    ap.add_argument("--stop", type=float, default=None, help="cut every scenario at this time (s)")
    args = ap.parse_args(argv)
    from container_support import differences, drive, reference
    from orchestrator.problems import ScenarioError
    from quadfmu.container import export_fmu_command

    bad = 0
    for scen in sorted((ROOT / "scenarios").glob("*.toml")):
        if args.only and scen.stem != args.only:
            continue
        sets = [f"stop={args.stop}"] if args.stop else []
        with tempfile.TemporaryDirectory() as tmp:
            fmus = {}
            for fmi in (2, 3):
                target = Path(tmp) / f"{scen.stem}{fmi}.fmu"
                if export_fmu_command(str(scen), out=str(target), overrides=sets, fmi=fmi) == 0:
                    fmus[fmi] = target
            if not fmus:
                print(f"{scen.stem}: not exported (the reason above)", flush=True)
                continue
            try:
                res, data, base = reference(scen.name, {"stop": args.stop} if args.stop else None)
            except ScenarioError as e:
                print(f"{scen.stem}: the run failed: {e}")
                continue
            from fractions import Fraction

            stop = float(Fraction(str(res.info["stop"])))   # the container ends itself where the run did
            for fmi, fmu in fmus.items():
                for h in (0.001, 0.01):
                    t0 = time.perf_counter()
                    names, times, values = drive(fmu, h, stop)
                    diff = differences(names, times, values, data, base)
                    bad += bool(diff)
                    print(f"{scen.stem}: FMI {fmi}.0, h = {h * 1000:g} ms, {len(names)} outputs x {len(times)} "
                          f"times to t = {times[-1]:g} s (run {res.status} at {float(res.t_end):g} s): "
                          + ("bit-identical" if not diff else f"DIFFERS: {diff[0]} (+{len(diff) - 1})")
                          + f" [{time.perf_counter() - t0:.1f} s]", flush=True)
    print("all bit-identical" if not bad else f"{bad} containers differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""The quadfmu Python API in one script (tests/quadfmu/test_api.py runs it; about half a minute).

    .venv/bin/python docs/api_example.py [OUT]      # OUT: where runs and the sweep go (default out/api_example)

1. one scenario with overrides, results as numpy arrays;
2. the same scenario as a dict, changed in code;
3. an earlier run loaded from its folder;
4. a small sweep (2 runs on a local Dask cluster of 1 worker).
"""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import numpy as np

import quadfmu

ROOT = Path(__file__).resolve().parent.parent
HOVER = ROOT / "scenarios" / "hover.toml"


def main(out: Path) -> None:

    # 1. a shipped scenario, 4 s, with the controller believing the true mass (1.2 kg)
    run = quadfmu.simulate(HOVER, {"ctrl.mass_hat": 1.2}, stop_time=4.0, out_dir=out / "hover")
    print(run.status, run.t_end, run.instances)
    plant = run["plant"]                                      # {"time": array, "z": array, ...}
    print(f"altitude at {plant['time'][-1]:.2f} s: {-plant['z'][-1]:.3f} m")
    m = run.metrics()
    print(f"RMS tracking error {m['rms_error_m']:.3f} m, chattering {m['chattering_N_per_s']:.1f} N/s")
    arr = run.array("ctrl")                                   # one structured array, as fmpy returns
    print("thrust T1 min / max:", float(arr["T1"].min()), float(arr["T1"].max()))

    # 2. the scenario as a dict: no sensor noise (relative FMU paths start at base_dir)
    scen = tomllib.loads(HOVER.read_text())
    scen["instances"]["sensor"]["parameters"].update(
        {f"noise_{g}": 0.0 for g in ("position", "velocity", "attitude", "rates", "rotors")})
    quiet = quadfmu.simulate(scen, stop_time=4.0, out_dir=out / "hover_quiet", base_dir=HOVER.parent)
    print(f"without noise: chattering {quiet.metrics()['chattering_N_per_s']:.2f} N/s")

    # 3. load the first run again from its folder
    again = quadfmu.load(out / "hover")
    assert np.array_equal(again["plant"]["z"], run["plant"]["z"])
    print("loaded", again.dir, again.status)
    try:
        print(again.frame("plant").tail(3))                   # only where pandas is installed
    except ImportError as e:
        print(e)

    # 4. a sweep over the mass belief
    sweep_file = out / "mass_belief.toml"
    sweep_file.write_text(f'name = "mass_belief"\nbase = "{HOVER}"\n[set]\nstop = 3.0\n'
                          '[axes]\n"ctrl.mass_hat" = [0.9, 1.2]\n')
    sw = quadfmu.run_sweep(sweep_file, out=out / "sweep", workers=1)
    print(f"sweep: {sw.completed} completed, {sw.failed} failed")
    for row in sw.rows:
        print(f"  mass_hat {row['ctrl.mass_hat']}: {row['status']}, RMS {float(row['rms_error_m']):.3f} m")


if __name__ == "__main__":   # needed for the sweep: Dask's worker processes import this module
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out") / "api_example")

"""`quadfmu demo`: one closed-loop run through the FMUs, with plots.

ASMC (the paper's choice) on the cylindrical spiral with biased estimates, noisy
200 Hz feedback, the roll fed back forced to zero on [5, 9.8] s and rotor 1 at
50 % from 20 s: `scenarios/spiral_asmc_faults.toml`. The full reproduction of
the paper is `quadfmu reproduce`.
"""
from __future__ import annotations

from pathlib import Path

from quadfmu.build import DEFAULT_OUT

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / "scenarios" / "spiral_asmc_faults.toml"


def run_demo(out: Path) -> int:
    from orchestrator import run_scenario, summary_text

    from quadfmu.analysis import summary_line
    from quadfmu.figures import plot_run

    if not (DEFAULT_OUT / "QuadrotorPlant.fmu").exists():
        print(f"FMUs missing in {DEFAULT_OUT}: run `quadfmu build` first")
        return 2
    res = run_scenario(SCENARIO, out_dir=out / "run", progress=True, force=True)   # the demo's own folder
    data = res.load()
    print(summary_text(res, summary_line(data)))
    for f in plot_run(data, out / "plots", title="ASMC, spiral, roll fault, 50 % rotor"):
        print(f"wrote {f}")
    return res.exit_code

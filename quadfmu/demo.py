"""The README's main job.

Until the closed loop is wired, this is a plant-only open-loop run of
QuadrotorPlant.fmu through fmpy: hover thrust plus a small roll-moment pulse,
then the payload drop; it writes a plot.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from quadfmu.build import DEFAULT_OUT


def run_demo(out: Path) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from fmpy import simulate_fmu

    out.mkdir(parents=True, exist_ok=True)
    fmu = DEFAULT_OUT / "QuadrotorPlant.fmu"
    if not fmu.exists():
        print(f"{fmu} missing: run `quadfmu build` first")
        return 1
    m, g = 1.38, 9.81
    hover = m * g / 4
    # roll-moment pulse 1.0-1.1 s: T4 up, T2 down (u2 = l (T4 - T2))
    t_in = np.array([0.0, 1.0, 1.0, 1.1, 1.1, 5.0])
    dT = np.array([0.0, 0.0, 0.05, 0.05, 0.0, 0.0])
    one = np.ones(6)
    inputs = np.array(list(zip(t_in, hover * one, hover - dT, hover * one, hover + dT, one, one, one, one)),
                      dtype=[("time", float)] + [(n, float) for n in ("T1", "T2", "T3", "T4",
                                                                       "eta1", "eta2", "eta3", "eta4")])
    res = simulate_fmu(str(fmu), stop_time=5.0, output_interval=0.005, input=inputs,
                       start_values={"mass": m, "payload_mass": 0.364, "payload_drop_time": 3.0, "z0": -1.0},
                       output=["x", "y", "z", "phi", "theta", "m_total"])
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(res["time"], -res["z"], label="altitude -z")
    ax[0].plot(res["time"], res["y"], label="y")
    ax[0].set_ylabel("m")
    ax[0].legend()
    ax[1].plot(res["time"], np.degrees(res["phi"]))
    ax[1].set_ylabel("roll (deg)")
    ax[2].plot(res["time"], res["m_total"])
    ax[2].set_ylabel("mass (kg)")
    ax[2].set_xlabel("time (s)")
    fig.suptitle("QuadrotorPlant.fmu open loop: roll pulse at 1 s, payload drop at 3 s")
    fig.tight_layout()
    fig.savefig(out / "open_loop.png", dpi=100)
    print(f"wrote {out / 'open_loop.png'}")
    return 0

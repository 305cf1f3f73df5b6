"""Convergence study of the plant's RK4 substep h_max (plant/README.md "Integration step").

    .venv/bin/python benchmarks/h_max_study.py        # about a minute

The plant (plant.quadrotor, fast path) is flown directly by a controller at 200 Hz (5 ms
communication steps, the shipped scenarios' rate) with h_max = 5, 2.5, 1 and 0.5 ms, and
compared with h_max = 0.1 ms: the largest position and attitude difference over the run.
Cases: an open-loop manoeuvre (3 s of thrust doublets, tumbling: the raw integration error),
the 60 s spiral with the table-1 beliefs and rotor 1 at 75 % from 20 s (ASMC and PID) without
the ground plane, and the same with the ground plane (the shipped default), whose contact is
applied once per substep and is therefore first order in h_max.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from controllers.asmc import ASMCController  # noqa: E402
from controllers.pid import CascadedPIDController  # noqa: E402
from controllers.trajectories import make_trajectory  # noqa: E402
from plant.quadrotor import Quadrotor  # noqa: E402
from quadfmu.closed_loop import run_closed_loop  # noqa: E402

BELIEFS = {"mass_hat": 0.9, "Ixx_hat": 0.01599, "Iyy_hat": 0.01599, "Izz_hat": 0.02912}
H_MAX = (0.005, 0.0025, 0.001, 0.0005)
H_REF = 0.0001
DT = 0.005


def closed_loop(h_max: float, ctrl_cls, ground: float, stop: float = 60.0):
    """The plant's outputs after each step (quadfmu.closed_loop), rotor 1 at 75 % from 20 s."""
    traj = make_trajectory({"trajectory": 1})
    res = run_closed_loop(ctrl_cls(dict(BELIEFS)), lambda t: traj.at(t)[:12], stop, dt=DT,
                          plant_params={"h_max": h_max, "ground_contact": ground},
                          eta=lambda t: (0.75 if t >= 20.0 else 1.0, 1.0, 1.0, 1.0))
    return [*res["plant"][1:].tolist(), res["final"]]


def open_loop(h_max: float, stop: float = 3.0):
    q = Quadrotor({"h_max": h_max, "ground_contact": 0.0})
    hover = q.params["mass"] * q.params["g"] / 4.0
    out = []
    for k in range(round(stop / DT)):
        t = k * DT
        a = 0.08 * math.sin(2.0 * math.pi * 1.5 * t)
        q.set_inputs(hover * (1 + a), hover * (1 - 0.5 * a), hover * (1 - a), hover * (1 + 0.7 * a))
        q.step(t, DT)
        out.append(q.outputs())
    return out


def max_errors(a, b):
    """(largest position distance in m, largest Euler-angle difference in rad)."""
    pos = max(math.dist(x[:3], y[:3]) for x, y in zip(a, b))
    ang = max(max(abs(x[i] - y[i]) for i in (6, 7, 8)) for x, y in zip(a, b))
    return pos, ang


CASES = (
    ("open loop, 3 s thrust doublets (tumbling)", open_loop),
    ("ASMC spiral 60 s, no ground plane", lambda h: closed_loop(h, ASMCController, 0.0)),
    ("PID spiral 60 s, no ground plane", lambda h: closed_loop(h, CascadedPIDController, 0.0)),
    ("ASMC spiral 60 s, ground plane (default)", lambda h: closed_loop(h, ASMCController, 1.0)),
    ("PID spiral 60 s, ground plane (default)", lambda h: closed_loop(h, CascadedPIDController, 1.0)),
)


def main() -> int:
    print(f"| case | " + " | ".join(f"h_max {1e3 * h:g} ms" for h in H_MAX) + " |")
    print("|---|" + "---|" * len(H_MAX))
    for name, fn in CASES:
        ref = fn(H_REF)
        cells = []
        for h in H_MAX:
            p, a = max_errors(fn(h), ref)
            cells.append(f"{p:.1e} m / {a:.1e} rad")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    print(f"(largest position / attitude difference from h_max = {1e3 * H_REF:g} ms over the run; "
          f"communication step {1e3 * DT:g} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

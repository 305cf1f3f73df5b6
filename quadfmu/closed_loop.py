"""In-process closed loop (no FMI): plant + controller at a fixed rate, for tests, benchmarks
and controller design in a notebook.  The one such loop of the project (the co-simulation of
scenarios, with sensors, faults and delays, is the orchestrator's).

At every sample t_k = k dt: the controller reads the plant's outputs (true
state, no noise) and the reference at t_k, its thrusts are held over
[t_k, t_k + dt) while the plant integrates.  Returns arrays of time, plant
outputs, controller outputs.

    from controllers.pid import CascadedPIDController
    from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop

    res = run_closed_loop(CascadedPIDController(), hover_reference(z=-1.0), 10.0)
    rms_position_error(res, t_from=5.0)
"""
from __future__ import annotations

import numpy as np

from controllers.metrics import position_error_norm
from plant.quadrotor import Quadrotor


def hover_reference(x=0.0, y=0.0, z=-1.0, psi=0.0):
    ref = (x, y, z, psi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return lambda t: ref


def run_closed_loop(controller, reference, duration, dt=0.005, plant_params=None, eta=None,
                    sensor=None):
    """Fly ``controller`` (a controllers.common.Controller) on ``reference(t) -> 12-tuple``.

    ``eta(t) -> 4-tuple`` gives rotor efficiencies (default healthy).  ``sensor``: a
    :class:`plant.sensors.Sensor` sampled at every t_k between the plant and the controller
    (noise, bias, faults; default: the controller reads the true state).
    Returns dict with t (n,), plant (n, 17: the outputs at t_k, before the step), ctrl (n, 10),
    ref (n, 12), meas (n, 16: what the controller read), and final (17 floats: the plant's
    outputs after the last step).  Stops early (keeping what was computed) if the plant raises.
    """
    # no ground plane unless asked: the controller tests measure tracking from take-off at the
    # origin, and their bounds were measured without a ground (the vehicle may sag below Z = 0)
    plant = Quadrotor({"ground_contact": 0.0, **(plant_params or {})})
    n = int(round(duration / dt))
    ts, ys, us, rs, ms = [], [], [], [], []
    if sensor is not None:
        sensor.reset(plant.outputs()[:16])
    for k in range(n):
        t = k * dt
        y = plant.outputs()
        r = reference(t)
        m = y[:16] if sensor is None else tuple(sensor.sample(t, y[:16]))
        u = controller.step(t, dt, m, r)
        ts.append(t), ys.append(y), us.append(u), rs.append(r), ms.append(m)
        e = eta(t) if eta else (1.0, 1.0, 1.0, 1.0)
        plant.set_inputs(u[0], u[1], u[2], u[3], *e)
        try:
            plant.step(t, dt)
        except ValueError:
            break
    return {"t": np.array(ts), "plant": np.array(ys), "ctrl": np.array(us), "ref": np.array(rs),
            "meas": np.array(ms), "final": list(plant.outputs())}


def rms_position_error(res, t_from=0.0):
    """RMS over the (uniform) samples from t_from of ||r - r_ref|| (controllers.metrics)."""
    sel = res["t"] >= t_from
    e = position_error_norm(res["plant"][sel, :3], res["ref"][sel, :3])
    return float(np.sqrt(np.mean(e * e)))


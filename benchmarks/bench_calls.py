"""``run.py`` sections 2 and 3b: the direct cost of the models' calls (no FMI) and the per-call
cost of fmi2SetReal / fmi2DoStep / fmi2GetReal through the fmi backend and through fmpy."""
from __future__ import annotations

import os
import statistics
import time

from bench_common import ROOT, spread


def _time_calls(fn, n: int, repeat: int = 5) -> dict:
    per = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        per.append(1e6 * (time.perf_counter() - t0) / n)
    return spread(per)


def _recorded_inputs():
    """A realistic measurement and reference: the state of a closed loop at t = 30 s."""
    from controllers.pid import CascadedPIDController
    from controllers.trajectories import make_trajectory
    from quadfmu.closed_loop import run_closed_loop

    traj = make_trajectory({"trajectory": 1})
    res = run_closed_loop(CascadedPIDController(), lambda t: traj.at(t)[:12], 30.0, dt=0.005)
    t = float(res["t"][-1])
    return t, tuple(res["final"][:16]), tuple(traj.at(t)[:12]), tuple(res["ctrl"][-1][:4].tolist())


def bench_direct(n: int, log) -> dict:
    from controllers.asmc import ASMCController
    from controllers.trajectories import make_trajectory
    from plant.faults import RotorFaults
    from plant.quadrotor import Quadrotor
    from plant.sensors import Sensor
    from quadfmu.components import controller_classes

    t, meas, ref, thrust = _recorded_inputs()
    beliefs = {"mass_hat": 0.9, "Ixx_hat": 0.01599, "Iyy_hat": 0.01599, "Izz_hat": 0.02912}
    dt = 0.005
    out = {}
    for name, cls in controller_classes().items():
        ctrl = cls(dict(beliefs))
        ctrl.step(t, dt, meas, ref)
        out[f"{name}_step_us"] = _time_calls(lambda c=ctrl: c.step(t, dt, meas, ref), n)
    a = ASMCController(dict(beliefs))
    a.step(t, dt, meas, ref)
    s_, w_, Phi_, M_ = (0.1, 0.05, -0.02, 0.01), (0.3, -0.2, 0.1, 0.05), tuple(0.01 * k for k in range(9)), \
        (-1.0, 1.0, 1.0, 1.0)
    out["asmc_adapt_us"] = _time_calls(lambda: a.adapt(dt, s_, w_, Phi_, M_), n)
    plant = Quadrotor()
    plant.set_inputs(*thrust)
    plant.state = list(plant.state)
    out["plant_step_us"] = _time_calls(lambda: (plant.set_inputs(*thrust), plant.step(t, dt)), n)
    plant2 = Quadrotor()
    out["plant_outputs_us"] = _time_calls(plant2.outputs, n)
    sen = Sensor({"seed": 1})
    out["sensor_sample_us"] = _time_calls(lambda: sen.sample(t, meas), n)
    traj = make_trajectory({"trajectory": 1})
    out["trajectory_at_us"] = _time_calls(lambda: traj.at(t), n)
    flt = RotorFaults({"fault1_rotor": 1, "fault1_start": 20.0, "fault1_efficiency": 0.75})
    out["faults_us"] = _time_calls(lambda: flt.efficiencies(t), n)
    for k, v in out.items():
        log(f"  {k:22s} {v['median']:7.2f} us  ({v['min']:.2f}..{v['max']:.2f})")
    return out



CALL_FMUS = (("pythonfmu", "Sensor.fmu"), ("pythonfmu, reference wrapper", "Sensor.fmu"),
             ("native", "native/Sensor.fmu"), ("native", "native/QuadrotorPlant.fmu"))


def bench_calls(n: int, log) -> dict:
    """Per-call cost of fmi2SetReal (every input), fmi2DoStep (5 ms) and fmi2GetReal (every
    output) of one instance through the fmi backend's own bound functions and arguments (the
    prototypes without argtypes, ``RunOptions.raw_calls``) and through fmpy's prototypes (the reference
    path); us per call, CPU time, median of 3 loops of n calls.  DoStep includes the model's step.
    ``pythonfmu, reference wrapper``: the same pythonfmu FMU with every call through pythonfmu
    (QUADFMU_PYBOOT_REFERENCE at instantiation: fmus/native/quadfmu_pyboot.c's fast paths off)."""
    import ctypes

    from orchestrator.backends import make_instance
    from orchestrator.fmuinfo import read_fmu_info

    out = {}
    for flavour, rel in CALL_FMUS:
        path = ROOT / "build" / "fmus" / rel
        info = read_fmu_info(path)
        if "reference wrapper" in flavour:
            os.environ["QUADFMU_PYBOOT_REFERENCE"] = "1"
        try:
            b = make_instance("fmi", "calls", info)
            b.setup(0.0, {})
        finally:
            os.environ.pop("QUADFMU_PYBOOT_REFERENCE", None)
        real = ("Real", "Float64")   # the all-Real path (an Integer output would take the typed one)
        ins = [v for v in info.variables.values() if v.causality == "input" and v.type in real]
        outs = [v for v in info.variables.values() if v.causality == "output" and v.type in real]
        b.configure([v.vr for v in ins], [v.vr for v in outs], [v.type for v in ins], [v.type for v in outs])
        for j, v in enumerate(ins):
            b.in_buf[j] = float(v.start or 0.0)
        # raw: the backend's own kind of call, through the capability the C executor uses
        # (Instance.c_handle: the function addresses, value references and buffers); fmpy: its
        # prototypes with argtypes (fmpy keeps them in a private table: the one third-party
        # internal, as in orchestrator/backends/fmi.py)
        hd = b.c_handle()
        kind = ctypes.PYFUNCTYPE if hd.needs_gil else ctypes.CFUNCTYPE
        set_, do_, get_ = (kind(ctypes.c_int)(hd.functions[n]) for n in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        c_arg, n_in, n_out = ctypes.c_void_p(hd.component), ctypes.c_size_t(len(ins)), ctypes.c_size_t(len(outs))
        f, comp = b.fmu._functions, hd.component
        t = [0.0]
        h, ch = 0.005, ctypes.c_double(0.005)

        def do_raw():
            t[0] += h
            return do_(c_arg, ctypes.c_double(t[0] - h), ch, 1)

        def do_fmpy():
            t[0] += h
            return f["fmi2DoStep"](comp, t[0] - h, h, 1)

        paths = {
            "raw": (lambda: set_(c_arg, hd.in_vr, n_in, hd.in_buf), do_raw,
                    lambda: get_(c_arg, hd.out_vr, n_out, hd.out_buf)),
            "fmpy": (lambda: f["fmi2SetReal"](comp, hd.in_vr, len(ins), hd.in_buf), do_fmpy,
                     lambda: f["fmi2GetReal"](comp, hd.out_vr, len(outs), hd.out_buf))}
        row = {"fmu": rel, "flavour": flavour, "inputs": len(ins), "outputs": len(outs)}
        for pname, fns in paths.items():
            for call, fn in zip(("SetReal", "DoStep", "GetReal"), fns):
                per = []
                for _ in range(3):
                    c0 = time.process_time()
                    for _ in range(n):
                        st = fn()
                    per.append(1e6 * (time.process_time() - c0) / n)
                    if st > 1:
                        raise RuntimeError(f"{rel}: {call} returned {st}")
                row[f"{call}_{pname}_us"] = statistics.median(per)
        b.close()
        key = f"{rel}, reference wrapper" if "reference wrapper" in flavour else rel
        out[key] = row
        log(f"  {key:28s} ({len(ins):2d} in, {len(outs):2d} out)  "
            + "  ".join(f"{c} {row[f'{c}_raw_us']:.2f} us (fmpy {row[f'{c}_fmpy_us']:.2f})"
                        for c in ("SetReal", "DoStep", "GetReal")))
    return out

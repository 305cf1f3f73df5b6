"""Per-step cost of each controller, the Python model and its C twin side by side (the report's
compute-cost section). Both flavours step from the same inputs (the hover state: 1 m up, the
reference there, rotors at the hover speed) with dt = 5 ms; CPU time per step, the median of rounds
that alternate between the controllers, so a loaded machine slows every controller alike."""
from __future__ import annotations

import statistics
import time
from pathlib import Path

DT = 0.005


def _hover_inputs() -> tuple[tuple, tuple]:
    from controllers.common import MEASUREMENT_NAMES, REFERENCE_NAMES

    meas = {n: 0.0 for n in MEASUREMENT_NAMES}
    meas["z_m"] = -1.0
    for i in range(1, 5):
        meas[f"Omega{i}_m"] = 500.0
    ref = {n: 0.0 for n in REFERENCE_NAMES}
    ref["z_ref"] = -1.0
    return tuple(meas.values()), tuple(ref.values())


class _Native:
    """A controller's native FMU (fmpy, FMI 2.0 co-simulation) stepping with its inputs held."""

    def __init__(self, path, meas, ref):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        from controllers.common import MEASUREMENT_NAMES, REFERENCE_NAMES
        from orchestrator.archives import extract_all   # every name and size checked (not fmpy.extract)

        self.dir = extract_all(path)
        md = read_model_description(str(Path(self.dir) / "modelDescription.xml"))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cost")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = (*MEASUREMENT_NAMES, *REFERENCE_NAMES)
        self.fmu.setReal([vr[n] for n in names], [*meas, *ref])
        self.t = 0.0

    def step(self):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=DT)
        self.t += DT

    def close(self):
        import shutil

        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def step_costs(rounds: int = 5, python_calls: int = 400, native_calls: int = 4000) -> dict[str, dict[str, float]]:
    """{"python" | "native": {controller: us per step}} for every controller (quadfmu.components)."""
    from quadfmu.build import DEFAULT_OUT
    from quadfmu.components import controller_classes, controller_fmus

    meas, ref = _hover_inputs()
    steppers: dict[tuple[str, str], tuple] = {}
    natives = []
    for name, cls in controller_classes().items():
        ctrl = cls()
        clock = [0.0]

        def py_step(c=ctrl, clock=clock):
            c.step(clock[0], DT, meas, ref)
            clock[0] += DT
        steppers[("python", name)] = (py_step, python_calls)
        path = DEFAULT_OUT / "native" / f"{controller_fmus()[name]}.fmu"
        if path.is_file():
            n = _Native(path, meas, ref)
            natives.append(n)
            steppers[("native", name)] = (n.step, native_calls)
    per: dict[tuple[str, str], list[float]] = {k: [] for k in steppers}
    try:
        for fn, _ in steppers.values():   # warm-up
            fn()
        for _ in range(rounds):
            for key, (fn, n) in steppers.items():
                c0 = time.process_time()
                for _ in range(n):
                    fn()
                per[key].append(1e6 * (time.process_time() - c0) / n)
    finally:
        for n in natives:
            n.close()
    out: dict[str, dict[str, float]] = {"python": {}, "native": {}}
    for (flavour, name), v in per.items():
        out[flavour][name] = statistics.median(v)
    for name in controller_classes():
        out["native"].setdefault(name, float("nan"))
    return out

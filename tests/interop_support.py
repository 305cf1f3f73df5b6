"""Helpers of the interoperability tests (tests/test_interop_*.py).

Generic over the FMUs: every ``fmus/*_fmu.py`` script is one FMU, found by its
model class name, so a new FMU is covered without touching the tests.  The
input pattern is deterministic: every Real input at its start value plus a
small sinusoid (relative size 1e-3, different phase per input and step).
INPUT_BASE replaces the start value where it would leave the model idle (the
plant rests on the ground with zero thrust).
"""
from __future__ import annotations

import contextlib
import math
import shutil
from pathlib import Path

from quadfmu.build import _model_class, fmu_scripts

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi_host.c"
SCRIPTS = [p.stem for p in fmu_scripts()]
DT = 0.01
NSTEPS = 20
INPUT_BASE = {"QuadrotorPlant": {f"T{i}": 4.0 for i in range(1, 5)}}  # above hover: it flies


def compile_c_host(out_dir: Path, platform=None) -> Path:
    """tests/c_host/fmi_host.c compiled for ``platform`` (an orchestrator.fmubuild.Platform;
    default this machine's) the way the FMUs' binaries are (orchestrator.fmubuild.compile_c),
    with fmpy's FMI headers; returns the executable."""
    import fmpy

    from orchestrator import fmubuild

    platform = platform or fmubuild.LINUX64
    exe = Path(out_dir) / f"fmi_host{platform.exe_suffix}"
    fmubuild.compile_c(platform, [HOST_SOURCE], exe, output="executable", include_dirs=[Path(fmpy.__file__).parent / "c-code"],
                       cflags=("-Wall", "-Werror"), libs=("dl",))
    return exe


def fmu_path(fmu_dir: Path, script_stem: str) -> Path:
    script = next(p for p in fmu_scripts() if p.stem == script_stem)
    return fmu_dir / f"{_model_class(script).__name__}.fmu"


def variables(md):
    """(parameters, inputs, outputs) Real variables of a model description."""
    real = [v for v in md.modelVariables if v.type in ("Real", "Float64")]
    return ([v for v in real if v.causality == "parameter"],
            [v for v in real if v.causality == "input"],
            [v for v in real if v.causality == "output"])


def input_rows(md, inputs, nsteps: int = NSTEPS) -> list[list[float]]:
    base = INPUT_BASE.get(md.modelName, {})
    rows = []
    for k in range(nsteps):
        row = []
        for j, v in enumerate(inputs):
            s = base.get(v.name, float(v.start) if v.start is not None else 0.0)
            row.append(s + 1e-3 * (1.0 + abs(s)) * math.sin(0.7 * k + 1.3 * j))
        rows.append(row)
    return rows


@contextlib.contextmanager
def fmpy_instance(path: Path, md, instance_name: str = "inst"):
    """An extracted FMU as fmpy's FMU2Slave (not yet instantiated); freed and removed after."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    d = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    try:
        yield fmu
    finally:
        with contextlib.suppress(Exception):  # never instantiated, or already failed
            fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)


def run_fmpy(path: Path, nsteps: int = NSTEPS, dt: float = DT) -> list[str]:
    """The C host's protocol, driven through fmpy (same calls, same values, same text)."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException

    md = read_model_description(str(path))
    params, inputs, outputs = variables(md)
    lines: list[str] = []
    out_vr = [v.valueReference for v in outputs]
    in_vr = [v.valueReference for v in inputs]
    call = ""
    with fmpy_instance(path, md, "c_host") as fmu:
        try:
            fmu.instantiate(loggingOn=True)
            call = "fmi2SetupExperiment"
            fmu.setupExperiment(startTime=0.0)
            call = "fmi2EnterInitializationMode"
            fmu.enterInitializationMode()
            if params:
                call = "fmi2SetReal"
                fmu.setReal([v.valueReference for v in params], [float(v.start) for v in params])
            call = "fmi2ExitInitializationMode"
            fmu.exitInitializationMode()
            call = "fmi2GetReal"
            lines.append(" ".join(["init"] + [repr(x) for x in fmu.getReal(out_vr)]))
            for k, row in enumerate(input_rows(md, inputs, nsteps)):
                if in_vr:
                    call = "fmi2SetReal"
                    fmu.setReal(in_vr, row)
                call = "fmi2DoStep"
                fmu.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
                call = "fmi2GetReal"
                lines.append(" ".join(["step", str(k)] + [repr(x) for x in fmu.getReal(out_vr)]))
            call = "fmi2Terminate"
            fmu.terminate()
        except FMICallException as e:
            lines.append(f"status {call} {e.status}")
    return lines


def write_spec(path: Path, spec: Path, nsteps: int = NSTEPS, dt: float = DT) -> None:
    """The C host's SPEC file for an FMU (see tests/c_host/fmi_host.c)."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    params, inputs, outputs = variables(md)
    lines = [f"{dt!r} {nsteps}",
             " ".join([str(len(params))] + [f"{v.valueReference} {float(v.start)!r}" for v in params]),
             " ".join([str(len(inputs))] + [str(v.valueReference) for v in inputs]),
             " ".join([str(len(outputs))] + [str(v.valueReference) for v in outputs])]
    lines += [" ".join(repr(x) for x in row) for row in input_rows(md, inputs, nsteps)]
    spec.write_text("\n".join(lines) + "\n")


def normalized(lines: list[str]) -> list[str]:
    """Numbers as Python's shortest repr (C's %.17g and repr denote the same double)."""
    out = []
    for line in lines:
        words = line.split()
        if words and words[0] in ("init", "step"):
            head = 1 if words[0] == "init" else 2
            words = words[:head] + [repr(float(w)) for w in words[head:]]
        out.append(" ".join(words))
    return out

"""Helpers of the container-FMU tests: export a scenario, drive the container as a host does
(fmpy's low-level API, doStep(k*h, h)), and compare each output at each host time with the
orchestrator's run of the same scenario (the latest recorded row at or before that time)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from native_support import Driven
from quadfmu.container import export_fmu_command

REPO = Path(__file__).resolve().parents[1]


def export(scenario: str, target: Path, *args: str, fmi: int = 2) -> Path:
    """quadfmu export-fmu SCENARIO -o TARGET --fmi FMI [--set ...] (exit 0 asserted)."""
    sets = [a for a in args]
    rc = export_fmu_command(str(REPO / "scenarios" / scenario), out=str(target), overrides=sets, fmi=fmi)
    assert rc == 0, f"export-fmu {scenario} failed"
    return target


def drive(path: Path, h: float, stop: float, params: dict | None = None, log: list | None = None):
    """(output names, host times, values[time, output]) of the container driven at step h."""
    from fmpy.fmi1 import FMICallException

    d = Driven(path, name="loop", params=params, log=log)
    names = d.names("output")
    try:
        d.init()
        times, rows = [0.0], [d.get(names)]
        k = 0
        while k * h < stop - 1e-12:
            ended = False
            try:
                r = d.fmu.doStep(k * h, h)
                ended = d.fmi3 and bool(r[1])            # FMI 3.0: terminateSimulation
            except FMICallException as e:                # FMI 2.0: Discard + fmi2Terminated
                from fmpy.fmi2 import fmi2Terminated

                if d.fmi3 or e.status != 2 or not d.fmu.getBooleanStatus(fmi2Terminated):
                    raise
                ended = True
            k += 1
            times.append(k * h)
            rows.append(d.get(names))
            if ended:                                    # the scenario's stop condition ended it
                break
    finally:
        d.close()
    return names, np.array(times), np.array(rows)


def reference(scenario: str, overrides: dict | None = None, flavour: str = "native"):
    """The orchestrator's run (recording in memory) of the scenario with the native twins."""
    import tempfile

    from orchestrator import run_scenario
    from quadfmu.flavours import flavour_overrides

    src = str(REPO / "scenarios" / scenario)
    ov = flavour_overrides(src, dict(overrides or {}), flavour)
    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario(src, overrides=ov, out_dir=Path(tmp) / "run", recording="memory")
    tb = res.info["timebase"]
    return res, res.data, (tb["ticks_per_second"] if isinstance(tb, dict) else tb)


def expected(data, base: int, name: str, times) -> np.ndarray:
    """The latest row of INST at or before each host time (the container's rule: a host time
    between ticks rounds down to the tick, within 1e-9 relative)."""
    inst, var = name.split(".", 1)
    ticks = np.rint(np.asarray(data[inst]["time"]) * base)
    col = np.asarray(data[inst][var])
    out = np.empty(len(times))
    for k, t in enumerate(times):
        x = t * base
        target = math.floor(x + 1e-9 * max(1.0, abs(x)))
        idx = int(np.searchsorted(ticks, target, side="right")) - 1
        out[k] = col[max(idx, 0)]
    return out


def differences(names, times, values, data, base) -> list[str]:
    """Every output that differs from the run at some host time (first time, both values)."""
    bad = []
    for c, name in enumerate(names):
        want = expected(data, base, name, times)
        got = values[:, c]
        same = (want == got) | (np.isnan(want) & np.isnan(got))
        if not same.all():
            k = int(np.argmin(same))
            bad.append(f"{name} at t={times[k]!r}: run {want[k]!r}, container {got[k]!r}")
    return bad

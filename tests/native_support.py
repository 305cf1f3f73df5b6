"""Helpers of the native-flavour tests: the native FMUs, and a lockstep driver that runs an FMU
of each flavour on the same parameters and inputs through fmpy and returns every output at
every step (for bit-for-bit comparison)."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from quadfmu import native
from quadfmu.build import DEFAULT_OUT, adapter_classes

TWINS = native.twins(adapter_classes())          # (script, adapter class, C twin)
NAMES = [cls.__name__ for _, cls, _ in TWINS]


def native_fmu(fmu_dir: Path, name: str, fmi: int = 2) -> Path:
    return native.out_dir_of(fmu_dir, fmi) / f"{name}.fmu"


class Driven:
    """One FMU instance (FMI 2.0 or 3.0) driven through fmpy's low-level API; every variable
    read and written by name with its declared type."""

    def __init__(self, path: Path, name: str = "inst", params: dict | None = None, logging: bool = True,
                 log: list | None = None, start_time: float = 0.0):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.log = log if log is not None else []
        self.fmi3 = self.md.fmiVersion.startswith("3")
        mid = self.md.coSimulation.modelIdentifier
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=mid,
                                 instanceName=name)
            self.fmu.instantiate(loggingOn=logging,
                                 logMessage=lambda *a: self.log.append((a[1], a[3].decode())))
            self.fmu.enterInitializationMode(startTime=start_time)
        else:
            from fmpy.fmi2 import FMU2Slave

            from component_fmu_helpers import _capturing_callbacks

            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=mid,
                                 instanceName=name)
            self._cb = _capturing_callbacks(self.log)
            self.fmu.instantiate(loggingOn=logging, callbacks=self._cb)
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        if params:
            self.set(params)

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == causality]

    def set(self, values: dict) -> None:
        for n, x in values.items():
            v = self.vars[n]
            t = v.type
            if t in ("Real", "Float64"):
                (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([v.valueReference], [float(x)])
            elif t in ("Integer", "Int32"):
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)([v.valueReference], [int(x)])
            elif t == "Enumeration":   # FMI 3.0: fmi3SetInt64
                (self.fmu.setInt64 if self.fmi3 else self.fmu.setInteger)([v.valueReference], [int(x)])
            else:
                self.fmu.setBoolean([v.valueReference], [bool(x)])

    def get(self, names) -> list:
        out = []
        for n in names:
            v = self.vars[n]
            if v.type in ("Real", "Float64"):
                out += (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([v.valueReference])
            elif v.type in ("Integer", "Int32"):
                out += (self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger)([v.valueReference])
            elif v.type == "Enumeration":
                out += (self.fmu.getInt64 if self.fmi3 else self.fmu.getInteger)([v.valueReference])
            else:
                out += self.fmu.getBoolean([v.valueReference])
        return out

    def init(self) -> None:
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - a failed instance may refuse terminate
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(path: Path, params: dict, times, inputs: dict | None = None) -> tuple[list[str], np.ndarray]:
    """Outputs after initialisation and after each doStep(t_k, t_{k+1} - t_k), inputs[name][k]
    set before step k; returns (output names, array n_steps+1 x n_outputs)."""
    f = Driven(path, params=params)
    try:
        outs = f.names("output")
        f.init()
        rows = [f.get(outs)]
        for k in range(len(times) - 1):
            if inputs:
                f.set({n: col[k] for n, col in inputs.items()})
            f.step(times[k], times[k + 1] - times[k])
            rows.append(f.get(outs))
        return outs, np.array(rows, dtype=float)
    finally:
        f.close()


def assert_bit_identical(a: np.ndarray, b: np.ndarray, names: list[str], what: str) -> None:
    """Every value equal bit for bit (-0.0 differs from 0.0, NaN equals the same NaN)."""
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    diff = np.argwhere(a.view(np.uint64) != b.view(np.uint64))
    if len(diff):
        k, j = diff[0]
        rel = np.nanmax(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))
        raise AssertionError(f"{what}: {len(diff)} values differ; first at step {k}, {names[j]}: "
                             f"{a[k, j]!r} vs {b[k, j]!r} (largest relative difference {rel:.3g})")


__all__ = ["TWINS", "NAMES", "DEFAULT_OUT", "Driven", "run", "assert_bit_identical", "native_fmu"]

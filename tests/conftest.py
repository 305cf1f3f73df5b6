"""Shared fixtures: the project's FMUs, built once (file lock: safe under xdist)."""
from __future__ import annotations

import fcntl
import shutil
from pathlib import Path

import pytest

from quadfmu.build import DEFAULT_OUT, build_all


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """build/fmus with every FMU up to date (builds only what changed)."""
    DEFAULT_OUT.mkdir(parents=True, exist_ok=True)
    with open(DEFAULT_OUT / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        build_all(DEFAULT_OUT, verbose=False)
        fcntl.flock(lock, fcntl.LOCK_UN)
    return DEFAULT_OUT


class LowLevelFMU:
    """A project FMU driven through fmpy's low-level API (FMU2Slave)."""

    def __init__(self, path: Path, instance_name: str = "inst", params: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.log: list[str] = []
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if params:
            self.set(params)
        self.fmu.exitInitializationMode()

    def set(self, values: dict) -> None:
        from component_fmu_helpers import set_typed

        set_typed(self.fmu, self.md, values)

    def get(self, names) -> list:
        from component_fmu_helpers import get_typed

        return get_typed(self.fmu, self.md, names)

    def step(self, t: float, dt: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def low_level():
    """Factory: low_level(path, params=...) -> LowLevelFMU, closed after the test."""
    opened = []

    def make(path, instance_name="inst", params=None):
        f = LowLevelFMU(path, instance_name, params)
        opened.append(f)
        return f

    yield make
    for f in opened:
        try:
            f.close()
        except Exception:  # noqa: BLE001 - a failed instance may refuse terminate
            pass

"""Every FMU's outputs after initialisation are what its modelDescription declares:
an output with ``initial="exact"`` has its declared ``start``, one with ``initial="calculated"``
declares none (FMI 2.0 and 3.0: a calculated output has no start), and every value lies in the
declared [min, max].  Every FMU of both flavours (pythonfmu, native FMI 2.0 and FMI 3.0), through
fmpy, with default parameters; then, for the exact outputs, with the parameters of every shipped
scenario's instance of that FMU (an exact start must not depend on the parameters)."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from quadfmu.build import adapter_classes
from quadfmu.linkfmu import LINKS_DIR
from quadfmu.linkfmu import adapters as link_adapters

NAMES = sorted(cls.__name__ for _, cls in adapter_classes())
LINK_NAMES = sorted(cls.__name__ for _, cls in link_adapters())   # native only, in build/fmus/links
FLAVOURS = {"python": ("", 2), "native": ("native", 2), "native-fmi3": ("native/fmi3", 3)}
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _typed(v, x):
    if v.type in ("Real", "Float64"):
        return float(x)
    if v.type == "Boolean":
        return bool(x)
    return int(x)


def outputs_after_init(path: Path, params: dict | None = None) -> tuple[dict, dict]:
    """(name -> model variable, name -> value) of every output after exitInitializationMode."""
    md = read_model_description(str(path))
    var = {v.name: v for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output"]
    tmp = extract(str(path))
    try:
        if md.fmiVersion.startswith("3"):
            from fmpy.fmi3 import FMU3Slave

            fmu = FMU3Slave(guid=md.guid, unzipDirectory=tmp, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName="init")
            fmu.instantiate()
            fmu.enterInitializationMode(startTime=0.0)
            get = {"Float64": fmu.getFloat64, "Int32": fmu.getInt32, "Enumeration": fmu.getInt64,
                   "Boolean": fmu.getBoolean}
            set_ = {"Float64": fmu.setFloat64, "Int32": fmu.setInt32, "Enumeration": fmu.setInt64,
                    "Boolean": fmu.setBoolean}
        else:
            from fmpy.fmi2 import FMU2Slave

            fmu = FMU2Slave(guid=md.guid, unzipDirectory=tmp, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName="init")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            get = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Enumeration": fmu.getInteger,
                   "Boolean": fmu.getBoolean}
            set_ = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger,
                    "Boolean": fmu.setBoolean}
        for name, x in (params or {}).items():
            v = var[name]
            set_[v.type]([v.valueReference], [_typed(v, x)])
        fmu.exitInitializationMode()
        values = {v.name: get[v.type]([v.valueReference])[0] for v in outs}
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {v.name: v for v in outs}, values


def _start(v):
    s = v.start
    if isinstance(s, str):   # fmpy keeps start as the XML text for some types
        return {"true": True, "false": False}.get(s, None) if v.type == "Boolean" else float(s)
    return s


def fmu_path(fmu_dir: Path, flavour: str, name: str) -> Path:
    if name in LINK_NAMES:
        return fmu_dir / LINKS_DIR / FLAVOURS[flavour][0] / f"{name}.fmu"
    return fmu_dir / FLAVOURS[flavour][0] / f"{name}.fmu"


CASES = ([(f, n) for n in NAMES for f in sorted(FLAVOURS)]
         + [(f, n) for n in LINK_NAMES for f in ("native", "native-fmi3")])


@pytest.mark.parametrize("flavour, name", CASES)
def test_outputs_after_initialisation_are_the_declared_starts(fmu_dir, flavour, name):
    outs, values = outputs_after_init(fmu_path(fmu_dir, flavour, name))
    wrong = []
    for n, v in outs.items():
        x = values[n]
        if v.initial == "calculated":
            assert v.start is None, f"{name}.{n}: initial='calculated' declares start {v.start!r}"
        else:
            assert v.initial in (None, "exact"), f"{name}.{n}: initial {v.initial!r}"
            assert v.start is not None, f"{name}.{n}: initial exact without a start"
            if x != _start(v):
                wrong.append(f"{n} = {x!r}, declared start {v.start!r}")
        lo, hi = getattr(v, "min", None), getattr(v, "max", None)
        if isinstance(x, float) and math.isfinite(x):
            if lo is not None and x < float(lo) or hi is not None and x > float(hi):
                wrong.append(f"{n} = {x!r} outside the declared [{lo}, {hi}]")
    assert not wrong, (f"{flavour} {name}: outputs after initialisation contradict the modelDescription: "
                       f"{wrong}; fix: mark them calculated (modelkit.schema.calculated) or correct the "
                       "start in the variable table")


def _scenario_parameter_sets() -> dict[str, list[dict]]:
    """FMU name -> the distinct parameter sets of the shipped scenarios' instances of it."""
    from orchestrator import load_scenario

    sets: dict[str, list[dict]] = {}
    for path in sorted(SCENARIOS.glob("*.toml")):
        scen = load_scenario(path)
        for inst in scen.instances.values():
            params = dict(getattr(inst, "parameters", None) or {})
            name = Path(inst.fmu.path).stem
            if params and params not in sets.setdefault(name, []):
                sets[name].append(params)
    return sets


@pytest.mark.parametrize("name", NAMES)
def test_exact_outputs_do_not_depend_on_the_parameters(fmu_dir, name):
    """The native FMI 2.0 twin with every shipped scenario's parameters of this FMU: each exact
    output still has its declared start (a start that held only for the defaults would lie)."""
    sets = _scenario_parameter_sets().get(name, [])
    if not sets:
        pytest.skip(f"no shipped scenario sets parameters of {name}")
    path = fmu_path(fmu_dir, "native", name)
    for params in sets:
        outs, values = outputs_after_init(path, params)
        wrong = [f"{n} = {values[n]!r} (start {v.start})" for n, v in outs.items()
                 if v.initial != "calculated" and values[n] != _start(v)]
        assert not wrong, f"{name} with {params}: exact outputs off their start: {wrong}"

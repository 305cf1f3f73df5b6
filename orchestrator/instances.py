"""Instances of a scenario: each ``[instances.NAME]`` table validated into an InstanceSpec.

One validator per concern, each adding its problems to the collector: the FMU file
(``_fmu``), the timing (``_timing``: rate, period, phase, continuous), the start values
(``_parameters``) and the recorded variables (``_record``).
"""
from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

from .fmuinfo import read_fmu_info
from .model import INSTANCE_KEYS, RECORDABLE_TYPES, FmuInfo, InstanceSpec
from .paths import resolve_fmu_path
from .problems import Problems
from .stepsemantics import STANDARD, START
from .stepsemantics import VALUES as SEMANTICS
from .vartypes import check_value_type, close_names


def validate_instances(raw: dict, base_dir: Path, P: Problems) -> tuple[dict[str, InstanceSpec], dict]:
    """(the instances whose FMU could be read, the raw instance tables)."""
    instances: dict[str, InstanceSpec] = {}
    raw_insts = raw.get("instances")
    if not isinstance(raw_insts, dict) or not raw_insts:
        P.add(("instances",), "no instances", "add at least one [instances.NAME] table with fmu = ...")
        raw_insts = {}
    for name, spec in raw_insts.items():
        inst = _instance(name, spec, base_dir, P)
        if inst is not None:
            instances[name] = inst
    return instances, raw_insts


def _instance(name: str, spec, base_dir: Path, P: Problems) -> InstanceSpec | None:
    keys = ("instances", name)
    if not isinstance(spec, dict):
        P.add(keys, "must be a table", f"write [instances.{name}] with fmu = \"...\"")
        return None
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        P.add(keys, f"instance name {name!r} is not an identifier",
              "use letters, digits and underscores, starting with a letter")
    for k in spec:
        if k not in INSTANCE_KEYS:
            P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(INSTANCE_KEYS))}")
    info = _fmu(name, spec, base_dir, P)
    if info is not None:
        for line in info.unsupported:
            P.add(keys + ("fmu",), f"{info.model_name} ({name}): {line}")
    cont, period, phase = _timing(name, spec, info, P)
    semantics = _step_semantics(name, spec, info, cont, P)
    params = _parameters(name, spec, info, P)
    rec_list = _record(name, spec, info, P)
    if info is None:
        return None
    return InstanceSpec(name, info, cont, period, phase, dict(params), rec_list, semantics)


def _fmu(name: str, spec: dict, base_dir: Path, P: Problems) -> FmuInfo | None:
    keys = ("instances", name)
    if "fmu" not in spec:
        P.add(keys + ("fmu",), "missing fmu", "add fmu = \"path/to/Model.fmu\" (relative to the scenario file)")
    elif not isinstance(spec["fmu"], str):
        P.add(keys + ("fmu",), "fmu must be a string path", "write fmu = \"path/to/Model.fmu\"")
    else:
        fpath, tried = resolve_fmu_path(spec["fmu"], base_dir)
        if fpath is None:
            P.add(keys + ("fmu",), f"FMU file not found: {spec['fmu']!r} (looked in "
                  f"{', '.join(str(t) for t in tried)})",
                  "build the FMUs or correct the path, relative to the scenario file",
                  override=P.override(f"{name}.fmu", f"instances.{name}.fmu"))
        else:
            try:
                return read_fmu_info(fpath)
            except Exception as e:  # noqa: BLE001 - any corrupt FMU
                P.add(keys + ("fmu",), f"cannot read {fpath}: {e}",
                      "rebuild the FMU; check it with `python -m orchestrator info`")
    return None


def _timing(name: str, spec: dict, info: FmuInfo | None, P: Problems):
    """(continuous, period or None, phase)."""
    keys = ("instances", name)
    cont = spec.get("continuous", False)
    rate = spec.get("rate")
    if rate == "continuous":
        cont, rate = True, None
    if not isinstance(cont, bool):
        P.add(keys + ("continuous",), "continuous must be true or false", "write continuous = true")
        cont = False
    period = None
    if rate is not None and "period" in spec:
        P.add(keys + ("rate",), "both rate and period given", "keep one of them")
    if rate is not None:
        r = _positive(name, "rate", rate, "Hz", "give a positive rate in Hz, e.g. rate = 200", P)
        if r is not None:
            period = 1 / r
    elif "period" in spec:
        period = _positive(name, "period", spec["period"], "s",
                           "give a positive period in seconds, e.g. period = 0.005", P)
    elif not cont:
        P.add(keys + ("rate",), "no rate", "add rate = HZ (or period = S), or continuous = true "
              "for a continuous-time component")
    phase = P.frac(keys + ("phase",), spec.get("phase", 0), "phase", P.override(f"{name}.phase")) or Fraction(0)
    if phase < 0:
        P.add(keys + ("phase",), f"phase must be >= 0, got {spec['phase']!r}", "use a phase >= 0")
        phase = Fraction(0)
    if info is not None and cont and not info.can_handle_variable_step:
        P.add(keys + ("continuous",), f"{info.model_name} cannot handle variable communication "
              "step sizes", "give it a fixed rate instead of continuous = true")
    return cont, period, phase


def _step_semantics(name: str, spec: dict, info: FmuInfo | None, cont: bool, P: Problems) -> str:
    """The instance's step semantics: the scenario's ``step_semantics``, else the FMU's
    declaration (orchestrator/stepsemantics.py); continuous instances are standard."""
    keys = ("instances", name, "step_semantics")
    v = spec.get("step_semantics")
    if v is None:
        return STANDARD if cont or info is None else info.step_semantics
    if v not in SEMANTICS:
        P.add(keys, f"step_semantics must be one of {', '.join(map(repr, SEMANTICS))}, got {v!r}",
              f"write step_semantics = \"{STANDARD}\" (the FMI standard's) or \"{START}\"",
              override=P.override(f"{name}.step_semantics"))
        return STANDARD if cont or info is None else info.step_semantics
    if cont and v != STANDARD:
        P.add(keys, f"a continuous instance has standard step semantics, got {v!r}",
              "remove step_semantics or continuous = true", override=P.override(f"{name}.step_semantics"))
    return v


def _positive(name: str, key: str, value, unit: str, fix: str, P: Problems):
    """A rate or period: an exact time > 0, or None after adding a problem."""
    keys = ("instances", name, key)
    override = P.override(f"{name}.{key}", f"instances.{name}.{key}")
    x = P.frac(keys, value, key, override)
    if x is not None and x <= 0:
        P.add(keys, f"{key} must be > 0 {unit}, got {value!r}", fix, override=override)
        return None
    return x


def _parameters(name: str, spec: dict, info: FmuInfo | None, P: Problems) -> dict:
    keys = ("instances", name)
    params = spec.get("parameters", {})
    if not isinstance(params, dict):
        P.add(keys + ("parameters",), "parameters must be a table", "write parameters = { k = v }")
        params = {}
    if info is None:
        return params
    for pname, pval in params.items():
        pk = keys + ("parameters", pname)
        ov = P.override(f"{name}.{pname}", f"{name}.parameters.{pname}", f"instances.{name}.{pname}",
                        f"instances.{name}.parameters.{pname}")
        var = info.variables.get(pname)
        if var is None:
            close = close_names(pname, info.variables)
            P.add(pk, f"{info.model_name} ({name}) has no variable {pname!r}",
                  f"use one of its parameters{close}", override=ov)
            continue
        if var.causality == "structuralParameter":
            users = [v.name for v in info.variables.values() if pname in v.dim_params]
            P.add(pk, f"{name}.{pname} is a structural parameter"
                  + (f" (the size of array(s) {', '.join(users[:5])})" if users else "")
                  + "; changing it (configuration mode) is not supported, array sizes are fixed at load",
                  f"remove it: the FMU's start value {var.start} is used", override=ov)
            continue
        if var.causality in ("output", "calculatedParameter", "independent") or var.variability == "constant":
            P.add(pk, f"{name}.{pname} cannot be set (causality {var.causality}, variability "
                  f"{var.variability})", "set a parameter or input instead", override=ov)
            continue
        err = check_value_type(var, pval)
        if err:
            P.add(pk, f"{name}.{pname}: {err}", f"give a {var.type} value", override=ov)
    return params


def _record(name: str, spec: dict, info: FmuInfo | None, P: Problems) -> list[str]:
    keys = ("instances", name)
    record = spec.get("record")
    rec_list: list[str] = []
    if info is None:
        return rec_list
    real_outputs = [v.name for v in info.variables.values()
                    if v.causality == "output" and v.type in RECORDABLE_TYPES and not v.shape]
    if record is None or record == "*" or record == ["*"]:
        return real_outputs
    if not isinstance(record, list) or not all(isinstance(x, str) for x in record):
        P.add(keys + ("record",), "record must be a list of variable names",
              "write record = [\"x\", \"y\"] (or \"*\" for all outputs)")
        return rec_list
    for rv in record:
        if rv == "*":
            rec_list.extend(x for x in real_outputs if x not in rec_list)
            continue
        var = info.variables.get(rv)
        if var is None:
            P.add(keys + ("record",), f"{info.model_name} ({name}) has no variable {rv!r}",
                  f"record one of its variables{close_names(rv, info.variables)}", needle=f'"{rv}"')
        elif var.type not in RECORDABLE_TYPES:
            P.add(keys + ("record",), f"{name}.{rv} is {var.type}; only numeric, Boolean and String "
                  "variables can be recorded", "remove it from record", needle=f'"{rv}"')
        elif var.shape:      # a whole array: its elements
            rec_list.extend(n for n, e in info.variables.items() if e.array == rv and n not in rec_list)
        elif rv not in rec_list:
            rec_list.append(rv)
    return rec_list

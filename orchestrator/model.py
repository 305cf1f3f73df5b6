"""The scenario data model: what a loaded, validated scenario is (no reading, no checks).

``Scenario`` holds ``InstanceSpec`` (an FMU instance with its timing, start values and
recorded variables), ``ConnectionSpec`` (one variable link) and ``StopCondition``;
``FmuInfo`` and ``Variable`` describe an FMU's modelDescription.xml.  Reading them is in
``fmuinfo.py``, loading and validating a scenario in ``scenario.py``.
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from .fmufiles import sha256_file
from .timebase import TimeBase

TOP_KEYS = {"name", "description", "start", "stop", "algorithm", "seed", "instances",
            "connections", "stop_when", "meta"}
INSTANCE_KEYS = {"fmu", "rate", "period", "phase", "continuous", "step_semantics", "parameters",
                 "record", "description"}
CONNECTION_KEYS = {"from", "to", "delay", "jitter", "vars", "loss", "loss_model", "p_gb", "p_bg",
                   "loss_good", "loss_bad", "delay_dist", "delay_mean", "delay_std", "delay_median",
                   "delay_sigma", "delay_trace", "spike_p", "spike_delay", "spike_len", "order",
                   "age_to", "preset"}   # the link model's keys: linkmodel.LINK_KEYS
STOP_KEYS = {"expr", "after", "status", "message"}
REAL_TYPES = ("Real", "Float64", "Float32")
# recorded, connected and usable in stop conditions (values: floats, ints, Booleans as 0/1)
NUMERIC_TYPES = REAL_TYPES + ("Integer", "Enumeration", "Boolean", "Int8", "UInt8", "Int16", "UInt16",
                              "Int32", "UInt32", "Int64", "UInt64")
# recorded and connected (String values: vartypes.Text, quoted in the CSV); not in stop conditions
RECORDABLE_TYPES = NUMERIC_TYPES + ("String",)


@dataclass
class Variable:
    name: str
    vr: int
    type: str           # 'Real', 'Integer', 'Boolean', 'String', 'Float64', ...
    causality: str
    variability: str | None
    unit: str | None
    start: str | None
    description: str | None
    # FMI 3.0 arrays: the array itself has its shape (fixed at load) and ``dim_params`` (the
    # structural parameters its dimensions come from); each element is a Variable of its own
    # named ``y[2]`` / ``A[1,2]`` (1-based, row-major) with ``array`` (the array's name) and
    # ``element`` (its 0-based position in the row-major serialization)
    shape: tuple[int, ...] = ()
    dim_params: tuple[str, ...] = ()
    array: str | None = None
    element: int = 0
    items: dict[str, int] | None = None   # Enumeration: its declared type's items (name -> value)


@dataclass
class FmuInfo:
    path: Path
    fmi_version: str            # '2.0' or '3.0...'
    guid: str
    model_identifier: str
    model_name: str
    generation_tool: str | None
    variables: dict[str, Variable]
    # output name -> set of input names it depends on (None: all inputs)
    dependencies: dict[str, set[str] | None]
    is_pythonfmu: bool
    can_handle_variable_step: bool
    step_semantics: str = "standard"    # declared by the FMU (stepsemantics.py)
    unsupported: list[str] = field(default_factory=list)   # features refused at load, one line each
    binary: str | None = None   # the zip entry of this platform's binary (None: there is none)

    @property
    def fmi_major(self) -> int:
        return int(self.fmi_version.split(".")[0])


@dataclass
class InstanceSpec:
    name: str
    fmu: FmuInfo
    continuous: bool
    period: Fraction | None      # None: continuous without own max step
    phase: Fraction
    parameters: dict[str, Any]
    record: list[str]
    step_semantics: str = "standard"   # "standard" or "start-of-step" (stepsemantics.py)
    # filled by the scheduler's planning
    period_ticks: int = 0
    phase_ticks: int = 0

    @property
    def end_of_step(self) -> bool:
        """Outputs after doStep(t, h) valid at t + h (standard semantics or continuous)."""
        return self.continuous or self.step_semantics == "standard"


@dataclass
class ConnectionSpec:
    index: int
    src: str
    src_var: str
    dst: str
    dst_var: str
    delay: Fraction
    jitter: Fraction
    key: str
    link: Any = None     # linkmodel.LinkParams: loss, random delays, spikes, order, age_to (None: none)


@dataclass
class StopCondition:
    index: int
    expr: str
    after: Fraction
    status: str
    message: str
    refs: list[tuple[str, str]]     # (instance, variable) in argument order
    code: Any                        # compiled lambda source (str)


@dataclass
class Scenario:
    path: Path | None
    name: str
    description: str
    start: Fraction
    stop: Fraction
    algorithm: str
    seed: int
    instances: dict[str, InstanceSpec]
    connections: list[ConnectionSpec]
    stop_when: list[StopCondition]
    meta: dict
    raw: dict                      # the resolved scenario dictionary (overrides applied)
    overrides: dict = field(default_factory=dict)
    timebase: TimeBase | None = None
    order: list[str] = field(default_factory=list)   # discrete dataflow order

    def fingerprint(self) -> str:
        """sha256 of the resolved scenario and the FMU files' sha256: equal fingerprints,
        equal runs (for caching and resumable sweeps)."""
        d = self.to_dict()
        d["_fmus"] = {n: sha256_file(i.fmu.path) for n, i in self.instances.items()}
        links = {c.key: {**c.link.source, "delay": str(c.delay), "jitter": str(c.jitter)}
                 for c in self.connections if c.link is not None}
        if links:   # the link models as used (a preset's keys filled in)
            d["_links"] = _jsonable(links)
        traces = {c.link.trace_file for c in self.connections if c.link is not None and c.link.trace_file}
        if traces:   # a link's recorded delays (linkmodel.py)
            d["_traces"] = {t: sha256_file(Path(t)) for t in sorted(traces)}
        for k in ("name", "description"):
            d.pop(k, None)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

    def to_dict(self) -> dict:
        """The resolved scenario (JSON-serialisable), FMU paths absolute."""
        d = copy.deepcopy(self.raw)
        for name, inst in self.instances.items():
            d.setdefault("instances", {}).setdefault(name, {})["fmu"] = str(inst.fmu.path)
        return _jsonable(d)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Fraction):
        return str(x)
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return str(x)


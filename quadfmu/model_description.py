"""modelDescription.xml (FMI 2.0 and FMI 3.0) from an FMU adapter's variable tables.

One description per component, used by every flavour: the native FMUs' XML is
written here (``quadfmu.native``), and the pythonfmu FMUs can take theirs from
here too (issue 13), so names, value references, types, causalities,
variabilities, units, starts and output dependencies cannot drift between the
flavours.

Source: the adapter class in ``fmus/*_fmu.py`` (a ``quadfmu_slave.ModelSlave``):

* ``PARAMETERS``, ``INPUTS``, ``OUTPUTS``: tables of ``(name, unit, description, start)``.
  Value references are the row positions in the order parameters, inputs,
  outputs (0, 1, 2, ...), which is also the order pythonfmu registers them in.
* The **type** follows the start value's Python type, one rule for every table:
  ``bool`` -> Boolean (a switch: ``("measure_position", "1", "...", True)``), a member of a
  ``modelkit.schema.Codes`` class -> Enumeration (a code or mode of a closed set:
  ``("trajectory", "1", "...", TrajectoryKind.spiral)``; the class is the variable's
  ``declaredType``, written once per FMU as a TypeDefinition with its members as items),
  ``int`` -> Integer (a seed or a count: ``("seed", "1", "...", 1)``), ``float`` -> Real.
  ``modelkit.schema.fmi_type`` implements it (bundled in the pythonfmu FMUs, whose base
  class ``fmus/quadfmu_slave.py`` registers the same types; an Enumeration as a pythonfmu
  Integer, which is how FMI 2.0 accesses it).  FMI 3.0: Real Float64, Integer Int32,
  Enumeration Enumeration (fmi3Get/SetInt64), Boolean Boolean.
* Units: every physical variable names its unit; ``"1"`` (dimensionless) is
  written without a unit attribute.  Every unit used must be in
  :data:`BASE_UNITS` (SI base-unit exponents for UnitDefinitions).
* ``SAMPLED`` (class attribute, default False): the outputs are sampled at
  communication points (``variability="discrete"``); False: continuous (a
  plant integrating over the step).  Integer and Boolean variables are always
  discrete (parameters: fixed).
* Step semantics: every description carries the orchestrator's step-semantics annotation
  (``orchestrator/stepsemantics.py``): ``start-of-step`` for a SAMPLED component (``doStep(t,
  h)`` computes the outputs at t from the inputs at t and holds them), ``standard`` for one
  that integrates over the step (the plant: after ``doStep(t, h)`` its outputs are the state
  at t + h, so a plant run discrete has its rows stamped t + h; run ``continuous = true``, as
  in every shipped scenario, it is standard anyway).
* ``FEEDTHROUGH`` (default False): the outputs depend on the inputs at the
  same instant (a controller, a sensor) and ``ModelStructure`` lists every
  input as a dependency of every output; False: no output depends on an input
  at the same instant (a plant: outputs are the state at t + h; time-only
  models) and the dependency lists are empty.
* ``DEFAULT_EXPERIMENT`` (optional dict with startTime, stopTime, stepSize).
* ``description`` (the pythonfmu class attribute).

Use from the pythonfmu side::

    from quadfmu.model_description import describe, fmi2_xml
    info = describe(AdapterClass)
    xml = fmi2_xml(info, guid=guid, generation_tool="...",
                   can_serialize_state=False, needs_execution_tool=True)
    # replace the archive's modelDescription.xml with xml; the adapter must
    # register Integer/Boolean variables where variable_type(start) says so.
"""
from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator.stepsemantics import STANDARD, START
from orchestrator.stepsemantics import annotation as _step_annotation
from modelkit.schema import fmi_type

# unit name -> SI base-unit exponents (FMI BaseUnit attributes)
BASE_UNITS = {
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "m/s4": {"m": 1, "s": -4},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.s2/rad2": {"kg": 1, "m": 1, "rad": -2},
    "Hz": {"s": -1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/s3": {"s": -3},
}

CAUSALITIES = ("parameter", "input", "output")
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 10.0, "stepSize": 0.01}
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with Warning status."),
    ("logStatusDiscard", "Log messages with Discard status."),
    ("logStatusError", "Log messages with Error status (always logged, whether or not debug logging is on)."),
    ("logStatusFatal", "Log messages with Fatal status."),
    ("logAll", "Log all messages."),
)


variable_type = fmi_type   # bool Boolean, Codes Enumeration, int Integer, float Real (modelkit.schema)


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    causality: str        # parameter | input | output
    type: str             # Real | Integer | Enumeration | Boolean
    variability: str      # fixed | continuous | discrete
    unit: str | None      # None: dimensionless
    description: str
    start: float | int | bool
    declared_type: type | None = None   # Enumeration: its modelkit.schema.Codes class


@dataclass
class ModelInfo:
    model_identifier: str
    description: str
    variables: list[Variable]
    feedthrough: bool
    default_experiment: dict = field(default_factory=lambda: dict(DEFAULT_EXPERIMENT))
    sampled: bool = False

    @property
    def step_semantics(self) -> str:
        """What the step-semantics annotation says (orchestrator/stepsemantics.py): a sampled
        component (controllers, sensor, trajectory, faults) start-of-step; the plant, which
        integrates over the step, standard (its outputs after doStep(t, h) are the state at
        t + h: a discrete plant's rows are stamped so; continuous, as in every shipped
        scenario, it is standard anyway)."""
        return START if self.sampled else STANDARD

    def of(self, causality: str) -> list[Variable]:
        return [v for v in self.variables if v.causality == causality]

    def enumerations(self) -> list[type]:
        """The Codes classes of the Enumeration variables (TypeDefinitions), in first-use order;
        two classes of one name are an error (the name is the declaredType)."""
        out: dict[str, type] = {}
        for v in self.variables:
            c = v.declared_type
            if c is not None and out.setdefault(c.__name__, c) is not c:
                raise ValueError(f"{self.model_identifier}: two enumeration types named {c.__name__}")
        return list(out.values())

    def units(self) -> list[str]:
        used = sorted({v.unit for v in self.variables if v.unit})
        unknown = [u for u in used if u not in BASE_UNITS]
        if unknown:
            raise ValueError(f"{self.model_identifier}: unit(s) {unknown} have no entry in "
                             "quadfmu.model_description.BASE_UNITS; add them")
        return used


def variables(parameters, inputs, outputs, *, sampled: bool) -> list[Variable]:
    """Variables from the three tables, value references in table order."""
    out = []
    for causality, table in zip(CAUSALITIES, (parameters, inputs, outputs)):
        for name, unit, desc, start in table:
            t = variable_type(start)
            if causality == "parameter":
                variability = "fixed"
            elif t != "Real" or sampled:
                variability = "discrete"
            else:
                variability = "continuous"
            out.append(Variable(name, len(out), causality, t, variability,
                                None if unit in ("1", "", None) else unit, desc, start,
                                type(start) if t == "Enumeration" else None))
    names = [v.name for v in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"variable name(s) {dup} declared twice")
    return out


def describe(cls) -> ModelInfo:
    """The description of an adapter class (module docstring)."""
    sampled = bool(getattr(cls, "SAMPLED", False))
    exp = dict(DEFAULT_EXPERIMENT)
    exp.update(getattr(cls, "DEFAULT_EXPERIMENT", None) or {})
    return ModelInfo(cls.__name__, " ".join((getattr(cls, "description", None) or cls.__name__).split()),
                     variables(cls.PARAMETERS, cls.INPUTS, cls.OUTPUTS, sampled=sampled),
                     bool(getattr(cls, "FEEDTHROUGH", False)), exp, sampled)


def _num(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    return repr(x) if isinstance(x, float) else str(int(x))


def _type_definitions(root, info: ModelInfo, fmi_major: int) -> None:
    """TypeDefinitions: one enumeration type per Codes class (FMI 2.0 SimpleType/Enumeration,
    FMI 3.0 EnumerationType), items = the class's members."""
    enums = info.enumerations()
    if not enums:
        return
    td = ET.SubElement(root, "TypeDefinitions")
    for c in enums:
        desc = " ".join((c.__doc__ or c.__name__).split())
        if fmi_major == 2:
            el = ET.SubElement(ET.SubElement(td, "SimpleType", name=c.__name__, description=desc), "Enumeration")
        else:
            el = ET.SubElement(td, "EnumerationType", name=c.__name__, description=desc)
        for m in c:
            ET.SubElement(el, "Item", name=m.name, value=str(int(m)))


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def _dependencies(info: ModelInfo, key) -> str:
    return " ".join(str(key(v)) for v in info.of("input")) if info.feedthrough else ""


def _common(root, units, info, fmi_major: int):
    """UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment (same in FMI 2.0 and
    3.0), in FMI 2.0 the step-semantics VendorAnnotations, then ModelVariables: yields
    (variable, its common attributes, the ModelVariables element)."""
    if units:
        ud = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(ET.SubElement(ud, "Unit", name=u), "BaseUnit",
                          {k: str(v) for k, v in BASE_UNITS[u].items()})
    _type_definitions(root, info, fmi_major)
    lc = ET.SubElement(root, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", name=name, description=desc)
    ET.SubElement(root, "DefaultExperiment", {k: _num(float(v)) for k, v in info.default_experiment.items()})
    if fmi_major == 2:
        _step_annotation(root, 2, info.step_semantics)
    mv = ET.SubElement(root, "ModelVariables")
    for v in info.variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.causality == "output":
            attrs["initial"] = "exact"
        yield v, attrs, mv


def fmi2_xml(info: ModelInfo, *, guid: str, generation_tool: str, version: str = "0.1.0",
             author: str = "quadfmu developers", license: str = "MIT",
             source_files: list[str] | None = None, can_serialize_state: bool = True,
             needs_execution_tool: bool = False, date: str | None = None) -> bytes:
    """FMI 2.0 co-simulation modelDescription.xml."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": info.model_identifier, "guid": guid,
        "description": info.description, "author": author, "version": version, "license": license,
        "generationTool": generation_tool, "generationDateAndTime": date or _now(),
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": info.model_identifier,
        "needsExecutionTool": _num(needs_execution_tool),
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": _num(can_serialize_state),
        "providesDirectionalDerivative": "false"})
    if source_files:
        sf = ET.SubElement(cs, "SourceFiles")
        for f in source_files:
            ET.SubElement(sf, "File", name=f)
    for v, attrs, mv in _common(root, info.units(), info, 2):
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        typed = {"start": _num(v.start)}
        if v.declared_type is not None:
            typed = {"declaredType": v.declared_type.__name__, **typed}
        if v.unit and v.type == "Real":
            typed["unit"] = v.unit
        ET.SubElement(sv, v.type, typed)
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    for v in info.of("output"):
        ET.SubElement(outs, "Unknown", index=str(v.vr + 1), dependencies=_dependencies(info, lambda u: u.vr + 1))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean"}


def fmi3_xml(info: ModelInfo, *, token: str, generation_tool: str, version: str = "0.1.0",
             author: str = "quadfmu developers", license: str = "MIT",
             can_serialize_state: bool = True, needs_execution_tool: bool = False,
             date: str | None = None) -> bytes:
    """FMI 3.0 co-simulation modelDescription.xml (sources are listed in
    sources/buildDescription.xml: :func:`build_description_xml`).  The independent
    variable ``time`` gets the value reference after the last table variable."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": info.model_identifier, "instantiationToken": token,
        "description": info.description, "author": author, "version": version, "license": license,
        "generationTool": generation_tool, "generationDateAndTime": date or _now(),
        "variableNamingConvention": "flat"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": info.model_identifier,
        "needsExecutionTool": _num(needs_execution_tool),
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": _num(can_serialize_state),
        "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
        "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false", "providesEvaluateDiscreteStates": "false"})
    for v, attrs, mv in _common(root, sorted(set(info.units()) | {"s"}), info, 3):   # s: time's unit
        if v.declared_type is not None:
            attrs["declaredType"] = v.declared_type.__name__
        if v.unit and v.type == "Real":
            attrs["unit"] = v.unit
        attrs["start"] = _num(v.start)
        ET.SubElement(mv, FMI3_TYPES[v.type], attrs)
    mv = root.find("ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(len(info.variables)),
                                  "causality": "independent", "variability": "continuous",
                                  "description": "simulation time", "unit": "s"})
    ms = ET.SubElement(root, "ModelStructure")
    for v in info.of("output"):
        ET.SubElement(ms, "Output", valueReference=str(v.vr), dependencies=_dependencies(info, lambda u: u.vr))
    _step_annotation(root, 3, info.step_semantics)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description_xml(model_identifier: str, sources: list[str], libraries=("m",)) -> bytes:
    """FMI 3.0 sources/buildDescription.xml: one C99 source-file set."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for s in sources:
        ET.SubElement(sfs, "SourceFile", name=s)
    for lib in libraries:
        ET.SubElement(bc, "Library", name=lib)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def description_sources() -> list[Path]:
    """The modules that write every FMU's modelDescription.xml (part of every build hash)."""
    import orchestrator.stepsemantics

    return [Path(__file__), Path(orchestrator.stepsemantics.__file__)]

"""modelDescription.xml (FMI 2.0 and FMI 3.0) from an FMU adapter's variable tables.

One description per component, used by every flavour: the native FMUs' XML is
written here (``quadfmu.native``), and the pythonfmu FMUs can take theirs from
here too, so names, value references, types, causalities,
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


def _package_version() -> str:
    """The FMU's ``version`` attribute: the quadfmu distribution's (pyproject.toml)."""
    from quadfmu import __version__

    return __version__

import datetime as _dt
import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator.stepsemantics import STANDARD, START
from orchestrator.stepsemantics import annotation as _step_annotation
from modelkit.schema import fmi_type, table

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

# a unit's display units (FMI DisplayUnit: value in the display unit = factor * value), and the
# one a variable of that unit shows by default (a Var's display_unit overrides it)
DISPLAY_UNITS = {
    "rad": {"deg": 180.0 / math.pi},
    "rad/s": {"deg/s": 180.0 / math.pi, "rpm": 30.0 / math.pi},
    "rad/s2": {"deg/s2": 180.0 / math.pi},
}
DEFAULT_DISPLAY_UNIT = {"rad": "deg", "rad/s": "deg/s", "rad/s2": "deg/s2"}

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
    min: float | None = None            # declared range (inclusive); None: unbounded
    max: float | None = None
    initial: str | None = None          # outputs: "exact" (start is the value after
    #                                     initialisation) or "calculated" (no start); else None
    display_unit: str | None = None     # Real: a DisplayUnit of its unit (DISPLAY_UNITS)

    @property
    def has_start(self) -> bool:
        """FMI: every parameter and input has a start, an output only with initial="exact"."""
        return self.initial != "calculated"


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

    def display_units(self, unit: str) -> list[str]:
        """The display units of ``unit`` that this FMU's variables use (UnitDefinitions)."""
        return sorted({v.display_unit for v in self.variables if v.unit == unit and v.display_unit})


def variables(parameters, inputs, outputs, *, sampled: bool) -> list[Variable]:
    """Variables from the three tables, value references in table order."""
    out = []
    for causality, rows in zip(CAUSALITIES, (parameters, inputs, outputs)):
        for r in table(*rows):
            t = variable_type(r.start)
            if causality == "parameter":
                variability = "fixed"
            elif t != "Real" or sampled:
                variability = "discrete"
            else:
                variability = "continuous"
            unit = None if r.unit in ("1", "", None) else r.unit
            display = None
            if t == "Real" and unit in DISPLAY_UNITS:
                display = r.display_unit or DEFAULT_DISPLAY_UNIT[unit]
                if display not in DISPLAY_UNITS[unit]:
                    raise ValueError(f"{r.name}: display unit {display!r} of {unit} unknown; fix: use one of "
                                     f"{sorted(DISPLAY_UNITS[unit])} or add it to "
                                     "quadfmu.model_description.DISPLAY_UNITS")
            elif r.display_unit:
                raise ValueError(f"{r.name}: display unit {r.display_unit!r} for unit {r.unit!r}: fix: add "
                                 "the unit to quadfmu.model_description.DISPLAY_UNITS")
            if r.initial not in (None, "exact", "calculated"):
                raise ValueError(f"{r.name}: initial {r.initial!r}; fix: None (exact) or 'calculated'")
            if r.initial == "calculated" and causality != "output":
                raise ValueError(f"{r.name}: initial='calculated' is for outputs only (a {causality} has a start)")
            initial = (r.initial or "exact") if causality == "output" else None
            if t == "Boolean" and (r.min is not None or r.max is not None):
                raise ValueError(f"{r.name}: a Boolean has no min / max")
            if r.min is not None and r.max is not None and r.min > r.max:
                raise ValueError(f"{r.name}: min {r.min!r} > max {r.max!r}")
            if initial != "calculated" and ((r.min is not None and r.start < r.min)
                                            or (r.max is not None and r.start > r.max)):
                raise ValueError(f"{r.name}: start {r.start!r} outside [min, max] = [{r.min}, {r.max}]")
            out.append(Variable(r.name, len(out), causality, t, variability, unit, r.description, r.start,
                                type(r.start) if t == "Enumeration" else None,
                                _bound(t, r.min), _bound(t, r.max), initial, display))
    names = [v.name for v in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"variable name(s) {dup} declared twice")
    return out


def _bound(kind: str, x):
    """A range bound as the variable's type (Integer and Enumeration bounds are integers)."""
    if x is None:
        return None
    return float(x) if kind == "Real" else int(x)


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
            unit = ET.SubElement(ud, "Unit", name=u)
            ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[u].items()})
            for d in info.display_units(u):
                ET.SubElement(unit, "DisplayUnit", name=d, factor=_num(DISPLAY_UNITS[u][d]))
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
        if v.initial is not None:
            attrs["initial"] = v.initial
        yield v, attrs, mv


def _typed_attributes(v: Variable) -> dict[str, str]:
    """declaredType, unit, displayUnit, min, max, start of a variable (the attributes of FMI 2.0's
    type element; FMI 3.0 puts them on the variable), in the standards' order."""
    a = {}
    if v.declared_type is not None:
        a["declaredType"] = v.declared_type.__name__
    if v.unit and v.type == "Real":
        a["unit"] = v.unit
        if v.display_unit:
            a["displayUnit"] = v.display_unit
    if v.min is not None:
        a["min"] = _num(v.min)
    if v.max is not None:
        a["max"] = _num(v.max)
    if v.has_start:
        a["start"] = _num(v.start)
    return a


def fmi2_xml(info: ModelInfo, *, guid: str, generation_tool: str, version: str | None = None,
             author: str = "quadfmu developers", license: str = "MIT",
             source_files: list[str] | None = None, can_serialize_state: bool = True,
             needs_execution_tool: bool = False, date: str | None = None) -> bytes:
    """FMI 2.0 co-simulation modelDescription.xml."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": info.model_identifier, "guid": guid,
        "description": info.description, "author": author, "version": version or _package_version(), "license": license,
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
        ET.SubElement(sv, v.type, _typed_attributes(v))
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    for v in info.of("output"):
        ET.SubElement(outs, "Unknown", index=str(v.vr + 1), dependencies=_dependencies(info, lambda u: u.vr + 1))
    calc = [v for v in info.of("output") if not v.has_start]
    if calc:   # computed during initialisation (from parameters and inputs: no dependency list = all)
        iu = ET.SubElement(ms, "InitialUnknowns")
        for v in calc:
            ET.SubElement(iu, "Unknown", index=str(v.vr + 1))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean"}


def fmi3_xml(info: ModelInfo, *, token: str, generation_tool: str, version: str | None = None,
             author: str = "quadfmu developers", license: str = "MIT",
             can_serialize_state: bool = True, needs_execution_tool: bool = False,
             date: str | None = None) -> bytes:
    """FMI 3.0 co-simulation modelDescription.xml (sources are listed in
    sources/buildDescription.xml: :func:`orchestrator.fmubuild.build_description_xml`).  The independent
    variable ``time`` gets the value reference after the last table variable."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": info.model_identifier, "instantiationToken": token,
        "description": info.description, "author": author, "version": version or _package_version(), "license": license,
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
        ET.SubElement(mv, FMI3_TYPES[v.type], {**attrs, **_typed_attributes(v)})
    mv = root.find("ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(len(info.variables)),
                                  "causality": "independent", "variability": "continuous",
                                  "description": "simulation time", "unit": "s"})
    ms = ET.SubElement(root, "ModelStructure")
    for v in info.of("output"):
        ET.SubElement(ms, "Output", valueReference=str(v.vr), dependencies=_dependencies(info, lambda u: u.vr))
    for v in info.of("output"):
        if not v.has_start:
            ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr))
    _step_annotation(root, 3, info.step_semantics)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def description_sources() -> list[Path]:
    """The modules that write every FMU's modelDescription.xml, its documentation/index.html
    (quadfmu/fmudoc.py) and its reference result (quadfmu/reference_result.py): part of every
    build hash."""
    import orchestrator.stepsemantics

    here = Path(__file__)
    return [here, Path(orchestrator.stepsemantics.__file__), here.with_name("fmudoc.py"),
            here.with_name("reference_result.py")]

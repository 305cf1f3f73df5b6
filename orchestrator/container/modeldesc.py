"""modelDescription.xml of a container FMU (FMI 2.0 and 3.0) and its FMI 3.0
sources/buildDescription.xml, from an :class:`~.interface.Interface`."""
from __future__ import annotations

import datetime as _dt
import xml.etree.ElementTree as ET

from .interface import Interface

GENERATION_TOOL = "orchestrator container"
LOG_CATEGORIES = (("logEvents", "the container's steps and the inner instances' calls"),
                  ("logStatusWarning", "warnings"), ("logStatusError", "errors (an inner FMU's included)"))
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def _variability(v) -> str:
    if v.kind in ("parameter", "link"):
        return "fixed"
    return "continuous" if v.ctype == "Real" else "discrete"


def _attrs(v) -> dict:
    a = {"name": v.name, "valueReference": str(v.vr), "causality": "output" if v.kind == "output" else
         ("input" if v.kind == "input" else "parameter"), "variability": _variability(v)}
    if v.description:
        a["description"] = v.description
    if v.kind == "output":
        a["initial"] = "calculated"
    elif v.kind != "input":
        a["initial"] = "exact"
    return a


def _typed(v) -> dict:
    t = {}
    if v.ctype == "Real" and v.unit:
        t["unit"] = v.unit
    if v.kind != "output":
        t["start"] = v.start if v.start is not None else ("0.0" if v.ctype == "Real" else
                                                           "false" if v.ctype == "Boolean" else "0")
    return t


def _head(root, itf: Interface, units: dict, experiment: dict) -> ET.Element:
    used = sorted({v.unit for v in itf.variables if v.unit and v.ctype == "Real"} | {"s"})
    ud = ET.SubElement(root, "UnitDefinitions")
    for u in used:
        el = units.get(u)
        if el is not None:
            ud.append(el)
        else:
            ET.SubElement(ud, "Unit", name=u)
    lc = ET.SubElement(root, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", name=name, description=desc)
    ET.SubElement(root, "DefaultExperiment", {k: repr(float(v)) for k, v in experiment.items()})
    return ET.SubElement(root, "ModelVariables")


def _flag(b: bool) -> str:
    return "true" if b else "false"


def fmi2_xml(itf: Interface, *, model_identifier: str, guid: str, description: str, units: dict,
             experiment: dict, source_files: list[str], state: bool = False, serialize: bool = False) -> bytes:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid, "description": description,
        "generationTool": GENERATION_TOOL, "generationDateAndTime": _now(),
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": _flag(state), "canSerializeFMUstate": _flag(state and serialize),
        "providesDirectionalDerivative": "false"})
    sf = ET.SubElement(cs, "SourceFiles")
    for f in source_files:
        ET.SubElement(sf, "File", name=f)
    mv = _head(root, itf, units, experiment)
    index = {}
    for k, v in enumerate(itf.variables, 1):
        index[v.vr] = k
        sv = ET.SubElement(mv, "ScalarVariable", _attrs(v))
        ET.SubElement(sv, v.ctype, _typed(v))
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    init = ET.SubElement(ms, "InitialUnknowns")
    for v in itf.of_kind("output"):
        ET.SubElement(outs, "Unknown", index=str(index[v.vr]))
        ET.SubElement(init, "Unknown", index=str(index[v.vr]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def fmi3_xml(itf: Interface, *, model_identifier: str, token: str, description: str, units: dict,
             experiment: dict, state: bool = False, serialize: bool = False) -> bytes:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model_identifier, "instantiationToken": token,
        "description": description, "generationTool": GENERATION_TOOL, "generationDateAndTime": _now(),
        "variableNamingConvention": "flat"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": _flag(state),
        "canSerializeFMUState": _flag(state and serialize), "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false", "providesEvaluateDiscreteStates": "false"})
    mv = _head(root, itf, units, experiment)
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                  "variability": "continuous", "description": "simulation time",
                                  "unit": "s"})
    for v in itf.variables:
        ET.SubElement(mv, FMI3_TYPES[v.ctype], {**_attrs(v), **_typed(v)})
    ms = ET.SubElement(root, "ModelStructure")
    for v in itf.of_kind("output"):
        ET.SubElement(ms, "Output", valueReference=str(v.vr))
    for v in itf.of_kind("output"):
        ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def unit_elements(md_bytes: bytes) -> dict:
    """``{name: <Unit> element}`` of an inner modelDescription.xml."""
    root = ET.fromstring(md_bytes)
    return {u.get("name"): u for u in root.iter("Unit") if u.get("name")}

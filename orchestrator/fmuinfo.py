"""Reading an FMU's modelDescription.xml into :class:`~orchestrator.model.FmuInfo` (cached),
with the load-time checks every FMU passes before anything of it is instantiated
(:func:`structural_problems`): a ``modelIdentifier`` that is a plain C identifier (the FMI
standard's rule: it names the binary, so ``../x`` would load a library outside the FMU),
unique variable names (and value references: FMI 3.0; FMI 2.0 aliases share theirs), array dimensions positive and bounded
(:data:`MAX_ARRAY_ELEMENTS` per variable, :data:`MAX_FMU_ELEMENTS` per FMU, each overridable
by the environment variable ``ORCHESTRATOR_<NAME>``); modelDescription.xml itself is read
within ``archives.MAX_XML_BYTES``."""
from __future__ import annotations

import os
import re
from pathlib import Path

import xml.etree.ElementTree as ET

from .archives import check_archive, read_member
from .model import FmuInfo, Variable
from .stepsemantics import declared
from .vartypes import element_names


_FMU_CACHE: dict[tuple, FmuInfo] = {}


def read_fmu_info(path: Path) -> FmuInfo:
    """Read modelDescription.xml (cached per path, size and mtime)."""
    import zipfile

    from fmpy import read_model_description

    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    hit = _FMU_CACHE.get(key)
    if hit is not None:
        return hit
    try:
        with zipfile.ZipFile(path) as z:
            is_py = "resources/slavemodule.txt" in z.namelist()
            members = set(z.namelist())
            if "modelDescription.xml" not in members:
                raise ValueError("no modelDescription.xml in the archive")
            check_archive(z, str(path))   # what unzipping it at instantiation would refuse
            xml = read_member(z, "modelDescription.xml", str(path))
    except zipfile.BadZipFile as e:
        raise ValueError(f"not an FMU (not a zip archive: {e})") from None
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise ValueError(f"modelDescription.xml is not well-formed XML ({e})") from None
    problems = _dimension_problems(root)
    if problems:   # before fmpy reads the shapes (and before any element is made)
        raise ValueError("; ".join(problems))
    try:
        md = read_model_description(str(path), validate=False)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
        # fmpy's own messages for a malformed description: "'ScalarVariable'", "int() argument ... NoneType"
        raise ValueError(f"malformed modelDescription.xml (fmpy: {type(e).__name__}: {e}); fix: check it "
                         "with fmpy.validation or rebuild the FMU") from None
    if md.coSimulation is None:
        raise ValueError("the FMU does not support co-simulation")
    problems = structural_problems(md)
    if problems:
        raise ValueError("; ".join(problems))
    variables = {}
    for v in md.modelVariables:
        unit = v.unit
        if unit is None and v.declaredType is not None:
            unit = getattr(v.declaredType, "unit", None)
        items = None
        if v.type == "Enumeration" and v.declaredType is not None and getattr(v.declaredType, "items", None):
            items = {it.name: int(it.value) for it in v.declaredType.items}
        var = Variable(v.name, int(v.valueReference), v.type, v.causality or "local",
                       v.variability, unit, v.start, v.description, items=items)
        variables[v.name] = var
        if getattr(v, "dimensions", None) and v.type in ARRAY_TYPES:
            _add_elements(var, v, variables)
    deps: dict[str, set[str] | None] = {}
    for u in md.outputs:
        if u.dependencies is None:
            deps[u.variable.name] = None
        else:
            deps[u.variable.name] = {d.name for d in u.dependencies}
    info = FmuInfo(
        path=path.resolve(), fmi_version=md.fmiVersion,
        guid=md.guid if md.fmiVersion.startswith("2") else (md.instantiationToken or md.guid),
        model_identifier=md.coSimulation.modelIdentifier, model_name=md.modelName,
        generation_tool=md.generationTool, variables=variables, dependencies=deps,
        is_pythonfmu=is_py,
        can_handle_variable_step=bool(getattr(md.coSimulation, "canHandleVariableCommunicationStepSize", True)),
        step_semantics=declared(root), unsupported=_unsupported(md),
        binary=binary_member(md.fmiVersion, md.coSimulation.modelIdentifier, members),
    )
    _FMU_CACHE[key] = info
    return info



# the FMI 3.0 types whose arrays are handled element-wise (String, Binary and Clock arrays are refused)
ARRAY_TYPES = ("Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
               "UInt64", "Boolean", "Enumeration")


def _add_elements(var: Variable, v, variables: dict) -> None:
    """An FMI 3.0 array: its shape from the <Dimension> elements (start=, or valueReference= of
    a structural parameter: that parameter's start; fixed at load), then one Variable per
    element (vartypes.element_names), each with its share of the array's start values."""
    var.shape = tuple(int(d) for d in v.shape)
    var.dim_params = tuple(d.variable.name for d in v.dimensions if getattr(d, "variable", None) is not None)
    starts = v.start.split() if isinstance(v.start, str) else []
    for k, name in enumerate(element_names(var.name, var.shape)):
        variables[name] = Variable(name, var.vr, var.type, var.causality, var.variability, var.unit,
                                   starts[k] if k < len(starts) else None, var.description,
                                   array=var.name, element=k)


def _unsupported(md) -> list[str]:
    """What this orchestrator cannot run, one line per feature (refused at load)."""
    out = []
    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    if clocks:
        out.append(f"clocks are not supported (Clock variable(s) {', '.join(clocks[:5])}); "
                   "use an FMU without clocks")
    arrays = [v.name for v in md.modelVariables if getattr(v, "dimensions", None) and v.type not in ARRAY_TYPES]
    if arrays:
        out.append(f"array variable(s) {', '.join(arrays[:5])} not supported (arrays of String, Binary "
                   "and Clock variables are not handled; numbers and Booleans are); use an FMU "
                   "without them")
    return out


# FMI 3.0 arrays: elements per variable and per FMU (each element is a Variable here and a
# column of the CSV); ORCHESTRATOR_MAX_ARRAY_ELEMENTS / ORCHESTRATOR_MAX_FMU_ELEMENTS override
MAX_ARRAY_ELEMENTS = 100_000
MAX_FMU_ELEMENTS = 1_000_000
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _env_limit(name: str, default: int) -> int:
    text = os.environ.get(f"ORCHESTRATOR_{name}")
    try:
        return int(float(text)) if text else default
    except ValueError:
        raise ValueError(f"environment variable ORCHESTRATOR_{name}={text!r} is not a number; fix: "
                         "set it to a count or unset it") from None


def _dimension_problems(root) -> list[str]:
    """Every <Dimension> of an FMI 3.0 modelDescription positive and bounded, read from the XML
    (a structural parameter's start included) before fmpy computes any shape."""
    if not str(root.get("fmiVersion", "")).startswith("3"):
        return []
    mv = root.find("ModelVariables")
    if mv is None:
        return []
    per_var, per_fmu = _env_limit("MAX_ARRAY_ELEMENTS", MAX_ARRAY_ELEMENTS), _env_limit("MAX_FMU_ELEMENTS",
                                                                                          MAX_FMU_ELEMENTS)
    starts = {v.get("valueReference"): v.get("start") for v in mv}
    out, total = [], 0
    for v in mv:
        dims = v.findall("Dimension")
        if not dims:
            continue
        name, size = v.get("name"), 1
        for d in dims:
            text = d.get("start") if d.get("start") is not None else starts.get(d.get("valueReference"))
            try:
                n = int(str(text).strip())
            except ValueError:
                out.append(f"array {name!r}: dimension {text!r} is not an integer; fix: give "
                           "<Dimension start=\"N\"> or the valueReference of an integer structural parameter")
                size = None
                break
            if n < 1:
                out.append(f"array {name!r}: dimension {n} is not positive; fix: every dimension must be >= 1")
                size = None
                break
            size *= n
            if size > per_var:
                break
        if size is None:
            continue
        if size > per_var:
            out.append(f"array {name!r} has more than {per_var} elements (the limit per variable, "
                       "ORCHESTRATOR_MAX_ARRAY_ELEMENTS); fix: a smaller array, or raise the limit")
            continue
        total += size
    if total > per_fmu and not out:
        out.append(f"the arrays hold {total} elements, above the limit of {per_fmu} per FMU "
                   "(ORCHESTRATOR_MAX_FMU_ELEMENTS); fix: smaller arrays, or raise the limit")
    return out


def structural_problems(md) -> list[str]:
    """What makes an FMU unusable whatever the scenario: a modelIdentifier that is not a plain
    C identifier, duplicate variable names, duplicate value references (FMI 3.0; FMI 2.0
    aliases share a value reference by design)."""
    out = []
    mi = md.coSimulation.modelIdentifier
    if not isinstance(mi, str) or not _IDENTIFIER.match(mi):
        out.append(f"modelIdentifier {mi!r} is not a C identifier (the FMI standard's rule: it names the "
                   "binary, binaries/<platform>/<modelIdentifier>); fix: letters, digits and underscores")
    seen: dict[str, int] = {}
    vrs: dict[int, str] = {}
    fmi3 = md.fmiVersion.startswith("3")
    for v in md.modelVariables:
        if v.name in seen:
            seen[v.name] += 1
            if seen[v.name] == 2:
                out.append(f"variable name {v.name!r} is declared more than once; fix: unique names "
                           "(FMI standard)")
            continue
        seen[v.name] = 1
        other = vrs.setdefault(v.valueReference, v.name) if fmi3 and not getattr(v, "alias", None) else None
        if other is not None and other != v.name:
            out.append(f"variables {other!r} and {v.name!r} share value reference {v.valueReference}; "
                       "fix: unique value references (FMI 3.0)")
        if len(out) >= 5:
            out.append("(further problems not listed)")
            break
    return out


def binary_member(fmi_version: str, model_identifier: str, members) -> str | None:
    """The zip entry of this platform's binary (``binaries/<platform>/<modelIdentifier><ext>``,
    fmpy's platform names), or None when the FMU has none for this platform."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    if not isinstance(model_identifier, str) or not _IDENTIFIER.match(model_identifier):
        return None
    plat = platform_tuple if fmi_version.startswith("3") else platform
    name = f"binaries/{plat}/{model_identifier}{sharedLibraryExtension}"
    return name if name in members else None

"""Reading an FMU's modelDescription.xml into :class:`~orchestrator.model.FmuInfo` (cached)."""
from __future__ import annotations

from pathlib import Path

import xml.etree.ElementTree as ET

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
    md = read_model_description(str(path), validate=False)
    if md.coSimulation is None:
        raise ValueError("the FMU does not support co-simulation")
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
    with zipfile.ZipFile(path) as z:
        is_py = "resources/slavemodule.txt" in z.namelist()
        root = ET.fromstring(z.read("modelDescription.xml"))
    info = FmuInfo(
        path=path.resolve(), fmi_version=md.fmiVersion,
        guid=md.guid if md.fmiVersion.startswith("2") else (md.instantiationToken or md.guid),
        model_identifier=md.coSimulation.modelIdentifier, model_name=md.modelName,
        generation_tool=md.generationTool, variables=variables, dependencies=deps,
        is_pythonfmu=is_py,
        can_handle_variable_step=bool(getattr(md.coSimulation, "canHandleVariableCommunicationStepSize", True)),
        step_semantics=declared(root), unsupported=_unsupported(md),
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

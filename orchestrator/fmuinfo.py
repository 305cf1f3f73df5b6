"""Reading an FMU's modelDescription.xml into :class:`~orchestrator.model.FmuInfo` (cached)."""
from __future__ import annotations

from pathlib import Path

import xml.etree.ElementTree as ET

from .model import FmuInfo, Variable
from .stepsemantics import declared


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
        variables[v.name] = Variable(v.name, int(v.valueReference), v.type, v.causality or "local",
                                     v.variability, unit, v.start, v.description)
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



def _unsupported(md) -> list[str]:
    """What this orchestrator cannot run, one line per feature (refused at load)."""
    out = []
    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    if clocks:
        out.append(f"clocks are not supported (Clock variable(s) {', '.join(clocks[:5])}); "
                   "use an FMU without clocks")
    arrays = [v.name for v in md.modelVariables if getattr(v, "dimensions", None)]
    if arrays:
        out.append(f"array variable(s) {', '.join(arrays[:5])} not supported (FMI 3.0 arrays are "
                   "neither connected nor recorded yet); use an FMU with scalar variables")
    return out

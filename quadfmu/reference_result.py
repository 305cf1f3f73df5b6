"""The reference result inside every FMU: its outputs over its DefaultExperiment.

The layout of the FMI Layered Standard for references (FMI-LS-REF, 1.0.0-alpha.1), as the
Modelica Association's Reference FMUs ship it::

    extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml    <fmiReferences ...> one <Related role="result">
    extra/org.fmi-standard.fmi-ls-ref/<modelIdentifier>_out.csv

The CSV: a header ``time,<output>,...`` (every output, in modelDescription order), then one row
per communication point of the DefaultExperiment (start to stop, step stepSize; default
parameters, inputs at their start values), as fmpy's ``simulate_fmu`` returns them; Reals in
Python's shortest round-trip form (``repr``), Integers and Enumerations as integers, Booleans
as 0 / 1.  The build simulates each freshly built FMU (both flavours) and adds the two files
(:func:`add`); ``tests/fmus/test_fmu_reference_result.py`` reruns every FMU and compares.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

LS_REF = "extra/org.fmi-standard.fmi-ls-ref"
MANIFEST = f"{LS_REF}/fmi-ls-manifest.xml"
LS_VERSION = "1.0.0-alpha.1"


def csv_member(model_identifier: str) -> str:
    return f"{LS_REF}/{model_identifier}_out.csv"


def simulate(fmu: Path):
    """The FMU's outputs over its DefaultExperiment: (names, rows) with rows as tuples, time first."""
    from fmpy import read_model_description, simulate_fmu

    desc = read_model_description(str(fmu))
    exp = desc.defaultExperiment
    outputs = [v.name for v in desc.modelVariables if v.causality == "output"]
    step = float(exp.stepSize)   # fmpy keeps the attributes' text
    res = simulate_fmu(str(fmu), validate=False, start_time=float(exp.startTime), stop_time=float(exp.stopTime),
                       step_size=step, output_interval=step, output=outputs, model_description=desc)
    return ["time", *outputs], [tuple(r) for r in res.tolist()]


def _cell(x) -> str:
    if isinstance(x, bool):
        return "1" if x else "0"
    if isinstance(x, int):
        return str(x)
    return repr(float(x))


def csv_text(names, rows) -> str:
    return "\n".join([",".join(names), *(",".join(map(_cell, r)) for r in rows)]) + "\n"


def parse_csv(text: str):
    """(names, rows of floats) of a reference CSV."""
    lines = text.splitlines()
    return lines[0].split(","), [tuple(float(c) for c in ln.split(",")) for ln in lines[1:] if ln]


def manifest_xml(model_identifier: str) -> bytes:
    ns = "http://fmi-standard.org/fmi-ls-manifest"
    ET.register_namespace("fmi-ls", ns)
    root = ET.Element("fmiReferences", {f"{{{ns}}}fmi-ls-name": "org.fmi-standard.fmi-ls-ref",
                                        f"{{{ns}}}fmi-ls-version": LS_VERSION})
    ET.SubElement(root, "Related", {"type": "text/csv", "source": f"{model_identifier}_out.csv",
                                    "role": "result",
                                    "description": "Outputs of the default experiment (default parameters, "
                                                   "inputs at their start values)"})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def add(fmu: Path) -> None:
    """Simulate ``fmu`` (a finished archive, not yet in place) and append its reference result."""
    from fmpy import read_model_description

    mid = read_model_description(str(fmu)).coSimulation.modelIdentifier
    text = csv_text(*simulate(fmu))
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as z:
        z.writestr(MANIFEST, manifest_xml(mid))
        z.writestr(csv_member(mid), text)

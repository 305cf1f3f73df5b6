"""SSP names shared by the reader and the writer: namespaces, annotation types, element labels."""
from __future__ import annotations

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "sc": "urn:fmi-orchestrator:scenario",
}
OSP_ANNOTATION = "com.opensimulationplatform"
OWN_ANNOTATION = "org.fmi-orchestrator.scenario"
# the annotation as earlier versions wrote it (type, namespace of its Scenario element): still read
LEGACY_ANNOTATIONS = {"org.quadfmu.scenario": "urn:org.quadfmu:scenario"}
FMU_MIME = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"

SSC_TYPE = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer",
            "Int32": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration"}


class SspWarning(UserWarning):
    """Something the SSP archive or the scenario cannot carry exactly."""


def q(tag: str) -> str:
    """``ssd:Component`` -> ``{namespace}Component``."""
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


_PREFIX = {uri: prefix for prefix, uri in NS.items()}


def label(el) -> str:
    """An element as the messages name it: ``ssd:Component name='ctrl'``."""
    tag = el.tag
    if tag.startswith("{"):
        uri, local = tag[1:].split("}")
        tag = f"{_PREFIX.get(uri, uri)}:{local}"
    name = el.get("name")
    return f"{tag} name={name!r}" if name is not None else tag

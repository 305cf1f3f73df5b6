"""Step semantics: when an FMU's outputs after ``doStep(t, h)`` are valid (stated once, here).

* ``"standard"`` (the FMI standard's, the default for every FMU): after ``doStep(t, h)``
  the outputs are the values at ``t + h``; the instance's CSV rows are stamped ``t + h``
  (plus one row at start: the outputs after initialization), a consumer reads them from
  ``t + h`` on.
* ``"start-of-step"`` (a convention some FMUs declare, this project's own among them):
  ``doStep(t, h)`` samples the inputs at ``t`` and leaves outputs valid at ``t``, held over
  ``[t, t + h)``; rows are stamped ``t``.

An FMU declares start-of-step semantics with a vendor annotation (FMI 2.0:
``<VendorAnnotations><Tool name="org.fmi-orchestrator.step-semantics">``, FMI 3.0:
``<Annotations><Annotation type="org.fmi-orchestrator.step-semantics">``) holding
``<StepSemantics outputs="start-of-step"/>``; :func:`annotation` makes that element for FMU
generators, :func:`declared` reads it.  A scenario overrides it per instance with
``step_semantics = "standard" | "start-of-step"``; ``continuous = true`` is standard semantics
with a variable communication step.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

TOOL = "org.fmi-orchestrator.step-semantics"
STANDARD = "standard"
START = "start-of-step"
VALUES = (STANDARD, START)


def annotation(parent: ET.Element, fmi_major: int, outputs: str = START) -> ET.Element:
    """Append the annotation to a modelDescription root (FMI 2.0: VendorAnnotations, placed
    before ModelVariables by the caller's order; FMI 3.0: Annotations, the last element)."""
    if fmi_major >= 3:
        holder = ET.SubElement(ET.SubElement(parent, "Annotations"), "Annotation", type=TOOL)
    else:
        holder = ET.SubElement(ET.SubElement(parent, "VendorAnnotations"), "Tool", name=TOOL)
    ET.SubElement(holder, "StepSemantics", outputs=outputs)
    return holder


def declared(root: ET.Element) -> str:
    """The semantics a modelDescription root declares (standard without the annotation);
    ValueError for an annotation with an unknown value."""
    for path in (f"VendorAnnotations/Tool[@name='{TOOL}']/StepSemantics",
                 f"Annotations/Annotation[@type='{TOOL}']/StepSemantics"):
        el = root.find(path)
        if el is not None:
            v = el.get("outputs")
            if v not in VALUES:
                raise ValueError(f"annotation {TOOL}: StepSemantics outputs={v!r}; "
                                 f"expected one of {', '.join(VALUES)}")
            return v
    return STANDARD

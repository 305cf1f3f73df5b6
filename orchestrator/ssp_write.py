"""Writing a scenario as an SSP 1.0 archive (``write_ssp``; the format is described in ``ssp.py``)."""
from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
import zipfile
from fractions import Fraction
from pathlib import Path

from . import algorithms
from .model import Scenario
from .scenario import load_scenario
from .vartypes import coerce_value
from .ssp_format import FMU_MIME, NS, OSP_ANNOTATION, OWN_ANNOTATION, SSC_TYPE, SSD_NAME, q
from .stepsemantics import START


def _num(x: Fraction | float) -> str:
    return repr(float(x))


def _frac_gcd(values: list[Fraction]) -> Fraction:
    num = 0
    den = 1
    for v in values:
        den = math.lcm(den, v.denominator)
    for v in values:
        num = math.gcd(num, int(v * den))
    return Fraction(num, den)


def base_step(scen) -> Fraction:
    """libcosim's base step: the largest step of which every instance's step is a multiple
    (the gcd of the discrete periods and the continuous instances' own maximum steps)."""
    periods = [i.period for i in scen.instances.values() if i.period is not None]
    if periods:
        return _frac_gcd(periods)
    return (scen.stop - scen.start) / 1000


def _ns_exact(x: Fraction) -> bool:
    return (x * 10**9).denominator == 1


def inexpressible(scen) -> list[str]:
    """What of the scenario SSP (with libcosim's annotations) cannot express; one line each."""
    notes = []
    base = base_step(scen)
    periods = {n: i.period for n, i in scen.instances.items() if not i.continuous}
    if len(set(periods.values())) > 1:
        rates = ", ".join(f"{n} {1 / p} Hz" for n, p in periods.items())
        notes.append(f"mixed rates ({rates}): the step size hints carry them, but a fixed-step "
                     "master such as libcosim transfers a value between two instances only at "
                     "the common multiples of their step counts")
    bad_ns = [n for n, p in periods.items() if not _ns_exact(p)]
    if bad_ns or not _ns_exact(base):
        notes.append(f"step sizes not a whole number of nanoseconds ({', '.join(bad_ns) or 'base step'}; "
                     "libcosim counts time in integer nanoseconds): the exact rates")
    for n, i in scen.instances.items():
        if i.continuous:
            notes.append(f"continuous instance {n} (stepped at every point of the instances it is "
                         f"connected to; the hint says the base step {_num(base)} s)")
        if i.phase:
            notes.append(f"phase of {n} ({i.phase} s)")
    # an FMU's own declaration travels in the FMU; a scenario's override only in the annotation
    sos = [f"{n} {i.step_semantics}" for n, i in scen.instances.items()
           if not i.continuous and i.step_semantics != i.fmu.step_semantics]
    if sos:
        notes.append(f"step semantics set by the scenario ({', '.join(sos)}; the FMU declares otherwise, "
                     "see orchestrator/README 'Step semantics'): another master follows the FMU")
    links: dict[str, list] = {}
    for c in scen.connections:
        if c.delay or c.jitter:
            links.setdefault(c.key, []).append(c)
    for key, cs in links.items():
        c = cs[0]
        what = " and ".join(x for x in (f"delay {c.delay} s" if c.delay else "",
                                         f"jitter {c.jitter} s" if c.jitter else "") if x)
        ends = (f"{c.src}.{c.src_var} -> {c.dst}.{c.dst_var}" if len(cs) == 1
                else f"{c.src} -> {c.dst}, {len(cs)} variables")
        notes.append(f"{what} on {key} ({ends})")
    models: dict[str, dict] = {}
    for c in scen.connections:
        if c.link is not None:
            models.setdefault(c.key, c.link.source)
    for key, src in models.items():
        notes.append(f"link model on {key}: {', '.join(f'{k} = {v!r}' for k, v in src.items())}")
    if any(c.jitter or (c.link is not None and c.link.random) for c in scen.connections):
        notes.append(f"seed {scen.seed} (draws the jitter and the link models)")
    for s in scen.stop_when:
        notes.append(f"stop condition {s.expr!r} (status {s.status})")
    note = algorithms.get(scen.algorithm).ssp_note
    if note:
        notes.append(note)
    for n, spec in scen.raw.get("instances", {}).items():
        if isinstance(spec, dict) and "record" in spec:
            notes.append(f"record list of {n}")
    return notes


def _resource_names(scen) -> dict[str, str]:
    """instance -> archive path of its FMU (one copy per FMU file)."""
    by_file: dict[Path, str] = {}
    used: set[str] = set()
    out = {}
    for n, i in scen.instances.items():
        p = i.fmu.path
        if p not in by_file:
            name = f"resources/{p.name}"
            if name in used:
                name = f"resources/{n}_{p.name}"
            used.add(name)
            by_file[p] = name
        out[n] = by_file[p]
    return out


def _unit_definitions(paths) -> dict[str, dict]:
    from fmpy import read_model_description

    units: dict[str, dict] = {}
    for p in paths:
        md = read_model_description(str(p), validate=False)
        for u in md.unitDefinitions:
            b = u.baseUnit
            attrs = {}
            if b is not None:
                for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                    if getattr(b, k, 0):
                        attrs[k] = str(getattr(b, k))
                if b.factor not in (None, 1.0):
                    attrs["factor"] = repr(float(b.factor))
                if b.offset not in (None, 0.0):
                    attrs["offset"] = repr(float(b.offset))
            units.setdefault(u.name, attrs)
    return units


def _param_element(parent, var, value):
    t = SSC_TYPE.get(var.type, var.type)
    value = coerce_value(var, value)[0] if t != "String" else value   # seed = 1.0, trajectory = "spiral"
    if t == "Real":
        ET.SubElement(parent, q("ssv:Real"), value=repr(float(value)))
    elif t in ("Integer", "Enumeration"):
        ET.SubElement(parent, q("ssv:Integer"), value=str(int(value)))
    elif t == "Boolean":
        ET.SubElement(parent, q("ssv:Boolean"), value="true" if value else "false")
    else:
        ET.SubElement(parent, q("ssv:String"), value=str(value))


def build_ssd(scen, sources: dict[str, str]) -> bytes:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(q("ssd:SystemStructureDescription"), name=scen.name, version="1.0")
    system = ET.SubElement(root, q("ssd:System"), name=scen.name)
    if scen.description:
        system.set("description", scen.description)
    elements = ET.SubElement(system, q("ssd:Elements"))
    base = base_step(scen)
    for n, inst in scen.instances.items():
        _component(elements, n, inst, sources[n], base)
    connections = ET.SubElement(system, q("ssd:Connections"))
    for c in scen.connections:
        ET.SubElement(connections, q("ssd:Connection"), startElement=c.src, startConnector=c.src_var,
                      endElement=c.dst, endConnector=c.dst_var)
    _units(root, scen)
    exp = ET.SubElement(root, q("ssd:DefaultExperiment"), startTime=_num(scen.start), stopTime=_num(scen.stop))
    anns = ET.SubElement(exp, q("ssd:Annotations"))
    ann = ET.SubElement(anns, q("ssc:Annotation"), type=OSP_ANNOTATION)
    ET.SubElement(ET.SubElement(ann, q("osp:Algorithm")), q("osp:FixedStepAlgorithm"), baseStepSize=_num(base))
    # the orchestrator's own annotation: the resolved scenario, FMUs named by their archive path
    d = scen.to_dict()
    for n in d.get("instances", {}):
        d["instances"][n]["fmu"] = sources[n]
    d["_connections"] = [[c.index, f"{c.src}.{c.src_var}", f"{c.dst}.{c.dst_var}"] for c in scen.connections]
    for c in scen.connections:   # a link model travels resolved: its preset's keys in, the trace's path absolute
        raw = d.get("connections", [])[c.index] if c.link is not None else None
        if isinstance(raw, dict):
            if raw.pop("preset", None) is not None:
                raw.update(delay=str(c.delay), jitter=str(c.jitter))
            raw.update(c.link.source)
            if c.link.trace_file:
                raw["delay_trace"] = c.link.trace_file
    anns = ET.SubElement(root, q("ssd:Annotations"))
    ann = ET.SubElement(anns, q("ssc:Annotation"), type=OWN_ANNOTATION)
    own = ET.SubElement(ann, q("sc:Scenario"), format="json")
    own.text = json.dumps(d, indent=1, sort_keys=True)
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _component(elements, n: str, inst, source: str, base: Fraction) -> None:
    """One ssd:Component: connectors (every input and output), parameter values, step size hint."""
    comp = ET.SubElement(elements, q("ssd:Component"), name=n, source=source, type=FMU_MIME)
    conns = ET.SubElement(comp, q("ssd:Connectors"))
    for v in sorted(inst.fmu.variables.values(), key=lambda v: v.vr):
        if v.causality not in ("input", "output") or v.type not in SSC_TYPE or v.shape:   # arrays: their elements
            continue
        c = ET.SubElement(conns, q("ssd:Connector"), name=v.name, kind=v.causality)
        if v.description:
            c.set("description", v.description)
        t = ET.SubElement(c, q(f"ssc:{SSC_TYPE[v.type]}"))
        if SSC_TYPE[v.type] == "Real" and v.unit:
            t.set("unit", v.unit)
    if inst.parameters:
        binds = ET.SubElement(comp, q("ssd:ParameterBindings"))
        bind = ET.SubElement(binds, q("ssd:ParameterBinding"))
        vals = ET.SubElement(bind, q("ssd:ParameterValues"))
        pset = ET.SubElement(vals, q("ssv:ParameterSet"), version="1.0", name=f"{n}_parameters")
        params = ET.SubElement(pset, q("ssv:Parameters"))
        for pname, value in inst.parameters.items():
            p = ET.SubElement(params, q("ssv:Parameter"), name=pname)
            _param_element(p, inst.fmu.variables[pname], value)
    anns = ET.SubElement(comp, q("ssd:Annotations"))
    ann = ET.SubElement(anns, q("ssc:Annotation"), type=OSP_ANNOTATION)
    hint = base if inst.continuous else inst.period
    ET.SubElement(ann, q("osp:StepSizeHint"), value=_num(hint))


def _units(root, scen) -> None:
    """ssd:Units: every unit of a Real connector, with its SI base-unit exponents from the FMUs."""
    units = _unit_definitions(sorted({i.fmu.path for i in scen.instances.values()}))
    used = {v.unit for i in scen.instances.values() for v in i.fmu.variables.values()
            if v.unit and v.causality in ("input", "output") and SSC_TYPE.get(v.type) == "Real"}
    if used:
        ue = ET.SubElement(root, q("ssd:Units"))
        for u in sorted(used):
            ET.SubElement(ET.SubElement(ue, q("ssc:Unit"), name=u), q("ssc:BaseUnit"), **units.get(u, {}))


def write_ssp(source, out_path, overrides: dict | None = None) -> list[str]:
    """Write scenario ``source`` (path, dict or loaded Scenario) as an SSP archive; return the
    notes of what only the scenario annotation carries (see :func:`inexpressible`)."""
    scen = source if isinstance(source, Scenario) else load_scenario(source, overrides)
    sources = _resource_names(scen)
    ssd = build_ssd(scen, sources)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        done = set()
        for n, arc in sources.items():
            if arc not in done:
                z.write(scen.instances[n].fmu.path, arc, compress_type=zipfile.ZIP_STORED)
                done.add(arc)
    tmp.replace(out)
    return inexpressible(scen)

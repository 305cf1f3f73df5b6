"""SSP 1.0 (System Structure and Parameterization) archives: write a scenario as one, read one
back as a scenario.

An ``.ssp`` file is a zip with ``SystemStructure.ssd`` (components, connectors, connections,
parameter values) and the FMUs under ``resources/``.  SSP describes the structure, not the
master: the step sizes go into the Open Simulation Platform's annotation, which libcosim reads
(``osp:FixedStepAlgorithm baseStepSize`` on ``ssd:DefaultExperiment``, ``osp:StepSizeHint`` per
component; element names as libcosim's ``src/cosim/ssp/ssp_parser.cpp`` reads them, with the
literal prefixes ``ssd:``, ``ssc:``, ``ssv:``, ``osp:``), and everything else a scenario says
(exact rates, continuous instances, phases, delays, jitter, stop conditions, record lists,
seed, algorithm) into an annotation of this project's own, ``type="org.quadfmu.scenario"``,
which carries the resolved scenario as JSON.

Reading (``read_ssp``) checks the archive completely before anything is instantiated (every
problem names the SSD element) and returns a scenario dict for ``load_scenario``; the FMUs are
unzipped into a temporary folder of the process (one per archive content, removed at exit).  With the project's annotation the
scenario is the exported one (the SSD is still authoritative for components, FMUs, connections
and parameter values); without it, every component is a discrete instance at its step size
hint (else the base step size) and the algorithm is Jacobi (what a fixed-step master such as
libcosim does: every instance reads the values of the previous step).
"""
from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import re
import shutil
import tempfile
import warnings
import zipfile
import xml.etree.ElementTree as ET
from fractions import Fraction
from pathlib import Path

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "qf": "urn:org.quadfmu:scenario",
}
OSP_ANNOTATION = "com.opensimulationplatform"
OWN_ANNOTATION = "org.quadfmu.scenario"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"

_SSC_TYPE = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer",
             "Int32": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration"}


class SspWarning(UserWarning):
    """Something the SSP archive or the scenario cannot carry exactly."""


def _q(tag: str) -> str:
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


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


# ------------------------------------------------------------------------------------ export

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
    if any(c.jitter for c in scen.connections):
        notes.append(f"seed {scen.seed} (draws the jitter)")
    for s in scen.stop_when:
        notes.append(f"stop condition {s.expr!r} (status {s.status})")
    if scen.algorithm != "jacobi":
        notes.append(f"algorithm {scen.algorithm} (a fixed-step master gives every instance the "
                     "values of the previous step, i.e. jacobi)")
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
    t = _SSC_TYPE.get(var.type, var.type)
    if t == "Real":
        ET.SubElement(parent, _q("ssv:Real"), value=repr(float(value)))
    elif t in ("Integer", "Enumeration"):
        ET.SubElement(parent, _q("ssv:Integer"), value=str(int(value)))
    elif t == "Boolean":
        ET.SubElement(parent, _q("ssv:Boolean"), value="true" if value else "false")
    else:
        ET.SubElement(parent, _q("ssv:String"), value=str(value))


def build_ssd(scen, sources: dict[str, str]) -> bytes:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd:SystemStructureDescription"), name=scen.name, version="1.0")
    system = ET.SubElement(root, _q("ssd:System"), name=scen.name)
    if scen.description:
        system.set("description", scen.description)
    elements = ET.SubElement(system, _q("ssd:Elements"))
    base = base_step(scen)
    for n, inst in scen.instances.items():
        comp = ET.SubElement(elements, _q("ssd:Component"), name=n, source=sources[n], type=FMU_MIME)
        conns = ET.SubElement(comp, _q("ssd:Connectors"))
        for v in sorted(inst.fmu.variables.values(), key=lambda v: v.vr):
            if v.causality not in ("input", "output") or v.type not in _SSC_TYPE:
                continue
            c = ET.SubElement(conns, _q("ssd:Connector"), name=v.name, kind=v.causality)
            if v.description:
                c.set("description", v.description)
            t = ET.SubElement(c, _q(f"ssc:{_SSC_TYPE[v.type]}"))
            if _SSC_TYPE[v.type] == "Real" and v.unit:
                t.set("unit", v.unit)
        if inst.parameters:
            binds = ET.SubElement(comp, _q("ssd:ParameterBindings"))
            bind = ET.SubElement(binds, _q("ssd:ParameterBinding"))
            vals = ET.SubElement(bind, _q("ssd:ParameterValues"))
            pset = ET.SubElement(vals, _q("ssv:ParameterSet"), version="1.0", name=f"{n}_parameters")
            params = ET.SubElement(pset, _q("ssv:Parameters"))
            for pname, value in inst.parameters.items():
                p = ET.SubElement(params, _q("ssv:Parameter"), name=pname)
                _param_element(p, inst.fmu.variables[pname], value)
        anns = ET.SubElement(comp, _q("ssd:Annotations"))
        ann = ET.SubElement(anns, _q("ssc:Annotation"), type=OSP_ANNOTATION)
        hint = base if inst.continuous else inst.period
        ET.SubElement(ann, _q("osp:StepSizeHint"), value=_num(hint))
    connections = ET.SubElement(system, _q("ssd:Connections"))
    for c in scen.connections:
        ET.SubElement(connections, _q("ssd:Connection"), startElement=c.src, startConnector=c.src_var,
                      endElement=c.dst, endConnector=c.dst_var)
    units = _unit_definitions(sorted({i.fmu.path for i in scen.instances.values()}))
    used = {v.unit for i in scen.instances.values() for v in i.fmu.variables.values()
            if v.unit and v.causality in ("input", "output") and _SSC_TYPE.get(v.type) == "Real"}
    if used:
        ue = ET.SubElement(root, _q("ssd:Units"))
        for u in sorted(used):
            ET.SubElement(ET.SubElement(ue, _q("ssc:Unit"), name=u), _q("ssc:BaseUnit"), **units.get(u, {}))
    exp = ET.SubElement(root, _q("ssd:DefaultExperiment"), startTime=_num(scen.start), stopTime=_num(scen.stop))
    anns = ET.SubElement(exp, _q("ssd:Annotations"))
    ann = ET.SubElement(anns, _q("ssc:Annotation"), type=OSP_ANNOTATION)
    ET.SubElement(ET.SubElement(ann, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"), baseStepSize=_num(base))
    # the project's own annotation: the resolved scenario, FMUs named by their archive path
    d = scen.to_dict()
    for n in d.get("instances", {}):
        d["instances"][n]["fmu"] = sources[n]
    d["_connections"] = [[c.index, f"{c.src}.{c.src_var}", f"{c.dst}.{c.dst_var}"] for c in scen.connections]
    anns = ET.SubElement(root, _q("ssd:Annotations"))
    ann = ET.SubElement(anns, _q("ssc:Annotation"), type=OWN_ANNOTATION)
    own = ET.SubElement(ann, _q("qf:Scenario"), format="json")
    own.text = json.dumps(d, indent=1, sort_keys=True)
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def write_ssp(source, out_path, overrides: dict | None = None) -> list[str]:
    """Write scenario ``source`` (path, dict or loaded Scenario) as an SSP archive; return the
    notes of what only the project's annotation carries (see :func:`inexpressible`)."""
    from .model import Scenario
    from .scenario import load_scenario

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


# ------------------------------------------------------------------------------------ import

_PREFIX = {uri: prefix for prefix, uri in NS.items()}


def _label(el) -> str:
    """An element as the messages name it: ``ssd:Component name='ctrl'``."""
    tag = el.tag
    if tag.startswith("{"):
        uri, local = tag[1:].split("}")
        tag = f"{_PREFIX.get(uri, uri)}:{local}"
    name = el.get("name")
    return f"{tag} name={name!r}" if name is not None else tag


def _bool(text: str) -> bool | None:
    return {"true": True, "1": True, "false": False, "0": False}.get(text.strip())


_TMP: list[Path] = []


def _cache_dir(data_sha: str) -> Path:
    """Where an archive's FMUs are unzipped: one folder per archive content in a temporary
    folder of this process, removed at exit (an archive read twice is unzipped once)."""
    if not _TMP:
        _TMP.append(Path(tempfile.mkdtemp(prefix="orchestrator-ssp-")))
        atexit.register(shutil.rmtree, _TMP[0], True)
    return _TMP[0] / data_sha[:16]


def _extract(z: zipfile.ZipFile, member: str, dest: Path) -> Path:
    target = dest / member
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        tmp.write_bytes(z.read(member))
        tmp.replace(target)
    return target


def _parse_parameter_set(pset, where: str, P: list[str]) -> dict:
    out = {}
    params = pset.find(_q("ssv:Parameters"))
    if params is None:
        P.append(f"{where}: ssv:ParameterSet has no ssv:Parameters; fix: add them or remove the set")
        return out
    for p in params:
        name = p.get("name")
        lab = f"{where}/{_label(p)}"
        if p.tag != _q("ssv:Parameter") or not name:
            P.append(f"{lab}: expected ssv:Parameter with a name")
            continue
        if len(p) != 1:
            P.append(f"{lab}: expected one value element (ssv:Real, ssv:Integer, ssv:Boolean, ssv:String)")
            continue
        v = p[0]
        text = v.get("value")
        if text is None:
            P.append(f"{lab}: {_label(v)} has no value attribute")
            continue
        try:
            if v.tag == _q("ssv:Real"):
                out[name] = float(text)
            elif v.tag in (_q("ssv:Integer"), _q("ssv:Enumeration")):
                out[name] = int(text)
            elif v.tag == _q("ssv:Boolean"):
                b = _bool(text)
                if b is None:
                    raise ValueError(text)
                out[name] = b
            elif v.tag == _q("ssv:String"):
                out[name] = text
            else:
                P.append(f"{lab}: unsupported value element {_label(v)}")
        except ValueError:
            P.append(f"{lab}: cannot read value {text!r} of {_label(v)}")
    return out


def read_ssp(path) -> dict:
    """An SSP archive as a scenario dict for ``load_scenario``.  Raises ScenarioError naming
    every bad element; nothing is instantiated."""
    from .fmuinfo import read_fmu_info
    from .problems import ScenarioError

    path = Path(path)
    fname = str(path)
    P: list[str] = []
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioError([f"{fname}: cannot read the SSP archive ({e.strerror}); fix: check the path"]) from None
    try:
        z = zipfile.ZipFile(path)
        names = set(z.namelist())
    except zipfile.BadZipFile as e:
        raise ScenarioError([f"{fname}: not an SSP archive (not a zip file: {e}); "
                             "fix: export it again (quadfmu export-ssp)"]) from None
    with z:
        if SSD_NAME not in names:
            raise ScenarioError([f"{fname}: no {SSD_NAME} in the archive; fix: an SSP archive holds "
                                 f"{SSD_NAME} at its top level"])
        where = f"{fname}:{SSD_NAME}"
        try:
            root = ET.fromstring(z.read(SSD_NAME))
        except ET.ParseError as e:
            raise ScenarioError([f"{where}: malformed XML ({e}); fix: correct the SSD"]) from None
        if root.tag != _q("ssd:SystemStructureDescription"):
            raise ScenarioError([f"{where}: the root element is {_label(root)}, not "
                                 "ssd:SystemStructureDescription (namespace "
                                 f"{NS['ssd']}); fix: correct the SSD"])
        system = root.find(_q("ssd:System"))
        if system is None:
            raise ScenarioError([f"{where}: ssd:SystemStructureDescription has no ssd:System"])
        sys_where = f"{where}: {_label(system)}"
        elements = system.find(_q("ssd:Elements"))
        if elements is None or not len(elements):
            raise ScenarioError([f"{sys_where}: no ssd:Elements (no components)"])
        cache = _cache_dir(hashlib.sha256(data).hexdigest())
        instances: dict[str, dict] = {}
        connectors: dict[str, dict[str, str]] = {}
        hints: dict[str, str] = {}
        for comp in elements:
            lab = f"{sys_where}/{_label(comp)}"
            if comp.tag != _q("ssd:Component"):
                P.append(f"{lab}: only ssd:Component elements are supported (no nested systems or "
                         "signal dictionaries)")
                continue
            name = comp.get("name")
            if not name or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
                P.append(f"{lab}: the component name must be an identifier (letters, digits, underscores)")
                continue
            if name in instances:
                P.append(f"{lab}: a second component named {name!r}")
                continue
            ctype = comp.get("type", FMU_MIME)
            if ctype != FMU_MIME:
                P.append(f"{lab}: type {ctype!r} is not supported; fix: type=\"{FMU_MIME}\"")
                continue
            src = comp.get("source")
            if not src:
                P.append(f"{lab}: no source attribute; fix: source=\"resources/Model.fmu\"")
                continue
            member = src[2:] if src.startswith("./") else src
            if Path(member).is_absolute() or ".." in Path(member).parts:
                P.append(f"{lab}: source {src!r} points outside the archive; fix: source=\"resources/Model.fmu\"")
                continue
            if member not in names:
                P.append(f"{lab}: source {src!r} is not in the archive; fix: put the FMU at {member} "
                         "in the archive or correct the source")
                continue
            fmu = _extract(z, member, cache)
            try:
                info = read_fmu_info(fmu)
            except Exception as e:  # noqa: BLE001 - any corrupt FMU
                P.append(f"{lab}: source {src!r} is not a readable co-simulation FMU ({e}); "
                         "fix: replace it with a valid FMU")
                continue
            inst = {"fmu": str(fmu), "parameters": {}}
            instances[name] = inst
            connectors[name] = {}
            ce = comp.find(_q("ssd:Connectors"))
            for c in (ce if ce is not None else []):
                clab = f"{lab}/{_label(c)}"
                cname, kind = c.get("name"), c.get("kind")
                if not cname:
                    P.append(f"{clab}: connector without a name")
                    continue
                var = info.variables.get(cname)
                if var is None:
                    P.append(f"{clab}: {info.path.name} ({info.model_name}) has no variable {cname!r}; "
                             "fix: remove the connector or use the FMU's variable name")
                    continue
                if kind not in ("input", "output", "parameter", "calculatedParameter", "inout"):
                    P.append(f"{clab}: kind {kind!r} is not an SSP connector kind")
                    continue
                if kind in ("input", "output") and var.causality != kind:
                    P.append(f"{clab}: kind {kind} but {cname!r} is an {var.causality} of {info.path.name}")
                    continue
                types = [t for t in c if t.tag.startswith(f"{{{NS['ssc']}}}")]
                if types:
                    want = _SSC_TYPE.get(var.type, var.type)
                    got = types[0].tag.split("}")[1]
                    if got != want:
                        P.append(f"{clab}: ssc:{got} but {cname!r} is {var.type} in {info.path.name}")
                        continue
                connectors[name][cname] = kind
            pb = comp.find(_q("ssd:ParameterBindings"))
            for b in (pb if pb is not None else []):
                blab = f"{lab}/{_label(b)}"
                if b.tag != _q("ssd:ParameterBinding"):
                    P.append(f"{blab}: expected ssd:ParameterBinding")
                    continue
                if b.find(_q("ssd:ParameterMapping")) is not None or b.get("prefix"):
                    P.append(f"{blab}: parameter mappings and prefixes are not supported")
                    continue
                pset = None
                if b.get("source"):
                    s = b.get("source")
                    if s not in names:
                        P.append(f"{blab}: source {s!r} is not in the archive")
                        continue
                    try:
                        pset = ET.fromstring(z.read(s))
                    except ET.ParseError as e:
                        P.append(f"{blab}: {s}: malformed XML ({e})")
                        continue
                    if pset.tag != _q("ssv:ParameterSet"):
                        P.append(f"{blab}: {s} is not an ssv:ParameterSet")
                        continue
                else:
                    vals = b.find(_q("ssd:ParameterValues"))
                    pset = vals.find(_q("ssv:ParameterSet")) if vals is not None else None
                    if pset is None:
                        P.append(f"{blab}: neither a source nor inline ssd:ParameterValues/ssv:ParameterSet")
                        continue
                for pname, value in _parse_parameter_set(pset, f"{blab}/{_label(pset)}", P).items():
                    if pname not in info.variables:
                        P.append(f"{blab}/{_label(pset)}/ssv:Parameter name={pname!r}: {info.path.name} "
                                 f"has no variable {pname!r}; fix: remove it or use the FMU's name")
                        continue
                    inst["parameters"][pname] = value
            for ann in comp.iter(_q("ssc:Annotation")):
                if ann.get("type") == OSP_ANNOTATION:
                    h = ann.find(_q("osp:StepSizeHint"))
                    if h is not None:
                        hints[name] = h.get("value", "")
        # connections
        conns = []
        ce = system.find(_q("ssd:Connections"))
        for c in (ce if ce is not None else []):
            a = {k: c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")}
            clab = f"{sys_where}/ssd:Connections/ssd:Connection " + " ".join(f"{k}={v!r}" for k, v in a.items())
            if None in a.values():
                P.append(f"{clab}: needs startElement, startConnector, endElement and endConnector")
                continue
            if c.find(_q("ssc:LinearTransformation")) is not None or len(c):
                P.append(f"{clab}: transformations on connections are not supported")
                continue
            bad = False
            for el, con, role in ((a["startElement"], a["startConnector"], "output"),
                                  (a["endElement"], a["endConnector"], "input")):
                if el not in instances:
                    if el not in {e.get("name") for e in elements}:
                        P.append(f"{clab}: no component named {el!r}")
                    bad = True  # a component already reported
                elif con not in connectors[el]:
                    P.append(f"{clab}: component {el!r} has no connector {con!r}; fix: declare it in "
                             "the component's ssd:Connectors (it must be a variable of the FMU)")
                    bad = True
                elif connectors[el][con] != role:
                    P.append(f"{clab}: connector {el}.{con} is an {connectors[el][con]}, the "
                             f"{'start' if role == 'output' else 'end'} of a connection must be an {role}")
                    bad = True
            if not bad:
                conns.append({"from": f"{a['startElement']}.{a['startConnector']}",
                              "to": f"{a['endElement']}.{a['endConnector']}"})
        # experiment
        raw: dict = {"name": root.get("name") or path.stem, "algorithm": "jacobi", "instances": instances,
                     "connections": conns}
        base = None
        exp = root.find(_q("ssd:DefaultExperiment"))
        if exp is not None:
            for key, attr in (("start", "startTime"), ("stop", "stopTime")):
                if exp.get(attr) is not None:
                    try:
                        raw[key] = float(exp.get(attr))
                    except ValueError:
                        P.append(f"{where}: ssd:DefaultExperiment: cannot read {attr}={exp.get(attr)!r}")
            for fs in exp.iter(_q("osp:FixedStepAlgorithm")):
                base = fs.get("baseStepSize")
        for name, inst in instances.items():
            h = hints.get(name) or base
            if h is None:
                P.append(f"{sys_where}/ssd:Component name={name!r}: no step size (no osp:StepSizeHint and "
                         "no osp:FixedStepAlgorithm baseStepSize); fix: add one")
                continue
            try:
                if float(h) <= 0:
                    raise ValueError
            except ValueError:
                P.append(f"{sys_where}/ssd:Component name={name!r}: bad step size {h!r}")
                continue
            inst["period"] = float(h)
        own = None
        for ann in root.iter(_q("ssc:Annotation")):
            if ann.get("type") == OWN_ANNOTATION:
                el = ann.find(_q("qf:Scenario"))
                try:
                    own = json.loads(el.text if el is not None else "")
                except (TypeError, ValueError) as e:
                    P.append(f"{where}: ssc:Annotation type={OWN_ANNOTATION!r}: cannot read its JSON ({e})")
        if P:
            raise ScenarioError(P)
        if own is not None:
            _apply_own(raw, own, where)
    raw["_path"] = str(path)
    raw["_base_dir"] = str(cache)
    return raw


_TIMING = ("rate", "period", "phase", "continuous")


def _apply_own(raw: dict, own: dict, where: str) -> None:
    """The scenario annotation supplies what SSP cannot say; the SSD stays authoritative for
    the components, their FMUs and parameter values, and the connections."""
    for k in ("name", "description", "start", "stop", "algorithm", "seed", "stop_when", "meta"):
        if k in own:
            raw[k] = own[k]
        elif k in ("algorithm", "seed", "stop_when", "meta"):
            raw.pop(k, None)   # the scenario's default, not this reader's (jacobi for foreign SSPs)
    for name, spec in own.get("instances", {}).items():
        inst = raw["instances"].get(name)
        if inst is None:
            continue
        if any(k in spec for k in _TIMING):
            inst.pop("period", None)
        for k in _TIMING + ("record", "description"):
            if k in spec:
                inst[k] = spec[k]
    ssd_set = sorted((c["from"], c["to"]) for c in raw["connections"])
    own_set = sorted((a, b) for _, a, b in own.get("_connections", []))
    if ssd_set == own_set:
        raw["connections"] = own.get("connections", raw["connections"])
    else:
        warnings.warn(f"{where}: the ssd:Connections differ from the {OWN_ANNOTATION} annotation's; "
                      "the SSD's are used, without the annotation's delays and jitter", SspWarning,
                      stacklevel=3)
    dropped = sorted(set(own.get("instances", {})) - set(raw["instances"]))
    if dropped:
        warnings.warn(f"{where}: instances {', '.join(dropped)} of the {OWN_ANNOTATION} annotation are "
                      "not components of the SSD; ignored", SspWarning, stacklevel=3)

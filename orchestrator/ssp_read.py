"""Reading an SSP 1.0 archive as a scenario dict (``read_ssp``; the format is described in
``ssp.py``).  Each part of the SSD has its reader, every problem names its element."""
from __future__ import annotations

import atexit
import json
import re
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .archives import ArchiveError, check_name, extract_member, read_member
from .fmufiles import sha256_file
from .fmuinfo import read_fmu_info
from .problems import ScenarioError
from .ssp_format import (FMU_MIME, LEGACY_ANNOTATIONS, NS, OSP_ANNOTATION, OWN_ANNOTATION, SSC_TYPE, SSD_NAME,
                         SspWarning, label, q)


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


def _extract(z: zipfile.ZipFile, member: str, dest: Path, archive: str) -> Path:
    """One FMU of the archive, streamed within ``archives.MAX_ENTRY_BYTES``."""
    target = dest / check_name(archive, member)
    if not target.exists():
        extract_member(z, member, target, archive)
    return target


def _xml(z: zipfile.ZipFile, member: str, archive: str):
    """An XML entry parsed, read within ``archives.MAX_XML_BYTES``."""
    try:
        return ET.fromstring(read_member(z, member, archive))
    except ArchiveError as e:
        raise ScenarioError([str(e)]) from None


def _parse_parameter_set(pset, where: str, P: list[str]) -> dict:
    out = {}
    params = pset.find(q("ssv:Parameters"))
    if params is None:
        P.append(f"{where}: ssv:ParameterSet has no ssv:Parameters; fix: add them or remove the set")
        return out
    for p in params:
        name = p.get("name")
        lab = f"{where}/{label(p)}"
        if p.tag != q("ssv:Parameter") or not name:
            P.append(f"{lab}: expected ssv:Parameter with a name")
            continue
        if len(p) != 1:
            P.append(f"{lab}: expected one value element (ssv:Real, ssv:Integer, ssv:Boolean, ssv:String)")
            continue
        v = p[0]
        text = v.get("value")
        if text is None:
            P.append(f"{lab}: {label(v)} has no value attribute")
            continue
        try:
            if v.tag == q("ssv:Real"):
                out[name] = float(text)
            elif v.tag in (q("ssv:Integer"), q("ssv:Enumeration")):
                out[name] = int(text)
            elif v.tag == q("ssv:Boolean"):
                b = _bool(text)
                if b is None:
                    raise ValueError(text)
                out[name] = b
            elif v.tag == q("ssv:String"):
                out[name] = text
            else:
                P.append(f"{lab}: unsupported value element {label(v)}")
        except ValueError:
            P.append(f"{lab}: cannot read value {text!r} of {label(v)}")
    return out


def read_ssp(path) -> dict:
    """An SSP archive as a scenario dict for ``load_scenario``.  Raises ScenarioError naming
    every bad element; nothing is instantiated."""
    path = Path(path)
    P: list[str] = []
    data_sha, z, names = _open_archive(path)
    with z:
        root, system, elements, where = _system(z, str(path))
        sys_where = f"{where}: {label(system)}"
        cache = _cache_dir(data_sha)
        instances: dict[str, dict] = {}
        connectors: dict[str, dict[str, str]] = {}
        hints: dict[str, str] = {}
        for comp in elements:
            _component(comp, z, names, cache, sys_where, instances, connectors, hints, P)
        conns = _connections(system, elements, instances, connectors, sys_where, P)
        raw: dict = {"name": root.get("name") or path.stem, "algorithm": "jacobi", "instances": instances,
                     "connections": conns}
        _experiment(root, raw, hints, where, sys_where, P)
        own = _own_annotation(root, where, P)
        if P:
            raise ScenarioError(P)
        if own is not None:
            _apply_own(raw, own, where)
    raw["_path"] = str(path)
    raw["_base_dir"] = str(cache)
    return raw


def _open_archive(path: Path):
    """(sha256 of the file, open ZipFile, member names); ScenarioError if it is not a readable zip."""
    fname = str(path)
    try:
        data = sha256_file(path)
    except OSError as e:
        raise ScenarioError([f"{fname}: cannot read the SSP archive ({e.strerror}); fix: check the path"]) from None
    try:
        z = zipfile.ZipFile(path)
        names = set(z.namelist())
    except zipfile.BadZipFile as e:
        raise ScenarioError([f"{fname}: not an SSP archive (not a zip file: {e}); "
                             "fix: export it again"]) from None
    return data, z, names


def _system(z: zipfile.ZipFile, fname: str):
    """(root, ssd:System, ssd:Elements, where) of the SSD; ScenarioError if there is none."""
    if SSD_NAME not in z.namelist():
        raise ScenarioError([f"{fname}: no {SSD_NAME} in the archive; fix: an SSP archive holds "
                             f"{SSD_NAME} at its top level"])
    where = f"{fname}:{SSD_NAME}"
    try:
        root = _xml(z, SSD_NAME, fname)
    except ET.ParseError as e:
        raise ScenarioError([f"{where}: malformed XML ({e}); fix: correct the SSD"]) from None
    if root.tag != q("ssd:SystemStructureDescription"):
        raise ScenarioError([f"{where}: the root element is {label(root)}, not "
                             "ssd:SystemStructureDescription (namespace "
                             f"{NS['ssd']}); fix: correct the SSD"])
    system = root.find(q("ssd:System"))
    if system is None:
        raise ScenarioError([f"{where}: ssd:SystemStructureDescription has no ssd:System"])
    elements = system.find(q("ssd:Elements"))
    if elements is None or not len(elements):
        raise ScenarioError([f"{where}: {label(system)}: no ssd:Elements (no components)"])
    return root, system, elements, where


def _component(comp, z, names, cache, sys_where, instances, connectors, hints, P) -> None:
    """One ssd:Component: its FMU (unzipped), connectors, parameter values and step size hint."""
    lab = f"{sys_where}/{label(comp)}"
    if comp.tag != q("ssd:Component"):
        P.append(f"{lab}: only ssd:Component elements are supported (no nested systems or "
                 "signal dictionaries)")
        return
    name = comp.get("name")
    if not name or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        P.append(f"{lab}: the component name must be an identifier (letters, digits, underscores)")
        return
    if name in instances:
        P.append(f"{lab}: a second component named {name!r}")
        return
    ctype = comp.get("type", FMU_MIME)
    if ctype != FMU_MIME:
        P.append(f"{lab}: type {ctype!r} is not supported; fix: type=\"{FMU_MIME}\"")
        return
    src = comp.get("source")
    if not src:
        P.append(f"{lab}: no source attribute; fix: source=\"resources/Model.fmu\"")
        return
    member = src[2:] if src.startswith("./") else src
    if Path(member).is_absolute() or ".." in Path(member).parts:
        P.append(f"{lab}: source {src!r} points outside the archive; fix: source=\"resources/Model.fmu\"")
        return
    if member not in names:
        P.append(f"{lab}: source {src!r} is not in the archive; fix: put the FMU at {member} "
                 "in the archive or correct the source")
        return
    try:
        fmu = _extract(z, member, cache, str(z.filename))
    except ArchiveError as e:
        P.append(f"{lab}: {e}")
        return
    try:
        info = read_fmu_info(fmu)
    except Exception as e:  # noqa: BLE001 - any corrupt FMU
        P.append(f"{lab}: source {src!r} is not a readable co-simulation FMU ({e}); "
                 "fix: replace it with a valid FMU")
        return
    inst = {"fmu": str(fmu), "parameters": {}}
    instances[name] = inst
    connectors[name] = _connectors(comp, info, lab, P)
    _parameter_bindings(comp, z, names, info, inst, lab, P)
    for ann in comp.iter(q("ssc:Annotation")):
        if ann.get("type") == OSP_ANNOTATION:
            h = ann.find(q("osp:StepSizeHint"))
            if h is not None:
                hints[name] = h.get("value", "")


def _connectors(comp, info, lab: str, P: list[str]) -> dict[str, str]:
    """connector name -> kind, each checked against the FMU's variable."""
    out: dict[str, str] = {}
    ce = comp.find(q("ssd:Connectors"))
    for c in (ce if ce is not None else []):
        clab = f"{lab}/{label(c)}"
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
            want = SSC_TYPE.get(var.type, var.type)
            got = types[0].tag.split("}")[1]
            if got != want:
                P.append(f"{clab}: ssc:{got} but {cname!r} is {var.type} in {info.path.name}")
                continue
        out[cname] = kind
    return out


def _parameter_bindings(comp, z, names, info, inst: dict, lab: str, P: list[str]) -> None:
    """The component's ssd:ParameterBindings (inline or from a file) into inst["parameters"]."""
    pb = comp.find(q("ssd:ParameterBindings"))
    for b in (pb if pb is not None else []):
        blab = f"{lab}/{label(b)}"
        if b.tag != q("ssd:ParameterBinding"):
            P.append(f"{blab}: expected ssd:ParameterBinding")
            continue
        if b.find(q("ssd:ParameterMapping")) is not None or b.get("prefix"):
            P.append(f"{blab}: parameter mappings and prefixes are not supported")
            continue
        pset = _parameter_set(b, z, names, blab, P)
        if pset is None:
            continue
        for pname, value in _parse_parameter_set(pset, f"{blab}/{label(pset)}", P).items():
            if pname not in info.variables:
                P.append(f"{blab}/{label(pset)}/ssv:Parameter name={pname!r}: {info.path.name} "
                         f"has no variable {pname!r}; fix: remove it or use the FMU's name")
                continue
            inst["parameters"][pname] = value


def _parameter_set(b, z, names, blab: str, P: list[str]):
    """The ssv:ParameterSet of a binding (its source file or inline), or None (problem added)."""
    if b.get("source"):
        s = b.get("source")
        if s not in names:
            P.append(f"{blab}: source {s!r} is not in the archive")
            return None
        try:
            pset = ET.fromstring(read_member(z, s, str(z.filename)))
        except ET.ParseError as e:
            P.append(f"{blab}: {s}: malformed XML ({e})")
            return None
        except ArchiveError as e:
            P.append(f"{blab}: {e}")
            return None
        if pset.tag != q("ssv:ParameterSet"):
            P.append(f"{blab}: {s} is not an ssv:ParameterSet")
            return None
        return pset
    vals = b.find(q("ssd:ParameterValues"))
    pset = vals.find(q("ssv:ParameterSet")) if vals is not None else None
    if pset is None:
        P.append(f"{blab}: neither a source nor inline ssd:ParameterValues/ssv:ParameterSet")
    return pset


def _connections(system, elements, instances, connectors, sys_where: str, P: list[str]) -> list[dict]:
    conns = []
    ce = system.find(q("ssd:Connections"))
    for c in (ce if ce is not None else []):
        a = {k: c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")}
        clab = f"{sys_where}/ssd:Connections/ssd:Connection " + " ".join(f"{k}={v!r}" for k, v in a.items())
        if None in a.values():
            P.append(f"{clab}: needs startElement, startConnector, endElement and endConnector")
            continue
        if c.find(q("ssc:LinearTransformation")) is not None or len(c):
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
    return conns


def _experiment(root, raw: dict, hints: dict, where: str, sys_where: str, P: list[str]) -> None:
    """Start and stop from ssd:DefaultExperiment; each instance's period from its step size
    hint, else libcosim's base step."""
    base = None
    exp = root.find(q("ssd:DefaultExperiment"))
    if exp is not None:
        for key, attr in (("start", "startTime"), ("stop", "stopTime")):
            if exp.get(attr) is not None:
                try:
                    raw[key] = float(exp.get(attr))
                except ValueError:
                    P.append(f"{where}: ssd:DefaultExperiment: cannot read {attr}={exp.get(attr)!r}")
        for fs in exp.iter(q("osp:FixedStepAlgorithm")):
            base = fs.get("baseStepSize")
    for name, inst in raw["instances"].items():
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


def _own_annotation(root, where: str, P: list[str]) -> dict | None:
    """The scenario JSON of the orchestrator's annotation (or of its legacy name), if any."""
    own = None
    kinds = {OWN_ANNOTATION: NS["sc"], **LEGACY_ANNOTATIONS}
    for ann in root.iter(q("ssc:Annotation")):
        ns = kinds.get(ann.get("type"))
        if ns is None:
            continue
        el = ann.find(f"{{{ns}}}Scenario")
        try:
            own = json.loads(el.text if el is not None else "")
        except (TypeError, ValueError) as e:
            P.append(f"{where}: ssc:Annotation type={ann.get('type')!r}: cannot read its JSON ({e})")
    return own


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
        for k in _TIMING + ("step_semantics", "record", "description"):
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

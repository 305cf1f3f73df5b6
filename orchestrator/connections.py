"""Connections: the compact and grouped forms expanded to one link per variable, and validated.

``validate_connections`` checks each link on its own (``_connection``: its keys, delay and
jitter, both ends, causality, type, unit) and then what involves several links (an input
driven twice, an input both connected and given a value).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

from .linkmodel import read_preset, validate_link
from .model import CONNECTION_KEYS, REAL_TYPES, RECORDABLE_TYPES, ConnectionSpec, InstanceSpec
from .problems import Problems, keystr
from .vartypes import type_class


def expand_connections(raw_conns, instances, raw_insts, P):
    """Yield (index, connection) with grouped connections expanded:
    ``{ from = "sensor", to = "ctrl", vars = ["x_m", "y_m"] }`` (same names),
    ``vars = { x_m = "x_meas" }`` (source name = target name) or ``vars = "*"``
    (every output of the source that is an input of the target)."""
    for i, c in enumerate(raw_conns):
        if not (isinstance(c, dict) and "vars" in c):
            yield i, c
            continue
        keys = ("connections", i)
        src, dst, spec = c.get("from"), c.get("to"), c["vars"]
        if not isinstance(src, str) or not isinstance(dst, str) or "." in src or "." in dst:
            P.add(keys, "a grouped connection (with vars) connects two instances: from = \"INST\", "
                  "to = \"INST\"", "write e.g. { from = \"sensor\", to = \"ctrl\", vars = \"*\" }")
            continue
        bad = False
        for role, name in (("from", src), ("to", dst)):
            if name not in raw_insts:
                P.add(keys + (role,), f"unknown instance {name!r}",
                      f"use one of {', '.join(raw_insts) or '(none)'}", needle=name)
                bad = True
        if bad or src not in instances or dst not in instances:
            continue
        rest = {k: v for k, v in c.items() if k not in ("from", "to", "vars")}
        if spec == "*":
            sv = instances[src].fmu.variables
            dv = instances[dst].fmu.variables
            pairs = [(n, n) for n, v in sv.items() if v.causality == "output"
                     and n in dv and dv[n].causality == "input"]
            if not pairs:
                P.add(keys + ("vars",), f"no output of {src} has the name of an input of {dst}",
                      "list the variables: vars = { out = \"in\" }")
        elif isinstance(spec, list) and all(isinstance(x, str) for x in spec):
            pairs = [(n, n) for n in spec]
        elif isinstance(spec, dict) and all(isinstance(v, str) for v in spec.values()):
            pairs = list(spec.items())
        else:
            P.add(keys + ("vars",), f"cannot read vars = {spec!r}",
                  "write vars = \"*\", a list of names, or a table { out = \"in\" }")
            continue
        for a, b in pairs:
            yield i, {"from": f"{src}.{a}", "to": f"{dst}.{b}", **rest}


def conn_parts(c) -> tuple[str, str] | None:
    if isinstance(c, str):
        if "->" not in c:
            return None
        a, b = c.split("->", 1)
        return a.strip(), b.strip()
    if isinstance(c, dict):
        return c.get("from"), c.get("to")
    return None



def validate_connections(raw: dict, instances: dict[str, InstanceSpec], raw_insts: dict,
                         P: Problems, base_dir=None) -> list[ConnectionSpec]:
    """The valid connections of ``raw`` (one per variable); every problem is added to ``P``."""
    connections: list[ConnectionSpec] = []
    raw_conns = raw.get("connections", [])
    if not isinstance(raw_conns, list):
        P.add(("connections",), "connections must be a list", "use [[connections]] tables or a list of \"a.x -> b.u\"")
        raw_conns = []
    driven: dict[tuple[str, str], int] = {}
    ages: list[tuple[int, ConnectionSpec]] = []
    for i, c in expand_connections(raw_conns, instances, raw_insts, P):
        spec = _connection(i, c, instances, raw_insts, P, base_dir)
        if spec is None:
            continue
        keys, parts = ("connections", i), conn_parts(c)
        di, dv = spec.dst, spec.dst_var
        if (di, dv) in driven:
            P.add(keys + ("to",), f"input {di}.{dv} is driven twice (also by connections[{driven[(di, dv)]}])",
                  "remove one of the two connections", needle=parts[1])
            continue
        driven[(di, dv)] = i
        if spec.src == di:
            P.add(keys, f"{spec.src} is connected to itself ({spec.src_var} -> {dv})",
                  "connect different instances", needle=parts[0])
            continue
        connections.append(spec)
        if dv in instances[di].parameters:
            P.add(("instances", di, "parameters", dv), f"{di}.{dv} is both connected and given a value",
                  "remove the value or the connection")
        if spec.link is not None and spec.link.age_to and not any(k == i for k, _ in ages):
            ages.append((i, spec))   # a grouped connection: one age (its first variable's)
    for i, spec in ages:
        _age_to(i, spec, instances, raw_insts, driven, P)
    return connections


def _age_to(i: int, spec: ConnectionSpec, instances, raw_insts, driven: dict, P: Problems) -> None:
    """``age_to = "INST.INPUT"``: a Real input no connection drives and no value is given to."""
    keys = ("connections", i, "age_to")
    iname, vname = spec.link.age_to
    ov = P.override(f"connections[{i}].age_to", f"connections[{spec.dst}.{spec.dst_var}].age_to",
                    f"connections[{spec.src}->{spec.dst}].age_to")
    where = f"age_to = \"{iname}.{vname}\""
    if iname not in raw_insts:
        P.add(keys, f"{where}: unknown instance {iname!r}", f"use one of {', '.join(raw_insts) or '(none)'}",
              override=ov)
    elif iname in instances:
        var = instances[iname].fmu.variables.get(vname)
        reals = [v.name for v in instances[iname].fmu.variables.values()
                 if v.causality == "input" and v.type in REAL_TYPES and not v.shape]
        if var is None:
            P.add(keys, f"{where}: {iname} has no variable {vname!r}",
                  f"name a Real input of {iname}: {', '.join(reals[:12]) or '(none)'}", override=ov)
        elif var.causality != "input" or var.type not in REAL_TYPES or var.shape:
            P.add(keys, f"{where}: {iname}.{vname} is not a Real input (causality {var.causality}, type "
                  f"{var.type})", f"name a Real input of {iname}: {', '.join(reals[:12]) or '(none)'}", override=ov)
        elif (iname, vname) in driven:
            P.add(keys, f"{where}: {iname}.{vname} is already driven by connections[{driven[(iname, vname)]}]",
                  "name an input no connection drives", override=ov)
        elif vname in instances[iname].parameters:
            P.add(keys, f"{where}: {iname}.{vname} is also given a value", "remove the value or the age_to",
                  override=ov)
        else:
            driven[(iname, vname)] = i


def _connection(i: int, c, instances: dict[str, InstanceSpec], raw_insts: dict,
                P: Problems, base_dir=None) -> ConnectionSpec | None:
    """One expanded connection checked on its own; None (problems added) if it is invalid."""
    keys = ("connections", i)
    parts = conn_parts(c)
    needle = c if isinstance(c, str) else None
    if parts is None or not all(isinstance(x, str) for x in parts):
        P.add(keys, f"cannot read connection {c!r}",
              "write \"src.var -> dst.var\" or { from = \"src.var\", to = \"dst.var\" }", needle=needle)
        return None
    if isinstance(c, dict):
        for k in c:
            if k not in CONNECTION_KEYS:
                P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(CONNECTION_KEYS))}")
    # the --set keys that can have given this connection's delay / jitter (apply_overrides'
    # selectors: the target, the index, "src -> dst", and a grouped connection's "SRC->DST")
    sels = [parts[1], str(i), f"{parts[0]}->{parts[1]}",
            f"{parts[0].split('.', 1)[0]}->{parts[1].split('.', 1)[0]}"]
    def ovf(key):
        return P.override(*(f"connections[{s}].{key}" for s in sels))

    if isinstance(c, dict) and "preset" in c:
        c = read_preset(keys, c, base_dir or Path.cwd(), P, ovf)
    ovd, ovj = ovf("delay"), ovf("jitter")
    delay = P.frac(keys + ("delay",), c.get("delay", 0) if isinstance(c, dict) else 0, "delay", ovd)
    jitter = P.frac(keys + ("jitter",), c.get("jitter", 0) if isinstance(c, dict) else 0, "jitter", ovj)
    if delay is not None and delay < 0:
        P.add(keys + ("delay",), f"negative delay {c['delay']!r}", "use a delay >= 0 s", override=ovd)
    if jitter is not None and jitter < 0:
        P.add(keys + ("jitter",), f"negative jitter {c['jitter']!r}", "use a jitter bound >= 0 s", override=ovj)
    link = validate_link(keys, c, base_dir or Path.cwd(), P, ovf) if isinstance(c, dict) else None
    ends = [_end(keys, role, ref, instances, raw_insts, P) for role, ref in (("from", parts[0]), ("to", parts[1]))]
    if None in ends:
        return None
    (si, sv, svar), (di, dv, dvar) = ends
    if svar.causality != "output":
        P.add(keys + ("from",), f"{si}.{sv} is not an output (causality {svar.causality})",
              "connect from an output", needle=parts[0])
        return None
    if dvar.causality != "input":
        cands = [v.name for v in instances[di].fmu.variables.values() if v.causality == "input"]
        P.add(keys + ("to",), f"connection into {di}.{dv}, which is not an input (causality "
              f"{dvar.causality})", f"connect into one of {di}'s inputs: {', '.join(cands[:12]) or '(none)'}",
              needle=parts[1])
        return None
    if type_class(svar.type) != type_class(dvar.type):
        P.add(keys, f"type mismatch: {si}.{sv} is {svar.type} but {di}.{dv} is {dvar.type}",
              "connect variables of the same type", needle=parts[0])
        return None
    if svar.type not in RECORDABLE_TYPES:
        P.add(keys, f"{si}.{sv} -> {di}.{dv}: {svar.type} connections are not supported (numbers, "
              "Booleans and Strings are)", "pass the value as a number", needle=parts[0])
        return None
    for iname, vname, var, part in ((si, sv, svar, parts[0]), (di, dv, dvar, parts[1])):
        if var.shape:
            P.add(keys, f"{iname}.{vname} is an array ({'x'.join(map(str, var.shape))}); connections "
                  "link single values", f"connect its elements, e.g. {iname}.{vname}[1]"
                  + ("" if len(var.shape) == 1 else "...") + " (a grouped connection: vars = { ... })",
                  needle=part)
            return None
    if svar.unit and dvar.unit and svar.unit != dvar.unit:
        P.add(keys, f"unit mismatch: {si}.{sv} is in {svar.unit!r} but {di}.{dv} expects {dvar.unit!r}",
              "connect variables with the same unit (or convert in an FMU)", needle=parts[0])
        return None
    return ConnectionSpec(i, si, sv, di, dv, delay or Fraction(0), jitter or Fraction(0), keystr(keys), link)


def _end(keys: tuple, role: str, ref: str, instances: dict[str, InstanceSpec], raw_insts: dict,
         P: Problems):
    """(instance, variable name, Variable) of one end ``INST.VAR``; None (problem added) if unknown."""
    if "." not in ref:
        P.add(keys + (role,), f"{ref!r} is not INSTANCE.VARIABLE", "write e.g. plant.x", needle=ref)
        return None
    iname, vname = ref.split(".", 1)
    if iname not in raw_insts:
        P.add(keys + (role,), f"unknown instance {iname!r} in {ref!r}",
              f"use one of {', '.join(raw_insts) or '(none)'}", needle=ref)
        return None
    inst = instances.get(iname)
    if inst is None:  # its FMU failed to load; already reported
        return None
    var = inst.fmu.variables.get(vname)
    if var is None:
        want = "output" if role == "from" else "input"
        cands = [v.name for v in inst.fmu.variables.values() if v.causality == want]
        P.add(keys + (role,), f"{inst.fmu.model_name} ({iname}) has no variable {vname!r}",
              f"use one of its {want}s: {', '.join(cands[:12]) or '(none)'}", needle=ref)
        return None
    return iname, vname, var

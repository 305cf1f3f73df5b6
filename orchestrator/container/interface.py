"""The container FMU's variables, derived from a loaded scenario (no I/O).

* every recorded variable of every instance: an output ``INST.VAR``;
* every inner parameter (causality parameter, variability fixed or tunable): a parameter
  ``INST.PARAM`` with the inner unit and description, start = the scenario's value, else the
  inner start;
* each link's ``delay`` and ``jitter`` (one per connection of the scenario, a grouped one once):
  parameters ``connections[SEL].delay`` / ``.jitter`` (SEL as in ``--set`` keys); fixed at export
  (the plan's tick base depends on them): the container accepts the exported value only;
* inner inputs no connection feeds, listed in ``expose``: inputs ``INST.VAR``.

Numbers only: Real-like inner types become Real (FMI 3.0: Float64), integer types and
Enumeration become Integer (Int32), Boolean stays Boolean; anything else (String, Binary,
arrays, 64-bit integers) is left out of the interface, with a note.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..model import REAL_TYPES, Scenario, Variable
from ..problems import ScenarioError

INT32_TYPES = ("Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32")
KINDS = ("output", "parameter", "link", "input")


@dataclass
class CVar:
    """One variable of the container: ``kind`` output / parameter / link / input; ``inst`` the
    inner instance's index (the link's connection index for kind "link"), ``inner`` the inner
    variable (None for a link), ``ctype`` "Real" / "Integer" / "Boolean"."""
    name: str
    vr: int
    kind: str
    ctype: str
    inst: int
    inner: Variable | None
    start: str | None = None
    unit: str | None = None
    description: str | None = None
    field: str = ""            # kind "link": "delay" or "jitter"


@dataclass
class Interface:
    variables: list[CVar] = field(default_factory=list)
    init_values: list[tuple[int, Variable, str]] = field(default_factory=list)  # (inst, var, value)
    notes: list[str] = field(default_factory=list)

    def of_kind(self, kind: str) -> list[CVar]:
        return [v for v in self.variables if v.kind == kind]


def container_type(var: Variable) -> str | None:
    if var.shape:
        return None
    if var.type in REAL_TYPES:
        return "Real"
    if var.type in INT32_TYPES:
        return "Integer"
    if var.type == "Boolean":
        return "Boolean"
    return None


def value_text(ctype: str, v) -> str:
    """A start value as modelDescription text (Real: repr, the shortest round trip)."""
    if ctype == "Real":
        return repr(float(v))
    if ctype == "Boolean":
        return "true" if (v is True or v in (1, "1", "true")) else "false"
    return str(int(v))


def _start_of(var: Variable, ctype: str, given) -> str | None:
    if given is not None:
        return value_text(ctype, given)
    if var.start is None:
        return None
    if ctype == "Boolean":
        return "true" if var.start in ("true", "1") else "false"
    if ctype == "Real":
        return repr(float(var.start))
    if var.type == "Enumeration" and var.items and var.start in var.items:
        return str(var.items[var.start])
    return str(int(var.start))


def link_selector(scen: Scenario, index: int) -> str:
    """The ``--set`` selector of connection ``index``: ``SRC->DST`` (instances) when no other
    connection joins the two, else the index."""
    c = next(c for c in scen.connections if c.index == index)
    pairs = {(x.src, x.dst) for x in scen.connections if x.index != index}
    return f"{c.src}->{c.dst}" if (c.src, c.dst) not in pairs else str(index)


def build_interface(scen: Scenario, expose: list[str] | tuple = ()) -> Interface:
    """The container's variables for ``scen``; ScenarioError for a bad ``expose`` entry."""
    itf = Interface()
    names = list(scen.instances)
    vr = iter(range(1, 1 << 30))
    skipped: list[str] = []

    def add(kind, name, var, i, given=None, **kw):
        ctype = container_type(var)
        if ctype is None:
            skipped.append(f"{name} ({var.type}{' array' if var.shape else ''})")
            return
        itf.variables.append(CVar(name, next(vr), kind, ctype, i, var,
                                  _start_of(var, ctype, given) if kind != "output" else None,
                                  var.unit, var.description, **kw))

    problems = []
    for i, (iname, inst) in enumerate(scen.instances.items()):
        for vname in inst.record:
            var = inst.fmu.variables[vname]
            if var.causality in ("parameter", "input"):
                art = "an" if var.causality == "input" else "a"
                problems.append(f"instances.{iname}.record: {vname} is {art} {var.causality}; a container names its "
                                f"outputs INST.VAR like its {var.causality}s; fix: leave it out of record")
            add("output", f"{iname}.{vname}", var, i)
    for i, (iname, inst) in enumerate(scen.instances.items()):
        for var in inst.fmu.variables.values():
            if var.causality == "parameter" and var.variability in ("fixed", "tunable", None) and not var.array:
                add("parameter", f"{iname}.{var.name}", var, i, inst.parameters.get(var.name))
    for index in sorted({c.index for c in scen.connections}):
        c = next(c for c in scen.connections if c.index == index)
        sel = link_selector(scen, index)
        for fld, value in (("delay", c.delay), ("jitter", c.jitter)):
            itf.variables.append(CVar(f"connections[{sel}].{fld}", next(vr), "link", "Real", index, None,
                                      repr(float(value)), "s",
                                      f"{fld} of the link {c.src} -> {c.dst} (fixed at export)", field=fld))
    fed = {(c.dst, c.dst_var) for c in scen.connections}
    for ref in expose:
        iname, _, vname = ref.partition(".")
        inst = scen.instances.get(iname)
        var = inst.fmu.variables.get(vname) if inst else None
        if var is None or var.causality != "input":
            problems.append(f"--expose {ref}: not an input of an instance (INST.VAR); fix: name an input, "
                            f"e.g. {_unfed_example(scen, fed)}")
        elif (iname, vname) in fed:
            problems.append(f"--expose {ref}: a connection feeds this input; fix: expose an input no "
                            f"connection feeds, e.g. {_unfed_example(scen, fed)}")
        elif container_type(var) is None:
            problems.append(f"--expose {ref}: a {var.type} input; fix: expose a number or Boolean input")
        else:
            add("input", ref, var, names.index(iname), inst.parameters.get(vname))
    if problems:
        raise ScenarioError(problems)
    exposed = {(v.inst, v.inner.name) for v in itf.of_kind("input")}
    for i, (iname, inst) in enumerate(scen.instances.items()):
        for pname, value in inst.parameters.items():
            var = inst.fmu.variables.get(pname)
            if var is not None and var.causality == "input" and (i, pname) not in exposed:
                ctype = container_type(var)
                if ctype is None:
                    skipped.append(f"{iname}.{pname} ({var.type} input start value)")
                else:
                    itf.init_values.append((i, var, value_text(ctype, value)))
    if skipped:
        itf.notes.append("left out of the interface (not a Real, Integer or Boolean scalar): "
                         + ", ".join(skipped))
    return itf


def _unfed_example(scen: Scenario, fed: set) -> str:
    for iname, inst in scen.instances.items():
        for v in inst.fmu.variables.values():
            if v.causality == "input" and (iname, v.name) not in fed:
                return f"{iname}.{v.name}"
    return "(this scenario has no unconnected input)"

"""Scenario files: parsing, overrides and complete validation.

A scenario is a TOML file (format in ``orchestrator/README.md``).  Loading it
reads every referenced FMU's modelDescription.xml and checks everything that
can be checked before an FMU is instantiated; all problems are collected and
raised together as a :class:`ScenarioError` whose lines each name the file,
the line (where it can be found), the key, the problem and the fix.
"""
from __future__ import annotations

import ast
import copy
import math
import re
import tomllib
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from .timebase import TimeBase, TimeError, to_fraction

ALGORITHMS = ("gauss-seidel", "jacobi")
TOP_KEYS = {"name", "description", "start", "stop", "algorithm", "seed", "instances",
            "connections", "stop_when", "meta"}
INSTANCE_KEYS = {"fmu", "rate", "period", "phase", "continuous", "parameters", "record",
                 "description"}
CONNECTION_KEYS = {"from", "to", "delay", "jitter", "vars"}
STOP_KEYS = {"expr", "after", "status", "message"}
REAL_TYPES = ("Real", "Float64", "Float32")
FAILURE_STATUSES = ("crashed", "failed", "error")

# names usable in stop_when expressions (besides instance.variable references)
SAFE_FUNCS = {
    "abs": abs, "min": min, "max": max,
    **{n: getattr(math, n) for n in ("sqrt", "sin", "cos", "tan", "asin", "acos", "atan",
                                     "atan2", "exp", "log", "log10", "hypot", "floor",
                                     "ceil", "degrees", "radians", "isfinite", "isnan")},
    "pi": math.pi, "e": math.e, "inf": math.inf,
}


class ScenarioError(Exception):
    """Invalid scenario; ``problems`` is a list of one-line messages."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def report(self, stream, nothing: str = "nothing was run") -> None:
        """One 'error: ...' line per problem, then the count (the CLIs' exit-2 message)."""
        for line in self.problems:
            print(f"error: {line}", file=stream)
        print(f"{len(self.problems)} problem(s); {nothing}.", file=stream)


# --------------------------------------------------------------------------- data model

@dataclass
class Variable:
    name: str
    vr: int
    type: str           # 'Real', 'Integer', 'Boolean', 'String', 'Float64', ...
    causality: str
    variability: str | None
    unit: str | None
    start: str | None
    description: str | None


@dataclass
class FmuInfo:
    path: Path
    fmi_version: str            # '2.0' or '3.0...'
    guid: str
    model_identifier: str
    model_name: str
    generation_tool: str | None
    variables: dict[str, Variable]
    # output name -> set of input names it depends on (None: all inputs)
    dependencies: dict[str, set[str] | None]
    is_pythonfmu: bool
    can_handle_variable_step: bool

    @property
    def fmi_major(self) -> int:
        return int(self.fmi_version.split(".")[0])


@dataclass
class InstanceSpec:
    name: str
    fmu: FmuInfo
    continuous: bool
    period: Fraction | None      # None: continuous without own max step
    phase: Fraction
    parameters: dict[str, Any]
    record: list[str]
    # filled by the scheduler's planning
    period_ticks: int = 0
    phase_ticks: int = 0


@dataclass
class ConnectionSpec:
    index: int
    src: str
    src_var: str
    dst: str
    dst_var: str
    delay: Fraction
    jitter: Fraction
    key: str


@dataclass
class StopCondition:
    index: int
    expr: str
    after: Fraction
    status: str
    message: str
    refs: list[tuple[str, str]]     # (instance, variable) in argument order
    code: Any                        # compiled lambda source (str)


@dataclass
class Scenario:
    path: Path | None
    name: str
    description: str
    start: Fraction
    stop: Fraction
    algorithm: str
    seed: int
    instances: dict[str, InstanceSpec]
    connections: list[ConnectionSpec]
    stop_when: list[StopCondition]
    meta: dict
    raw: dict                      # the resolved scenario dictionary (overrides applied)
    overrides: dict = field(default_factory=dict)
    timebase: TimeBase | None = None
    order: list[str] = field(default_factory=list)   # discrete dataflow order

    def fingerprint(self) -> str:
        """sha256 of the resolved scenario and the FMU files' sha256: equal fingerprints,
        equal runs (for caching and resumable sweeps)."""
        import hashlib
        import json

        from .backends import sha256_file

        d = self.to_dict()
        d["_fmus"] = {n: sha256_file(i.fmu.path) for n, i in self.instances.items()}
        for k in ("name", "description"):
            d.pop(k, None)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

    def to_dict(self) -> dict:
        """The resolved scenario (JSON-serialisable), FMU paths absolute."""
        d = copy.deepcopy(self.raw)
        for name, inst in self.instances.items():
            d.setdefault("instances", {}).setdefault(name, {})["fmu"] = str(inst.fmu.path)
        return _jsonable(d)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Fraction):
        return str(x)
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return str(x)


# --------------------------------------------------------------------------- FMU reading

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
    info = FmuInfo(
        path=path.resolve(), fmi_version=md.fmiVersion,
        guid=md.guid if md.fmiVersion.startswith("2") else (md.instantiationToken or md.guid),
        model_identifier=md.coSimulation.modelIdentifier, model_name=md.modelName,
        generation_tool=md.generationTool, variables=variables, dependencies=deps,
        is_pythonfmu=is_py,
        can_handle_variable_step=bool(getattr(md.coSimulation, "canHandleVariableCommunicationStepSize", True)),
    )
    _FMU_CACHE[key] = info
    return info


# --------------------------------------------------------------------------- locating lines

class _Locator:
    """Finds the line of a key in the TOML text (tomllib reports none)."""

    def __init__(self, path: Path | None, text: str | None):
        self.path = path
        self.lines = text.splitlines() if text else []

    def _header(self, header_re: str, nth: int = 0) -> int | None:
        rx = re.compile(header_re)
        count = 0
        for i, line in enumerate(self.lines):
            if rx.match(line):
                if count == nth:
                    return i
                count += 1
        return None

    def _key_after(self, start: int, key: str) -> int | None:
        rx = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for i in range(start + 1, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[i]):
                break
            if rx.match(self.lines[i]):
                return i
        return None

    def _find_text(self, needle: str, start: int = 0) -> int | None:
        for i in range(start, len(self.lines)):
            code = self.lines[i].split("#", 1)[0] if "#" in self.lines[i] and needle not in self.lines[i].split("#", 1)[0] else self.lines[i]
            if needle in code:
                return i
        return None

    def line(self, keys: tuple, needle: str | None = None) -> int | None:
        if not self.lines:
            return None
        ln = None
        try:
            if keys and keys[0] == "instances" and len(keys) >= 2:
                name = re.escape(str(keys[1]))
                h = self._header(r"^\s*\[\s*instances\s*\.\s*\"?" + name + r"\"?\s*\]")
                if len(keys) >= 4 and keys[2] == "parameters":
                    hp = self._header(r"^\s*\[\s*instances\s*\.\s*\"?" + name + r"\"?\s*\.\s*parameters\s*\]")
                    if hp is not None:
                        ln = self._key_after(hp, str(keys[3]))
                    if ln is None and h is not None:
                        ln = self._find_text(str(keys[3]), h)
                elif len(keys) >= 3 and h is not None:
                    ln = self._key_after(h, str(keys[2]))
                if ln is None:
                    ln = h
                if ln is None:
                    ln = self._find_text(f"instances.{keys[1]}")
            elif keys and keys[0] in ("connections", "stop_when") and len(keys) >= 2 and isinstance(keys[1], int):
                h = self._header(r"^\s*\[\[\s*" + keys[0] + r"\s*\]\]", keys[1])
                if h is not None:
                    ln = self._key_after(h, str(keys[2])) if len(keys) >= 3 else None
                    if ln is None:
                        ln = h
            elif keys and len(keys) == 1:
                ln = self._key_after(-1, str(keys[0]))
            if ln is None and needle:
                ln = self._find_text(needle)
        except re.error:
            ln = None
        return None if ln is None else ln + 1


def _keystr(keys: tuple) -> str:
    out = ""
    for k in keys:
        if isinstance(k, int):
            out += f"[{k}]"
        else:
            out += ("." if out else "") + str(k)
    return out


class _Problems:
    def __init__(self, path: Path | None, text: str | None, overrides: dict):
        self.items: list[str] = []
        self.loc = _Locator(path, text)
        self.fname = str(path) if path else "<scenario>"
        self.override_keys = overrides

    def add(self, keys: tuple, message: str, fix: str | None = None, needle: str | None = None,
            override: str | None = None):
        if override is not None:
            where = f"{self.fname}: --set {override}"
        else:
            line = self.loc.line(keys, needle)
            where = f"{self.fname}:{line}" if line else self.fname
        msg = f"{where}: {_keystr(keys) or '(top level)'}: {message}"
        if fix:
            msg += f"; fix: {fix}"
        self.items.append(msg)


# --------------------------------------------------------------------------- overrides

def parse_override_value(text: str):
    """``--set`` values are TOML values (1.4, true, "x", [1, 2]); anything
    that does not parse as TOML is taken as a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_set_args(items: list[str]) -> dict:
    """['plant.mass=1.4', ...] -> {'plant.mass': 1.4}."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ScenarioError([f"--set {it}: expected KEY=VALUE; fix: e.g. --set plant.mass=1.4"])
        k, v = it.split("=", 1)
        out[k.strip()] = parse_override_value(v.strip())
    return out


_CONN_RX = re.compile(r"^connections\[(?P<sel>[^\]]+)\]\.(?P<key>\w+)$")


def apply_overrides(raw: dict, overrides: dict) -> list[tuple[str, str]]:
    """Apply overrides in place; return [(key, problem)] for keys that cannot be applied.

    Keys: ``seed``, ``start``, ``stop``, ``algorithm``, ``name`` (top level);
    ``INST.fmu|rate|period|phase|continuous|record`` (instance settings);
    ``INST.PARAM`` or ``INST.parameters.PARAM`` (a parameter / start value);
    ``connections[TARGET].delay|jitter`` with TARGET the connection's target
    ``inst.var`` (each input is driven once, so this is unique) or its index;
    ``meta.KEY`` (free-form metadata).
    """
    bad = []
    for key, value in overrides.items():
        m = _CONN_RX.match(key)
        if m:
            sel, sub = m.group("sel").strip().strip("\"'"), m.group("key")
            conns = raw.get("connections", [])
            idx = None
            if sel.isdigit():
                idx = int(sel)
                if idx >= len(conns):
                    idx = None
            else:
                for i, c in enumerate(conns):
                    parts = _conn_parts(c)
                    if parts and (parts[1] == sel or f"{parts[0]}->{parts[1]}" == sel.replace(" ", "")):
                        idx = i
                        break
            if idx is None:
                bad.append((key, f"no connection with target or index {sel!r}"))
                continue
            c = conns[idx]
            if isinstance(c, str):
                parts = _conn_parts(c)
                c = conns[idx] = {"from": parts[0], "to": parts[1]}
            c[sub] = value
            continue
        parts = key.split(".")
        if len(parts) == 1 and parts[0] in TOP_KEYS - {"instances", "connections", "stop_when", "meta"}:
            raw[parts[0]] = value
            continue
        if parts[0] == "meta" and len(parts) >= 2:
            d = raw.setdefault("meta", {})
            for p in parts[1:-1]:
                d = d.setdefault(p, {})
            d[parts[-1]] = value
            continue
        if parts[0] == "instances":
            parts = parts[1:]
        insts = raw.get("instances", {})
        if len(parts) >= 2 and parts[0] in insts:
            inst = insts[parts[0]]
            rest = parts[1:]
            if rest[0] == "parameters" and len(rest) >= 2:
                inst.setdefault("parameters", {})[".".join(rest[1:])] = value
            elif len(rest) == 1 and rest[0] in INSTANCE_KEYS - {"parameters"}:
                inst[rest[0]] = value
            else:
                inst.setdefault("parameters", {})[".".join(rest)] = value
            continue
        if len(parts) >= 2:
            bad.append((key, f"unknown instance {parts[0]!r} (instances: {', '.join(insts) or 'none'})"))
        else:
            bad.append((key, "unknown key (use INST.PARAM, INST.rate, connections[TARGET].delay, seed, stop, ...)"))
    return bad


def _expand_connections(raw_conns, instances, raw_insts, P):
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


def _conn_parts(c) -> tuple[str, str] | None:
    if isinstance(c, str):
        if "->" not in c:
            return None
        a, b = c.split("->", 1)
        return a.strip(), b.strip()
    if isinstance(c, dict):
        return c.get("from"), c.get("to")
    return None


# --------------------------------------------------------------------------- expressions

_ALLOWED_NODES = (ast.Expression, ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Call,
                  ast.Constant, ast.Name, ast.Attribute, ast.Load, ast.And, ast.Or, ast.Not,
                  ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Mod, ast.Pow, ast.FloorDiv, ast.USub,
                  ast.UAdd, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.IfExp)


def compile_condition(expr: str, known: dict[str, set[str]]):
    """Parse a stop expression; return (lambda_source, refs) or raise ValueError.

    ``inst.var`` (or ``inst.a.b`` for a variable named ``a.b``) becomes an
    argument; only arithmetic, comparisons, boolean operators and the
    functions in SAFE_FUNCS are allowed."""
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as e:
        raise ValueError(f"syntax error in {expr!r}: {e.msg}") from None
    refs: list[tuple[str, str]] = []

    def dotted(node):
        names = []
        while isinstance(node, ast.Attribute):
            names.append(node.attr)
            node = node.value
        if isinstance(node, ast.Name):
            names.append(node.id)
            return list(reversed(names))
        return None

    class T(ast.NodeTransformer):
        def visit_Attribute(self, node):
            d = dotted(node)
            if d is None or d[0] not in known:
                raise ValueError(f"{ast.unparse(node)!r} is not INSTANCE.VARIABLE "
                                 f"(instances: {', '.join(sorted(known))})")
            inst, var = d[0], ".".join(d[1:])
            if var not in known[inst]:
                raise ValueError(f"{inst!r} has no Real variable {var!r}")
            key = (inst, var)
            if key not in refs:
                refs.append(key)
            return ast.copy_location(ast.Name(id=f"_a{refs.index(key)}", ctx=ast.Load()), node)

        def visit_Name(self, node):
            if node.id not in SAFE_FUNCS:
                if node.id in known:
                    raise ValueError(f"{node.id!r} is an instance; write {node.id}.VARIABLE")
                raise ValueError(f"unknown name {node.id!r} (allowed functions: "
                                 f"{', '.join(sorted(SAFE_FUNCS))})")
            return node

        def visit_Call(self, node):
            if not isinstance(node.func, ast.Name) or node.func.id not in SAFE_FUNCS or node.keywords:
                raise ValueError(f"call {ast.unparse(node.func)!r} not allowed (allowed: "
                                 f"{', '.join(sorted(SAFE_FUNCS))})")
            node.args = [self.visit(a) for a in node.args]
            return node

        def generic_visit(self, node):
            if not isinstance(node, _ALLOWED_NODES):
                raise ValueError(f"{type(node).__name__} not allowed in a stop expression")
            return super().generic_visit(node)

    new = T().visit(tree)
    if not refs:
        raise ValueError(f"{expr!r} references no INSTANCE.VARIABLE")
    body = ast.unparse(new)
    args = ", ".join(f"_a{i}" for i in range(len(refs)))
    return f"lambda {args}: bool({body})", refs


def make_condition_function(src: str):
    return eval(src, {"__builtins__": {"bool": bool}, **SAFE_FUNCS})


# --------------------------------------------------------------------------- loading

def _project_root(start: Path) -> Path | None:
    for p in [start, *start.parents]:
        if (p / "pyproject.toml").exists():
            return p
    return None


def resolve_fmu_path(text: str, base_dir: Path) -> tuple[Path | None, list[Path]]:
    p = Path(text).expanduser()
    if p.is_absolute():
        return (p if p.exists() else None), [p]
    tried = [(base_dir / p)]
    root = _project_root(base_dir.resolve())
    if root is not None:
        tried.append(root / p)
    tried.append(Path.cwd() / p)
    for c in tried:
        if c.exists():
            return c.resolve(), tried
    return None, tried


def load_scenario(source, overrides: dict | None = None, check_backend: str | None = None) -> Scenario:
    """Load and completely validate a scenario.

    ``source``: path to a TOML file or an SSP archive (``.ssp``, see ``orchestrator/ssp.py``), or a dict (already parsed; FMU paths then
    relative to the current directory unless the dict has ``_base_dir``).
    ``overrides``: {key: value}, see :func:`apply_overrides`.
    Raises :class:`ScenarioError` listing every problem."""
    overrides = dict(overrides or {})
    text = None
    if isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".ssp":
        from .ssp import read_ssp  # an SSP archive: checked, then loaded as a scenario dict
        source = read_ssp(source)
    if isinstance(source, (str, Path)):
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError([f"{path}: cannot read the scenario file ({e.strerror}); "
                                 "fix: check the path"]) from None
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ScenarioError([f"{path}: TOML syntax error: {e}; fix: correct the syntax"]) from None
        base_dir = path.resolve().parent
    elif isinstance(source, dict):
        raw = copy.deepcopy(source)
        path = Path(raw.pop("_path")) if "_path" in raw else None
        base_dir = Path(raw.pop("_base_dir", path.parent if path else Path.cwd()))
    else:
        raise TypeError("scenario must be a path or a dict")

    P = _Problems(path, text, overrides)
    for key, msg in apply_overrides(raw, overrides):
        P.add((key,), msg, "check the key", override=key)

    # ---- top level
    for k in raw:
        if k not in TOP_KEYS:
            P.add((k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(TOP_KEYS))}")

    def frac(keys, value, what, override_key=None):
        try:
            return to_fraction(value, what)
        except TimeError as e:
            P.add(keys, str(e), "write a number such as 0.004 or \"1/250\"", override=override_key)
            return None

    def ovk(*cands):
        for c in cands:
            if c in overrides:
                return c
        return None

    start = frac(("start",), raw.get("start", 0), "start", ovk("start"))
    if "stop" not in raw:
        P.add(("stop",), "missing stop time", "add e.g. stop = 10.0")
        stop = None
    else:
        stop = frac(("stop",), raw["stop"], "stop", ovk("stop"))
    if start is not None and stop is not None and stop <= start:
        P.add(("stop",), f"stop ({stop}) must be after start ({start})", "increase stop",
              override=ovk("stop"))
    algorithm = raw.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        P.add(("algorithm",), f"unknown algorithm {algorithm!r}", f"use one of {', '.join(ALGORITHMS)}",
              override=ovk("algorithm"))
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        P.add(("seed",), f"seed must be a non-negative integer, got {seed!r}", "write e.g. seed = 1",
              override=ovk("seed"))
        seed = 0
    meta = raw.get("meta", {})
    if not isinstance(meta, dict):
        P.add(("meta",), "meta must be a table", "write [meta] with key = value lines")
        meta = {}

    # ---- instances
    instances: dict[str, InstanceSpec] = {}
    raw_insts = raw.get("instances")
    if not isinstance(raw_insts, dict) or not raw_insts:
        P.add(("instances",), "no instances", "add at least one [instances.NAME] table with fmu = ...")
        raw_insts = {}
    for name, spec in raw_insts.items():
        keys = ("instances", name)
        if not isinstance(spec, dict):
            P.add(keys, "must be a table", f"write [instances.{name}] with fmu = \"...\"")
            continue
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            P.add(keys, f"instance name {name!r} is not an identifier",
                  "use letters, digits and underscores, starting with a letter")
        for k in spec:
            if k not in INSTANCE_KEYS:
                P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(INSTANCE_KEYS))}")
        info = None
        if "fmu" not in spec:
            P.add(keys + ("fmu",), "missing fmu", "add fmu = \"path/to/Model.fmu\" (relative to the scenario file)")
        elif not isinstance(spec["fmu"], str):
            P.add(keys + ("fmu",), "fmu must be a string path", "write fmu = \"path/to/Model.fmu\"")
        else:
            fpath, tried = resolve_fmu_path(spec["fmu"], base_dir)
            if fpath is None:
                P.add(keys + ("fmu",), f"FMU file not found: {spec['fmu']!r} (looked in "
                      f"{', '.join(str(t) for t in tried)})",
                      "build the FMUs (quadfmu build) or correct the path, relative to the scenario file",
                      override=ovk(f"{name}.fmu", f"instances.{name}.fmu"))
            else:
                try:
                    info = read_fmu_info(fpath)
                except Exception as e:  # noqa: BLE001 - any corrupt FMU
                    P.add(keys + ("fmu",), f"cannot read {fpath}: {e}",
                          "rebuild the FMU; check it with `quadfmu info`")
        # timing
        cont = spec.get("continuous", False)
        rate = spec.get("rate")
        if rate == "continuous":
            cont, rate = True, None
        if not isinstance(cont, bool):
            P.add(keys + ("continuous",), "continuous must be true or false", "write continuous = true")
            cont = False
        period = None
        if rate is not None and "period" in spec:
            P.add(keys + ("rate",), "both rate and period given", "keep one of them")
        if rate is not None:
            r = frac(keys + ("rate",), rate, "rate", ovk(f"{name}.rate", f"instances.{name}.rate"))
            if r is not None:
                if r <= 0:
                    P.add(keys + ("rate",), f"rate must be > 0 Hz, got {rate!r}",
                          "give a positive rate in Hz, e.g. rate = 200",
                          override=ovk(f"{name}.rate", f"instances.{name}.rate"))
                else:
                    period = 1 / r
        elif "period" in spec:
            pp = frac(keys + ("period",), spec["period"], "period", ovk(f"{name}.period"))
            if pp is not None:
                if pp <= 0:
                    P.add(keys + ("period",), f"period must be > 0 s, got {spec['period']!r}",
                          "give a positive period in seconds, e.g. period = 0.005",
                          override=ovk(f"{name}.period", f"instances.{name}.period"))
                else:
                    period = pp
        elif not cont:
            P.add(keys + ("rate",), "no rate", "add rate = HZ (or period = S), or continuous = true "
                  "for a continuous-time component")
        phase = frac(keys + ("phase",), spec.get("phase", 0), "phase", ovk(f"{name}.phase")) or Fraction(0)
        if phase < 0:
            P.add(keys + ("phase",), f"phase must be >= 0, got {spec['phase']!r}", "use a phase >= 0")
            phase = Fraction(0)
        if info is not None and cont and not info.can_handle_variable_step:
            P.add(keys + ("continuous",), f"{info.model_name} cannot handle variable communication "
                  "step sizes", "give it a fixed rate instead of continuous = true")
        # parameters
        params = spec.get("parameters", {})
        if not isinstance(params, dict):
            P.add(keys + ("parameters",), "parameters must be a table", "write parameters = { k = v }")
            params = {}
        if info is not None:
            for pname, pval in params.items():
                pk = keys + ("parameters", pname)
                ov = ovk(f"{name}.{pname}", f"{name}.parameters.{pname}", f"instances.{name}.{pname}",
                         f"instances.{name}.parameters.{pname}")
                var = info.variables.get(pname)
                if var is None:
                    close = _close_names(pname, info.variables)
                    P.add(pk, f"{info.model_name} ({name}) has no variable {pname!r}",
                          f"use one of its parameters{close}", override=ov)
                    continue
                if var.causality in ("output", "calculatedParameter", "independent") or var.variability == "constant":
                    P.add(pk, f"{name}.{pname} cannot be set (causality {var.causality}, variability "
                          f"{var.variability})", "set a parameter or input instead", override=ov)
                    continue
                err = _check_value_type(var, pval)
                if err:
                    P.add(pk, f"{name}.{pname}: {err}", f"give a {var.type} value", override=ov)
        # record
        record = spec.get("record")
        rec_list: list[str] = []
        if info is not None:
            real_outputs = [v.name for v in info.variables.values()
                            if v.causality == "output" and v.type in REAL_TYPES]
            if record is None or record == "*" or record == ["*"]:
                rec_list = real_outputs
            elif not isinstance(record, list) or not all(isinstance(x, str) for x in record):
                P.add(keys + ("record",), "record must be a list of variable names",
                      "write record = [\"x\", \"y\"] (or \"*\" for all outputs)")
            else:
                for rv in record:
                    if rv == "*":
                        rec_list.extend(x for x in real_outputs if x not in rec_list)
                        continue
                    var = info.variables.get(rv)
                    if var is None:
                        P.add(keys + ("record",), f"{info.model_name} ({name}) has no variable {rv!r}",
                              f"record one of its variables{_close_names(rv, info.variables)}", needle=f'"{rv}"')
                    elif var.type not in REAL_TYPES:
                        P.add(keys + ("record",), f"{name}.{rv} is {var.type}; only Real/Float64 "
                              "variables can be recorded", "remove it from record", needle=f'"{rv}"')
                    elif rv not in rec_list:
                        rec_list.append(rv)
        if info is not None:
            instances[name] = InstanceSpec(name, info, cont, period, phase, dict(params), rec_list)

    # ---- connections
    connections: list[ConnectionSpec] = []
    raw_conns = raw.get("connections", [])
    if not isinstance(raw_conns, list):
        P.add(("connections",), "connections must be a list", "use [[connections]] tables or a list of \"a.x -> b.u\"")
        raw_conns = []
    driven: dict[tuple[str, str], int] = {}
    for i, c in _expand_connections(raw_conns, instances, raw_insts, P):
        keys = ("connections", i)
        parts = _conn_parts(c)
        needle = c if isinstance(c, str) else None
        if parts is None or not all(isinstance(x, str) for x in parts):
            P.add(keys, f"cannot read connection {c!r}",
                  "write \"src.var -> dst.var\" or { from = \"src.var\", to = \"dst.var\" }", needle=needle)
            continue
        if isinstance(c, dict):
            for k in c:
                if k not in CONNECTION_KEYS:
                    P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(CONNECTION_KEYS))}")
        ovd = ovk(f"connections[{parts[1]}].delay", f"connections[{i}].delay")
        delay = frac(keys + ("delay",), c.get("delay", 0) if isinstance(c, dict) else 0, "delay", ovd)
        jitter = frac(keys + ("jitter",), c.get("jitter", 0) if isinstance(c, dict) else 0, "jitter",
                      ovk(f"connections[{parts[1]}].jitter", f"connections[{i}].jitter"))
        if delay is not None and delay < 0:
            P.add(keys + ("delay",), f"negative delay {c['delay']!r}", "use a delay >= 0 s", override=ovd)
        if jitter is not None and jitter < 0:
            P.add(keys + ("jitter",), f"negative jitter {c['jitter']!r}", "use a jitter bound >= 0 s")
        ends = []
        ok = True
        for role, ref in (("from", parts[0]), ("to", parts[1])):
            if "." not in ref:
                P.add(keys + (role,), f"{ref!r} is not INSTANCE.VARIABLE", "write e.g. plant.x", needle=ref)
                ok = False
                continue
            iname, vname = ref.split(".", 1)
            if iname not in raw_insts:
                P.add(keys + (role,), f"unknown instance {iname!r} in {ref!r}",
                      f"use one of {', '.join(raw_insts) or '(none)'}", needle=ref)
                ok = False
                continue
            inst = instances.get(iname)
            if inst is None:  # its FMU failed to load; already reported
                ok = False
                continue
            var = inst.fmu.variables.get(vname)
            if var is None:
                want = "output" if role == "from" else "input"
                cands = [v.name for v in inst.fmu.variables.values() if v.causality == want]
                P.add(keys + (role,), f"{inst.fmu.model_name} ({iname}) has no variable {vname!r}",
                      f"use one of its {want}s: {', '.join(cands[:12]) or '(none)'}", needle=ref)
                ok = False
                continue
            ends.append((iname, vname, var))
        if not ok:
            continue
        (si, sv, svar), (di, dv, dvar) = ends
        if svar.causality != "output":
            P.add(keys + ("from",), f"{si}.{sv} is not an output (causality {svar.causality})",
                  "connect from an output", needle=parts[0])
            continue
        if dvar.causality != "input":
            cands = [v.name for v in instances[di].fmu.variables.values() if v.causality == "input"]
            P.add(keys + ("to",), f"connection into {di}.{dv}, which is not an input (causality "
                  f"{dvar.causality})", f"connect into one of {di}'s inputs: {', '.join(cands[:12]) or '(none)'}",
                  needle=parts[1])
            continue
        if _type_class(svar.type) != _type_class(dvar.type):
            P.add(keys, f"type mismatch: {si}.{sv} is {svar.type} but {di}.{dv} is {dvar.type}",
                  "connect variables of the same type", needle=parts[0])
            continue
        if svar.type not in REAL_TYPES:
            P.add(keys, f"{si}.{sv} -> {di}.{dv}: only Real/Float64 connections are supported "
                  f"(got {svar.type})", "pass the value as a Real", needle=parts[0])
            continue
        if svar.unit and dvar.unit and svar.unit != dvar.unit:
            P.add(keys, f"unit mismatch: {si}.{sv} is in {svar.unit!r} but {di}.{dv} expects {dvar.unit!r}",
                  "connect variables with the same unit (or convert in an FMU)", needle=parts[0])
            continue
        if (di, dv) in driven:
            P.add(keys + ("to",), f"input {di}.{dv} is driven twice (also by connections[{driven[(di, dv)]}])",
                  "remove one of the two connections", needle=parts[1])
            continue
        driven[(di, dv)] = i
        if si == di:
            P.add(keys, f"{si} is connected to itself ({sv} -> {dv})", "connect different instances",
                  needle=parts[0])
            continue
        connections.append(ConnectionSpec(i, si, sv, di, dv, delay or Fraction(0), jitter or Fraction(0),
                                          _keystr(keys)))
        if dv in instances[di].parameters:
            P.add(("instances", di, "parameters", dv), f"{di}.{dv} is both connected and given a value",
                  "remove the value or the connection")

    # ---- stop conditions
    stop_when: list[StopCondition] = []
    raw_stop = raw.get("stop_when", [])
    if isinstance(raw_stop, dict):
        raw_stop = [raw_stop]
    if not isinstance(raw_stop, list):
        P.add(("stop_when",), "stop_when must be a list of tables", "write [[stop_when]] with expr = \"...\"")
        raw_stop = []
    known = {n: {v.name for v in i.fmu.variables.values() if v.type in REAL_TYPES}
             for n, i in instances.items()}
    for i, s in enumerate(raw_stop):
        keys = ("stop_when", i)
        if isinstance(s, str):
            s = {"expr": s}
        if not isinstance(s, dict) or "expr" not in s:
            P.add(keys, "a stop condition needs expr", "write { expr = \"plant.z > 0.05\", status = \"crashed\" }")
            continue
        for k in s:
            if k not in STOP_KEYS:
                P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(STOP_KEYS))}")
        after = frac(keys + ("after",), s.get("after", 0), "after") or Fraction(0)
        status = s.get("status", "stopped")
        if not isinstance(status, str) or not re.match(r"^[A-Za-z_][\w-]*$", status):
            P.add(keys + ("status",), f"status must be a word, got {status!r}", "write e.g. status = \"crashed\"")
            status = "stopped"
        if status in ("completed", "running", "interrupted"):
            P.add(keys + ("status",), f"status {status!r} is reserved", "use e.g. \"crashed\" or \"stopped\"")
        if not isinstance(s["expr"], str):
            P.add(keys + ("expr",), "expr must be a string", "write expr = \"plant.z > 0.05\"")
            continue
        if instances and len(instances) == len(raw_insts):
            try:
                src, refs = compile_condition(s["expr"], known)
                make_condition_function(src)
            except ValueError as e:
                P.add(keys + ("expr",), str(e), "write a comparison of INSTANCE.VARIABLE values, "
                      "e.g. \"abs(plant.phi) > 1.396\"", needle=s["expr"])
                continue
            stop_when.append(StopCondition(i, s["expr"], after, status, str(s.get("message", "")), refs, src))

    # ---- time base
    timebase = None
    if start is not None and stop is not None and not P.items:
        vals = [start, stop]
        for inst in instances.values():
            vals.append(inst.phase)
            if inst.period is not None:
                vals.append(inst.period)
        for c in connections:
            vals.extend([c.delay])
        timebase = TimeBase.for_values(vals)
        for inst in instances.values():
            inst.phase_ticks = timebase.ticks(inst.phase)
            inst.period_ticks = timebase.ticks(inst.period) if inst.period is not None else 0

    scen = Scenario(path=path, name=str(raw.get("name", path.stem if path else "scenario")),
                    description=str(raw.get("description", "")), start=start or Fraction(0),
                    stop=stop or Fraction(0), algorithm=algorithm, seed=seed, instances=instances,
                    connections=connections, stop_when=stop_when, meta=meta, raw=raw,
                    overrides=overrides, timebase=timebase)
    # ---- algebraic loops (dataflow order of discrete instances)
    if not P.items:
        try:
            scen.order = dataflow_order(scen)
        except ValueError as e:
            if algorithm == "jacobi":  # every instance reads the previous point's values: no loop
                scen.order = [n for n, i in instances.items() if not i.continuous]
            else:
                P.add(("connections",), str(e), "add a delay > 0 on one connection of the loop, make "
                      "one of its instances continuous, or use algorithm = \"jacobi\"")
    if check_backend == "python":
        for name, inst in instances.items():
            if not inst.fmu.is_pythonfmu:
                P.add(("instances", name, "fmu"), f"{inst.fmu.path.name} is not a pythonfmu FMU; the python "
                      "backend can only run pythonfmu FMUs", "use --backend fmi")
    if P.items:
        raise ScenarioError(P.items)
    return scen


def _type_class(t: str) -> str:
    if t in REAL_TYPES:
        return "Real"
    if t in ("Integer", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64", "Enumeration"):
        return "Integer"
    return t


def _check_value_type(var: Variable, v) -> str | None:
    tc = _type_class(var.type)
    if tc == "Real":
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"expected a number, got {v!r}"
    elif tc == "Integer":
        if isinstance(v, bool) or not isinstance(v, int):
            return f"expected an integer, got {v!r}"
    elif tc == "Boolean":
        if not isinstance(v, bool):
            return f"expected true or false, got {v!r}"
    elif tc == "String":
        if not isinstance(v, str):
            return f"expected a string, got {v!r}"
    else:
        return f"type {var.type} cannot be set from a scenario"
    return None


def _close_names(name: str, variables: dict) -> str:
    import difflib
    settable = [n for n, v in variables.items() if v.causality in ("parameter", "input")]
    close = difflib.get_close_matches(name, list(variables), n=3)
    if close:
        return f" (did you mean {', '.join(close)}?)"
    if settable:
        return f": {', '.join(settable[:12])}"
    return ""


def feeds_through(inst: InstanceSpec, out_var: str, in_var: str) -> bool:
    deps = inst.fmu.dependencies.get(out_var, None)
    if out_var not in inst.fmu.dependencies:
        return True
    return deps is None or in_var in deps


def dataflow_order(scen: Scenario) -> list[str]:
    """Topological order of the discrete instances over their zero-delay
    direct-feedthrough connections; raises ValueError naming a loop."""
    names = [n for n, i in scen.instances.items() if not i.continuous]
    edges: dict[str, set[str]] = {n: set() for n in names}
    # an edge src -> dst exists when a value written by src at t can be read by dst at t
    # and dst's outputs depend on that input (dst's output at t depends on src at t)
    for c in scen.connections:
        if c.src not in edges or c.dst not in edges or c.delay > 0:
            continue
        edges[c.src].add(c.dst)
    # For ordering, every zero-delay connection orders producer before consumer.
    # A cycle matters only when every consumer on it feeds the value through to the
    # output that closes the cycle; without ModelStructure information we assume it does.
    state: dict[str, int] = {}
    order: list[str] = []
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(edges[n], key=names.index):
            if state.get(m) == 1:
                loop = stack[stack.index(m):] + [m]
                if _loop_feeds_through(scen, loop):
                    raise ValueError("algebraic loop among direct-feedthrough instances: "
                                     + " -> ".join(loop))
                continue
            if state.get(m) is None:
                visit(m)
        stack.pop()
        state[n] = 2
        order.append(n)

    for n in names:
        if state.get(n) is None:
            visit(n)
    order.reverse()
    return order


def _loop_feeds_through(scen: Scenario, loop: list[str]) -> bool:
    # loop = [a, b, c, a]: check that for each consecutive (prev -> cur -> next), some
    # connection prev->cur enters an input that a connected output cur->next depends on
    for k in range(1, len(loop) - 1 + 1):
        prev, cur = loop[k - 1], loop[k]
        nxt = loop[k + 1] if k + 1 < len(loop) else loop[1]
        ins = [c.dst_var for c in scen.connections if c.src == prev and c.dst == cur and c.delay == 0]
        outs = [c.src_var for c in scen.connections if c.src == cur and c.dst == nxt and c.delay == 0]
        inst = scen.instances[cur]
        if not any(feeds_through(inst, o, i) for o in outs for i in ins):
            return False
    return True

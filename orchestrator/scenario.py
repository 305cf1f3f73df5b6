"""Loading a scenario: read the source, apply overrides, validate every item, build a Scenario.

A scenario is a TOML file (format in ``orchestrator/README.md``), an SSP archive or a dict.
Loading it reads every referenced FMU's modelDescription.xml and checks everything that
can be checked before an FMU is instantiated; all problems are collected and raised
together as a :class:`ScenarioError` whose lines each name the file, the line (where it
can be found), the key, the problem and the fix.  The checks live beside what they check:
``instances.py``, ``connections.py``, ``conditions.py`` (stop conditions) and
``algorithms/`` (the order at a point, algebraic loops); this module checks the top level and puts them together.
"""
from __future__ import annotations

import copy
import tomllib
from fractions import Fraction
from pathlib import Path

from . import algorithms
from .backends import BACKENDS
from .conditions import validate_stop_conditions
from .connections import validate_connections
from .instances import validate_instances
from .model import TOP_KEYS, Scenario
from .overrides import apply_overrides, parse_set_args
from .problems import Problems, ScenarioError
from .ssp_read import read_ssp
from .timebase import TimeBase

# the names other modules import from here (the public loading API)
__all__ = ["load_scenario", "Scenario", "ScenarioError", "parse_set_args"]


def load_scenario(source, overrides: dict | None = None, check_backend: str | None = None) -> Scenario:
    """Load and completely validate a scenario.

    ``source``: path to a TOML file or an SSP archive (``.ssp``, see ``orchestrator/ssp.py``), or a dict (already parsed; FMU paths then
    relative to the current directory unless the dict has ``_base_dir``).
    ``overrides``: {key: value}, see :func:`~orchestrator.overrides.apply_overrides`.
    Raises :class:`ScenarioError` listing every problem."""
    overrides = dict(overrides or {})
    raw, path, text, base_dir = _read_source(source)
    P = Problems(path, text, overrides)
    for key, msg in apply_overrides(raw, overrides):
        P.add((key,), msg, "check the key", override=key)
    start, stop, algorithm, seed, meta = _top_level(raw, P)
    instances, raw_insts = validate_instances(raw, base_dir, P)
    connections = validate_connections(raw, instances, raw_insts, P, base_dir)
    stop_when = validate_stop_conditions(raw, instances, raw_insts, P)
    timebase = None
    if start is not None and stop is not None and not P.items:
        timebase = _timebase(start, stop, instances, connections)
        _resolution(start, stop, instances, P)
    scen = Scenario(path=path, name=str(raw.get("name", path.stem if path else "scenario")),
                    description=str(raw.get("description", "")), start=start or Fraction(0),
                    stop=stop or Fraction(0), algorithm=algorithm, seed=seed, instances=instances,
                    connections=connections, stop_when=stop_when, meta=meta, raw=raw,
                    overrides=overrides, timebase=timebase)
    if not P.items:
        _order(scen, P)
    if check_backend is not None and check_backend in BACKENDS:
        for name, problem, fix in BACKENDS[check_backend].check(scen):
            P.add(("instances", name, "fmu"), problem, fix)
    if P.items:
        raise ScenarioError(P.items)
    return scen


def parse_toml(text: str, where: str) -> dict:
    """``tomllib.loads`` with every failure one ScenarioError line: a syntax error, nesting too deep
    for the parser (RecursionError), an integer beyond Python's digit limit (ValueError)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError([f"{where}: TOML syntax error: {e}; fix: correct the syntax"]) from None
    except RecursionError:
        raise ScenarioError([f"{where}: nested too deeply to read; fix: flatten the tables and arrays"]) from None
    except (ValueError, MemoryError) as e:
        raise ScenarioError([f"{where}: cannot read a value ({str(e)[:120] or type(e).__name__}); fix: "
                             "numbers of at most a few hundred digits"]) from None


def _read_source(source):
    """(raw dict, path or None, TOML text or None, folder for relative FMU paths)."""
    text = None
    if isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".ssp":
        source = read_ssp(source)  # an SSP archive: checked, then loaded as a scenario dict
    if isinstance(source, (str, Path)):
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError([f"{path}: cannot read the scenario file ({e.strerror}); "
                                 "fix: check the path"]) from None
        except UnicodeDecodeError as e:
            raise ScenarioError([f"{path}: not UTF-8 text (byte {e.start}: {e.object[e.start:e.start + 1]!r}); "
                                 "fix: save the scenario as UTF-8"]) from None
        raw = parse_toml(text, str(path))
        base_dir = path.resolve().parent
    elif isinstance(source, dict):
        raw = copy.deepcopy(source)
        path = Path(raw.pop("_path")) if "_path" in raw else None
        base_dir = Path(raw.pop("_base_dir", path.parent if path else Path.cwd()))
    else:
        raise TypeError("scenario must be a path or a dict")
    return raw, path, text, base_dir


def _top_level(raw: dict, P: Problems):
    """(start, stop, algorithm, seed, meta) with the top-level keys checked."""
    for k in raw:
        if k not in TOP_KEYS:
            P.add((k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(TOP_KEYS))}")
    start = P.frac(("start",), raw.get("start", 0), "start", P.override("start"))
    if "stop" not in raw:
        P.add(("stop",), "missing stop time", "add e.g. stop = 10.0")
        stop = None
    else:
        stop = P.frac(("stop",), raw["stop"], "stop", P.override("stop"))
    if start is not None and stop is not None and stop <= start:
        P.add(("stop",), f"stop ({stop}) must be after start ({start})", "increase stop",
              override=P.override("stop"))
    algorithm = raw.get("algorithm", algorithms.DEFAULT)
    if algorithm not in algorithms.REGISTRY:
        P.add(("algorithm",), f"unknown algorithm {algorithm!r}", f"use one of {', '.join(algorithms.REGISTRY)}",
              override=P.override("algorithm"))
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        P.add(("seed",), f"seed must be a non-negative integer, got {seed!r}", "write e.g. seed = 1",
              override=P.override("seed"))
        seed = 0
    meta = raw.get("meta", {})
    if not isinstance(meta, dict):
        P.add(("meta",), "meta must be a table", "write [meta] with key = value lines")
        meta = {}
    return start, stop, algorithm, seed, meta


def _resolution(start, stop, instances, P: Problems) -> None:
    """Every period long enough that the float time handed to the FMU advances at ``stop``
    (``t + h > t``): a shorter one would step for ever at the same time."""
    end = float(max(abs(start), abs(stop)))
    for name, inst in instances.items():
        if inst.period is not None and end + float(inst.period) == end:
            P.add(("instances", name, "rate"), f"period {float(inst.period)!r} s is below the resolution of "
                  f"the time at stop ({end!r} s as a float)", "give a lower rate",
                  override=P.override(f"{name}.rate", f"{name}.period"))


def _timebase(start, stop, instances, connections) -> TimeBase:
    """One integer tick base for every time of the scenario; sets each instance's ticks."""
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
    return timebase


def _order(scen: Scenario, P: Problems) -> None:
    """The order of the discrete instances at a point, from the scenario's algorithm."""
    alg = algorithms.get(scen.algorithm)
    try:
        scen.order = alg.order(scen)
    except ValueError as e:
        P.add(("connections",), str(e), alg.loop_fix)

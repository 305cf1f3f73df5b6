"""``--set`` overrides: parsing ``KEY=VALUE`` and applying them to a scenario dictionary."""
from __future__ import annotations

import re
import tomllib

from .connections import conn_parts
from .model import INSTANCE_KEYS, TOP_KEYS
from .problems import ScenarioError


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
        try:
            out[k.strip()] = parse_override_value(v.strip())
        except (ValueError, RecursionError, MemoryError) as e:   # tomllib: a 5000-digit integer, deep nesting
            raise ScenarioError([f"--set {k.strip()}: cannot read the value ({str(e)[:120] or type(e).__name__}); "
                                 "fix: a number of at most a few hundred digits, or a flat value"]) from None
    return out


_CONN_RX = re.compile(r"^connections\[(?P<sel>[^\]]+)\]\.(?P<key>\w+)$")


def apply_overrides(raw: dict, overrides: dict) -> list[tuple[str, str]]:
    """Apply overrides in place; return [(key, problem)] for keys that cannot be applied.

    Keys: ``seed``, ``start``, ``stop``, ``algorithm``, ``name`` (top level);
    ``INST.fmu|rate|period|phase|continuous|record`` (instance settings);
    ``INST.PARAM`` or ``INST.parameters.PARAM`` (a parameter / start value);
    ``connections[TARGET].KEY`` (``delay``, ``jitter`` or a link-model key: ``loss``,
    ``order``, ``preset``, ...; validated by connections.py) with TARGET the connection's target
    ``inst.var`` (each input is driven once, so this is unique) or its index;
    ``meta.KEY`` (free-form metadata).
    """
    bad = []
    for key, value in overrides.items():
        m = _CONN_RX.match(key)
        problem = _connection_override(raw, m, value) if m else _key_override(raw, key, value)
        if problem:
            bad.append((key, problem))
    return bad


def _connection_override(raw: dict, m: re.Match, value) -> str | None:
    """``connections[TARGET].KEY = value``; the problem, or None when applied."""
    sel, sub = m.group("sel").strip().strip("\"'"), m.group("key")
    conns = raw.get("connections", [])
    idx = None
    if sel.isdigit():
        idx = int(sel)
        if idx >= len(conns):
            idx = None
    else:
        for i, c in enumerate(conns):
            parts = conn_parts(c)
            if parts and (parts[1] == sel or f"{parts[0]}->{parts[1]}" == sel.replace(" ", "")):
                idx = i
                break
    if idx is None:
        return f"no connection with target or index {sel!r}"
    c = conns[idx]
    if isinstance(c, str):
        parts = conn_parts(c)
        c = conns[idx] = {"from": parts[0], "to": parts[1]}
    c[sub] = value
    return None


def _key_override(raw: dict, key: str, value) -> str | None:
    """A top-level, ``meta.`` or instance key; the problem, or None when applied."""
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in TOP_KEYS - {"instances", "connections", "stop_when", "meta"}:
        raw[parts[0]] = value
        return None
    if parts[0] == "meta" and len(parts) >= 2:
        d = raw.setdefault("meta", {})
        for p in parts[1:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
        return None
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
        return None
    if len(parts) >= 2:
        return f"unknown instance {parts[0]!r} (instances: {', '.join(insts) or 'none'})"
    return "unknown key (use INST.PARAM, INST.rate, connections[TARGET].delay, seed, stop, ...)"

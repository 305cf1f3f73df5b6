"""Names of FMU variable types, and checking a scenario value against a variable's type."""
from __future__ import annotations

import difflib

from .model import REAL_TYPES, Variable


def type_class(t: str) -> str:
    if t in REAL_TYPES:
        return "Real"
    if t in ("Integer", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64", "Enumeration"):
        return "Integer"
    return t


def check_value_type(var: Variable, v) -> str | None:
    tc = type_class(var.type)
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


def close_names(name: str, variables: dict) -> str:
    settable = [n for n, v in variables.items() if v.causality in ("parameter", "input")]
    close = difflib.get_close_matches(name, list(variables), n=3)
    if close:
        return f" (did you mean {', '.join(close)}?)"
    if settable:
        return f": {', '.join(settable[:12])}"
    return ""


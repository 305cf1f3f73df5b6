"""Names of FMU variable types, and checking a scenario value against a variable's type."""
from __future__ import annotations

import difflib

from .model import REAL_TYPES, Variable


class Text(str):
    """A String value in an instance's output values: a str that a sum of the values ignores
    (``0 + Text("a") == 0``), so the loop's non-finite check (``sum(vals)``) needs no per-type
    branch; the CSV writes it quoted (``results``)."""

    __slots__ = ()

    def __radd__(self, other):
        return other


def type_class(t: str) -> str:
    if t in REAL_TYPES:
        return "Real"
    if t in ("Integer", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64", "Enumeration"):
        return "Integer"
    return t


INT_RANGES = {"Integer": (-2 ** 31, 2 ** 31 - 1), "Int32": (-2 ** 31, 2 ** 31 - 1),
              "Int8": (-2 ** 7, 2 ** 7 - 1), "Int16": (-2 ** 15, 2 ** 15 - 1), "Int64": (-2 ** 63, 2 ** 63 - 1),
              "UInt8": (0, 2 ** 8 - 1), "UInt16": (0, 2 ** 16 - 1), "UInt32": (0, 2 ** 32 - 1),
              "UInt64": (0, 2 ** 64 - 1), "Enumeration": (-2 ** 63, 2 ** 63 - 1)}


def coerce_value(var: Variable, v):
    """A scenario value as the variable's type: ``(value, None)`` or ``(None, problem)``.

    Real: any number (Booleans are not numbers here).  Integer types and Enumeration: an
    int, or a float holding an integer (``seed = 1.0`` is 1: sweeps and tunings often give
    floats), in the type's range; an Enumeration also takes an item's name (``"spiral"``)
    and must be one of its declared items.  Boolean: true / false, or 0 / 1 (also 0.0 / 1.0).
    String: a string."""
    tc = type_class(var.type)
    if tc == "Real":
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return None, f"expected a number, got {v!r}"
        return float(v), None
    if tc == "Integer":
        items = var.items or {}
        if isinstance(v, str) and var.type == "Enumeration":
            if v in items:
                return items[v], None
            return None, f"{v!r} is not an item of its enumeration" + _items_text(items)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and not v.is_integer()):
            return None, f"expected an integer, got {v!r}" + (_items_text(items) if items else "")
        n = int(v)
        lo, hi = INT_RANGES.get(var.type, (-2 ** 63, 2 ** 64 - 1))
        if not lo <= n <= hi:
            return None, f"{v!r} is outside the {var.type} range [{lo}, {hi}]"
        if items and n not in items.values():
            return None, f"{v!r} is not an item of its enumeration" + _items_text(items)
        return n, None
    if tc == "Boolean":
        if isinstance(v, bool):
            return v, None
        if isinstance(v, (int, float)) and v in (0, 1):
            return bool(v), None
        return None, f"expected true or false (or 1 / 0), got {v!r}"
    if tc == "String":
        if not isinstance(v, str):
            return None, f"expected a string, got {v!r}"
        return v, None
    return None, f"type {var.type} cannot be set from a scenario"


def _items_text(items: dict) -> str:
    return " (items: " + ", ".join(f"{k} = {n}" for k, n in items.items()) + ")" if items else ""


def check_value_type(var: Variable, v) -> str | None:
    """The problem with setting ``var`` to the scenario value ``v``, or None (:func:`coerce_value`;
    an FMI 3.0 array: every element)."""
    if var.shape:
        return _check_array(var, v)
    return coerce_value(var, v)[1]


def flat_array_value(var: Variable, v) -> list:
    """A whole-array value (a flat list of every element in row-major order, or nested lists
    of the array's shape) as the flat list; ValueError if it does not fit the shape."""
    def flat(x, shape):
        if not shape:
            if isinstance(x, list):
                raise ValueError("too many nesting levels")
            return [x]
        if not isinstance(x, list) or len(x) != shape[0]:
            raise ValueError(f"expected {shape[0]} values at this level")
        return [e for y in x for e in flat(y, shape[1:])]

    n = 1
    for d in var.shape:
        n *= d
    if isinstance(v, list) and len(v) == n and not any(isinstance(x, list) for x in v):
        return list(v)
    return flat(v, var.shape)


def _check_array(var: Variable, v) -> str | None:
    shape = "x".join(map(str, var.shape))
    try:
        values = flat_array_value(var, v)
    except ValueError:
        return (f"expected an array of {shape} values (a flat list in row-major order, or nested "
                f"lists), got {v!r}")
    elem = Variable(var.name, var.vr, var.type, var.causality, var.variability, None, None, None)
    for x in values:
        err = check_value_type(elem, x)
        if err:
            return f"an element: {err}"
    return None


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """``y[1]``, ``y[2]``, ... / ``A[1,1]``, ``A[1,2]``, ...: 1-based indices in row-major order
    (the order FMI 3.0 serializes an array's values in)."""
    import itertools

    return [f"{name}[{','.join(str(i + 1) for i in idx)}]"
            for idx in itertools.product(*(range(d) for d in shape))]


def close_names(name: str, variables: dict) -> str:
    settable = [n for n, v in variables.items() if v.causality in ("parameter", "input")]
    close = difflib.get_close_matches(name, list(variables), n=3)
    if close:
        return f" (did you mean {', '.join(close)}?)"
    if settable:
        return f": {', '.join(settable[:12])}"
    return ""


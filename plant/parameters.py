"""Variable tables of the models and their FMU adapters, and the parameter checks.

One shape for every table in plant/, controllers/ and fmus/ (parameters, inputs, outputs,
gains, beliefs): a tuple of :class:`Var` rows ``(name, unit, description, start)``, the
same rows the FMU adapters declare.  Models merge user values over the defaults
(:func:`merged`) and check them with the helpers below, raising ValueError that names the
parameter and its value (the FMU base logs it as an FMU error).
"""
from __future__ import annotations

import math
from typing import NamedTuple


class Var(NamedTuple):
    """One variable of a model or an FMU.

    Read the fields by name (``v.name``, ``v.start``): more fields with defaults may be added
    (e.g. variability) without touching the tables or their readers.
    """

    name: str
    unit: str            # "1": dimensionless; otherwise a unit of quadfmu.model_description.BASE_UNITS
    description: str
    start: float = 0.0   # start value (parameters: the default; its Python type gives the FMI type)


def fmi_type(start) -> str:
    """The FMI type of a table row, from its start value's Python type (one rule for every
    table and both FMU flavours): bool -> Boolean, int -> Integer (switches, seeds, codes),
    float -> Real."""
    if isinstance(start, bool):
        return "Boolean"
    if isinstance(start, int):
        return "Integer"
    if isinstance(start, float):
        return "Real"
    raise TypeError(f"start value {start!r}: use a float (Real), an int (Integer) or a bool (Boolean)")


def table(*rows) -> tuple[Var, ...]:
    """A variable table from rows: :class:`Var` or plain ``(name, unit, description[, start])``."""
    return tuple(r if isinstance(r, Var) else Var(*r) for r in rows)


def merged(table, params: dict | None, what: str) -> dict[str, float]:
    """Defaults of ``table`` overridden by ``params`` (floats); unknown names raise."""
    p = {v.name: v.start for v in table}
    if params:
        unknown = set(params) - set(p)
        if unknown:
            raise ValueError(f"unknown {what} parameter(s): {sorted(unknown)}")
        p.update({k: float(v) for k, v in params.items()})
    return p


def integer(p: dict, name: str, lo: int, hi: int) -> int:
    """An integer-valued Real parameter in [lo, hi]."""
    v = p[name]
    if not (math.isfinite(v) and v == int(v) and lo <= v <= hi):
        raise ValueError(f"{name} = {v!r}: must be an integer in [{lo}, {hi}]")
    return int(v)


def checked(p: dict, name: str, positive: bool = False, nonneg: bool = False) -> float:
    """A finite parameter, optionally > 0 or >= 0."""
    v = p[name]
    if not math.isfinite(v) or (positive and v <= 0.0) or (nonneg and v < 0.0):
        need = "> 0" if positive else (">= 0" if nonneg else "finite")
        raise ValueError(f"{name} = {v!r}: must be {need}")
    return float(v)


def finite_inputs(names, values, t: float) -> None:
    """Raise ValueError naming the first non-finite input (the sensor's and the controllers'
    message: ``input NAME = VALUE at t = T s is not finite``).  One sum checks all values
    at once: a NaN or infinity (or an overflowing sum, then none is) makes it non-finite."""
    tot = sum(values)
    if tot - tot != 0.0:
        for name, v in zip(names, values):
            if not math.isfinite(v):
                raise ValueError(f"input {name} = {v!r} at t = {t!r} s is not finite")

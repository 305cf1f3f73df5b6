"""Variable tables of the models and their FMU adapters, and the parameter checks.

One shape for every table in plant/, controllers/ and fmus/ (parameters, inputs, outputs,
gains, beliefs): a tuple of :class:`Var` rows ``(name, unit, description, start)``, the
same rows the FMU adapters declare.  Models merge user values over the defaults
(:func:`merged`) and check them with the helpers below, raising ValueError that names the
parameter and its value (the FMU base logs it as an FMU error).
"""
from __future__ import annotations

import enum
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
    min: float | None = None   # the range the model accepts (parameters) or its values lie in
    max: float | None = None   # (outputs), inclusive; None: unbounded (FMI min / max)
    initial: str | None = None   # outputs: "calculated" when the value after initialisation is
    #                              computed (from parameters or inputs); None: "exact", it is start
    display_unit: str | None = None   # None: the unit's default (quadfmu.model_description.DISPLAY_UNITS)

    def with_start(self, value) -> "Var":
        """This row with another start value of the row's own type (a default read from a data
        file, e.g. the vehicle's ``ground_contact = 1.0``, keeps the table's Boolean)."""
        v = typed(self.start, value, self.name)
        return self._replace(start=type(self.start)(v) if isinstance(self.start, Codes) else v)


class Codes(enum.IntEnum):
    """Base of a closed set of codes (an FMI Enumeration with a TypeDefinition): a table row
    whose start is a member is an Enumeration variable of that type.  The class name is the
    type's name, the members its items (name = value), the class docstring the type's
    description."""


def fmi_type(start) -> str:
    """The FMI type of a table row, from its start value's Python type (one rule for every
    table and both FMU flavours): bool -> Boolean (switches), a :class:`Codes` member ->
    Enumeration (codes and modes of a closed set), int -> Integer (seeds, counts),
    float -> Real."""
    if isinstance(start, bool):
        return "Boolean"
    if isinstance(start, Codes):
        return "Enumeration"
    if isinstance(start, int):
        return "Integer"
    if isinstance(start, float):
        return "Real"
    raise TypeError(f"start value {start!r}: use a float (Real), an int (Integer), a bool (Boolean) "
                    "or a modelkit.schema.Codes member (Enumeration)")


INT32 = (-2 ** 31, 2 ** 31 - 1)   # FMI 2.0 Integer (and FMI 3.0 Int32) range


def typed(start, value, name: str):
    """``value`` as the type of the row whose start is ``start`` (``merged``, ``Var.with_start``):
    Real: any number; Integer and Enumeration: an int or an integral float (1.0 -> 1; an
    Enumeration's range is the model's check, as for an FMU's setInteger), an Enumeration also
    an item's name (a gains file's ``allocation = "prioritised"``); Boolean: true/false or 0/1.
    Anything else raises ValueError naming the parameter."""
    kind = fmi_type(start)
    if kind == "Enumeration" and isinstance(value, str):
        items = type(start).__members__
        if value not in items:
            raise ValueError(f"{name} = {value!r}: not an item of {type(start).__name__} "
                             f"({', '.join(f'{k} = {int(m)}' for k, m in items.items())})")
        return int(items[value])
    if kind == "Real":
        return float(value)
    if kind == "Boolean":
        if isinstance(value, (bool, int, float)) and value in (0, 1):
            return bool(value)
        raise ValueError(f"{name} = {value!r}: must be true or false (1 or 0)")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value != int(value) or not INT32[0] <= value <= INT32[1]:
        raise ValueError(f"{name} = {value!r}: must be an integer in [{INT32[0]}, {INT32[1]}]")
    return int(value)


def bounded(rows, ranges: dict) -> tuple[Var, ...]:
    """``rows`` with ``min`` / ``max`` from ``ranges`` (name -> (min, max), None: unbounded);
    a name that is not a row raises (a range never silently misses its variable)."""
    rows = table(*rows)
    unknown = set(ranges) - {r.name for r in rows}
    if unknown:
        raise ValueError(f"bounded: no row named {sorted(unknown)}")
    return tuple(r._replace(min=ranges[r.name][0], max=ranges[r.name][1]) if r.name in ranges else r
                 for r in rows)


def calculated(rows, names=None) -> tuple[Var, ...]:
    """``rows`` (outputs) marked ``initial="calculated"``: their value after initialisation is
    computed from parameters or inputs, so they declare no start (``names``: only those rows)."""
    rows = table(*rows)
    if names is not None:
        unknown = set(names) - {r.name for r in rows}
        if unknown:
            raise ValueError(f"calculated: no row named {sorted(unknown)}")
    return tuple(r._replace(initial="calculated") if names is None or r.name in names else r for r in rows)


def table(*rows) -> tuple[Var, ...]:
    """A variable table from rows: :class:`Var` or plain ``(name, unit, description[, start])``."""
    return tuple(r if isinstance(r, Var) else Var(*r) for r in rows)


def merged(table, params: dict | None, what: str) -> dict[str, float]:
    """Defaults of ``table`` overridden by ``params``, each as its row's type (:func:`typed`:
    floats for Real rows, ints for Integer and Enumeration rows, bools for Boolean rows);
    unknown names raise."""
    p = {v.name: v.start for v in table}
    if params:
        unknown = set(params) - set(p)
        if unknown:
            raise ValueError(f"unknown {what} parameter(s): {sorted(unknown)}")
        p.update({k: typed(p[k], v, k) for k, v in params.items()})
    return p


def integer(p: dict, name: str, lo: int, hi: int) -> int:
    """An integer-valued parameter (Integer, Enumeration, or a Real holding an integer) in
    [lo, hi]."""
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

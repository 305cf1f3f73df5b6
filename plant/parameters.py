"""Parameter tables of the component models (sensor, faults, trajectories).

A table is a tuple of ``(name, unit, description, default)`` rows, the same
rows the FMU adapters declare.  Models merge user values over the defaults
and check them with the helpers below, raising ValueError that names the
parameter and its value (the FMU base logs it as an FMU error).
"""
from __future__ import annotations

import math


def merged(table, params: dict | None, what: str) -> dict[str, float]:
    """Defaults of ``table`` overridden by ``params`` (floats); unknown names raise."""
    p = {name: default for name, _, _, default in table}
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

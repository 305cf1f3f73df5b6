"""Exact rational time.

Every time quantity read from a scenario (start, stop, rates, periods, phases,
delays, jitter bounds) is turned into a :class:`fractions.Fraction` from its
*decimal text* (``0.007`` is 7/1000, not the nearest binary float), then once
into an integer number of ticks of a common time base: ``ticks_per_second`` is
the least common multiple of all denominators (150, 200 and 250 Hz give 3000
ticks per second, i.e. a tick of 1/3000 s).  The scheduler works on integer
ticks only; the float handed to an FMU is the exact time rounded once,
``ticks / ticks_per_second`` (Python's int/int true division is correctly
rounded, so this equals ``float(Fraction(ticks, ticks_per_second))``).
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import Iterable


class TimeError(ValueError):
    pass


# the magnitudes a time (s) or rate (Hz) may have: beyond them the float times handed to the
# FMUs stop advancing (1e300 Hz: h = 1e-300 s, t + h == t) or overflow ("1e400": inf)
MAX_MAGNITUDE = Fraction(10) ** 15
MIN_MAGNITUDE = Fraction(1, 10 ** 12)


def to_fraction(value, what: str = "value") -> Fraction:
    """Exact rational from a TOML value: int, float (via its shortest repr,
    which is the decimal text that was written), or a string such as
    ``"1/150"``, ``"0.004"`` or ``"7e-3"``; zero or of a magnitude within
    [MIN_MAGNITUDE, MAX_MAGNITUDE] (1e-12 to 1e15)."""
    x = _to_fraction(value, what)
    if x and not MIN_MAGNITUDE <= abs(x) <= MAX_MAGNITUDE:
        raise TimeError(f"{what}: {value!r} is outside the usable range (0, or 1e-12 to 1e15 in magnitude)")
    return x


def _to_fraction(value, what: str) -> Fraction:
    if isinstance(value, bool):
        raise TimeError(f"{what}: expected a number, got a boolean")
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise TimeError(f"{what}: {value!r} is not finite")
        return Fraction(repr(value))
    if isinstance(value, str):
        if len(value) > 100:
            raise TimeError(f"{what}: a number of {len(value)} characters (write e.g. 150, 0.004 or \"1/150\")")
        try:
            return Fraction(value.strip())
        except (ValueError, ZeroDivisionError, OverflowError):
            raise TimeError(f"{what}: cannot read {value!r} as a number "
                            "(write e.g. 150, 0.004 or \"1/150\")") from None
    raise TimeError(f"{what}: expected a number, got {type(value).__name__}")


def lcm_denominators(values: Iterable[Fraction]) -> int:
    base = 1
    for v in values:
        base = math.lcm(base, v.denominator)
    return base


class TimeBase:
    """Integer ticks of 1/ticks_per_second seconds."""

    __slots__ = ("ticks_per_second",)

    def __init__(self, ticks_per_second: int):
        if ticks_per_second <= 0:
            raise TimeError("ticks_per_second must be positive")
        self.ticks_per_second = int(ticks_per_second)

    @classmethod
    def for_values(cls, values: Iterable[Fraction]) -> "TimeBase":
        return cls(lcm_denominators(values))

    def ticks(self, seconds: Fraction) -> int:
        """Exact conversion; raises if ``seconds`` is not on the base."""
        n = seconds * self.ticks_per_second
        if n.denominator != 1:
            raise TimeError(f"{seconds} s is not a multiple of 1/{self.ticks_per_second} s")
        return int(n)

    def __repr__(self) -> str:
        return f"TimeBase(1/{self.ticks_per_second} s)"

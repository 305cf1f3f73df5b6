"""Reproducible Gaussian noise: one specified algorithm, the same bits in Python and in C.

The sensors' noise must be the same numbers in the Python models and in their C twins
(plant/sensors.c), bit for bit, so it cannot come from numpy's generators (their normal
transform, a ziggurat with tables, is not something a twin should copy).  The algorithm:

* generator: **splitmix64** (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number
  generators", OOPSLA 2014; the generator of Java's SplittableRandom; reference code
  https://prng.di.unimi.it/splitmix64.c): a Weyl sequence x_k = x_0 + k G modulo 2^64,
  G = 0x9E3779B97F4A7C15, and the output of step k (k = 1, 2, ...) is mix(x_k) with
  mix(z) = z1 ^ (z1 >> 31), z1 = (z0 ^ (z0 >> 27)) * 0x94D049BB133111EB,
  z0 = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9 (products modulo 2^64).  Period 2^64; it passes
  BigCrush.  Output k depends on k alone (a counter-based generator), so a block of outputs
  is a handful of exact numpy integer operations (:meth:`NormalStream._fill`) and the C twin
  computes them one at a time;
* seeding: x_0 = mix(seed + G) (the first splitmix64 output from state seed), so that nearby
  seeds start at unrelated points of the sequence;
* uniforms from the top 53 bits of an output x: u1 = ((x >> 11) + 1) 2^-53 in (0, 1] (the
  logarithm's argument), u2 = (x >> 11) 2^-53 in [0, 1) (exact in double);
* normals: **Box-Muller**, two per pair of outputs (u1 from the odd, u2 from the even one):
  r = sqrt(-2 log u1), a = (2 pi) u2, n0 = r cos a, n1 = r sin a, with the C library's log,
  sqrt, cos and sin (which Python's math calls; numpy's ufuncs may not, so they are not used
  for these), so the C twin gets the same bits.  No rejection: one output per normal.

:func:`splitmix64` is the definition in plain ints (the tests check the blocks against it).
"""
from __future__ import annotations

import math

import numpy as np

M64 = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
MIX1, MIX2 = 0xBF58476D1CE4E5B9, 0x94D049BB133111EB
TWO_PI = 2.0 * math.pi
TO_UNIT = 2.0 ** -53


def mix64(z: int) -> int:
    """splitmix64's output function (a bijection of [0, 2^64))."""
    z = ((z ^ (z >> 30)) * MIX1) & M64
    z = ((z ^ (z >> 27)) * MIX2) & M64
    return z ^ (z >> 31)


def splitmix64(x: int) -> tuple[int, int]:
    """One splitmix64 step from state x: (next state, output)."""
    x = (x + GAMMA) & M64
    return x, mix64(x)


def box_muller(a: int, b: int) -> tuple[float, float]:
    """Two standard normals from two 64-bit outputs (module docstring)."""
    r = math.sqrt(-2.0 * math.log(((a >> 11) + 1) * TO_UNIT))
    ang = TWO_PI * ((b >> 11) * TO_UNIT)
    return r * math.cos(ang), r * math.sin(ang)


class NormalStream:
    """Rows of ``width`` standard normals (width even) from splitmix64 seeded with ``seed``
    (0 <= seed < 2^64); row j holds outputs j width + 1 ... (j + 1) width.  Generated
    ``block`` rows at a time (the same stream as row by row); the state is plain ints and a
    list of float rows."""

    def __init__(self, seed: int, width: int, block: int = 1024):
        if not (isinstance(seed, int) and 0 <= seed <= M64):
            raise ValueError(f"seed = {seed!r}: must be an integer in [0, 2^64)")
        if width <= 0 or width % 2:
            raise ValueError(f"width = {width!r}: must be even and > 0")
        self.width, self.block = width, block
        self.x0 = splitmix64(seed)[1]
        self.used = 0            # outputs consumed by the blocks generated so far
        self._rows: list = []
        self._i = block

    def row(self) -> list[float]:
        """The next row of normals (a list the caller must not modify)."""
        i = self._i
        if i == self.block:
            self._fill()
            i = 0
        self._i = i + 1
        return self._rows[i]

    def _fill(self) -> None:
        n = self.block * self.width
        k = np.arange(self.used + 1, self.used + 1 + n, dtype=np.uint64)
        z = k * np.uint64(GAMMA) + np.uint64(self.x0)          # x_k, modulo 2^64
        z = (z ^ (z >> np.uint64(30))) * np.uint64(MIX1)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(MIX2)
        top = (z ^ (z >> np.uint64(31))) >> np.uint64(11)
        u1 = ((top[0::2] + np.uint64(1)).astype(np.float64) * TO_UNIT).tolist()
        u2 = (top[1::2].astype(np.float64) * TO_UNIT).tolist()
        log, sqrt, cos, sin, two_pi = math.log, math.sqrt, math.cos, math.sin, TWO_PI
        flat = []
        put = flat.append
        for a, b in zip(u1, u2):   # box_muller(), inlined
            r = sqrt(-2.0 * log(a))
            ang = two_pi * b
            put(r * cos(ang))
            put(r * sin(ang))
        w = self.width
        self._rows = [flat[j:j + w] for j in range(0, n, w)]
        self.used += n

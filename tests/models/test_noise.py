"""plant/noise.py: the specified noise generator both sensor twins are to use (splitmix64 +
Box-Muller, see its docstring): the reference code's published outputs, blocks equal to the
plain-int definition, N(0, 1) moments and tails."""
from __future__ import annotations

import math

import numpy as np

from plant.noise import NormalStream, box_muller, mix64, splitmix64

Z = 4.5        # confidence bound in standard errors
WIDTH = 16


def test_noise_stream_is_the_specified_algorithm():
    x, outs = 0, []
    for _ in range(3):
        x, o = splitmix64(x)
        outs.append(o)
    assert outs == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    assert splitmix64(7)[1] == mix64(7 + 0x9E3779B97F4A7C15)
    x = splitmix64(7)[1]            # x_0
    outs = []
    for _ in range(5 * WIDTH):
        x, o = splitmix64(x)
        outs.append(o)
    ref = [v for i in range(0, len(outs), 2) for v in box_muller(outs[i], outs[i + 1])]
    for block in (1, 2, 3, 1024):
        g = NormalStream(7, WIDTH, block)
        assert [v for _ in range(5) for v in g.row()] == ref


def test_noise_stream_is_standard_normal():
    g = NormalStream(123, WIDTH)
    x = np.array([g.row() for _ in range(12500)]).ravel()
    n = len(x)
    assert abs(x.mean()) < Z / math.sqrt(n)
    assert abs(x.var() - 1.0) < Z * math.sqrt(2.0 / n)
    assert abs(np.mean(x ** 3)) < Z * math.sqrt(15.0 / n)
    assert abs(np.mean(x ** 4) - 3.0) < Z * math.sqrt(96.0 / n)
    for k, p in ((1.0, 0.3173105), (2.0, 0.0455003), (3.0, 0.0026998)):
        frac = np.mean(np.abs(x) > k)
        assert abs(frac - p) < Z * math.sqrt(p * (1 - p) / n), (k, frac)

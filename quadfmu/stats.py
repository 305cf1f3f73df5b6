"""Student's t quantile without scipy (the 95 % intervals of the reproduction).

For an integer number of degrees of freedom ``nu`` the t distribution's two-sided probability
``A(t | nu) = P(|T| <= t)`` is a finite sum (Abramowitz and Stegun 26.7.3 and 26.7.4, with
``theta = atan(t / sqrt(nu))``); :func:`t_quantile` solves ``A(t | nu) = 2 p - 1`` by Newton's
method from the normal quantile, with the density ``dA/dt = 2 f(t)``.  It agrees with
``scipy.stats.t.ppf`` to about 1e-12 relative (tests/quadfmu/test_packaging_extras.py, where scipy is
installed).
"""
from __future__ import annotations

import math


def _two_sided(t: float, nu: int) -> float:
    """A(t | nu) = P(|T| <= t), t >= 0 (A&S 26.7.3: nu odd, 26.7.4: nu even)."""
    theta = math.atan(t / math.sqrt(nu))
    c2, s = math.cos(theta) ** 2, math.sin(theta)
    if nu % 2:
        if nu == 1:
            return 2.0 * theta / math.pi
        term, total = math.cos(theta), math.cos(theta)    # cos, (2/3) cos^3, (2*4)/(3*5) cos^5 ...
        for k in range(1, (nu - 1) // 2):
            term *= c2 * (2 * k) / (2 * k + 1)
            total += term
        return 2.0 / math.pi * (theta + s * total)
    term, total = 1.0, 1.0                                 # 1, (1/2) cos^2, (1*3)/(2*4) cos^4 ...
    for k in range(1, nu // 2):
        term *= c2 * (2 * k - 1) / (2 * k)
        total += term
    return s * total


def _density(t: float, nu: int) -> float:
    logc = math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2) - 0.5 * math.log(nu * math.pi)
    return math.exp(logc - (nu + 1) / 2 * math.log1p(t * t / nu))


def t_quantile(p: float, nu: int) -> float:
    """The ``p`` quantile of Student's t with ``nu`` (an integer >= 1) degrees of freedom,
    0 < p < 1: ``scipy.stats.t.ppf(p, nu)``."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), not {p}")
    if int(nu) != nu or nu < 1:
        raise ValueError(f"nu must be an integer >= 1, not {nu}")
    nu = int(nu)
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -t_quantile(1.0 - p, nu)
    target = 2.0 * p - 1.0
    if nu == 1:
        return math.tan(math.pi * (p - 0.5))
    if nu == 2:
        return target / math.sqrt(2.0 * p * (1.0 - p))
    t = _normal_quantile(p)
    for _ in range(100):
        step = (_two_sided(t, nu) - target) / (2.0 * _density(t, nu))
        t_new = t - step
        if t_new <= 0.0:           # the normal guess is below t's quantile: never overshoot to <= 0
            t_new = t / 2.0
        if abs(t_new - t) <= 1e-15 * t_new:
            return t_new
        t = t_new
    return t


def _normal_quantile(p: float) -> float:
    """The standard normal quantile (bisection on erfc: only Newton's starting point)."""
    lo, hi = 0.0, 40.0
    for _ in range(80):
        mid = (lo + hi) / 2
        if 0.5 * math.erfc(-mid / math.sqrt(2)) < p:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2

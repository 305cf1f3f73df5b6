"""Bounded adaptation: the smooth projection operator, shared by MRAC (33) and ASMC (41)-(42).

The paper points to the projection operator for adaptive laws ([14, p. 332], [83, Def. B.3]:
Lavretsky and Wise, "Robust and Adaptive Control", Definition B.3).  For a convex
function f, Proj(theta, y) = y - f(theta) grad f (grad f^T y) / |grad f|^2 if f(theta) > 0 and
y^T grad f > 0, else y.  Here f is the function of a ball of centre c and radius r,

    f(theta) = ((1 + eps) |theta - c|^2 - r^2) / (eps r^2),

so that Omega_0 = {f <= 0} is the ball of radius r / sqrt(1 + eps) (the law is untouched there)
and Omega_1 = {f <= 1} the ball of radius r (the parameter never leaves it; in between the
outward part of y is scaled by 1 - f, which makes Proj continuous in theta).  Properties (tested
in tests/models/test_adaptation.py):

1. theta(t0) in Omega_1  =>  theta(t) in Omega_1 for every t (for the ODE theta' = Proj(theta, y));
2. Proj(theta, y) = y where f(theta) <= 0;
3. (theta - theta*)^T (Proj(theta, y) - y) <= 0 for every theta* in Omega_0: the term the
   Lyapunov argument of (33) and (41)-(42) needs, so the stability proofs still hold if the
   ideal parameters lie in Omega_0.

The adaptive laws use the scalar case (an interval [lo, hi], the ball of centre (lo + hi)/2
and radius (hi - lo)/2 in one dimension): each adapted entry gets its own interval, derived
from physical bounds stated as controller parameters (see controllers/README.md), so the
parameter vector stays in a box, a closed convex set.  A scalar gain Gamma > 0 commutes with
the scalar operator, Gamma Proj(theta, y) = Proj(theta, Gamma y), so the Gamma-weighted
Lyapunov function of the laws is unchanged.

Discrete time: the laws are integrated by one RK4 step per controller step (:func:`rk4_proj`);
the ODE keeps theta in Omega_1, but a finite step can overshoot the boundary by O(dt^2), so the
result is clipped back into [lo, hi] (the exact projection onto the interval, a no-op inside).
"""
from __future__ import annotations

import math

# default width of the boundary layer: Omega_0 has radius r / sqrt(1 + eps)
DEFAULT_EPS = 0.1


def check_bound_parameters(p: dict, factors: tuple, bounds: tuple, init_name: str) -> None:
    """ValueError naming the first bad bound parameter of a law with projection (the switch
    ``projection``): with it on, each of ``factors`` (the belief's interval is [belief/f, belief f])
    must be > 1, each of ``bounds`` and ``proj_eps`` > 0, and ``init_name`` (the initialisation
    from the beliefs) on, since a zero start lies outside the intervals."""
    if not p["projection"]:
        return
    for name in factors:
        if not p[name] > 1.0:
            raise ValueError(f"{name} = {p[name]!r}: must be > 1 (the estimate's interval is "
                             f"[belief/{name}, belief*{name}])")
    for name in ("proj_eps",) + bounds:
        if not p[name] > 0.0:
            raise ValueError(f"{name} = {p[name]!r}: must be > 0 (bound of the projection)")
    if not p[init_name]:
        raise ValueError(f"{init_name} = false with projection = true: the zero initial parameters lie outside the "
                         f"projection's intervals; set {init_name} = true or projection = false")


def ball_f(theta, center, radius: float, eps: float) -> float:
    """f of the ball |theta - center| <= radius (vectors as sequences): <= 0 inside Omega_0, 1 on
    the boundary of Omega_1."""
    d2 = sum((a - c) * (a - c) for a, c in zip(theta, center))
    r2 = radius * radius
    return ((1.0 + eps) * d2 - r2) / (eps * r2)


def proj(theta, y, center, radius: float, eps: float = DEFAULT_EPS) -> list:
    """Lavretsky and Wise's Proj(theta, y) for the ball |theta - center| <= radius (Def. B.3)."""
    f = ball_f(theta, center, radius, eps)
    if f <= 0.0:
        return list(y)
    grad = [2.0 * (1.0 + eps) * (a - c) / (eps * radius * radius) for a, c in zip(theta, center)]
    gy = sum(g * v for g, v in zip(grad, y))
    if gy <= 0.0:
        return list(y)
    gg = sum(g * g for g in grad)
    k = f * gy / gg
    return [v - k * g for v, g in zip(y, grad)]


def interval(lo: float, hi: float, eps: float = DEFAULT_EPS) -> tuple:
    """Constants of the scalar operator on [lo, hi]: (c, lo_in, hi_in, (1+eps)/(eps r^2), 1/eps, lo,
    hi), with [lo_in, hi_in] = Omega_0, so that f(theta) = (theta - c)^2 (1+eps)/(eps r^2) - 1/eps.  Raises ValueError if the interval is empty."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or not hi > lo:
        raise ValueError(f"empty or non-finite interval [{lo!r}, {hi!r}]")
    if not eps > 0.0:
        raise ValueError(f"eps = {eps!r}: the boundary layer of the projection must be > 0")
    c, r = 0.5 * (lo + hi), 0.5 * (hi - lo)
    r0 = r / math.sqrt(1.0 + eps)
    return (c, c - r0, c + r0, (1.0 + eps) / (eps * r * r), 1.0 / eps, lo, hi)


def proj1(theta: float, y: float, b: tuple) -> float:
    """Scalar Proj(theta, y) on the interval b = :func:`interval` (the one-dimensional ball: equals
    :func:`proj` on one-element vectors, tested)."""
    c, lo_in, hi_in, a, ie, _, _ = b
    if lo_in <= theta <= hi_in:
        return y
    d = theta - c
    if d * y <= 0.0:
        return y
    return y * (1.0 + ie - a * d * d)  # y (1 - f): in one dimension grad f is along d


def rk4_proj(theta: float, rates, lam: float, theta0: float, b: tuple, dt: float) -> float:
    """One classical RK4 step of theta' = Proj(theta, r_k - lam (theta - theta0)) across dt.

    ``rates`` = (r1, r2, r3, r4): the raw law (Gamma times the regressor product) at the four RK4
    stages (equal when the measurement is held and the law does not depend on other states);
    ``lam`` the leakage (sigma modification, 0 = off) towards theta0; ``b`` an :func:`interval`.
    The result is clipped into [lo, hi] (discrete-time overshoot, see the module docstring)."""
    r1, r2, r3, r4 = rates
    if lam == 0.0 and r1 == r2 == r3 == r4:
        # constant raw law: while every stage stays in Omega_0 RK4 is this Euler step exactly
        out = theta + dt * r1
        if b[1] <= theta <= b[2] and b[1] <= out <= b[2]:
            return out
    h2 = 0.5 * dt
    k1 = proj1(theta, r1 - lam * (theta - theta0), b)
    t2 = theta + h2 * k1
    k2 = proj1(t2, r2 - lam * (t2 - theta0), b)
    t3 = theta + h2 * k2
    k3 = proj1(t3, r3 - lam * (t3 - theta0), b)
    t4 = theta + dt * k3
    k4 = proj1(t4, r4 - lam * (t4 - theta0), b)
    out = theta + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    lo, hi = b[5], b[6]
    return lo if out < lo else (hi if out > hi else out)

"""Scheduling algorithms: the contract (``base.Algorithm``) and the registered ones.

``ALGORITHMS`` is the tuple of registered names (the first is the default);
``get(name)`` returns one.  Each algorithm is its own module; importing it registers it.
"""
from __future__ import annotations

from . import gauss_seidel, jacobi  # noqa: F401 - importing registers them
from .base import REGISTRY, Algorithm, register

ALGORITHMS = tuple(REGISTRY)
DEFAULT = ALGORITHMS[0]


def get(name: str) -> Algorithm:
    return REGISTRY[name]


__all__ = ["ALGORITHMS", "DEFAULT", "Algorithm", "REGISTRY", "get", "register"]

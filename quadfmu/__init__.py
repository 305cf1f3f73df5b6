"""quadfmu: FMI co-simulation components for robust quadrotor flight control.

The Python API (quadfmu/api.py, imported on first use): ``simulate``, ``load``, ``run_sweep``,
``Run``, ``SweepResult``; the command line: ``quadfmu --help``.
"""
from __future__ import annotations

_API = ("Run", "SweepResult", "load", "run_sweep", "simulate")
__all__ = list(_API)


def __getattr__(name: str):
    if name in _API:   # lazily: `quadfmu` on the command line does not import the orchestrator
        from quadfmu import api

        return getattr(api, name)
    raise AttributeError(f"module 'quadfmu' has no attribute {name!r}")

"""quadfmu: FMI co-simulation components for robust quadrotor flight control.

The Python API (quadfmu/api.py, imported on first use): ``simulate``, ``load``, ``run_sweep``,
``Run``, ``SweepResult``; the command line: ``quadfmu --help``.  ``__version__`` is the installed
distribution's version (pyproject.toml's ``version``, the one place it is written).
"""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

try:
    __version__ = _dist_version("quadfmu")
except PackageNotFoundError:   # the sources on sys.path without an install (pip install -e . fixes it)
    __version__ = "0+unknown"

_API = ("Run", "SweepResult", "load", "run_sweep", "simulate")
__all__ = [*_API, "__version__"]


def __getattr__(name: str):
    if name in _API:   # lazily: `quadfmu` on the command line does not import the orchestrator
        from quadfmu import api

        return getattr(api, name)
    raise AttributeError(f"module 'quadfmu' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})

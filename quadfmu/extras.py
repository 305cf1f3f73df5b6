"""The optional dependencies (pyproject.toml's extras) and the one-line error naming the extra.

``require("dask.distributed", "sweep", "quadfmu sweep")`` imports and returns the module, or raises
:class:`MissingExtra` (the command line prints its message and exits 2; the Python API raises it:
it is an ``ImportError``).  Every command and API function that needs an optional package calls it
before any work, so nothing is started and then lost.
"""
from __future__ import annotations

import importlib
from types import ModuleType

# import name -> (distribution to install, extra that brings it)
PACKAGES = {
    "matplotlib": ("matplotlib", "plot"),
    "dask": ("dask[distributed]", "sweep"),
    "distributed": ("dask[distributed]", "sweep"),
    "optuna": ("optuna", "tune"),
    "cmaes": ("cmaes", "tune"),
    "scipy": ("scipy", "export"),
    "pyarrow": ("pyarrow", "export"),
    "pandas": ("pandas", "notebook"),
    "xarray": ("xarray", "notebook"),
}


class MissingExtra(ImportError):
    """An optional package is not installed; the message names the extra and the pip command."""


def require(module: str, extra: str, what: str) -> ModuleType:
    """``module`` imported; :class:`MissingExtra` naming ``extra`` when it (or its top package) is
    missing.  ``what``: who needs it (``"quadfmu sweep"``, ``"Run.frame()"``)."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        top = module.split(".")[0]
        dist = PACKAGES.get(top, (top, extra))[0]
        missing = getattr(e, "name", None) or top
        raise MissingExtra(f"{what} needs {dist} ({missing} is not installed); "
                           f"fix: pip install 'quadfmu[{extra}]'") from None

"""The project's components, discovered rather than listed.

* controllers: every :class:`controllers.common.Controller` subclass with a ``NAME``
  defined in a module of ``controllers/`` (templates, ``*_template.py``, excluded);
* FMU adapters: every script ``fmus/*_fmu.py`` and its adapter class
  (``quadfmu.build.adapter_classes``: what ``quadfmu build`` builds);
* controller FMUs: the adapters whose ``CONTROLLER`` is a discovered controller.

Tests (``tests/fmus/test_components.py`` checks every component against its contract) and
``scenarios/generate.py`` take their lists from here, so adding a controller is adding its
files (see controllers/README.md "How to add a controller"), not editing lists.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil

TEMPLATE_SUFFIX = "_template"


def controller_classes() -> dict[str, type]:
    """NAME -> controller class, by module name (a module may define several)."""
    import controllers
    from controllers.common import Controller

    found: dict[str, type] = {}
    for info in sorted(pkgutil.iter_modules(controllers.__path__), key=lambda m: m.name):
        if info.name.endswith(TEMPLATE_SUFFIX):
            continue
        module = importlib.import_module(f"controllers.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, Controller) and cls.__module__ == module.__name__ and cls.NAME:
                if cls.NAME in found and found[cls.NAME] is not cls:
                    raise ValueError(f"controller NAME {cls.NAME!r} is used by {found[cls.NAME].__qualname__} "
                                     f"and {cls.__qualname__}: each controller needs its own")
                found[cls.NAME] = cls
    return found


def adapters() -> dict[str, type]:
    """FMU script stem -> adapter class (the FMU is named after the class)."""
    from quadfmu.build import adapter_classes

    return {script.stem: cls for script, cls in adapter_classes()}


def controller_fmus() -> dict[str, str]:
    """controller NAME -> the model name of its FMU (``build/fmus/<model>.fmu``)."""
    out = {}
    for cls in adapters().values():
        ctrl = getattr(cls, "CONTROLLER", None)
        if ctrl is not None:
            out[ctrl.NAME] = cls.__name__
    return out

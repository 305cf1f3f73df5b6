"""Workarounds for pythonfmu 0.7.0's binary, used by the fmi backend on pythonfmu FMUs:
a reference-count bug in its ``findClass``, and the GIL it takes in every call."""
from __future__ import annotations

import ctypes
import importlib
import sys
from pathlib import Path

_PYTHONFMU_DICT_REFS: list = []


def compensate_pythonfmu_findclass(resources: Path) -> None:
    """Work around a reference-count bug in pythonfmu 0.7.0's binary.

    Its ``findClass`` (run by every fmi2Instantiate) takes the FMU module's namespace
    with ``PyModule_GetDict`` (a borrowed reference) and then ``Py_DECREF``s it, so each
    instantiation in a process removes one reference from that module's ``__dict__``;
    once the count reaches zero the namespace is freed while the module still uses it, and
    the process segfaults (measured: the second instantiation of the project's controller
    FMUs, whose module defines no function; other FMUs a few instantiations and garbage
    collections later).  Importing the module here (the binary then finds the same object
    in ``sys.modules``) and keeping one extra reference per instantiation balances it; if
    the binary is fixed, the cost is a namespace that is never freed (it lives in
    ``sys.modules`` anyway)."""
    try:
        modname = (resources / "slavemodule.txt").read_text().strip()
        if str(resources) not in sys.path:
            sys.path.insert(0, str(resources))
        module = importlib.import_module(modname)
        _PYTHONFMU_DICT_REFS.append(module.__dict__)
    except Exception:  # noqa: BLE001 - the FMU's own instantiate will report the problem
        pass


# pythonfmu's binary takes the GIL (PyGILState_Ensure) in every FMI call, so ctypes' default
# (release the GIL around a foreign call) only adds a release and a re-acquisition per call.
# The hot calls of a pythonfmu FMU (SetReal, GetReal, DoStep) are therefore made through a
# PYFUNCTYPE prototype of the same function (as ctypes.pydll does), which keeps the GIL: the
# same function, arguments and results; other Python threads still get the GIL at the
# interpreter's switch interval while the FMU's Python code runs.  Other FMUs keep ctypes'
# default (a C FMU must not block the host's other threads).
# RunOptions.keep_gil_for_pythonfmu False: ctypes' default for them too (the reference).


def keep_gil(f):
    """The same C function as a PYFUNCTYPE without argtypes (called with ctypes objects built
    once: ctypes' per-argument conversion is the larger part of a call's cost)."""
    return ctypes.PYFUNCTYPE(f.restype)(ctypes.cast(f, ctypes.c_void_p).value)

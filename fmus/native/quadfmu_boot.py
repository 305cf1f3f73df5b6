"""quadfmu_boot.py: the Python half of the FMU binary (run by quadfmu_pyboot.c).

Bundled into every pythonfmu FMU as ``resources/quadfmu_boot.py``.  The C
wrapper executes this file (by path, never by module name) in the host's
interpreter and calls its functions around pythonfmu's own fmi2Instantiate and
fmi2FreeInstance.  It gives every extraction folder of every FMU its own module
namespace:

* The folder's Python code (the adapter script, ``quadfmu_slave``, the bundled
  packages ``plant``, ``controllers`` and ``pythonfmu``) is imported under a
  prefix unique to the folder, ``_quadfmu_<hash of the folder's path and
  inode>``: ``plant.quadrotor`` of that folder is the module
  ``_quadfmu_0123abcd.plant.quadrotor``.  Nothing is put on ``sys.path``, so
  neither the host nor another FMU can import them by their plain names.
* Every module of the folder runs with its own ``__builtins__`` whose
  ``__import__`` maps the bundled top-level names to the folder's prefix, so
  ``from plant.quadrotor import Quadrotor`` inside the FMU (at import time or
  later, inside a function) gets the folder's module and never one of another
  FMU or of the host.  Other imports (numpy, ...) are the host's.
* pythonfmu 0.7.0's findClass imports the module named in
  ``resources/slavemodule.txt`` (the build names ``quadfmu_entry``), executes
  ``resources/quadfmu_entry.py`` in its namespace and returns its attribute
  named after the deepest Fmi2Slave subclass that execution defined.
  ``enter`` puts a fresh module under that name into ``sys.modules`` for the
  duration of one fmi2Instantiate, holding the adapter class, wrapped in a
  ``_Recorder``, as the attribute ``""``: the entry file defines no class, so
  findClass returns the recorder and neither re-executes the adapter script nor
  leaks the class-name strings it builds per class.  pythonfmu calls the
  recorder as it would the class (at fmi2Instantiate and at every fmi2Reset);
  the recorder keeps the instance it made (``last``) for the C wrapper's fast
  fmi2SetReal / fmi2GetReal, and gives every other attribute as the class's.  findClass also releases one reference to that
  module's ``__dict__`` that it never owned; the C wrapper gives the dict that
  reference beforehand (``Py_IncRef`` before the call).
* ``leave`` restores ``sys.modules`` and removes the resources folder that
  pythonfmu inserts into ``sys.path`` at every instantiation.
* A folder's modules are dropped (``sys.modules``, the import caches) once it has
  no live instance and the folder is gone (deleted, or replaced by another
  folder at the same path), so a host that extracts, runs and deletes an FMU
  over and over does not accumulate them.

The state shared by every FMU loaded in the process (the folders, a lock) lives
in one finder object on ``sys.meta_path`` marked with ``_quadfmu_isolation``
(this file's ``VERSION``); FMUs built with another version of this file use
their own finder and prefixes, so they cannot disturb each other either.
"""
from __future__ import annotations

import builtins
import hashlib
import importlib
import importlib.machinery
import os
import sys
import threading
import types

VERSION = 1
ENTRY = "quadfmu_entry"           # the module name in resources/slavemodule.txt
_NOT_BUNDLED = {"quadfmu_boot", ENTRY}
_MISSING = object()
error = ""                        # the last failure's message, read by the C wrapper


class _Loader:
    """A source loader whose modules get the folder's ``__builtins__`` before they run."""

    def __init__(self, inner, builtins_dict):
        self._inner = inner
        self._builtins = builtins_dict

    def create_module(self, spec):
        return self._inner.create_module(spec)

    def exec_module(self, module):
        module.__dict__["__builtins__"] = self._builtins
        self._inner.exec_module(module)

    def __getattr__(self, name):          # get_resource_reader, is_package, ...
        return getattr(self._inner, name)


class _Folder:
    """One extraction folder's resources: its prefix, bundled names and builtins."""

    def __init__(self, resources: str, ident: tuple):
        self.resources = resources
        self.ident = ident
        self.prefix = "_quadfmu_" + hashlib.sha256(repr((resources, ident)).encode()).hexdigest()[:16]
        self.names = frozenset(_bundled_names(resources))
        self.instances = 0
        self.builtins = dict(builtins.__dict__)
        self.builtins["__import__"] = self._import
        pkg = types.ModuleType(self.prefix, f"quadfmu FMU resources {resources}")
        pkg.__path__ = [resources]
        pkg.__package__ = self.prefix
        pkg.__spec__ = importlib.machinery.ModuleSpec(self.prefix, None, is_package=True)
        pkg.__spec__.submodule_search_locations = pkg.__path__
        sys.modules[self.prefix] = pkg

    def _import(self, name, globals=None, locals=None, fromlist=(), level=0,
                _real=builtins.__import__):
        if level == 0:
            top = name.partition(".")[0]
            if top in self.names:
                module = _real(f"{self.prefix}.{name}", globals, locals, fromlist, 0)
                return module if fromlist else sys.modules[f"{self.prefix}.{top}"]
        return _real(name, globals, locals, fromlist, level)

    def gone(self) -> bool:
        try:
            return _identity(self.resources) != self.ident
        except OSError:
            return True

    def drop(self) -> None:
        start = self.prefix + "."
        for name in [n for n in sys.modules if n == self.prefix or n.startswith(start)]:
            del sys.modules[name]
        for key in [k for k in sys.path_importer_cache
                    if isinstance(k, str) and (k == self.resources or k.startswith(self.resources + os.sep))]:
            del sys.path_importer_cache[key]


class _Finder:
    """Finds the modules of every registered folder (first on sys.meta_path)."""

    _quadfmu_isolation = VERSION

    def __init__(self):
        self.folders: dict[str, _Folder] = {}        # resources path -> folder
        self.by_prefix: dict[str, _Folder] = {}
        self.lock = threading.RLock()

    def find_spec(self, name, path=None, target=None):
        folder = self.by_prefix.get(name.partition(".")[0])
        if folder is None or "." not in name:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader, folder.builtins)
        return spec

    def invalidate_caches(self):
        pass

    def folder(self, resources: str) -> _Folder:
        ident = _identity(resources)
        f = self.folders.get(resources)
        if f is not None and f.ident != ident:
            if f.instances:
                raise RuntimeError(f"{resources} was replaced while instances of the FMU it held are alive")
            self.forget(f)
            f = None
        if f is None:
            f = _Folder(resources, ident)
            self.folders[resources] = f
            self.by_prefix[f.prefix] = f
        return f

    def forget(self, f: _Folder) -> None:
        f.drop()
        self.folders.pop(f.resources, None)
        self.by_prefix.pop(f.prefix, None)

    def purge(self) -> None:
        for f in [f for f in self.folders.values() if f.instances == 0 and f.gone()]:
            self.forget(f)


def _identity(path: str) -> tuple:
    st = os.stat(path)
    return (st.st_dev, st.st_ino)


def _bundled_names(resources: str) -> list[str]:
    names = []
    for entry in os.listdir(resources):
        full = os.path.join(resources, entry)
        if entry.endswith(".py") and os.path.isfile(full):
            names.append(entry[:-3])
        elif os.path.isfile(os.path.join(full, "__init__.py")):
            names.append(entry)
    return [n for n in names if n not in _NOT_BUNDLED and n.isidentifier()]


def _finder() -> _Finder:
    for f in sys.meta_path:
        if getattr(f, "_quadfmu_isolation", None) == VERSION:
            return f
    f = _Finder()
    sys.meta_path.insert(0, f)
    return f


class _Recorder:
    """What pythonfmu's findClass returns as the adapter class: calling it makes an instance of
    the class and keeps it as ``last`` (read by quadfmu_pyboot.c after fmi2Instantiate and
    fmi2Reset); any other attribute is the class's (``_fmu_state_to_bytes``, ...)."""

    def __init__(self, cls):
        self.cls = cls
        self.last = None

    def __call__(self, *args, **kwargs):
        self.last = self.cls(*args, **kwargs)
        return self.last

    def __getattr__(self, name):
        return getattr(self.cls, name)


def _script(resources: str) -> str:
    """The adapter script's module name (resources/quadfmu_script.txt, written by the build)."""
    with open(os.path.join(resources, "quadfmu_script.txt"), encoding="utf-8") as fh:
        return fh.read().strip()


def _adapter_class(module):
    """pythonfmu's rule: the Fmi2Slave subclass with the longest MRO defined in the script."""
    best = None
    for value in vars(module).values():
        if isinstance(value, type) and value.__module__ == module.__name__ and \
                any(c.__name__ == "Fmi2Slave" for c in value.__mro__[1:]):
            if best is None or len(value.__mro__) > len(best.__mro__):
                best = value
    if best is None:
        raise ImportError(f"{module.__file__} defines no Fmi2Slave subclass")
    return best


def enter(resources: str):
    """Before pythonfmu's fmi2Instantiate: the entry module for findClass, or None (see ``error``)."""
    global error
    error = ""
    finder = _finder()
    finder.lock.acquire()
    try:
        finder.purge()
        folder = finder.folder(resources)
        name = _script(resources)
        module = importlib.import_module(f"{folder.prefix}.{name}")
        entry = types.ModuleType(ENTRY)
        entry.__dict__[""] = _Recorder(_adapter_class(module))
        entry.__dict__["__builtins__"] = folder.builtins
        entry._quadfmu_saved = sys.modules.get(ENTRY, _MISSING)
        entry._quadfmu_folder = folder
        sys.modules[ENTRY] = entry
        return entry
    except BaseException as err:  # noqa: BLE001 - becomes fmi2Instantiate's message
        finder.lock.release()
        error = (f"cannot load the FMU's Python code from {resources}: {type(err).__name__}: {err} "
                 f"(Python {sys.version.split()[0]} at {sys.prefix}; sys.path {sys.path})")
        return None


def leave(entry, instantiated) -> None:
    """After pythonfmu's fmi2Instantiate (whatever it returned)."""
    finder = _finder()
    try:
        saved = entry.__dict__.pop("_quadfmu_saved")
        folder = entry.__dict__.pop("_quadfmu_folder")
        if saved is _MISSING:
            sys.modules.pop(ENTRY, None)
        else:
            sys.modules[ENTRY] = saved
        target = os.path.normpath(folder.resources)
        sys.path[:] = [p for p in sys.path if not (isinstance(p, str) and os.path.normpath(p) == target)]
        if instantiated:
            folder.instances += 1
    finally:
        finder.lock.release()


def release(resources: str) -> None:
    """After pythonfmu's fmi2FreeInstance of an instance of this folder."""
    finder = _finder()
    with finder.lock:
        f = finder.folders.get(resources)
        if f is not None and f.instances > 0:
            f.instances -= 1
        finder.purge()

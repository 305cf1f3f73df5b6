"""Backends: how one FMU instance is driven.

Both backends expose the same small interface to the scheduler:

* ``setup(start, params)``  instantiate, setupExperiment, enter initialization
  mode, set start values, exit initialization mode (raises :class:`FmuError`);
* ``configure(in_vrs, out_vrs)``  prebuild the buffers of the hot path;
* ``in_buf``  the input values; the scheduler writes ``in_buf[j]`` before ``step``;
* ``step(t, h) -> status``  set all inputs, doStep(t, h), get all outputs into
  ``vals`` (a fresh list of floats); status is the worst FMI status
  (0 ok, 1 warning, 2 discard, 3 error, 4 fatal);
* ``read(out) -> status``  get outputs without stepping (after initialization);
* ``close()``  terminate and free (after a fatal status: free only), remove the
  unzipped folder; never raises;
* ``log``  the last log lines of the instance (a deque of str);
* ``failed_call``  the name of the FMI function that returned the bad status.

``fmi``: fmpy's low-level classes (FMU2Slave, FMU3Slave), the FMI functions
called through their ctypes pointers with prebuilt value-reference and value
arrays.  ``python``: a pythonfmu FMU's own slave class, instantiated in this
process from the FMU's ``resources/`` (the same code the FMU runs), called
directly.  The same floats reach the model code in the same order of calls,
so the recorded results are bit-identical.
"""
from __future__ import annotations

import atexit
import ctypes
import importlib.util
import inspect
import os
import shutil
import sys
import threading
import traceback
from collections import deque
from pathlib import Path

from .fmufiles import sha256_file  # noqa: F401 - re-exported (run.json, tests)

STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
LOG_LINES = 30


def status_name(st: int) -> str:
    return STATUS_NAMES[st] if 0 <= st < len(STATUS_NAMES) else f"illegal status {st}"


class FmuError(Exception):
    def __init__(self, instance: str, call: str, status: int, log: list[str], detail: str = ""):
        self.instance, self.call, self.status, self.log = instance, call, status, list(log)
        msg = f"{instance}: {call} returned {status_name(status)}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


def _set_values(setters, info, params):
    """Group start values by type -> [(kind, [vr], [value])]."""
    groups: dict[str, tuple[list, list]] = {}
    for name, value in params.items():
        var = info.variables[name]
        t = var.type
        if t in ("Real", "Float64", "Float32"):
            kind, value = "real", float(value)
        elif t in ("Integer", "Enumeration", "Int32", "Int64", "Int16", "Int8", "UInt8", "UInt16", "UInt32", "UInt64"):
            kind, value = "int", int(value)
        elif t == "Boolean":
            kind, value = "bool", bool(value)
        else:
            kind, value = "str", str(value)
        g = groups.setdefault(kind, ([], []))
        g[0].append(var.vr)
        g[1].append(value)
    return groups


# --------------------------------------------------------------------------- unzipping

_EXTRACTED: dict[tuple, str] = {}
_EXTRACT_LOCK = threading.Lock()


def unzip(info) -> tuple[str, bool]:
    """Unzip an FMU; return (folder, owned) where owned means "delete it when the
    instance is closed".

    pythonfmu FMUs share this process's interpreter and ``sys.modules``: a module
    imported from one FMU's ``resources/`` (the model, its packages, pythonfmu itself)
    stays cached for every later instance, so its folder must outlive the run (deleting
    it makes the next instance of the same model fail, or crash the process, measured
    with the project's plant FMU). They are therefore unzipped once per process and file
    version, reused by later runs (a sweep worker unzips each FMU once), and removed at
    interpreter exit or by :func:`cleanup_extracted`.  Other FMUs get a folder per
    instance, removed when the instance is closed."""
    from fmpy import extract

    if not info.is_pythonfmu:
        return extract(str(info.path)), True
    st = os.stat(info.path)
    key = (str(info.path), st.st_size, st.st_mtime_ns)
    with _EXTRACT_LOCK:
        d = _EXTRACTED.get(key)
        if d is None or not os.path.isdir(d):
            d = _EXTRACTED[key] = extract(str(info.path))
    return d, False


def cleanup_extracted() -> None:
    """Remove the unzipped pythonfmu FMUs of this process (also done at exit)."""
    with _EXTRACT_LOCK:
        for d in _EXTRACTED.values():
            shutil.rmtree(d, ignore_errors=True)
        _EXTRACTED.clear()


atexit.register(cleanup_extracted)


# --------------------------------------------------------------------------- fmi backend

_LOG_SINKS: dict = {}
_LEAKED: list = []      # fmpy objects of instances that returned fatal (never freed)
_FMI2_LOGGER = []


def _dispatch_log(env, inst_name, status, category, message):
    sink = _LOG_SINKS.get(inst_name)
    if sink is not None:
        sink._logger2(env, inst_name, status, category, message)


def _shared_fmi2_logger():
    if not _FMI2_LOGGER:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        _FMI2_LOGGER.append(fmi2CallbackLoggerTYPE(_dispatch_log))
    return _FMI2_LOGGER[0]


_PYTHONFMU_DICT_REFS: list = []


def _compensate_pythonfmu_findclass(resources: Path) -> None:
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
KEEP_GIL_FOR_PYTHONFMU = True


def _keep_gil(f):
    """The same C function as a PYFUNCTYPE without argtypes (called with ctypes objects built
    once: ctypes' per-argument conversion is the larger part of a call's cost)."""
    return ctypes.PYFUNCTYPE(f.restype)(ctypes.cast(f, ctypes.c_void_p).value)


class _Instance:
    """What both backends keep per instance: name, FMU info, last log lines, failure flags,
    the unzipped folder (own or shared), and the buffers of the per-step values."""

    def __init__(self, name: str, info, unzip_dir: str | None = None):
        self.name = name
        self.info = info
        self.log: deque[str] = deque(maxlen=LOG_LINES)
        self.n_errors = 0           # log messages with status Error or Fatal
        self.failed_call = ""
        self.fatal = False
        if unzip_dir is None:
            unzip_dir, self._own_dir = unzip(info)
        else:
            self._own_dir = False
        self.unzip_dir = unzip_dir
        self.initialized = False
        self.vals: list[float] = []


class FmiInstance(_Instance):
    """An FMU instance through fmpy (FMI 2.0 or 3.0 co-simulation)."""

    def __init__(self, name: str, info, unzip_dir: str | None = None):
        super().__init__(name, info, unzip_dir)
        self.fmu = None
        self.instantiated = False
        self.in_buf = None
        self._fmi3 = info.fmi_major >= 3

    # -- logging
    def _logger2(self, env, inst_name, status, category, message):
        try:
            cat = category.decode("utf-8", "replace") if category else ""
            msg = message.decode("utf-8", "replace") if message else ""
            self.log.append(f"[{status_name(status)}] {cat + ': ' if cat else ''}{msg}")
            if status >= 3:
                self.n_errors += 1
        except Exception:  # noqa: BLE001 - never raise into C
            pass

    def _logger3(self, env, status, category, message):
        self._logger2(env, None, status, category, message)

    def setup(self, start: float, params: dict):
        from fmpy.fmi1 import FMICallException

        info = self.info
        try:
            if not self._fmi3:
                from fmpy import calloc, free
                from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
                self.fmu = FMU2Slave(guid=info.guid, unzipDirectory=self.unzip_dir,
                                     modelIdentifier=info.model_identifier, instanceName=self.name)
                cb = fmi2CallbackFunctions()
                # fmpy's native logger proxy keeps ONE Python logger for the process, so a
                # single dispatcher routes messages to instances by instance name
                _LOG_SINKS[self.name.encode("utf-8")] = self
                cb.logger = _shared_fmi2_logger()
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                try:
                    from fmpy.logging import addLoggerProxy
                    addLoggerProxy(ctypes.byref(cb))
                except Exception:  # noqa: BLE001 - proxy only formats varargs
                    pass
                self._callbacks = cb
                self.failed_call = "fmi2Instantiate"
                if info.is_pythonfmu:
                    _compensate_pythonfmu_findclass(Path(self.unzip_dir) / "resources")
                self.fmu.instantiate(callbacks=cb, loggingOn=True)
                self.instantiated = True
                self.failed_call = "fmi2SetupExperiment"
                self.fmu.setupExperiment(startTime=start)
                self.failed_call = "fmi2EnterInitializationMode"
                self.fmu.enterInitializationMode()
            else:
                from fmpy.fmi3 import FMU3Slave
                self.fmu = FMU3Slave(guid=info.guid, unzipDirectory=self.unzip_dir,
                                     modelIdentifier=info.model_identifier, instanceName=self.name)
                self.failed_call = "fmi3InstantiateCoSimulation"
                self.fmu.instantiate(loggingOn=True, logMessage=self._logger3)
                self.instantiated = True
                self.failed_call = "fmi3EnterInitializationMode"
                self.fmu.enterInitializationMode(startTime=start)
            f = self.fmu
            for kind, (vrs, values) in _set_values(None, info, params).items():
                if self._fmi3:
                    self.failed_call = {"real": "fmi3SetFloat64", "int": "fmi3SetInt32",
                                        "bool": "fmi3SetBoolean", "str": "fmi3SetString"}[kind]
                    {"real": f.setFloat64, "int": f.setInt32, "bool": f.setBoolean,
                     "str": f.setString}[kind](vrs, values)
                else:
                    self.failed_call = {"real": "fmi2SetReal", "int": "fmi2SetInteger",
                                        "bool": "fmi2SetBoolean", "str": "fmi2SetString"}[kind]
                    {"real": f.setReal, "int": f.setInteger, "bool": f.setBoolean,
                     "str": f.setString}[kind](vrs, values)
            self.failed_call = "fmi3ExitInitializationMode" if self._fmi3 else "fmi2ExitInitializationMode"
            f.exitInitializationMode()
            self.initialized = True
            self.failed_call = ""
        except FMICallException as e:
            self.fatal = e.status >= 4
            raise FmuError(self.name, e.function, e.status, self.log) from None
        except Exception as e:  # noqa: BLE001 - e.g. failed to instantiate / load library
            raise FmuError(self.name, self.failed_call or "load", 3, self.log, str(e)) from None

    def configure(self, in_vrs: list[int], out_vrs: list[int]):
        c_uint, c_double = ctypes.c_uint32, ctypes.c_double
        self._n_in, self._n_out = len(in_vrs), len(out_vrs)
        self._in_vr = (c_uint * len(in_vrs))(*in_vrs)
        self._out_vr = (c_uint * len(out_vrs))(*out_vrs)
        self.in_buf = (c_double * len(in_vrs))()
        self._out_buf = (c_double * len(out_vrs))()
        fn = self.fmu._functions
        if self._fmi3:
            self._set = fn["fmi3SetFloat64"]
            self._get = fn["fmi3GetFloat64"]
            self._do3 = fn["fmi3DoStep"]
            self._ev = ctypes.c_bool()
            self._term = ctypes.c_bool()
            self._early = ctypes.c_bool()
            self._last = ctypes.c_double()
            self._pev, self._pterm = ctypes.pointer(self._ev), ctypes.pointer(self._term)
            self._pearly, self._plast = ctypes.pointer(self._early), ctypes.pointer(self._last)
            self.step = self._step3
        else:
            self._set = fn["fmi2SetReal"]
            self._get = fn["fmi2GetReal"]
            self._do = fn["fmi2DoStep"]
            # arguments as ctypes objects built once: valid for both kinds of prototype
            self._c_arg = ctypes.c_void_p(self.fmu.component)
            self._n_in_arg, self._n_out_arg = ctypes.c_size_t(len(in_vrs)), ctypes.c_size_t(len(out_vrs))
            if self.info.is_pythonfmu and KEEP_GIL_FOR_PYTHONFMU:
                self._set, self._get, self._do = (_keep_gil(f) for f in (self._set, self._get, self._do))
                self.step = self._step2_raw
            else:
                self.step = self._step2

    def read(self) -> int:
        if self._fmi3:
            st = self._get(self.fmu.component, self._out_vr, self._n_out, self._out_buf, self._n_out)
        else:
            st = self._get(self._c_arg, self._out_vr, self._n_out_arg, self._out_buf)
        if st > 1:
            self.failed_call = "fmi3GetFloat64" if self._fmi3 else "fmi2GetReal"
            self.fatal = st >= 4
        self.vals = self._out_buf[:]
        return st

    def _step2(self, t: float, h: float) -> int:
        c = self.fmu.component
        worst = 0
        if self._n_in:
            st = self._set(c, self._in_vr, self._n_in, self.in_buf)
            if st > 1:
                return self._bad("fmi2SetReal", st)
            worst = st
        st = self._do(c, t, h, 1)
        if st > 1:
            return self._bad("fmi2DoStep", st)
        if st > worst:
            worst = st
        st = self._get(c, self._out_vr, self._n_out, self._out_buf)
        if st > 1:
            return self._bad("fmi2GetReal", st)
        self.vals = self._out_buf[:]
        return st if st > worst else worst

    def _step2_raw(self, t: float, h: float) -> int:
        """_step2 through the prototypes of _keep_gil (every argument a ctypes object)."""
        c = self._c_arg
        worst = 0
        if self._n_in:
            st = self._set(c, self._in_vr, self._n_in_arg, self.in_buf)
            if st > 1:
                return self._bad("fmi2SetReal", st)
            worst = st
        st = self._do(c, ctypes.c_double(t), ctypes.c_double(h), 1)
        if st > 1:
            return self._bad("fmi2DoStep", st)
        if st > worst:
            worst = st
        st = self._get(c, self._out_vr, self._n_out_arg, self._out_buf)
        if st > 1:
            return self._bad("fmi2GetReal", st)
        self.vals = self._out_buf[:]
        return st if st > worst else worst

    def _step3(self, t: float, h: float) -> int:
        c = self.fmu.component
        worst = 0
        n = self._n_in
        if n:
            st = self._set(c, self._in_vr, n, self.in_buf, n)
            if st > 1:
                return self._bad("fmi3SetFloat64", st)
            worst = st
        st = self._do3(c, t, h, True, self._pev, self._pterm, self._pearly, self._plast)
        if st > 1:
            return self._bad("fmi3DoStep", st)
        if self._term.value:
            self.log.append("[Discard] fmi3DoStep: the FMU requested termination (terminateSimulation)")
            return self._bad("fmi3DoStep", 2)
        if st > worst:
            worst = st
        n = self._n_out
        st = self._get(c, self._out_vr, n, self._out_buf, n)
        if st > 1:
            return self._bad("fmi3GetFloat64", st)
        self.vals = self._out_buf[:]
        return st if st > worst else worst

    def _bad(self, call: str, st: int) -> int:
        self.failed_call = call
        if st >= 4:
            self.fatal = True
        return st

    def close(self):
        f = self.fmu
        try:
            if f is not None and self.instantiated:
                if not self.fatal and self.initialized:
                    try:
                        f._functions["fmi3Terminate" if self._fmi3 else "fmi2Terminate"](f.component)
                    except Exception:  # noqa: BLE001
                        pass
                # After a fatal status the instance is left alone: pythonfmu instances corrupt
                # the heap if freed after a Python exception (measured: segfault in the next
                # garbage collection), so the instance and its library are leaked on purpose.
                if not self.fatal:
                    try:
                        f._functions["fmi3FreeInstance" if self._fmi3 else "fmi2FreeInstance"](f.component)
                    except Exception:  # noqa: BLE001
                        pass
            if f is not None and not self.fatal:
                try:
                    f.freeLibrary()
                except Exception:  # noqa: BLE001
                    pass
            elif f is not None:
                _LEAKED.append(f)
        finally:
            if _LOG_SINKS.get(self.name.encode("utf-8")) is self:
                del _LOG_SINKS[self.name.encode("utf-8")]
            self.fmu = None
            self.instantiated = False
            if self._own_dir and self.unzip_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
                self.unzip_dir = None


# --------------------------------------------------------------------------- python backend

_MODULE_COUNTER = [0]


def load_pythonfmu_class(resources: Path):
    """Import the module named in resources/slavemodule.txt (from that folder)
    and return its Fmi2Slave subclass with the longest MRO, as pythonfmu's
    builder chooses it."""
    from pythonfmu.fmi2slave import Fmi2Slave

    modname = (resources / "slavemodule.txt").read_text().strip()
    src = resources / f"{modname}.py"
    if str(resources) not in sys.path:
        sys.path.insert(0, str(resources))
    _MODULE_COUNTER[0] += 1
    alias = f"_orchestrator_fmu_{_MODULE_COUNTER[0]}_{modname}"
    spec = importlib.util.spec_from_file_location(alias, src)
    module = importlib.util.module_from_spec(spec)
    sys.modules[alias] = module
    spec.loader.exec_module(module)
    classes = {}
    for _, obj in inspect.getmembers(module, inspect.isclass):
        mro = inspect.getmro(obj)
        if Fmi2Slave in mro and not inspect.isabstract(obj):
            classes[obj] = len(mro)
    if not classes:
        raise ImportError(f"no Fmi2Slave subclass in {src}")
    longest = max(classes.values())
    best = [c for c, n in classes.items() if n == longest]
    if len(best) > 1:
        raise ImportError(f"several Fmi2Slave subclasses in {src}: {best}")
    return best[0], alias


class PythonInstance(_Instance):
    """A pythonfmu FMU's slave class instantiated in this process (no FMI)."""

    def __init__(self, name: str, info, unzip_dir: str | None = None):
        super().__init__(name, info, unzip_dir)
        self.slave = None
        self.in_buf: list[float] = []
        self._alias = None
        self._resources = Path(self.unzip_dir) / "resources"

    def _drain(self):
        q = self.slave.log_queue
        for m in q:
            try:
                st = int(m.status)
            except Exception:  # noqa: BLE001
                st = 0
            cat = getattr(m, "category", "") or ""
            self.log.append(f"[{status_name(st)}] {cat + ': ' if cat else ''}{getattr(m, 'msg', m)}")
            if st >= 3:
                self.n_errors += 1
        q.clear()

    def _exception(self, call: str, e: BaseException) -> int:
        tb = traceback.extract_tb(e.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        self.log.append(f"[Fatal] Python exception in {call}{where}: {e!r}")
        self.failed_call = call
        self.fatal = True
        return 4

    def setup(self, start: float, params: dict):
        call = "import"
        try:
            cls, self._alias = load_pythonfmu_class(self._resources)
            call = "instantiate"
            self.slave = cls(instance_name=self.name, resources=str(self._resources))
            call = "setup_experiment"
            self.slave.setup_experiment(start, None, None)
            call = "enter_initialization_mode"
            self.slave.enter_initialization_mode()
            s = self.slave
            for kind, (vrs, values) in _set_values(None, self.info, params).items():
                call = f"set_{ {'real': 'real', 'int': 'integer', 'bool': 'boolean', 'str': 'string'}[kind] }"
                {"real": s.set_real, "int": s.set_integer, "bool": s.set_boolean,
                 "str": s.set_string}[kind](vrs, values)
            call = "exit_initialization_mode"
            s.exit_initialization_mode()
            self.initialized = True
            self._drain()
        except Exception as e:  # noqa: BLE001
            self._exception(call, e)
            if self.slave is not None:
                self._drain()
            raise FmuError(self.name, call, 4, self.log, repr(e)) from None

    def configure(self, in_vrs: list[int], out_vrs: list[int]):
        self._in_vr = list(in_vrs)
        self._out_vr = list(out_vrs)
        self.in_buf = [0.0] * len(in_vrs)
        s = self.slave
        self._set = s.set_real
        self._get = s.get_real
        self._do = s.do_step
        self._q = s.log_queue

    def read(self) -> int:
        try:
            self.vals = self._get(self._out_vr)
        except Exception as e:  # noqa: BLE001
            return self._exception("get_real", e)
        return 0

    def step(self, t: float, h: float) -> int:
        try:
            if self._in_vr:
                self._set(self._in_vr, self.in_buf)
            ok = self._do(t, h)
            if self._q:
                self._drain()
            if not ok:
                self.failed_call = "do_step"
                return 2  # pythonfmu maps do_step() == False to fmi2Discard
            self.vals = self._get(self._out_vr)
        except Exception as e:  # noqa: BLE001
            self._drain()
            return self._exception("do_step", e)
        return 0

    def close(self):
        try:
            if self.slave is not None and self.initialized and not self.fatal:
                try:
                    self.slave.terminate()
                except Exception:  # noqa: BLE001
                    pass
        finally:
            self.slave = None
            if self._alias:
                sys.modules.pop(self._alias, None)
            if self._own_dir and self.unzip_dir:
                try:
                    sys.path.remove(str(self._resources))
                except ValueError:
                    pass
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
                self.unzip_dir = None


BACKENDS = {"fmi": FmiInstance, "python": PythonInstance}


def make_instance(backend: str, name: str, info):
    try:
        cls = BACKENDS[backend]
    except KeyError:
        raise ValueError(f"unknown backend {backend!r} (use fmi or python)") from None
    return cls(name, info)


def package_versions() -> dict:
    import platform

    out = {"python": platform.python_version()}
    for mod in ("fmpy", "pythonfmu", "numpy"):
        try:
            from importlib.metadata import version
            out[mod] = version(mod)
        except Exception:  # noqa: BLE001
            out[mod] = None
    try:
        from importlib.metadata import version
        out["quadfmu"] = version("quadfmu")
    except Exception:  # noqa: BLE001
        out["quadfmu"] = None
    out["platform"] = platform.platform()
    out["pid"] = os.getpid()
    return out

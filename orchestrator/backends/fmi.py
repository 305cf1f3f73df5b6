"""The ``fmi`` backend: an FMU instance through fmpy's low-level classes (FMU2Slave,
FMU3Slave), the FMI functions called through their ctypes pointers with prebuilt
value-reference and value arrays.  What both FMI versions share is here; instantiation,
the function names and the stepping of each version are in ``fmi2.py`` and ``fmi3.py``."""
from __future__ import annotations

import ctypes
import functools
import shutil

from ..model import REAL_TYPES
from ..vartypes import Text
from .base import CHandle, FmuError, Instance, array_values, start_value_groups, status_name
from .fmilog import SINKS

LEAKED: list = []      # fmpy objects of instances that returned fatal (never freed)

_FUNCTION_TABLES: dict[type, list] = {}


def slave_class(base: type, cache_tables: bool = True) -> type:
    """``_slave_class(base)``, or fmpy's ``base`` itself when not ``cache_tables`` (fmpy's
    ``_loadFunctions`` for every instance: the reference, ``RunOptions.cache_function_tables``)."""
    return _slave_class(base) if cache_tables else base


@functools.lru_cache(maxsize=None)
def _slave_class(base: type) -> type:
    """fmpy's ``base`` (FMU2Slave, FMU3Slave) with its function table built once per process.

    fmpy's ``_loadFunctions`` reads the signature of every FMI method with ``inspect`` for
    each instance (a large share of a native run's setup) to set
    each C function's argtypes and restype; those depend on the class alone.  The subclass lets
    fmpy build them for the first instance of the class and gives later instances the same
    names, argtypes and restypes on their own library's functions (the same calls, the same
    errors: a function missing from a library raises AttributeError as fmpy's would)."""
    class Slave(base):
        def _loadFunctions(self) -> None:
            table = _FUNCTION_TABLES.get(base)
            if table is None:
                super()._loadFunctions()
                _FUNCTION_TABLES[base] = [(n, f.argnames, f.argtypes, f.restype)
                                          for n, f in self._functions.items()]
                return
            dll, functions = self.dll, self._functions
            for name, argnames, argtypes, restype in table:
                f = getattr(dll, name)
                f.argnames, f.argtypes, f.restype = argnames, argtypes, restype
                functions[name] = f

    Slave.__name__ = Slave.__qualname__ = base.__name__     # fmpy reads the prefix from the name
    return Slave


class FmiInstance(Instance):
    """An FMU instance through fmpy; :meth:`create` returns the subclass of the FMU's FMI version."""

    HELP = "through the FMUs with fmpy"

    # per FMI version: the names of the calls (for messages) and the setters by value kind
    SET_CALLS: dict[str, str] = {}
    EXIT_INIT = TERMINATE = FREE = GET_REAL = DO_STEP = ""

    VERSIONS: dict[int, type] = {}     # FMI major version -> subclass (fmi2.py, fmi3.py add theirs)

    @classmethod
    def create(cls, name: str, info, options=None) -> "FmiInstance":
        return Instance.create.__func__(cls.VERSIONS[3 if info.fmi_major >= 3 else 2], name, info, options)

    @staticmethod
    def check(scen) -> list[tuple[str, str, str]]:
        from fmpy import platform, platform_tuple

        return [(name, f"{inst.fmu.path.name} has no binary for this platform (binaries/"
                 f"{platform_tuple if inst.fmu.fmi_major >= 3 else platform}/{inst.fmu.model_identifier}.*)",
                 "use an FMU built for this platform")
                for name, inst in scen.instances.items() if inst.fmu.binary is None]

    def __init__(self, name: str, info, unzip_dir: str | None = None):
        super().__init__(name, info, unzip_dir)
        self._check_binary()
        self.fmu = None
        self.instantiated = False
        self.in_buf = None
        self._fn_addr = None     # the hot functions' addresses (all-Real path: c_handle)
        self._own_step = None    # the step configure bound (a later replacement must run)

    def _check_binary(self) -> None:
        """The library fmpy will load lies inside this instance's unzipped folder (resolved:
        no link or name leads out of it)."""
        import os

        root = os.path.realpath(self.unzip_dir)
        lib = os.path.realpath(os.path.join(root, self.info.binary or ""))
        if self.info.binary is None or os.path.commonpath([root, lib]) != root or not os.path.isfile(lib):
            raise ValueError(f"{self.name}: the FMU's binary {self.info.binary!r} is not a file inside its "
                           "unzipped folder; use an FMU whose binary is binaries/<platform>/<modelIdentifier>")

    # -- logging
    def log_message(self, env, inst_name, status, category, message):
        """The FMU's log callback for this instance (fmilog dispatches by instance name)."""
        try:
            cat = category.decode("utf-8", "replace") if category else ""
            msg = message.decode("utf-8", "replace") if message else ""
            self.log.append(f"[{status_name(status)}] {cat + ': ' if cat else ''}{msg}")
            if status >= 3:
                self.n_errors += 1
        except Exception:  # noqa: BLE001 - never raise into C
            pass

    def _instantiate(self, start: float) -> None:
        """Instantiate and enter initialization mode (set ``failed_call`` before each call)."""
        raise NotImplementedError

    def _setters(self) -> dict:
        """kind (real / int / bool / str) -> fmpy setter of this FMI version."""
        raise NotImplementedError

    def _bind(self, fn: dict, n_in: int, n_out: int) -> None:
        """Bind ``self.step`` and ``self._get`` to this version's functions ``fn``."""
        raise NotImplementedError

    def _read_outputs(self) -> int:
        raise NotImplementedError

    def setup(self, start: float, params: dict):
        from fmpy.fmi1 import FMICallException

        self._params = params
        try:
            self._instantiate(start)
            setters = self._setters()
            for kind, (vrs, values) in start_value_groups(self.info, params).items():
                self.failed_call = self.SET_CALLS[kind]
                setters[kind](vrs, values)
            self.failed_call = self.EXIT_INIT
            self.fmu.exitInitializationMode()
            self.initialized = True
            self.failed_call = ""
        except FMICallException as e:
            self.fatal = e.status >= 4
            raise FmuError(self.name, e.function, e.status, self.log) from None
        except Exception as e:  # noqa: BLE001 - e.g. failed to instantiate / load library
            raise FmuError(self.name, self.failed_call or "load", 3, self.log, str(e)) from None

    # FMU variable type -> the fmpy accessor suffix (get<X>/set<X>) of this FMI version
    ACCESSORS: dict[str, str] = {}

    def configure(self, in_vrs: list[int], out_vrs: list[int], in_types=None, out_types=None,
                  in_vars=None, out_vars=None):
        if (any(t not in REAL_TYPES for t in list(in_types or ()) + list(out_types or ()))
                or any(v.array is not None for v in list(in_vars or ()) + list(out_vars or ()))):
            self._configure_typed(in_vrs, out_vrs, in_types, out_types, in_vars, out_vars)
            return
        c_uint, c_double = ctypes.c_uint32, ctypes.c_double
        self._n_in, self._n_out = len(in_vrs), len(out_vrs)
        self._in_vr = (c_uint * len(in_vrs))(*in_vrs)
        self._out_vr = (c_uint * len(out_vrs))(*out_vrs)
        self.in_buf = (c_double * len(in_vrs))()
        self._out_buf = (c_double * len(out_vrs))()
        self.out_buf = self._out_buf   # the outputs as C doubles (the recorder copies its rows from it)
        self._bind(self.fmu._functions, len(in_vrs), len(out_vrs))

    def c_handle(self):
        """The instance for the C executor (``base.CHandle``), or None: not on the all-Real
        path (typed or array variables), or ``step`` replaced after configure."""
        if self._fn_addr is None or self.step is not self._own_step:
            return None
        return CHandle(3 if self.info.fmi_major >= 3 else 2, self.fmu.component, self._fn_addr, self._in_vr,
                       self._out_vr, self.in_buf, self._out_buf, self.info.is_pythonfmu)

    def _configure_typed(self, in_vrs, out_vrs, in_types, out_types, in_vars=None, out_vars=None) -> None:
        """Inputs and outputs of several types, or FMI 3.0 array elements: one get/set call
        per type through fmpy's methods, set up once here (the all-Real scalar instances keep
        the raw ctypes path).  Integer and Enumeration values are ints, Booleans 0/1, Strings
        vartypes.Text.  An array is got and set whole (FMI 3.0: a value reference stands for
        all its values): its elements are positions in the call's value list; an input
        array's unconnected elements keep their start values (or the scenario's)."""
        f, info = self.fmu, self.info

        def groups(vrs, types, vars_, prefix):
            g: dict[str, tuple[list, dict, list]] = {}     # acc -> (unique vrs, vr -> offset, [(pos, j)])
            for j, (vr, t) in enumerate(zip(vrs, types)):
                acc = self.ACCESSORS[t]
                uniq, off, pos = g.setdefault(acc, ([], {}, []))
                var = vars_[j] if vars_ else None
                if vr not in off:
                    off[vr] = sum(self._size(u) for u in uniq)
                    uniq.append(vr)
                pos.append((off[vr] + (var.element if var is not None and var.array is not None else 0), j))
            out = []
            for acc, (uniq, off, pos) in g.items():
                n = sum(self._size(u) for u in uniq)
                if prefix == "set":
                    conv = {"Real": float, "Float64": float, "Float32": float, "Boolean": bool,
                            "String": str}.get(acc, int)
                    full = []
                    for u in uniq:
                        a = self._arrays.get(u)
                        full.extend(array_values(info, a, self._params) if a else [conv(0) if acc != "String" else ""])
                else:
                    conv = {"Boolean": int, "String": self._text}.get(acc)
                    full = None
                out.append((getattr(f, prefix + acc), prefix + acc, uniq, pos, conv, n, full))
            return out

        self._arrays = {v.vr: n for n, v in info.variables.items() if v.shape}
        self._n_in, self._n_out = len(in_vrs), len(out_vrs)
        self.in_buf = [0.0] * len(in_vrs)
        self._typed_in = groups(in_vrs, in_types, in_vars, "set")
        self._typed_out = groups(out_vrs, out_types, out_vars, "get")
        self.step = self._step_typed
        self.read = self._read_typed

    def _size(self, vr: int) -> int:
        a = self._arrays.get(vr)
        if a is None:
            return 1
        n = 1
        for d in self.info.variables[a].shape:
            n *= d
        return n

    @staticmethod
    def _text(v) -> Text:
        return Text(v.decode("utf-8", "replace") if isinstance(v, bytes) else (v or ""))

    def _get_typed(self) -> int:
        from fmpy.fmi1 import FMICallException

        vals = [0.0] * self._n_out
        try:
            for get, call, vrs, pos, conv, n, _ in self._typed_out:
                self.failed_call = call
                got = get(vrs) if n == len(vrs) else get(vrs, n)
                if conv is None:
                    for p, j in pos:
                        vals[j] = got[p]
                else:
                    for p, j in pos:
                        vals[j] = conv(got[p])
        except FMICallException as e:
            return self._bad(call, e.status)
        self.failed_call = ""
        self.vals = vals
        return 0

    def _read_typed(self) -> int:
        return self._get_typed()

    def _step_typed(self, t: float, h: float) -> int:
        from fmpy.fmi1 import FMICallException

        buf = self.in_buf
        call = ""
        try:
            for set_, call, vrs, pos, conv, _, full in self._typed_in:
                for p, j in pos:
                    full[p] = conv(buf[j])
                set_(vrs, full)
            call = self.DO_STEP
            term = self.fmu.doStep(t, h)
        except FMICallException as e:
            return self._step_failed(call, e.status, t, h)
        if isinstance(term, tuple) and term[1]:       # FMI 3.0: terminateSimulation
            return self._terminated(term[3] if term[2] else t + h)
        return self._get_typed()

    def read(self) -> int:
        st = self._read_outputs()
        if st > 1:
            self.failed_call = self.GET_REAL
            self.fatal = st >= 4
        self.vals = self._out_buf[:]
        return st

    def _step_failed(self, call: str, st: int, t: float, h: float) -> int:
        """A status > Warning from a call of a step (FMI 2.0 overrides it for Discard)."""
        return self._bad(call, st)

    def _terminated(self, t_end: float) -> int:
        """The FMU asked to end the simulation after a step whose outputs are valid at
        ``t_end``: read them, keep ``end_at``; the status Discard makes the loop end the run
        (``loop.fail_step``: status stopped, the last row recorded)."""
        self.end_at = t_end
        st = self.read()
        if st > 1:
            return st
        self.log.append(f"[OK] {self.DO_STEP}: the FMU requested the end of the simulation at t={t_end!r} s")
        return self._bad(self.DO_STEP, 2)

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
                        f._functions[self.TERMINATE](f.component)
                    except Exception:  # noqa: BLE001
                        pass
                # After a fatal status the instance is left alone: pythonfmu instances corrupt
                # the heap if freed after a Python exception (measured: segfault in the next
                # garbage collection), so the instance and its library are leaked on purpose.
                if not self.fatal:
                    try:
                        f._functions[self.FREE](f.component)
                    except Exception:  # noqa: BLE001
                        pass
            if f is not None and not self.fatal:
                try:
                    f.freeLibrary()
                except Exception:  # noqa: BLE001
                    pass
            elif f is not None:
                LEAKED.append(f)
        finally:
            if SINKS.get(self.name.encode("utf-8")) is self:
                del SINKS[self.name.encode("utf-8")]
            self.fmu = None
            self.instantiated = False
            if self._own_dir and self.unzip_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
                self.unzip_dir = None

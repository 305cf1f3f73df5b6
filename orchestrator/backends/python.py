"""The ``python`` backend: a pythonfmu FMU's own slave class, instantiated in this process
from the FMU's ``resources/`` (the same code the FMU runs) and called directly, without FMI.
The same floats reach the model code in the same order of calls as through the ``fmi``
backend, so the recorded results are bit-identical."""
from __future__ import annotations

import importlib.util
import inspect
import shutil
import sys
import traceback
from pathlib import Path

from ..vartypes import Text
from .base import FmuError, Instance, start_value_groups, status_name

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


class PythonInstance(Instance):
    """A pythonfmu FMU's slave class instantiated in this process (no FMI)."""

    HELP = "pythonfmu slave classes in process"

    @staticmethod
    def check(scen) -> list[tuple[str, str, str]]:
        return [(name, f"{inst.fmu.path.name} is not a pythonfmu FMU; the python backend can only run "
                 "pythonfmu FMUs", "use --backend fmi")
                for name, inst in scen.instances.items() if not inst.fmu.is_pythonfmu]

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
            for kind, (vrs, values) in start_value_groups(self.info, params).items():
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

    def configure(self, in_vrs: list[int], out_vrs: list[int], in_types=None, out_types=None,
                  in_vars=None, out_vars=None):
        self._in_vr = list(in_vrs)
        self._out_vr = list(out_vrs)
        self.in_buf = [0.0] * len(in_vrs)
        s = self.slave
        self._set = s.set_real
        self._get = s.get_real
        self._do = s.do_step
        self._q = s.log_queue
        if any(t != "Real" for t in list(in_types or ()) + list(out_types or ())):
            self._typed(s, in_vrs, out_vrs, in_types, out_types)

    def _typed(self, s, in_vrs, out_vrs, in_types, out_types) -> None:
        """Inputs/outputs of several types: one pythonfmu get/set call per type (the
        fmi backend's grouping); Integer and Enumeration as ints, Booleans 0/1, Strings
        vartypes.Text."""
        acc = {"Real": (s.get_real, s.set_real, float), "Integer": (s.get_integer, s.set_integer, int),
               "Enumeration": (s.get_integer, s.set_integer, int), "Boolean": (s.get_boolean, s.set_boolean, bool),
               "String": (s.get_string, s.set_string, str)}

        def groups(vrs, types):
            g: dict[str, tuple[list, list]] = {}
            for j, (vr, t) in enumerate(zip(vrs, types)):
                e = g.setdefault(t if t != "Enumeration" else "Integer", ([], []))
                e[0].append(vr)
                e[1].append(j)
            return [(acc[t], vs, idx) for t, (vs, idx) in g.items()]

        ins, outs, n_out = groups(in_vrs, in_types), groups(out_vrs, out_types), len(out_vrs)

        def set_(_vrs, buf):
            for (_, setter, conv), vs, idx in ins:
                setter(vs, [conv(buf[j]) for j in idx])

        def get_(_vrs):
            vals = [0.0] * n_out
            for (getter, _, conv), vs, idx in outs:
                for p, v in zip(idx, getter(vs)):
                    vals[p] = int(v) if conv is bool else (Text(v) if conv is str else v)
            return vals

        self._set, self._get = set_, get_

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

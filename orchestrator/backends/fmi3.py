"""FMI 3.0 co-simulation through fmpy's FMU3Slave (Float64 inputs and outputs)."""
from __future__ import annotations

import ctypes

from .fmi import FmiInstance, slave_class


class Fmi3Instance(FmiInstance):
    SET_CALLS = {"real": "fmi3SetFloat64", "int": "fmi3SetInt32", "bool": "fmi3SetBoolean",
                 "str": "fmi3SetString"}
    EXIT_INIT, TERMINATE, FREE, GET_REAL = ("fmi3ExitInitializationMode", "fmi3Terminate",
                                            "fmi3FreeInstance", "fmi3GetFloat64")
    DO_STEP = "fmi3DoStep"
    ACCESSORS = {t: t for t in ("Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32",
                                "UInt32", "Int64", "UInt64", "Boolean")}
    ACCESSORS["Enumeration"] = "Int64"
    ACCESSORS["String"] = "String"

    def _logger3(self, env, status, category, message):
        self.log_message(env, None, status, category, message)

    def _instantiate(self, start: float) -> None:
        from fmpy.fmi3 import FMU3Slave

        info = self.info
        self.fmu = slave_class(FMU3Slave, self.options.cache_function_tables)(guid=info.guid, unzipDirectory=self.unzip_dir,
                                          modelIdentifier=info.model_identifier, instanceName=self.name)
        self.failed_call = "fmi3InstantiateCoSimulation"
        self.fmu.instantiate(loggingOn=True, logMessage=self._logger3)
        self.instantiated = True
        self.failed_call = "fmi3EnterInitializationMode"
        self.fmu.enterInitializationMode(startTime=start)

    def _setters(self) -> dict:
        """Start values by kind; a number kind is set with the setter of each variable's
        exact type (value references are unique in FMI 3.0)."""
        f = self.fmu
        types = {v.vr: v.type for v in self.info.variables.values()}

        def by_type(vrs, values):
            groups: dict[str, tuple[list, list]] = {}
            for vr, x in zip(vrs, values):
                g = groups.setdefault(self.ACCESSORS[types[vr]], ([], []))
                g[0].append(vr)
                if isinstance(x, list):      # an array: all its values
                    g[1].extend(x)
                else:
                    g[1].append(x)
            for acc, (vs, xs) in groups.items():
                getattr(f, "set" + acc)(vs, xs)

        return {"real": by_type, "int": by_type, "bool": by_type, "str": f.setString}

    def _bind(self, fn: dict, n_in: int, n_out: int) -> None:
        self._set = fn["fmi3SetFloat64"]
        self._get = fn["fmi3GetFloat64"]
        self._do3 = fn["fmi3DoStep"]
        self._ev = ctypes.c_bool()
        self._term = ctypes.c_bool()
        self._early = ctypes.c_bool()
        self._last = ctypes.c_double()
        self._pev, self._pterm = ctypes.pointer(self._ev), ctypes.pointer(self._term)
        self._pearly, self._plast = ctypes.pointer(self._early), ctypes.pointer(self._last)
        self.step = self._own_step = self._step
        self._fn_addr = {n: ctypes.cast(fn[n], ctypes.c_void_p).value
                         for n in ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")}

    def call_failed(self, call: str, st: int, t: float, h: float, t_end: float | None = None) -> int:
        """The Python path's answer to a hot call made outside it (the C executor): ``st`` >
        Warning from ``call``, or (``t_end`` given) fmi3DoStep's terminateSimulation with the
        outputs valid at ``t_end`` (``_step``'s handlers)."""
        if t_end is not None:
            return self._terminated(t_end)
        return self._bad(call, st)

    def _read_outputs(self) -> int:
        return self._get(self.fmu.component, self._out_vr, self._n_out, self._out_buf, self._n_out)

    def _step(self, t: float, h: float) -> int:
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
            return self._terminated(self._last.value if self._early.value else t + h)
        if st > worst:
            worst = st
        n = self._n_out
        st = self._get(c, self._out_vr, n, self._out_buf, n)
        if st > 1:
            return self._bad("fmi3GetFloat64", st)
        self.vals = self._out_buf[:]
        return st if st > worst else worst


FmiInstance.VERSIONS[3] = Fmi3Instance

"""What every backend shares: FMI status names, :class:`FmuError`, start values grouped by
type, and :class:`Instance` (name, FMU info, last log lines, failure flags, unzipped folder)."""
from __future__ import annotations

from collections import deque

from ..options import DEFAULT as DEFAULT_OPTIONS
from ..vartypes import coerce_value
from .unzip import unzip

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


_INT_TYPES = ("Integer", "Enumeration", "Int32", "Int64", "Int16", "Int8", "UInt8", "UInt16", "UInt32", "UInt64")


def value_kind(t: str) -> tuple[str, type]:
    """(kind real / int / bool / str, the Python conversion) of an FMU variable type."""
    if t in ("Real", "Float64", "Float32"):
        return "real", float
    if t in _INT_TYPES:
        return "int", int
    if t == "Boolean":
        return "bool", bool
    return "str", str


def array_start(info, name: str) -> list:
    """The start values of FMI 3.0 array ``name``, flat in row-major order (modelDescription's
    start attribute; zeros / false where it gives none)."""
    var = info.variables[name]
    kind, conv = value_kind(var.type)
    vals = []
    for e in (v for v in info.variables.values() if v.array == name):
        x = e.start
        if x is None:
            vals.append(conv(0))
        elif kind == "bool":
            vals.append(x in ("true", "1"))
        else:
            vals.append(conv(float(x)) if kind == "real" else conv(x))
    return vals


def array_values(info, name: str, params: dict) -> list:
    """All values of FMI 3.0 array ``name``, flat in row-major order: the scenario's whole
    value (``params[name]``) or the start values, then the scenario's element values."""
    from ..vartypes import flat_array_value

    var = info.variables[name]
    _, conv = value_kind(var.type)
    full = [conv(x) for x in flat_array_value(var, params[name])] if name in params else array_start(info, name)
    for pname, value in params.items():
        e = info.variables[pname]
        if e.array == name:
            full[e.element] = conv(value)
    return full


def start_value_groups(info, params) -> dict[str, tuple[list, list]]:
    """Group start values by type -> {kind: ([vr], [value])}, kind real / int / bool / str; each
    scalar value as its variable's type (vartypes.coerce_value: the scenario's checks made it
    valid).  An FMI 3.0 array given whole (a list) or element-wise (``"y[2]"``) is one value
    reference with the list of all its values (the other elements keep their start)."""
    groups: dict[str, tuple[list, list]] = {}
    arrays: list[str] = []
    for name, value in params.items():
        var = info.variables[name]
        if var.shape or var.array is not None:
            a = name if var.shape else var.array
            if a not in arrays:
                arrays.append(a)
            continue
        kind = value_kind(var.type)[0]
        value, err = coerce_value(var, value)
        if err:
            raise ValueError(f"{name}: {err}")
        g = groups.setdefault(kind, ([], []))
        g[0].append(var.vr)
        g[1].append(value)
    for name in arrays:
        var = info.variables[name]
        g = groups.setdefault(value_kind(var.type)[0], ([], []))
        g[0].append(var.vr)
        g[1].append(array_values(info, name, params))
    return groups


class CHandle:
    """An instance as the C executor drives it (``Instance.c_handle``): FMI major version,
    component pointer, the addresses of its hot functions by FMI name (FMI 2.0: fmi2SetReal,
    fmi2DoStep, fmi2GetReal; 3.0: fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64), the value
    reference arrays and the C double buffers of its inputs and outputs (ctypes arrays the
    executor reads and writes in place: ``in_buf`` / ``out_buf`` stay the instance's own), and
    whether its calls need the GIL held (a pythonfmu FMU's binary)."""

    __slots__ = ("fmi", "component", "functions", "in_vr", "out_vr", "in_buf", "out_buf", "needs_gil")

    def __init__(self, fmi, component, functions, in_vr, out_vr, in_buf, out_buf, needs_gil):
        self.fmi, self.component, self.functions = fmi, component, functions
        self.in_vr, self.out_vr, self.in_buf, self.out_buf = in_vr, out_vr, in_buf, out_buf
        self.needs_gil = needs_gil


class Instance:
    """What both backends keep per instance: name, FMU info, last log lines, failure flags,
    the unzipped folder (own or shared), and the buffers of the per-step values."""

    def __init__(self, name: str, info, unzip_dir: str | None = None):
        self.name = name
        self.info = info
        self.log: deque[str] = deque(maxlen=LOG_LINES)
        self.n_errors = 0           # log messages with status Error or Fatal
        self.failed_call = ""
        self.fatal = False
        # the time the outputs are valid at when the FMU asked to end the simulation
        # (FMI 2.0 fmi2Terminated after Discard, FMI 3.0 terminateSimulation); None otherwise
        self.end_at: float | None = None
        if unzip_dir is None:
            unzip_dir, self._own_dir = unzip(info)
        else:
            self._own_dir = False
        self.unzip_dir = unzip_dir
        self.initialized = False
        self.vals: list[float] = []
        # the outputs as a C double buffer holding the values of ``vals`` after every step
        # and read (all-Real instances of the fmi backend), else None
        self.out_buf = None
        self.options = DEFAULT_OPTIONS    # the run's RunOptions (``create``)
        # the hot calls hold the GIL (a pythonfmu FMU's binary takes it anyway)
        self.keep_gil = False

    @classmethod
    def create(cls, name: str, info, options=None) -> "Instance":
        inst = cls(name, info)
        inst.options = options if options is not None else DEFAULT_OPTIONS
        return inst

    def c_handle(self):
        """What the C executor (``cexec/``) needs to drive this instance without Python, or
        None (this backend or this instance cannot be driven from C): see ``fmi2.py``."""
        return None

    @staticmethod
    def check(scen) -> list[tuple[str, str, str]]:
        return []

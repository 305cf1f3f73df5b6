"""What every backend shares: FMI status names, :class:`FmuError`, start values grouped by
type, and :class:`Instance` (name, FMU info, last log lines, failure flags, unzipped folder)."""
from __future__ import annotations

from collections import deque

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


def start_value_groups(info, params) -> dict[str, tuple[list, list]]:
    """Group start values by type -> {kind: ([vr], [value])}, kind real / int / bool / str."""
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

    @classmethod
    def create(cls, name: str, info) -> "Instance":
        return cls(name, info)

    @staticmethod
    def check(scen) -> list[tuple[str, str, str]]:
        return []

"""Host patterns of tests/fmus/test_host_patterns.py, each run in a fresh Python process.

    python host_patterns.py CASE SPEC.json

Needs only fmpy and numpy (it also runs in the Python 3.12 / 3.13 host venvs,
where this project is not installed).  SPEC.json holds the case's arguments
(FMU paths, input rows, ...).  One JSON object per line on stdout, flushed as
it is produced (a crash still leaves the lines before it); the last line is
{"done": true}.

Cases:
  simulate  fmpy.simulate_fmu on the FMUs in the order given (repeats allowed):
            one line per call with the sha256 of the result or the error.
  two_alive the FMU from one extraction folder alone, then two instances from two
            other folders alive at once, stepped in turn; the first of the two is
            freed and its folder deleted half-way while the second goes on.
  cycles    instantiate / initialise / step / terminate / free, N times, on one
            loaded binary; RSS (VmRSS) after a warm-up and at the end.
  rules     fmi2Reset then a second run; a bad parameter or input with logging
            off and on; step size, communication point, GUID and fmuType
            violations: statuses and messages of each call.
"""
from __future__ import annotations

import ctypes
import gc
import hashlib
import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, addLoggerProxy, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation, fmi2ModelExchange)

OK, ERROR = 0, 3


def emit(**kw) -> None:
    print(json.dumps(kw), flush=True)


class Log:
    """fmi2 callbacks collecting (status, message) of every logger call."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        addLoggerProxy(ctypes.byref(self.cb))

    def _log(self, env, name, status, category, message):
        self.messages.append((int(status), message.decode("utf-8", "replace")))

    def take(self) -> list:
        out, self.messages = self.messages, []
        return out


class Instance:
    """One instance of an extracted FMU, with its statuses recorded instead of raised."""

    def __init__(self, folder: str, md, log: Log | None = None, guid: str | None = None):
        self.md = md
        self.log = log or Log()
        self.fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=folder,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="inst")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]

    def instantiate(self, logging_on: bool = False) -> bool:
        try:
            self.fmu.instantiate(callbacks=self.log.cb, loggingOn=logging_on)
        except Exception:  # noqa: BLE001 - fmpy: "Failed to instantiate model"
            return False
        return True

    def call(self, fn, *args) -> int:
        try:
            fn(*args)
        except FMICallException as err:
            return int(err.status)
        return OK

    def set(self, name: str, value) -> int:
        t, vr = self.types[name], [self.vr[name]]
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Enumeration": self.fmu.setInteger,
                  "Boolean": self.fmu.setBoolean}[t]
        return self.call(setter, vr, [value])

    def init(self, params: dict | None = None, start: float = 0.0) -> int:
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        for k, v in (params or {}).items():
            self.set(k, v)
        return self.call(self.fmu.exitInitializationMode)

    def step(self, t: float, h: float, row=None) -> int:
        if row is not None:
            for name, v in zip(self.inputs, row):
                self.set(name, v)
        return self.call(self.fmu.doStep, t, h)

    def read(self) -> list:
        out = []
        for name in self.outputs:
            get = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Enumeration": self.fmu.getInteger,
                   "Boolean": self.fmu.getBoolean}[self.types[name]]
            out.append(float(get([self.vr[name]])[0]))
        return out

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def run(inst: Instance, rows, dt: float, k0: int = 0, k1: int | None = None) -> list:
    trace = []
    for k in range(k0, len(rows) if k1 is None else k1):
        st = inst.step(k * dt, dt, rows[k])
        trace.append([st] + inst.read())
    return trace


def digest(values) -> str:
    return hashlib.sha256(json.dumps(values).encode()).hexdigest()


# -- cases ----------------------------------------------------------------------------------
def case_simulate(spec):
    for fmu in spec["fmus"]:
        try:
            res = fmpy.simulate_fmu(fmu, stop_time=spec.get("stop_time", 0.5),
                                    output_interval=spec.get("dt", 0.01))
            emit(fmu=fmu, sha256=hashlib.sha256(res.tobytes()).hexdigest(), rows=len(res))
        except Exception as err:  # noqa: BLE001 - the test reports it
            emit(fmu=fmu, error=f"{type(err).__name__}: {err}")


def case_two_alive(spec):
    fmu, rows, dt = spec["fmu"], spec["rows"], spec["dt"]
    md = read_model_description(fmu)
    half = len(rows) // 2
    alone = Instance(extract(fmu), md)
    alone.instantiate()
    alone.init()
    ref = run(alone, rows, dt)
    alone.free()
    folders = [extract(fmu), extract(fmu)]
    a, b = Instance(folders[0], md), Instance(folders[1], md)
    ok = a.instantiate() and b.instantiate()
    a.init(), b.init()
    ta, tb = [], []
    for k in range(half):
        ta += run(a, rows, dt, k, k + 1)
        tb += run(b, rows, dt, k, k + 1)
    a.free()
    shutil.rmtree(folders[0])
    tb += run(b, rows, dt, half)
    b.free()
    emit(instantiated=ok, alone=digest(ref), first=digest(ta), first_ref=digest(ref[:half]),
         second=digest(tb), messages=a.log.take() + b.log.take())


def rss_kib() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def case_cycles(spec):
    fmu, n, warm = spec["fmu"], spec["cycles"], spec["warmup"]
    md = read_model_description(fmu)
    folder = extract(fmu)
    log = Log()
    inst = Instance(folder, md, log)      # the binary stays loaded; raw instantiate / free
    f = inst.fmu
    uri = Path(folder, "resources").as_uri().encode()
    guid = md.guid.encode()
    failures = 0

    def cycle():
        nonlocal failures
        f.component = f.fmi2Instantiate(b"inst", fmi2CoSimulation, guid, uri, ctypes.byref(log.cb), 0, 0)
        if f.component is None:
            failures += 1
            return
        failures += inst.init() != OK
        failures += inst.step(0.0, 0.01) != OK
        f.fmi2Terminate(f.component)
        f.fmi2FreeInstance(f.component)

    for _ in range(warm):
        cycle()
    gc.collect()
    r0 = rss_kib()
    for _ in range(n):
        cycle()
    gc.collect()
    emit(rss0_kib=r0, rss1_kib=rss_kib(), cycles=n, failures=failures, messages=log.take()[:5])


def case_rules(spec):
    fmu, rows, dt = spec["fmu"], spec["rows"], spec["dt"]
    md = read_model_description(fmu)
    folder = extract(fmu)

    def fresh(logging_on=False, **kw):
        inst = Instance(folder, md, **kw)
        ok = inst.instantiate(logging_on)
        return inst, ok

    # fmi2Reset, then the same run again
    inst, _ = fresh()
    inst.init()
    first = run(inst, rows, dt)
    reset = inst.call(inst.fmu.reset)
    inst.init()
    second = run(inst, rows, dt)
    inst.free()
    emit(check="reset", reset_status=reset, same=first == second, steps=len(first))

    # a bad parameter or input, logging off and on
    bad = spec["bad"]
    for logging_on in (False, True):
        inst, _ = fresh(logging_on)
        if bad["kind"] == "parameter":
            st = inst.init({bad["name"]: bad["value"]})
            later = inst.step(0.0, dt, rows[0])
        else:
            inst.init()
            row = list(rows[0])
            row[inst.inputs.index(bad["name"])] = bad["value"]
            st = inst.step(0.0, dt, row)
            later = inst.step(dt, dt, rows[1])
        emit(check="bad", logging_on=logging_on, status=st, later_step=later, messages=inst.log.take())
        inst.free()

    # step size and communication point
    for label, steps in (("zero step", [(0.0, 0.0)]), ("negative step", [(0.0, -dt)]),
                         ("nan step", [(0.0, math.nan)]),
                         ("backwards", [(0.0, dt), (dt, dt), (0.5 * dt, dt)]),
                         ("jump", [(0.0, dt), (3 * dt, dt)]),
                         ("start time", [(dt, dt)]),
                         ("exact", [(k * dt, dt) for k in range(10)])):
        inst, _ = fresh()
        inst.init()
        statuses = [inst.step(t, h, rows[0]) for t, h in steps]
        emit(check="time", label=label, statuses=statuses, messages=inst.log.take())
        inst.free()

    # going back with a saved FMU state is allowed
    inst, _ = fresh()
    inst.init()
    run(inst, rows, dt, 0, 3)
    state = inst.fmu.getFMUstate()
    after = run(inst, rows, dt, 3, 6)
    inst.fmu.setFMUstate(state)
    again = run(inst, rows, dt, 3, 6)
    inst.fmu.freeFMUstate(state)
    inst.free()
    emit(check="state", same=after == again, statuses=[r[0] for r in after + again])

    # GUID and fmuType
    log = Log()
    inst = Instance(folder, md, log, guid="{00000000-0000-0000-0000-000000000000}")
    emit(check="guid", instantiated=inst.instantiate(), messages=log.take())
    log = Log()
    inst = Instance(folder, md, log)
    uri = Path(folder, "resources").as_uri().encode()
    c = inst.fmu.fmi2Instantiate(b"inst", fmi2ModelExchange, md.guid.encode(), uri, ctypes.byref(log.cb),
                                 0, 0)
    emit(check="fmutype", instantiated=c is not None, messages=log.take())
    c = inst.fmu.fmi2Instantiate(b"inst", fmi2CoSimulation, md.guid.encode(), uri, ctypes.byref(log.cb), 0, 0)
    if c is not None:
        inst.fmu.fmi2FreeInstance(c)
    emit(check="cosim", instantiated=c is not None, messages=log.take())


def main() -> None:
    case, spec_file = sys.argv[1], sys.argv[2]
    spec = json.loads(Path(spec_file).read_text())
    tempfile.tempdir = spec.get("tmp") or None   # extraction folders of this case
    globals()[f"case_{case}"](spec)
    emit(done=True)


if __name__ == "__main__":
    main()

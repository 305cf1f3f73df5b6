"""Fast paths against their reference paths: bit-identical results.

* fmus/quadfmu_slave.py: ModelSlave.get_real / set_real (cached attrgetter / dict update)
  against pythonfmu's Fmi2Slave.get_real / set_real on the same instance, for every FMU
  adapter, including single references, repeated and unordered ones, and the fallback
  for references the fast path does not cover (errors as pythonfmu raises them);
* orchestrator/links.py: the block copies of zero-delay inputs (direct_blocks) cover
  every input exactly once;
* orchestrator/backends/fmi2.py: SetReal / DoStep / GetReal through the prototypes without
  argtypes (RunOptions.raw_calls) against fmpy's prototypes, native and pythonfmu FMUs: the
  same CSVs; the C executor without a compiler falls back to the same results;
* fmus/native/quadfmu_pyboot.c: the FMU binary's own fmi2SetReal / fmi2GetReal / fmi2DoStep on
  the instance pythonfmu created, against everything through pythonfmu
  (QUADFMU_PYBOOT_REFERENCE), every adapter's FMU through fmpy: values, statuses, messages.
(The CSV text's fast path: tests/orchestrator/test_results_format.py.)
"""
from __future__ import annotations

import ctypes
import random

import pytest
from pythonfmu import Fmi2Slave

from quadfmu.components import adapters
from orchestrator import cbuild

ADAPTERS = sorted(adapters())   # every FMU script of fmus/ (quadfmu.components)


@pytest.mark.parametrize("script", ADAPTERS)
def test_slave_get_set_real_equal_pythonfmu(script):
    S = adapters()[script]
    fast, ref = S(instance_name="fast"), S(instance_name="ref")
    for s in (fast, ref):
        s.exit_initialization_mode()
    from pythonfmu import Real

    vrs = sorted(vr for vr, v in fast.vars.items() if isinstance(v, Real))
    others = sorted(vr for vr, v in fast.vars.items() if not isinstance(v, Real))   # Integer, Boolean
    for vr in others:   # a Real request naming one of them is refused by both paths
        for s in (fast, ref):
            with pytest.raises(TypeError):
                Fmi2Slave.get_real(s, [vr]) if s is ref else s.get_real([vrs[0], vr])
    rnd = random.Random(1)
    requests = [vrs, vrs[:1], vrs[::-1], [vrs[-1], vrs[0], vrs[-1]], rnd.sample(vrs, min(5, len(vrs)))]
    for req in requests:
        assert fast.get_real(req) == Fmi2Slave.get_real(ref, req)
        assert fast.get_real(list(req)) == Fmi2Slave.get_real(ref, req)   # cached: the same again
    inputs = [vr for vr in vrs if fast.vars[vr].causality.name == "input"]
    for k in range(3):
        vals = [rnd.uniform(-1.0, 1.0) for _ in inputs]
        fast.set_real(inputs, vals)
        Fmi2Slave.set_real(ref, inputs, vals)
        if inputs:
            fast.do_step(0.01 * k, 0.01)
            ref.do_step(0.01 * k, 0.01)
        assert fast.get_real(vrs) == Fmi2Slave.get_real(ref, vrs)
    unknown = max(fast.vars) + 1
    with pytest.raises(KeyError):
        fast.get_real([vrs[0], unknown])
    with pytest.raises(KeyError):
        fast.set_real([unknown], [1.0])
    assert fast.get_real([]) == []


def test_direct_blocks_cover_every_input_once():
    from orchestrator.links import direct_blocks as _direct_blocks

    A, B = object(), object()
    direct = [(0, A, 3), (1, A, 4), (2, A, 9), (3, B, 0), (5, B, 1), (6, B, 2), (4, A, 0), (7, A, 1)]
    single, blocks = _direct_blocks(direct)
    vals = {A: list(range(100, 110)), B: list(range(200, 210))}
    buf = [None] * 8
    for j0, j1, P, g in blocks:
        buf[j0:j1] = g(vals[P])
    for j, P, i in single:
        buf[j] = vals[P][i]
    assert buf == [vals[P][i] for _, P, i in sorted(direct, key=lambda x: x[0])]
    assert len(blocks) == 2 and len(single) == 3


@pytest.mark.parametrize("flavour", ["native", "python"])
def test_fmi2_raw_calls_equal_fmpy_prototypes(tmp_path, monkeypatch, flavour):
    from pathlib import Path

    from orchestrator import RunOptions, run_scenario
    from quadfmu.flavours import flavour_overrides

    scen = Path(__file__).resolve().parents[2] / "scenarios" / "flight_test_asmc.toml"
    ov = flavour_overrides(scen, {"stop": 2.0}, flavour)
    out = {}
    for mode, raw in (("raw", True), ("fmpy", False)):
        d = tmp_path / mode
        res = run_scenario(scen, overrides=ov, out_dir=d, options=RunOptions(executor="compiled", raw_calls=raw))
        assert res.status == "completed", res.message
        out[mode] = {f.name: f.read_bytes() for f in sorted(d.glob("*.csv"))}
    assert out["fmpy"] and out["raw"] == out["fmpy"]


def test_c_executor_without_compiler_falls_back(tmp_path, monkeypatch, capsys):
    """No C compiler (or a failed build): the C executor is not used, one line on stderr says
    why, run.json says which loop ran and why, and the results are the same."""
    from pathlib import Path

    from orchestrator import run_scenario
    from orchestrator.cexec import library
    from quadfmu.flavours import flavour_overrides

    scen = Path(__file__).resolve().parents[2] / "scenarios" / "table1_pid.toml"
    ov = flavour_overrides(scen, {"stop": 1.0}, "native")
    out, used = {}, {}
    for case in ("executor", "no compiler"):
        if case == "no compiler":
            cbuild.forget("cexec")
            monkeypatch.setenv("ORCHESTRATOR_CACHE", str(tmp_path / "cache"))
            monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
        d = tmp_path / case.replace(" ", "_")
        res = run_scenario(scen, overrides=ov, out_dir=d, progress=False)
        assert res.status == "completed", res.message
        out[case] = {f.name: f.read_bytes() for f in sorted(d.glob("*.csv"))}
        used[case] = res.info["executor"]
    assert library() is None and "no-such-cc" in cbuild.NOTES["cexec"]
    cbuild.forget("cexec")
    err = capsys.readouterr().err
    assert err.count("the C executor is not used") == 1 and "the Python path runs" in err
    assert used["executor"]["used"] == "c"
    assert used["no compiler"]["used"] == "compiled" and "no-such-cc" in used["no compiler"]["reason"]
    assert out["executor"] and out["executor"] == out["no compiler"]


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_function_tables_built_once_equal_fmpys(tmp_path, monkeypatch, fmi):
    """backends/fmi.py slave_class: the second instance's function table (names, argtypes,
    restypes) is the one fmpy builds itself, on that instance's own library."""
    from pathlib import Path

    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from orchestrator.backends import fmi as fmib
    from orchestrator.fmuinfo import read_fmu_info

    root = Path(__file__).resolve().parents[2] / "build" / "fmus" / "native"
    path = (root / "fmi3" if fmi == 3 else root) / "Sensor.fmu"
    info = read_fmu_info(path)
    base = FMU3Slave if fmi == 3 else FMU2Slave
    tables = []
    for cached in (True, True, False):
        s = fmib.slave_class(base, cached)(guid=info.guid, unzipDirectory=extract(str(path), str(tmp_path / str(len(tables)))),
                                   modelIdentifier=info.model_identifier, instanceName="s")
        tables.append({n: (f.argnames, f.argtypes, f.restype, ctypes.cast(f, ctypes.c_void_p).value)
                       for n, f in s._functions.items()})
        assert all(ctypes.cast(f, ctypes.c_void_p).value == ctypes.cast(getattr(s.dll, n), ctypes.c_void_p).value
                   for n, f in s._functions.items())
        s.freeLibrary()
    assert base in fmib._FUNCTION_TABLES and len(tables[0]) > 20
    strip = [{n: v[:3] for n, v in t.items()} for t in tables]
    assert list(strip[1]) == list(strip[2]) and strip[1] == strip[2] == strip[0]


# ---- the FMU binary's fast SetReal / GetReal / DoStep (fmus/native/quadfmu_pyboot.c) -------------
def _wrapper_fmu(path, name, reference, monkeypatch, log):
    """A pythonfmu FMU of the project through fmpy, with the wrapper's fast paths or (reference)
    everything through pythonfmu (QUADFMU_PYBOOT_REFERENCE at fmi2Instantiate); its messages
    (status, text) appended to ``log``, every one (logging on)."""
    from component_fmu_helpers import _capturing_callbacks
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    d = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    if reference:
        monkeypatch.setenv("QUADFMU_PYBOOT_REFERENCE", "1")
    else:
        monkeypatch.delenv("QUADFMU_PYBOOT_REFERENCE", raising=False)
    cb = _capturing_callbacks(log)
    fmu.instantiate(loggingOn=True, callbacks=cb)
    fmu._test_callbacks = cb   # kept alive with the instance
    monkeypatch.delenv("QUADFMU_PYBOOT_REFERENCE", raising=False)
    return md, d, fmu


def _fmu_module(folder, name):
    """The FMU's own module ``name`` (imported under its extraction folder's prefix)."""
    import os
    import sys

    for key, m in list(sys.modules.items()):
        if key.endswith("." + name) and os.path.realpath(getattr(m, "__file__", "")).startswith(
                os.path.realpath(folder)):
            return m
    raise AssertionError(f"no module {name} from {folder}")


def _start(fmu):
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def _counted_wrapper_fmus(path, monkeypatch, logs, fmus: dict) -> tuple:
    """The FMU at ``path`` opened twice into ``fmus`` (mode -> (folder, fmu), filled as they open,
    so that the caller frees what opened), "fast" (the wrapper's fast paths) and "reference"
    (every call through pythonfmu), each started, with its slave's get_real / set_real calls
    counted: (model description, {mode: {"get": n, "set": n}})."""
    calls = {}
    for mode in ("fast", "reference"):
        md, d, fmu = _wrapper_fmu(path, "inst", mode == "reference", monkeypatch, logs[mode])
        fmus[mode] = (d, fmu)
        mod = _fmu_module(d, "quadfmu_slave")
        counted = calls[mode] = {"get": 0, "set": 0}
        for kind in ("get", "set"):
            inner = getattr(mod.ModelSlave, f"{kind}_real")

            def wrapped(self, *a, _inner=inner, _kind=kind, _c=counted):
                _c[_kind] += 1
                return _inner(self, *a)
            monkeypatch.setattr(mod.ModelSlave, f"{kind}_real", wrapped)
        _start(fmu)
    return md, calls


def _real_requests(md) -> tuple[list, list]:
    """(the Real inputs' value references, the GetReal requests: the outputs, every Real,
    reversed, one, repeated, and more rotations than the wrapper keeps plans for (NPLANS))."""
    real = [v for v in md.modelVariables if v.type == "Real"]
    ins = [v.valueReference for v in real if v.causality == "input"]
    outs = [v.valueReference for v in real if v.causality == "output"]
    every = [v.valueReference for v in real]
    requests = [outs, every, every[::-1], every[:1], [every[-1], every[0], every[-1]]]
    return ins, requests + [every[k:] + every[:k] for k in range(1, 10)]


def _steps_agree(fmus, ins, requests, steps: int, t0: float, seed: int) -> float:
    """``steps`` steps of 5 ms of every FMU with the same random inputs, every request read after
    each: the same values in every mode.  Returns the time reached."""
    rnd = random.Random(seed)
    got = {m: [] for m in fmus}
    for k in range(steps):
        vals = [rnd.uniform(-1.0, 1.0) for _ in ins]
        for m, (_, fmu) in fmus.items():
            if ins:
                fmu.setReal(ins, vals)
            fmu.doStep(t0 + 0.005 * k, 0.005)
            got[m].append([fmu.getReal(r) for r in requests if r])
    assert got["fast"] == got["reference"]
    return t0 + 0.005 * steps


def _statuses_of_a_raising_model(fmus, script, cls, t: float, monkeypatch) -> dict:
    """The model's step raises from ``t`` on: per mode, two doSteps' outcomes (the error or "OK"),
    then fmi2LastSuccessfulTime and fmi2Terminated."""
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    statuses = {}
    for m, (d, fmu) in fmus.items():
        script_cls = getattr(_fmu_module(d, script), cls.__name__)

        def broken(self, t, dt):
            raise ValueError(f"broken at t = {t!r}")
        monkeypatch.setattr(script_cls, "step", broken)
        statuses[m] = []
        for k in range(2):
            try:
                fmu.doStep(t + 0.005 * k, 0.005)
            except Exception as err:  # noqa: BLE001 - fmpy raises on a status > fmi2Warning
                statuses[m].append(str(err))
            else:
                statuses[m].append("OK")
        statuses[m] += [fmu.getRealStatus(fmi2LastSuccessfulTime), fmu.getBooleanStatus(fmi2Terminated)]
    return statuses


@pytest.mark.parametrize("script", ADAPTERS)
def test_wrapper_set_get_real_equal_pythonfmu(script, fmu_dir, monkeypatch):
    """Every adapter's FMU: the same values through the wrapper's fast SetReal / GetReal / DoStep as
    through pythonfmu (the reference), over steps, repeated, reordered and more distinct arrays than
    the wrapper keeps plans for, an FMU state restored, fmi2Reset, then a step whose model raises:
    the same statuses, messages, last successful time and terminated flag; and the fast
    instance's get_real / set_real are really not called (so the fast path is what was compared)."""
    import shutil

    cls = adapters()[script]
    logs, fmus = {"fast": [], "reference": []}, {}
    try:
        md, calls = _counted_wrapper_fmus(fmu_dir / f"{cls.__name__}.fmu", monkeypatch, logs, fmus)
        ins, requests = _real_requests(md)
        t = _steps_agree(fmus, ins, requests, 12, 0.0, 1)
        states = {m: fmu.getFMUstate() for m, (_, fmu) in fmus.items()}
        _steps_agree(fmus, ins, requests, 3, t, 2)
        for m, (_, fmu) in fmus.items():
            fmu.setFMUstate(states[m])
            fmu.freeFMUstate(states[m])
        _steps_agree(fmus, ins, requests, 3, t, 2)
        for _, fmu in fmus.values():
            fmu.reset()
            _start(fmu)
        t = _steps_agree(fmus, ins, requests, 5, 0.0, 3)
        statuses = _statuses_of_a_raising_model(fmus, script, cls, t, monkeypatch)
        assert statuses["fast"] == statuses["reference"]
        assert "status 3" in statuses["fast"][0] and "status 3" in statuses["fast"][1]
        assert logs["fast"] == logs["reference"]
        assert any("broken at t" in text for _, text in logs["fast"])
        assert calls["reference"]["get"] > 0 and (calls["reference"]["set"] > 0 or not ins)
        # the fast instance called get_real only for the arrays beyond the wrapper's plans
        assert calls["fast"]["set"] == 0
        assert 0 < calls["fast"]["get"] < calls["reference"]["get"]
    finally:
        for d, fmu in fmus.values():
            fmu.terminate()
            fmu.freeInstance()
            shutil.rmtree(d, ignore_errors=True)

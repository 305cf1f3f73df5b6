"""The native framework (fmus/c/) as a host sees it, for every native FMU of build/fmus/native
(FMI 2.0 and 3.0): wrong GUID / token, Model Exchange, bad step sizes and times, instantiate/free
cycles with flat memory, FMU states restored many times and serialised, fmpy's simulate_fmu
repeated in one process, and the rebuild from sources/ by fmpy.build (a foreign host's compile)."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from native_support import NAMES, Driven, assert_bit_identical, native_fmu, run
from test_native import TWIN_CASES

FMI = pytest.mark.parametrize("fmi", [2, 3], ids=["fmi2", "fmi3"])
ERROR = 3


def _case(name, n_max=400):
    """(parameters, times, inputs or None) of the model's last twin case, at most n_max steps."""
    case = TWIN_CASES[name][-1]
    params, stop, h = case[:3]
    times = [k * h for k in range(min(round(stop / h), n_max) + 1)]
    inputs = case[3](times) if len(case) > 3 and case[3] is not None else None
    return params, times, inputs


def _step(f, inputs, times, k):
    if inputs:
        f.set({n: col[k] for n, col in inputs.items()})
    f.step(times[k], times[k + 1] - times[k])


def _logger2(log):
    from component_fmu_helpers import _capturing_callbacks

    return _capturing_callbacks(log)


def _raw_instantiate(path, fmi, kind="cs", token=None):
    """Call the binary's instantiate directly: (instance pointer or None, log, fmu object)."""
    md = read_model_description(str(path))
    log: list = []
    f = Driven(path, name="probe", log=log)   # loads the binary (and a regular instance)
    token = (token or md.guid).encode()
    if fmi == 2:
        from fmpy.fmi2 import fmi2CoSimulation, fmi2ModelExchange

        cb = _logger2(log)
        inst = f.fmu.fmi2Instantiate(b"raw", fmi2ModelExchange if kind == "me" else fmi2CoSimulation, token,
                                     b"file:///tmp", ctypes.byref(cb), 0, 0)
        f._keep = cb
    else:
        from fmpy.fmi3 import fmi3LogMessageCallback

        def logger(env, status, category, message):
            log.append((status, message.decode()))

        cb = fmi3LogMessageCallback(logger)
        f._keep = cb
        if kind == "me":
            fn = f.fmu.dll.fmi3InstantiateModelExchange
            fn.restype = ctypes.c_void_p
            fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
                           ctypes.c_void_p, fmi3LogMessageCallback]
            inst = fn(b"raw", token, None, False, False, None, cb)
        else:
            fn = f.fmu.dll.fmi3InstantiateCoSimulation
            fn.restype = ctypes.c_void_p
            from fmpy.fmi3 import fmi3IntermediateUpdateCallback

            fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
                           ctypes.c_bool, ctypes.c_bool, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                           fmi3LogMessageCallback, fmi3IntermediateUpdateCallback]
            inst = fn(b"raw", token, None, False, False, False, False, None, 0, None, cb,
                      fmi3IntermediateUpdateCallback())
    return inst, log, f


@FMI
@pytest.mark.parametrize("name", NAMES)
def test_wrong_token_and_model_exchange_give_null_with_a_message(fmu_dir, name, fmi):
    path = native_fmu(fmu_dir, name, fmi)
    for kind, token, text in (("cs", "{00000000-0000-0000-0000-000000000000}", "wrong GUID / instantiation token"),
                              ("me", None, "Model Exchange requested")):
        inst, log, f = _raw_instantiate(path, fmi, kind, token)
        try:
            assert not inst, f"{kind}: an instance was returned"
            assert any(status == ERROR and text in m for status, m in log), log
        finally:
            f.close()


@FMI
@pytest.mark.parametrize("name", NAMES)
def test_bad_step_size_and_backward_time_are_errors(fmu_dir, name, fmi):
    params, times, inputs = _case(name)
    f = Driven(native_fmu(fmu_dir, name, fmi), params=params)
    try:
        f.init()
        if inputs:
            f.set({n: col[0] for n, col in inputs.items()})
        f.step(0.0, 0.01)
        for t, h, text in ((0.01, 0.0, "communication step size h = 0.0: must be > 0"),
                           (0.01, -0.01, "communication step size h = -0.01: must be > 0"),
                           (0.01, float("nan"), "communication step size h = nan"),
                           (0.005, 0.01, "communication point t = 0.005 s goes backwards: expected 0.01 s"),
                           (0.02, 0.01, "communication point t = 0.02 s jumps ahead: expected 0.01 s")):
            n = len(f.log)
            with pytest.raises(Exception, match="status 3|Error"):
                f.step(t, h)
            assert any(status == ERROR and text in m for status, m in f.log[n:]), (text, f.log[n:])
        f.step(0.01, 0.01)   # a host error is not a model failure: the instance goes on
    finally:
        f.close()


@FMI
@pytest.mark.parametrize("name", NAMES)
def test_state_restored_many_times_and_serialised(fmu_dir, name, fmi):
    params, times, inputs = _case(name)
    f = Driven(native_fmu(fmu_dir, name, fmi), params=params)
    g = Driven(native_fmu(fmu_dir, name, fmi), params=params, name="other")
    try:
        outs = f.names("output")
        f.init()
        g.init()
        half = len(times) // 2
        for k in range(half):
            _step(f, inputs, times, k)
        get, put = ((f.fmu.getFMUState, f.fmu.setFMUState) if f.fmi3 else (f.fmu.getFMUstate, f.fmu.setFMUstate))
        state = get()

        def rest():
            rows = []
            for k in range(half, len(times) - 1):
                _step(f, inputs, times, k)
                rows.append(f.get(outs))
            return np.array(rows, dtype=float)

        ref = rest()
        for _ in range(20):
            put(state)
            assert_bit_identical(rest(), ref, outs, f"{name} after restoring the state")
        ser = (f.fmu.serializeFMUState if f.fmi3 else f.fmu.serializeFMUstate)(state)
        (f.fmu.freeFMUState if f.fmi3 else f.fmu.freeFMUstate)(state)
        # into another instance: it continues exactly as f did
        s2 = (g.fmu.deserializeFMUState if g.fmi3 else g.fmu.deSerializeFMUstate)(ser)
        (g.fmu.setFMUState if g.fmi3 else g.fmu.setFMUstate)(s2)
        f, g = g, f
        assert_bit_identical(rest(), ref, outs, f"{name} after deserialising into another instance")
        f, g = g, f
        with pytest.raises(Exception):   # a truncated or foreign buffer is refused
            (g.fmu.deserializeFMUState if g.fmi3 else g.fmu.deSerializeFMUstate)(bytes(ser)[:-1])
        md = read_model_description(str(native_fmu(fmu_dir, name, fmi)))
        assert md.coSimulation.canSerializeFMUstate and md.coSimulation.canGetAndSetFMUstate
    finally:
        f.close()
        g.close()


def _rss_kib() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4


@FMI
@pytest.mark.parametrize("name", NAMES)
def test_10000_instantiate_free_cycles_keep_memory_flat(fmu_dir, name, fmi):
    path = native_fmu(fmu_dir, name, fmi)
    md = read_model_description(str(path))
    f = Driven(path)
    try:
        if fmi == 2:
            from fmpy.fmi2 import fmi2CoSimulation

            cb = _logger2([])
            args = (b"cycle", fmi2CoSimulation, md.guid.encode(), b"file:///tmp", ctypes.byref(cb), 0, 0)
            new, free = f.fmu.fmi2Instantiate, f.fmu.fmi2FreeInstance
            setup, enter, leave = (lambda c: f.fmu.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
                                   f.fmu.fmi2EnterInitializationMode, f.fmu.fmi2ExitInitializationMode)
        else:
            from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

            fn = f.fmu.dll.fmi3InstantiateCoSimulation
            fn.restype = ctypes.c_void_p
            fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
                           ctypes.c_bool, ctypes.c_bool, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                           fmi3LogMessageCallback, fmi3IntermediateUpdateCallback]
            args = (b"cycle", md.guid.encode(), None, False, False, False, False, None, 0, None,
                    fmi3LogMessageCallback(), fmi3IntermediateUpdateCallback())
            new, free = fn, f.fmu.dll.fmi3FreeInstance
            free.argtypes = [ctypes.c_void_p]
            ent = f.fmu.dll.fmi3EnterInitializationMode
            ent.argtypes = [ctypes.c_void_p, ctypes.c_bool, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                            ctypes.c_double]
            ext = f.fmu.dll.fmi3ExitInitializationMode
            ext.argtypes = [ctypes.c_void_p]
            setup, enter, leave = (lambda c: 0), (lambda c: ent(c, False, 0.0, 0.0, False, 0.0)), ext

        def cycles(n):
            for _ in range(n):
                c = new(*args)
                assert c
                setup(c), enter(c), leave(c)
                free(c)

        cycles(2000)   # warm-up: the allocator's pools, ctypes' caches
        before = _rss_kib()
        cycles(10_000)
        growth = (_rss_kib() - before) * 1024 / 10_000
        assert growth < 16, f"{name}: RSS grew {growth:.1f} bytes per instantiate/free cycle"
    finally:
        f.close()


def test_simulate_fmu_three_times_in_one_process_then_another_fmu(fmu_dir):
    """fmpy's own simulate_fmu: each native FMU three times (identical results), and two
    different native FMUs one after the other in the same process."""
    results = {}
    for name in NAMES:
        params, times, _ = _case(name, n_max=200)   # inputs at their start values
        runs = [simulate_fmu(str(native_fmu(fmu_dir, name)), start_values=params, stop_time=times[-1],
                             output_interval=times[1]) for _ in range(3)]
        for r in runs[1:]:
            assert r.tobytes() == runs[0].tobytes(), name
        results[name] = runs[0]
    for name in NAMES:   # and again after the others ran
        params, times, _ = _case(name, n_max=200)
        again = simulate_fmu(str(native_fmu(fmu_dir, name)), start_values=params, stop_time=times[-1],
                             output_interval=times[1])
        assert again.tobytes() == results[name].tobytes(), name


@FMI
@pytest.mark.parametrize("name", NAMES)
def test_rebuilt_from_sources_by_fmpy_gives_the_same_outputs(fmu_dir, name, fmi, tmp_path):
    """A host on another platform compiles sources/ (fmpy.build.build_platform_binary, CMake):
    here, on a copy with binaries/ stripped, the rebuilt binary computes the same outputs.  fmpy's
    CMakeLists links no libm: the one-line fix of fmus/c/README.md (CMAKE_C_STANDARD_LIBRARIES)
    makes the binary name libm.so.6 as it needs, so it loads in a host without libm too."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed (fmpy.build needs it)")
    from fmpy.build import build_platform_binary

    path = native_fmu(fmu_dir, name, fmi)
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as z:
        z.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake",
                          cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    if shutil.which("readelf"):
        so = next((unzipped / "binaries").rglob("*.so"))
        dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
        assert "[libm.so.6]" in dyn, dyn
    rebuilt = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in sorted(unzipped.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(unzipped).as_posix())
    params, times, inputs = _case(name)
    names, a = run(path, params, times, inputs)
    _, b = run(rebuilt, params, times, inputs)
    assert_bit_identical(b, a, names, f"{name} rebuilt from sources")

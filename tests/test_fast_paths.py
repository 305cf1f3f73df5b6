"""Fast paths against their reference paths (issue 8): bit-identical results.

* fmus/quadfmu_slave.py: ModelSlave.get_real / set_real (cached attrgetter / dict update)
  against pythonfmu's Fmi2Slave.get_real / set_real on the same instance, for every FMU
  adapter, including single references, repeated and unordered ones, and the fallback
  for references the fast path does not cover (errors as pythonfmu raises them);
* controllers/mrac.py: the unrolled RK4 of the adaptive laws (sigma_mod = 0) against the
  generic _rk4 through _rhs, on a noisy closed loop;
* orchestrator/links.py: the block copies of zero-delay inputs (direct_blocks) cover
  every input exactly once;
* orchestrator/backends/fmi2.py: SetReal / DoStep / GetReal in one call of the C step helper
  (backends/cstep.py) and through the prototypes without argtypes (RAW_CALLS) against fmpy's
  prototypes, native and pythonfmu FMUs: the same CSVs (the helper's failure paths, and the
  lean loop's one C call per point: tests/test_lean_loop.py).
(The plant's fast path: tests/test_plant_fast_path.py; the CSV text's: tests/test_results_format.py.)
"""
from __future__ import annotations

import ctypes
import random

import pytest
from pythonfmu import Fmi2Slave

from quadfmu.components import adapters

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


def test_mrac_fast_rk4_is_bit_identical_to_reference():
    from controllers.mrac import MRACController
    from controllers.trajectories import make_trajectory
    from plant.quadrotor import Quadrotor

    def fly(fast: bool, params: dict):
        rnd = random.Random(3)
        q = Quadrotor({"ground_contact": 0.0})
        c = MRACController(params)
        c.fast_path = fast
        traj = make_trajectory({"trajectory": 1})
        out, t = [], 0.0
        for k in range(2000):
            dt = 0.005 if k % 4 else 0.0037
            meas = [v + rnd.gauss(0.0, 0.01) for v in q.outputs()[:16]]
            o = c.step(t, dt, meas, traj.at(t)[:12])
            out.append(o + tuple(x for st in c.s for x in st))
            q.set_inputs(*o[:4])
            q.step(t, dt)
            t += dt
        return out

    tight = {"mass_hat": 0.9, "Pi_Phi_1_max_z": 0.5, "Pi_Phi_1_max_att": 0.2, "Pi_Phi_max": 1e-4,
             "mass_factor": 1.001, "ref_rates": 1.0}   # projection active on every kind of entry
    for params in ({}, {"mass_hat": 0.9, "Ixx_hat": 0.016}, {"init_nominal": 0.0, "projection": 0.0}, tight):
        assert fly(True, params) == fly(False, params)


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

    from orchestrator import run_scenario
    from orchestrator.backends import fmi2
    from quadfmu.native import flavour_overrides

    scen = Path(__file__).resolve().parents[1] / "scenarios" / "flight_test_asmc.toml"
    from orchestrator.backends import cstep

    ov = flavour_overrides(scen, {"stop": 2.0}, flavour)
    out = {}
    assert cstep.library() is not None, cstep.NOTE      # the machine has a C compiler (CI too)
    for mode, raw, helper in (("c helper", True, True), ("raw", True, False), ("fmpy", False, False)):
        monkeypatch.setattr(fmi2, "RAW_CALLS", raw)
        monkeypatch.setattr(cstep, "ENABLED", helper)
        d = tmp_path / mode.replace(" ", "_")
        res = run_scenario(scen, overrides=ov, out_dir=d)
        assert res.status == "completed", res.message
        out[mode] = {f.name: f.read_bytes() for f in sorted(d.glob("*.csv"))}
    assert out["fmpy"] and out["c helper"] == out["fmpy"] and out["raw"] == out["fmpy"]


def test_c_step_helper_without_compiler_falls_back(tmp_path, monkeypatch, capsys):
    """No C compiler (or a failed build): the helper is not used, one line on stderr says why,
    and the run takes the Python path with the same results."""
    from pathlib import Path

    from orchestrator import run_scenario
    from orchestrator.backends import cstep
    from quadfmu.native import flavour_overrides

    scen = Path(__file__).resolve().parents[1] / "scenarios" / "table1_pid.toml"
    ov = flavour_overrides(scen, {"stop": 1.0}, "native")
    out = {}
    for case in ("helper", "no compiler"):
        if case == "no compiler":
            monkeypatch.setattr(cstep, "_LIB", [])
            monkeypatch.setattr(cstep, "NOTE", [])
            monkeypatch.setenv("ORCHESTRATOR_CACHE", str(tmp_path / "cache"))
            monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
        d = tmp_path / case.replace(" ", "_")
        res = run_scenario(scen, overrides=ov, out_dir=d, progress=False)
        assert res.status == "completed", res.message
        out[case] = {f.name: f.read_bytes() for f in sorted(d.glob("*.csv"))}
    assert cstep.library() is None and "no-such-cc" in cstep.NOTE[0]
    err = capsys.readouterr().err
    assert err.count("the C step helper is not used") == 1 and "the Python path runs" in err
    assert out["helper"] and out["helper"] == out["no compiler"]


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

    root = Path(__file__).resolve().parents[1] / "build" / "fmus" / "native"
    path = (root / "fmi3" if fmi == 3 else root) / "Sensor.fmu"
    info = read_fmu_info(path)
    base = FMU3Slave if fmi == 3 else FMU2Slave
    tables = []
    for cached in (True, True, False):
        monkeypatch.setattr(fmib, "CACHE_FUNCTION_TABLES", cached)
        s = fmib.slave_class(base)(guid=info.guid, unzipDirectory=extract(str(path), str(tmp_path / str(len(tables)))),
                                   modelIdentifier=info.model_identifier, instanceName="s")
        tables.append({n: (f.argnames, f.argtypes, f.restype, ctypes.cast(f, ctypes.c_void_p).value)
                       for n, f in s._functions.items()})
        assert all(ctypes.cast(f, ctypes.c_void_p).value == ctypes.cast(getattr(s.dll, n), ctypes.c_void_p).value
                   for n, f in s._functions.items())
        s.freeLibrary()
    assert base in fmib._FUNCTION_TABLES and len(tables[0]) > 20
    strip = [{n: v[:3] for n, v in t.items()} for t in tables]
    assert list(strip[1]) == list(strip[2]) and strip[1] == strip[2] == strip[0]

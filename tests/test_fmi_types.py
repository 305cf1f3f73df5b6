"""Every FMI 2.0 type through the orchestrator (issue 18): Integer, Boolean, Enumeration and
Real outputs recorded (numbers as numbers, Booleans 0/1), connected, used in stop
conditions; every type settable as a start value; values equal to fmpy.simulate_fmu's."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator import ScenarioError, load_scenario, run_scenario
from orchestrator_support import generic_fmus, write_scenario

OUTS = ["x", "y", "n", "mi", "phase", "odd", "nb"]


@pytest.fixture(scope="module")
def fmus():
    f = generic_fmus()
    if "Typed2" not in f:
        pytest.skip("no C compiler")
    return f


def _run(tmp_path, text, name="s", **kw):
    res = run_scenario(write_scenario(tmp_path, text, f"{name}.toml"), out_dir=tmp_path / name,
                       progress=False, **kw)
    return res


def test_every_type_recorded_and_set_equal_fmpy(fmus, tmp_path):
    from fmpy import simulate_fmu

    fmu = fmus["Typed2"]
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 128
parameters = {{ k = 2.0, m = 4, b = true, label = "xyz" }}
"""
    res = _run(tmp_path, text)
    assert res.status == "completed", res.message
    d = res.load()["a"]
    ref = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1 / 128, output=OUTS,
                       start_values={"k": 2.0, "m": 4, "b": True, "label": "xyz"})
    assert np.array_equal(d["time"], ref["time"])
    for v in OUTS:                                    # every numeric output, by default
        assert np.array_equal(d[v], ref[v].astype(float)), v
    lines = (res.out_dir / "a.csv").read_text().splitlines()
    assert lines[0] == "time [s],x,y,n,mi,phase,odd,nb"
    row = lines[4].split(",")                         # t = 3/128: n = 3, mi = 12, phase 1, odd, not b
    assert row[3:] == ["3", "12", "1", "1", "0"], row


CONNECTED = """
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 128
record = ["n", "odd"]
[instances.b]
fmu = "{fmu}"
rate = 128
record = ["n", "mi", "nb"]
[[connections]]
from = "a.n"
to = "b.m"
[[connections]]
from = "a.odd"
to = "b.b"
[[stop_when]]
expr = "a.n >= 10 and b.nb == 0"
status = "stopped"
"""


@pytest.mark.parametrize("backend_algorithm", ["gauss-seidel", "jacobi"])
def test_integer_and_boolean_connections_and_stop_condition(fmus, tmp_path, backend_algorithm):
    text = f'algorithm = "{backend_algorithm}"\n' + CONNECTED.format(fmu=fmus["Typed2"])
    res = _run(tmp_path, text)
    assert res.status == "stopped", res.message
    d = res.load()
    n = d["b"]["n"]
    k = np.arange(len(n))
    # b's step from t_k reads a's values at t_k (a.n = k, a.odd = k odd)
    assert np.array_equal(d["b"]["mi"][1:], (k[:-1] * k[1:]).astype(float))
    assert np.array_equal(d["b"]["nb"][1:], (k[:-1] % 2 == 0).astype(float))
    # the run stops at the first point where both hold (evaluated after each step)
    t_stop = res.t_end
    i = int(round(t_stop * 128))
    assert i >= 10 and d["a"]["n"][i] >= 10 and d["b"]["nb"][i] == 0
    assert all(not (d["a"]["n"][j] >= 10 and d["b"]["nb"][j] == 0) for j in range(i))


def test_python_backend_records_integers_like_fmi(fmus, tmp_path):
    text = f"""
stop = 0.1
[instances.t]
fmu = "{fmus['TypedIO']}"
rate = 50
"""
    a = _run(tmp_path, text, "fmi", backend="fmi")
    b = _run(tmp_path, text, "py", backend="python")
    assert a.status == b.status == "completed", (a.message, b.message)
    fa, fb = (r.out_dir / "t.csv" for r in (a, b))
    assert "count" in fa.read_text().splitlines()[0]
    assert fa.read_text() == fb.read_text()


@pytest.mark.parametrize("extra, needle", [
    ('[[connections]]\nfrom = "a.odd"\nto = "b.m"\n', "type mismatch"),
    ('[[connections]]\nfrom = "a.tag"\nto = "b.u"\n', "a.tag"),
])
def test_incompatible_connections_refused_at_load(fmus, tmp_path, extra, needle):
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmus['Typed2']}"
rate = 100
[instances.b]
fmu = "{fmus['Typed2']}"
rate = 100
""" + extra
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, text))
    assert any(needle in p for p in e.value.problems), e.value.problems


def test_string_not_recorded(fmus, tmp_path):
    text = f'stop = 1.0\n[instances.a]\nfmu = "{fmus["Typed2"]}"\nrate = 100\nrecord = ["tag"]\n'
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, text))
    assert any("a.tag is String" in p for p in e.value.problems), e.value.problems


FMI3_OUTS = ["x", "n", "big", "m", "odd", "f32", "mode", "u32"]


def test_fmi3_scalar_types_equal_fmpy(fmus, tmp_path):
    from fmpy import simulate_fmu

    fmu = fmus["Typed3"]
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 128
parameters = {{ k = 2.0, i16 = -5, u8 = 200, u = 0.25 }}
"""
    res = _run(tmp_path, text)
    assert res.status == "completed", res.message
    d = res.load()["a"]
    start = {"k": 2.0, "i16": -5, "u8": 200, "u": 0.25}
    ref = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1 / 128, output=FMI3_OUTS, start_values=start)
    assert np.array_equal(d["time"], ref["time"])
    for v in FMI3_OUTS:
        if v == "big":      # 2**60 + n: exact in the CSV text, not as a float64 column
            continue
        assert np.array_equal(d[v], ref[v].astype(float)), v
    lines = (res.out_dir / "a.csv").read_text().splitlines()
    assert lines[0] == "time [s]," + ",".join(FMI3_OUTS)
    big = [int(r.split(",")[3]) for r in lines[1:]]
    assert big == [int(b) for b in ref["big"]]        # UInt64 to the last digit


@pytest.mark.parametrize("fmu, needle", [
    ("Array3", "array variable(s) y not supported"),
    ("Clocked3", "clocks are not supported (Clock variable(s) tick)"),
])
def test_fmi3_arrays_and_clocks_refused_at_load(fmus, tmp_path, fmu, needle):
    text = f'stop = 1.0\n[instances.a]\nfmu = "{fmus[fmu]}"\nrate = 100\n'
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, text))
    hits = [p for p in e.value.problems if needle in p]
    assert len(hits) == 1 and "instances.a.fmu" in hits[0], e.value.problems


def test_fmu_requested_end_stops_the_run_as_fmpy(fmus, tmp_path):
    """An FMU that asks to end the simulation (FMI 2.0: Discard from fmi2DoStep with
    fmi2Terminated) ends the run "stopped" (exit code 0) with its last row at
    fmi2LastSuccessfulTime, the rows fmpy.simulate_fmu gives."""
    from fmpy import simulate_fmu

    fmu = fmus["Typed2"]
    text = f'stop = 1.0\n[instances.a]\nfmu = "{fmu}"\nrate = 128\nparameters = {{ stop_after = 5 }}\n'
    res = _run(tmp_path, text)
    assert res.status == "stopped" and res.exit_code == 0, res.message
    assert "requested the end of the simulation at t=0.0390625 s" in res.message
    assert res.t_end == 5 / 128 and res.info["status"]["instance"] == "a"
    d = res.load()["a"]
    ref = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1 / 128, output=OUTS,
                       start_values={"stop_after": 5})
    assert len(d["time"]) == len(ref) == 6
    assert np.array_equal(d["time"], ref["time"])
    for v in OUTS:
        assert np.array_equal(d[v], ref[v].astype(float)), v

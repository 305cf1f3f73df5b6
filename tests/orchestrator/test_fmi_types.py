"""Every FMI 2.0 type through the orchestrator: Integer, Boolean, Enumeration and
Real outputs recorded (numbers as numbers, Booleans 0/1), connected, used in stop
conditions; String outputs recorded (quoted) and connected; every type settable as a start
value; values equal to fmpy.simulate_fmu's."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator import ScenarioError, load_scenario, run_scenario
from orchestrator_support import c_fmus_or_skip, write_scenario

OUTS = ["x", "y", "n", "mi", "phase", "odd", "nb"]


@pytest.fixture(scope="module")
def fmus():
    return c_fmus_or_skip()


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
    for v in OUTS:                                    # every output, by default
        assert np.array_equal(d[v], ref[v].astype(float)), v
    assert list(d["tag"]) == ["xyz"] * 3 + ["xyz!"] * 126      # the String output (n > 2 from t = 3/128)
    lines = (res.out_dir / "a.csv").read_text().splitlines()
    assert lines[0] == "time,x,y,n,mi,phase,odd,nb,tag"
    row = lines[4].split(",")                         # t = 3/128: n = 3, mi = 12, phase 1, odd, not b
    assert row[3:] == ["3", "12", "1", "1", "0", '"xyz!"'], row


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


def test_python_backend_records_integers_and_strings_like_fmi(fmus, tmp_path):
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
    assert list(a.load()["t"]["word"][-2:]) == ['a,"b" 4', 'a,"b" 5']    # a String output, quoted in the CSV


def test_strings_connected_and_quoted_in_the_csv(fmus, tmp_path):
    """a.tag -> b.note (String -> String); a label with a quote, a comma and a line break is
    written as one RFC 4180 field and read back unchanged; a String stop condition is refused."""
    label = 'say "hi", then\nbye'
    text = f"""
stop = 0.05
[instances.a]
fmu = "{fmus['Typed2']}"
rate = 100
record = ["n", "tag"]
parameters = {{ label = "say \\"hi\\", then\\nbye" }}
[instances.b]
fmu = "{fmus['Typed2']}"
rate = 100
record = ["tag", "n"]
[[connections]]
from = "a.tag"
to = "b.note"
"""
    res = _run(tmp_path, text)
    assert res.status == "completed", res.message
    d = res.load()
    a_tag = [label] * 3 + [label + "!"] * 3              # at t = 0, 0.01, ..., 0.05 (standard semantics)
    assert list(d["a"]["tag"]) == a_tag
    # b's step from t reads a's tag at t (its value after the step is stamped t + h)
    assert list(d["b"]["tag"]) == ["abc"] + ["abc" + x for x in a_tag[:2]] + ["abc!" + x for x in a_tag[2:5]]
    assert np.array_equal(d["a"]["n"], np.arange(6.0))
    raw = (res.out_dir / "a.csv").read_text()
    assert '\n0.01,1,"say ""hi"", then\nbye"\n' in raw, raw
    bad = text + '[[stop_when]]\nexpr = "a.tag == 1"\n'
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, bad, "bad.toml"))
    assert any("a.tag is String" in p and "stop_when[0].expr" in p for p in e.value.problems), e.value.problems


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
    assert lines[0] == "time," + ",".join(FMI3_OUTS)
    big = [int(r.split(",")[3]) for r in lines[1:]]
    assert big == [int(b) for b in ref["big"]]        # UInt64 to the last digit


@pytest.mark.parametrize("fmu, needle", [
    ("Clocked3", "clocks are not supported (Clock variable(s) tick)"),
])
def test_fmi3_clocks_refused_at_load(fmus, tmp_path, fmu, needle):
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


ARRAY_OUTS = ["x[1]", "x[2]", "k[1]", "k[2]", "k[3]", "flags[1]", "flags[2]", "s"]


def _element(ref, name):
    base, idx = name.split("[")
    return ref[base][:, int(idx[:-1]) - 1]


def test_fmi3_arrays_element_wise_equal_fmpy(fmus, tmp_path):
    """Array3: arrays recorded element-wise (x[1], x[2], ...: 1-based, row-major), a parameter
    array set whole (A, nested lists) and an input array element-wise (u[2]: u[1] keeps its
    start), every value bit-identical to fmpy.simulate_fmu's at 128 Hz."""
    from fmpy import simulate_fmu

    fmu = fmus["Array3"]
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 128
parameters = {{ A = [[2.0, 0.5], [0.0, 1.0]], "u[2]" = 0.25 }}
"""
    res = _run(tmp_path, text)
    assert res.status == "completed", res.message
    d = res.load()["a"]
    ref = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1 / 128,
                       start_values={"A": [2.0, 0.5, 0.0, 1.0], "u": [0.5, 0.25]})
    assert list(d) == ["time"] + ARRAY_OUTS
    assert np.array_equal(d["time"], ref["time"])
    for v in ARRAY_OUTS:
        r = ref[v] if "[" not in v else _element(ref, v)
        assert np.array_equal(d[v], r.astype(float)), v
    h = 1 / 128
    assert d["x[1]"][1] == 1.0 + h * (2.0 * 0.5 + 0.5 * 0.25 - 1.0)
    assert (res.out_dir / "a.csv").read_text().splitlines()[0] == "time," + ",".join(ARRAY_OUTS)


def test_fmi3_array_elements_connected_stop_condition_and_fmu_end(fmus, tmp_path):
    fmu = fmus["Array3"]
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 128
record = ["k"]
[instances.b]
fmu = "{fmu}"
rate = 128
record = ["x[1]"]
parameters = {{ stop_after = 20 }}
[[connections]]
from = "a.x[1]"
to = "b.u[2]"
[[stop_when]]
expr = "a.k[3] >= 30 and a.flags[1]"
"""
    res = _run(tmp_path, text)
    assert res.status == "stopped" and "stop condition" in res.message, res.message
    d = res.load()
    assert res.t_end == 11 / 128 and list(d["a"]) == ["time", "k[1]", "k[2]", "k[3]"]   # k[3] = 33, odd
    h = 1 / 128
    assert d["b"]["x[1]"][1] == 1.0 + h * (1.0 * 0.5 + 2.0 * 1.0 - 1.0)      # u[2] = a.x[1](0) = 1
    # the FMU's own end (terminateSimulation) before the condition: stopped at 5 steps
    res = _run(tmp_path, text.replace("stop_after = 20", "stop_after = 5"), "end")
    assert res.status == "stopped" and "requested the end" in res.message, res.message
    assert res.t_end == 5 / 128 and len(res.load()["b"]["time"]) == 6


@pytest.mark.parametrize("fmu, extra, needle", [
    ("Typed2", '[[connections]]\nfrom = "a.odd"\nto = "b.m"\n', "type mismatch"),
    ("Typed2", '[[connections]]\nfrom = "a.tag"\nto = "b.u"\n', "type mismatch: a.tag is String but b.u is Real"),
    ("Array3", "[instances.a.parameters]\nn = 3\n", "a.n is a structural parameter (the size of array(s) A, u, x)"),
    ("Array3", '[instances.a.parameters]\nA = [1.0, 2.0]\n', "a.A: expected an array of 2x2 values"),
    ("Array3", '[[connections]]\nfrom = "a.x"\nto = "b.u"\n', "a.x is an array (2); connections link single values"),
    ("Array3", '[[stop_when]]\nexpr = "a.x > 1"\n', "a.x is Float64 (an array)"),
])
def test_incompatible_use_refused_at_load(fmus, tmp_path, fmu, extra, needle):
    """Type mismatches, a String into a Real, and the misuse of FMI 3.0 arrays: one line each."""
    text = f"""
stop = 1.0
[instances.a]
fmu = "{fmus[fmu]}"
rate = 100
[instances.b]
fmu = "{fmus[fmu]}"
rate = 100
""" + extra
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, text))
    assert sum(needle in p for p in e.value.problems) == 1, e.value.problems


def test_fmi3_requested_end_on_the_float64_path(fmus, tmp_path):
    """Counter3 (Float64 only: the raw ctypes path; start-of-step semantics, declared) sets
    terminateSimulation in its 3rd step: the run ends stopped with that step's row, stamped t
    (start-of-step; a standard instance's would be stamped t + h)."""
    text = f'stop = 1.0\n[instances.g]\nfmu = "{fmus["Counter3"]}"\nrate = 10\nparameters = {{ stop_after = 3.0 }}\n'
    res = _run(tmp_path, text)
    assert res.status == "stopped" and res.exit_code == 0 and "requested the end" in res.message, res.message
    d = res.load()["g"]
    assert res.t_end == 0.2 and list(d["n"]) == [1.0, 2.0, 3.0] and list(d["time"]) == [0.0, 0.1, 0.2]

"""Every scenario-validation error: one line naming file, line/key, problem and fix; exit code 2."""
from __future__ import annotations

import argparse

import pytest

from orchestrator import ScenarioError, load_scenario
from orchestrator.cli import add_run_subcommands
from orchestrator_support import generic_fmus, write_scenario


@pytest.fixture(scope="session")
def fmus():
    return generic_fmus()


BASE = """stop = 1.0

[instances.src]
fmu = "{ClockSource}"
rate = 100

[instances.c]
fmu = "{ClockConsumer}"
rate = 50

[instances.t]
fmu = "{TypedIO}"
rate = 50

[instances.t2]
fmu = "{TypedIO}"
rate = 50
"""


def problems(fmus, tmp_path, extra: str, base: str = BASE, overrides=None) -> list[str]:
    text = base.format(**{k: str(v) for k, v in fmus.items()}) + extra
    path = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as ei:
        load_scenario(path, overrides)
    for line in ei.value.problems:
        assert "\n" not in line
        assert line.startswith(str(path))
        assert "fix:" in line
    return ei.value.problems


def line_of(text_path, needle):
    for i, ln in enumerate(text_path.read_text().splitlines(), 1):
        if needle in ln:
            return i
    raise AssertionError(needle)


def test_valid_base_scenario_loads(fmus, tmp_path):
    path = write_scenario(tmp_path, BASE.format(**{k: str(v) for k, v in fmus.items()}))
    s = load_scenario(path)
    assert set(s.instances) == {"src", "c", "t", "t2"}


def test_unknown_instance(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "nosuch.time"\nto = "c.u"\n')
    assert len(p) == 1
    assert "unknown instance 'nosuch'" in p[0] and "connections[0].from" in p[0]
    assert "use one of src, c, t, t2" in p[0]
    assert p[0].split(":")[1] == str(line_of(tmp_path / "scenario.toml", "nosuch"))


def test_unknown_variable(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src.tme"\nto = "c.u"\n')
    assert "ClockSource (src) has no variable 'tme'" in p[0]
    assert "use one of its outputs: time" in p[0]


def test_unknown_parameter(fmus, tmp_path):
    extra = "\n[instances.src.parameters]\nofset = 1.0\n"
    p = problems(fmus, tmp_path, extra)
    assert "instances.src.parameters.ofset" in p[0] and "has no variable 'ofset'" in p[0]
    assert "did you mean offset" in p[0]
    assert p[0].split(":")[1] == str(line_of(tmp_path / "scenario.toml", "ofset"))


def test_connection_into_a_non_input(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src.time"\nto = "c.y"\n')
    assert "connection into c.y, which is not an input (causality output)" in p[0]
    assert "connect into one of c's inputs: u" in p[0]


def test_connection_from_a_non_output(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "c.u"\nto = "t.in_m"\n')
    assert "c.u is not an output" in p[0]


def test_input_driven_twice(fmus, tmp_path):
    p = problems(fmus, tmp_path,
                 '\n[[connections]]\nfrom = "src.time"\nto = "c.u"\n\n[[connections]]\nfrom = "t.pos"\nto = "c.u"\n')
    assert len(p) == 1
    assert "input c.u is driven twice (also by connections[0])" in p[0]
    assert "connections[1].to" in p[0]
    assert p[0].split(":")[1] == str([i for i, ln in enumerate((tmp_path / "scenario.toml").read_text()
                                                              .splitlines(), 1) if 'to = "c.u"' in ln][1])


def test_type_mismatch(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "t.count"\nto = "c.u"\n')
    assert "type mismatch: t.count is Integer but c.u is Real" in p[0]


def test_unit_mismatch(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "t.pos"\nto = "t2.in_s"\n')
    assert "unit mismatch: t.pos is in 'm' but t2.in_s expects 's'" in p[0]


def test_units_match_or_one_side_has_none(fmus, tmp_path):
    text = BASE.format(**{k: str(v) for k, v in fmus.items()}) + \
        '\n[[connections]]\nfrom = "t.pos"\nto = "t2.in_m"\n\n[[connections]]\nfrom = "src.time"\nto = "t.in_s"\n'
    load_scenario(write_scenario(tmp_path, text))


@pytest.mark.parametrize("rate", ["0", "-5", '"-1/2"'])
def test_rate_not_positive(fmus, tmp_path, rate):
    base = BASE.replace("rate = 50\n\n[instances.t]", f"rate = {rate}\n\n[instances.t]")
    p = problems(fmus, tmp_path, "", base=base)
    assert "instances.c.rate: rate must be > 0 Hz" in p[0]
    assert p[0].split(":")[1] == str(line_of(tmp_path / "scenario.toml", f"rate = {rate}"))


def test_period_not_positive(fmus, tmp_path):
    base = BASE.replace("rate = 50\n\n[instances.t]", "period = 0.0\n\n[instances.t]")
    p = problems(fmus, tmp_path, "", base=base)
    assert "period must be > 0 s" in p[0]


def test_negative_delay(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src.time"\nto = "c.u"\ndelay = -0.001\n')
    assert "connections[0].delay: negative delay -0.001" in p[0] and "use a delay >= 0 s" in p[0]
    assert p[0].split(":")[1] == str(line_of(tmp_path / "scenario.toml", "delay = -0.001"))


def test_missing_fmu_file(fmus, tmp_path):
    base = BASE.replace('"{ClockConsumer}"', '"../build/fmus/NoSuch.fmu"', 1)
    p = problems(fmus, tmp_path, "", base=base)
    assert "instances.c.fmu: FMU file not found: '../build/fmus/NoSuch.fmu'" in p[0]
    assert "build the FMUs" in p[0]
    assert p[0].split(":")[1] == str(line_of(tmp_path / "scenario.toml", "NoSuch"))


def test_unknown_keys_everywhere(fmus, tmp_path):
    base = BASE.replace("stop = 1.0", "stop = 1.0\nstpo = 2").replace("rate = 100", "rate = 100\nrat = 3")
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src.time"\nto = "c.u"\ndelai = 0.1\n', base=base)
    joined = "\n".join(p)
    assert len(p) == 3
    assert "stpo: unknown key 'stpo'" in joined
    assert "instances.src.rat: unknown key 'rat'" in joined
    assert "connections[0].delai: unknown key 'delai'" in joined


def test_algebraic_loop_is_named(fmus, tmp_path):
    extra = '\n[[connections]]\nfrom = "c.y"\nto = "t.in_m"\n\n[[connections]]\nfrom = "t.pos"\nto = "c.u"\n'
    p = problems(fmus, tmp_path, extra)
    assert "algebraic loop among direct-feedthrough instances: c -> t -> c" in p[0]
    assert "add a delay > 0" in p[0]
    # a delay on one link breaks the loop
    ok = BASE.format(**{k: str(v) for k, v in fmus.items()}) + extra + "delay = 0.02\n"
    load_scenario(write_scenario(tmp_path, ok, "ok.toml"))
    # in Jacobi mode every instance reads the previous point's values: no algebraic loop
    jacobi = BASE.format(**{k: str(v) for k, v in fmus.items()}) + extra
    load_scenario(write_scenario(tmp_path, jacobi, "jacobi.toml"), {"algorithm": "jacobi"})


def test_bad_stop_expression(fmus, tmp_path):
    p = problems(fmus, tmp_path, '\n[[stop_when]]\nexpr = "__import__(\'os\').system(\'x\') or c.y > 1"\n')
    assert "stop_when[0].expr" in p[0] and "not allowed" in p[0]
    p = problems(fmus, tmp_path, '\n[[stop_when]]\nexpr = "c.nope > 1"\n')
    assert "'c' has no numeric variable 'nope'" in p[0]


def test_bad_override(fmus, tmp_path):
    p = problems(fmus, tmp_path, "", overrides={"nosuch.mass": 1.0})
    assert "--set nosuch.mass" in p[0] and "unknown instance 'nosuch'" in p[0]
    p = problems(fmus, tmp_path, "", overrides={"c.rate": 0})
    assert "--set c.rate" in p[0] and "rate must be > 0" in p[0]


def test_all_problems_are_reported_together(fmus, tmp_path):
    extra = ('\n[[connections]]\nfrom = "src.time"\nto = "c.y"\n'
             '\n[[connections]]\nfrom = "t.count"\nto = "t2.in_m"\ndelay = -1\n')
    p = problems(fmus, tmp_path, extra, overrides={"c.rate": -1})
    assert len(p) == 4


def test_cli_exit_code_2_and_nothing_run(fmus, tmp_path, capsys):
    path = write_scenario(tmp_path, BASE.format(**{k: str(v) for k, v in fmus.items()})
                          + '\n[[connections]]\nfrom = "src.time"\nto = "c.y"\n')
    parser = argparse.ArgumentParser()
    add_run_subcommands(parser.add_subparsers(dest="cmd"))
    out = tmp_path / "run"
    args = parser.parse_args(["run", str(path), "--out", str(out), "--quiet"])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert "not an input" in err and "nothing was run" in err
    assert not out.exists()


def test_grouped_connections(fmus, tmp_path):
    base = BASE.format(**{k: str(v) for k, v in fmus.items()})
    ok = base + '\n[[connections]]\nfrom = "src"\nto = "c"\nvars = { time = "u" }\ndelay = 0.01\n'
    s = load_scenario(write_scenario(tmp_path, ok, "ok.toml"), {"connections[src->c].delay": 0.02})
    (c,) = s.connections
    assert (c.src, c.src_var, c.dst, c.dst_var) == ("src", "time", "c", "u")
    assert float(c.delay) == 0.02
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src"\nto = "c"\nvars = "*"\n')
    assert "no output of src has the name of an input of c" in p[0]
    p = problems(fmus, tmp_path, '\n[[connections]]\nfrom = "src.time"\nto = "c"\nvars = "*"\n')
    assert "a grouped connection (with vars) connects two instances" in p[0]


def test_scenario_values_as_the_variable_types():
    """vartypes.coerce_value, the one conversion of a scenario value (load checks, start values,
    SSP export): integral floats for Integer and Enumeration (seed = 1.0 is 1, from sweeps and
    tunings), an Enumeration item by name or value and nothing else, 0 / 1 for Booleans."""
    from orchestrator.model import Variable
    from orchestrator.vartypes import coerce_value

    def var(t, items=None):
        return Variable("v", 0, t, "parameter", "fixed", None, None, None, items=items)

    integer, enum, boolean = var("Integer"), var("Enumeration", {"hover": 0, "spiral": 1}), var("Boolean")
    assert coerce_value(integer, 3) == (3, None) and coerce_value(integer, 3.0) == (3, None)
    assert type(coerce_value(integer, 3.0)[0]) is int
    for bad, says in ((1.5, "expected an integer, got 1.5"), (True, "expected an integer"),
                      ("3", "expected an integer"), (2 ** 31, "outside the Integer range")):
        assert says in coerce_value(integer, bad)[1]
    assert coerce_value(enum, "spiral") == (1, None) == coerce_value(enum, 1.0)
    assert coerce_value(enum, 7)[1] == "7 is not an item of its enumeration (items: hover = 0, spiral = 1)"
    assert "'circle' is not an item" in coerce_value(enum, "circle")[1]
    assert coerce_value(var("Enumeration"), 7) == (7, None)   # no declared items known: any integer
    assert [coerce_value(boolean, x)[0] for x in (True, 0, 1.0, False)] == [True, False, True, False]
    assert "expected true or false" in coerce_value(boolean, 2)[1]
    assert coerce_value(var("Real"), 2) == (2.0, None) and "expected a number" in coerce_value(var("Real"), True)[1]

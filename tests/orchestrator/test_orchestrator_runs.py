"""Failures, backend equality, FMI 3.0, the CLI and the run directory."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
import pytest

from orchestrator import load_run, run_scenario
from orchestrator import observers as observers_mod
from orchestrator.cli import add_run_subcommands
from orchestrator_support import generic_fmus, write_scenario


@pytest.fixture(scope="session")
def fmus():
    return generic_fmus()


def fmt(text, fmus, **kw):
    return text.format(**{k: str(v) for k, v in fmus.items()}, **kw)


FAIL = """
name = "fail"
stop = 2.0
[instances.src]
fmu = "{ClockSource}"
rate = 100
[instances.bad]
fmu = "{Failing}"
rate = 50
parameters = {{ fail_at = 0.5, mode = {mode} }}
[instances.c]
fmu = "{ClockConsumer}"
rate = 100
[instances.x]
fmu = "{Integrator}"
continuous = true
[[connections]]
from = "src.time"
to = "bad.u"
[[connections]]
from = "bad.y"
to = "c.u"
[[connections]]
from = "src.time"
to = "x.u"
"""


@pytest.mark.parametrize("backend", ["fmi", "python"])
@pytest.mark.parametrize("mode,status,text", [
    (0, "Discard", "deliberate failure at t=0.5"),
    (1, "Fatal", "deliberate exception at t=0.5"),
    (2, "OK", None),
])
def test_failing_fmu_leaves_complete_run_json_and_partial_csvs(fmus, tmp_path, backend, mode, status, text):
    scen = write_scenario(tmp_path, fmt(FAIL, fmus, mode=mode))
    res = run_scenario(scen, out_dir=tmp_path / "run", backend=backend)
    # the process is alive (we are here), the run is failed at t = 0.5 by 'bad'
    assert res.status == "failed" and res.exit_code == 1
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    st = info["status"]
    assert st["state"] == "failed" and st["instance"] == "bad" and st["t"] == 0.5
    assert st["fmi_status"] == status
    if text:
        assert any(text in line for line in st["log"]), st["log"]
    else:
        assert "non-finite output y" in st["message"]
    assert info["finished_at"] and info["wall_time_s"] is not None and info["exit_code"] == 1
    assert info["instances"]["bad"]["sha256"] and info["instances"]["bad"]["guid"]
    data = load_run(tmp_path / "run")
    # everything computed before the failure is on disk
    assert data["bad"]["time"][-1] == 0.48
    assert data["c"]["time"][-1] <= 0.5
    assert data["src"]["time"][-1] == 0.5
    assert len(data["x"]["time"]) > 10
    # unzip folders are removed
    assert not [p for p in os.listdir(tmp_path) if p.startswith("fmpy")]


def test_failure_at_initialization(fmus, tmp_path):
    scen = write_scenario(tmp_path, fmt(FAIL, fmus, mode=0))
    res = run_scenario(scen, out_dir=tmp_path / "run", overrides={"bad.fail_at": 0.0})
    assert res.status == "failed" and res.info["status"]["t"] == 0.0


def test_interrupt_finishes_run_dir_and_reraises(fmus, tmp_path, monkeypatch):
    scen = write_scenario(tmp_path, fmt(FAIL, fmus, mode=0))
    calls = {"n": 0}
    orig = observers_mod.CsvRecorder.register

    def register(self, name, names, units, floats=False):
        row = orig(self, name, names, units, floats)

        def counted(t, values):          # a Ctrl-C at the 40th row recorded (inside the loop)
            calls["n"] += 1
            if calls["n"] == 40:
                raise KeyboardInterrupt
            return row(t, values)
        return counted if row is not None else None

    monkeypatch.setattr(observers_mod.CsvRecorder, "register", register)
    with pytest.raises(KeyboardInterrupt):
        run_scenario(scen, out_dir=tmp_path / "run", overrides={"bad.fail_at": 10.0})
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["status"]["state"] == "interrupted" and info["exit_code"] == 130   # the exit code of an interrupted process
    assert 0 < info["status"]["t"] < 2.0


MIX = """
name = "mix"
stop = 3.0
seed = 3
[instances.src]
fmu = "{ClockSource}"
rate = 1000
[instances.x]
fmu = "{Integrator}"
continuous = true
[instances.c150]
fmu = "{ClockConsumer}"
rate = 150
[instances.c250]
fmu = "{ClockConsumer}"
rate = 250
phase = 0.001
[instances.c200]
fmu = "{ClockConsumer}"
rate = 200
[[connections]]
from = "src.time"
to = "x.u"
[[connections]]
from = "x.x"
to = "c150.u"
[[connections]]
from = "x.t_now"
to = "c250.u"
delay = 0.007
[[connections]]
from = "src.time"
to = "c200.u"
delay = 0.002
jitter = 0.004
"""


@pytest.mark.parametrize("algo", ["gauss-seidel", "jacobi"])
def test_backends_are_bit_identical(fmus, tmp_path, algo):
    scen = write_scenario(tmp_path, fmt(MIX, fmus).replace('seed = 3', f'seed = 3\nalgorithm = "{algo}"'))
    a = run_scenario(scen, out_dir=tmp_path / "fmi", backend="fmi")
    b = run_scenario(scen, out_dir=tmp_path / "py", backend="python")
    assert a.status == b.status == "completed"
    for name in ("src", "x", "c150", "c250", "c200"):
        fa = (tmp_path / "fmi" / f"{name}.csv").read_bytes()
        fb = (tmp_path / "py" / f"{name}.csv").read_bytes()
        assert fa == fb, name
        assert len(fa) > 100
    # and the CSV text is exact: floats round-trip
    d = load_run(tmp_path / "fmi")
    assert d["c150"]["time"][3] == 3 / 150


def test_python_backend_refuses_non_pythonfmu(fmus, tmp_path):
    from orchestrator import ScenarioError

    text = fmt("stop = 1.0\n[instances.g]\nfmu = \"{Counter3}\"\nrate = 10\n", fmus)
    scen = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as ei:
        run_scenario(scen, out_dir=tmp_path / "run", backend="python")
    assert "not a pythonfmu FMU" in str(ei.value)


FMI3 = """
stop = 1.0
[instances.src]
fmu = "{ClockSource}"
rate = 200
[instances.g]
fmu = "{Counter3}"
rate = 100
parameters = {{ k = 3.0 }}
[instances.c]
fmu = "{ClockConsumer}"
rate = 100
[[connections]]
from = "src.time"
to = "g.u"
[[connections]]
from = "g.y"
to = "c.u"
"""


def test_fmi3_fmu_runs(fmus, tmp_path):
    if "Counter3" not in fmus:
        pytest.skip("no C compiler to build the FMI 3.0 test FMU")
    scen = write_scenario(tmp_path, fmt(FMI3, fmus))
    res = run_scenario(scen, out_dir=tmp_path / "run")
    assert res.status == "completed", res.message
    assert res.info["instances"]["g"]["fmi_version"] == "3.0"
    d = res.load()
    t = d["g"]["time"]
    assert len(t) == 100
    assert np.array_equal(d["g"]["t_step"], t)
    assert np.array_equal(d["g"]["y"], 3.0 * t)      # k * (src time at t), src stepped first
    assert np.array_equal(d["c"]["y"], 3.0 * t)      # and c reads it at the same t


def test_cli_run_and_info(fmus, tmp_path, capsys):
    scen = write_scenario(tmp_path, fmt(FAIL, fmus, mode=0))
    parser = argparse.ArgumentParser()
    add_run_subcommands(parser.add_subparsers(dest="cmd"),
                        summary_hook=lambda r: f"hook saw {r.status}")
    args = parser.parse_args(["run", str(scen), "--out", str(tmp_path / "ok"), "--set", "bad.fail_at=5",
                              "--engine", "inprocess"])
    assert args.func(args) == 0
    cap = capsys.readouterr()
    assert "COMPLETED" in cap.out and "hook saw completed" in cap.out
    assert "real time" in cap.err                       # the progress bar
    args = parser.parse_args(["run", str(scen), "--out", str(tmp_path / "bad"), "--quiet"])
    assert args.func(args) == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "deliberate failure" in out
    args = parser.parse_args(["info", str(fmus["TypedIO"])])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "in_m" in out and "input" in out and " m " in out
    args = parser.parse_args(["info", str(tmp_path / "nope.fmu")])
    assert args.func(args) == 2


@pytest.mark.parametrize("backend", ["fmi", "python"])
def test_error_logged_during_initialization_fails_at_start(fmus, tmp_path, backend):
    """An FMU that logs an error in exitInitializationMode but returns OK fails the run at t0."""
    text = fmt('stop = 1.0\n[instances.a]\nfmu = "{InitLog}"\nrate = 10\n', fmus)
    res = run_scenario(write_scenario(tmp_path, text), out_dir=tmp_path / "run", backend=backend)
    assert res.status == "failed" and res.t_end == 0.0
    assert "logged an error during initialization" in res.message and "bad parameter" in res.message


def test_fingerprint_changes_with_overrides(fmus, tmp_path):
    from orchestrator import load_scenario

    scen = write_scenario(tmp_path, fmt(FAIL, fmus, mode=0))
    a = load_scenario(scen).fingerprint()
    assert a == load_scenario(scen).fingerprint()
    assert a != load_scenario(scen, {"bad.fail_at": 0.7}).fingerprint()


def test_many_instantiations_of_a_thin_pythonfmu_module_in_one_process(fmus, tmp_path):
    """pythonfmu 0.7.0 drops one reference to the FMU module's namespace per fmi2Instantiate;
    without the backend's compensation the second instance of this FMU segfaults the host.
    Run in a subprocess so that a regression fails this test, not the test session."""
    import subprocess
    import sys

    text = "stop = 0.1\n" + "".join(f'[instances.t{k}]\nfmu = "{fmus["Thin"]}"\nrate = 100\n' for k in range(6))
    scen = write_scenario(tmp_path, text)
    code = (f"import gc, orchestrator as o\n"
            f"for k in range(3):\n"
            f"    r = o.run_scenario({str(scen)!r}, out_dir={str(tmp_path)!r} + f'/r{{k}}')\n"
            f"    assert r.status == 'completed', r.message\n"
            f"    gc.collect()\n"
            f"print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[2])
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stdout + proc.stderr[-2000:]
    assert load_run(tmp_path / "r2")["t5"]["n"][-1] == 10.0


def test_every_registered_algorithm_keeps_the_contract(fmus, tmp_path):
    """Each algorithm of the registry reads every due instance before stepping it, steps each
    exactly once, and runs a mixed-rate scenario with delays, jitter and a continuous instance."""
    from orchestrator import algorithms

    assert algorithms.ALGORITHMS == tuple(algorithms.REGISTRY) and algorithms.DEFAULT == "gauss-seidel"
    for name, alg in algorithms.REGISTRY.items():
        assert alg.name == name and isinstance(alg.loop_fix, str)
        calls = []
        alg.point(["a", "b", "c"], 7, lambda I, t: calls.append(("read", I, t)),
                  lambda I, t: calls.append(("step", I, t)))
        assert sorted(calls) == sorted((k, i, 7) for k in ("read", "step") for i in "abc"), name
        assert all(calls.index(("read", i, 7)) < calls.index(("step", i, 7)) for i in "abc"), name
        scen = write_scenario(tmp_path, fmt(MIX, fmus).replace('seed = 3', f'seed = 3\nalgorithm = "{name}"'))
        res = run_scenario(scen, out_dir=tmp_path / f"run-{name}")
        assert res.status == "completed" and res.info["algorithm"] == name
        assert res.info["instances"]["c150"]["rows"] == 3 * 150


def test_backend_choices_come_from_the_registry():
    import argparse

    from orchestrator.backends import BACKENDS
    from orchestrator.cli import add_run_subcommands, engines

    parser = argparse.ArgumentParser()
    add_run_subcommands(parser.add_subparsers())
    ENGINES = engines()
    assert sorted(ENGINES.values()) == sorted(BACKENDS)     # every backend has its --engine name
    for engine, name in ENGINES.items():
        assert parser.parse_args(["run", "x.toml", "--engine", engine]).backend == name
        assert parser.parse_args(["run", "x.toml", "--backend", name]).backend == name   # the old option
    for bad in ("--engine", "--backend"):
        with pytest.raises(SystemExit):
            parser.parse_args(["run", "x.toml", bad, "no-such-backend"])


def _same_data(a: dict, b: dict) -> bool:
    def same(x, y):
        return x.dtype == y.dtype and (x.tolist() == y.tolist() if x.dtype == object else x.tobytes() == y.tobytes())
    return list(a) == list(b) and all(list(a[k]) == list(b[k]) and all(same(a[k][v], b[k][v]) for v in a[k])
                                      for k in a)


TYPED = """
stop = 0.5
[instances.a]
fmu = "{Typed2}"
rate = 128
parameters = {{ label = "say \\"hi\\", then" }}
"""


@pytest.mark.parametrize("text", ["MIX", "FAIL", "TYPED"])
def test_recording_in_memory_gives_what_the_csvs_load_to(fmus, tmp_path, text):
    """recording="memory" (a sweep's runs) and "both": RunResult.data holds exactly the arrays
    load_run reads back from the CSVs, also of a run that fails midway and for Integer, Boolean
    and String outputs."""
    src = {"MIX": lambda: fmt(MIX, fmus), "FAIL": lambda: fmt(FAIL, fmus, mode=1),
           "TYPED": lambda: fmt(TYPED, fmus)}[text]()
    scen = write_scenario(tmp_path, src)
    ref = run_scenario(scen, out_dir=tmp_path / "csv")
    both = run_scenario(scen, out_dir=tmp_path / "both", recording="both")
    mem = run_scenario(scen, out_dir=tmp_path / "mem", recording="memory")
    assert ref.status == both.status == mem.status == ("failed" if text == "FAIL" else "completed")
    assert ref.data is None and _same_data(ref.load(), load_run(tmp_path / "csv"))
    assert _same_data(both.data, load_run(tmp_path / "csv")) and _same_data(mem.data, both.data)
    assert all(len(v["time"]) > 10 for v in mem.data.values())
    assert not list((tmp_path / "mem").glob("*.csv"))     # memory: run.json only
    info = json.loads((tmp_path / "mem" / "run.json").read_text())
    assert info["recording"] == "memory" and all(i["csv"] is None for i in info["instances"].values())
    assert [i["rows"] for i in info["instances"].values()] == [
        i["rows"] for i in json.loads((tmp_path / "csv" / "run.json").read_text())["instances"].values()]
    with pytest.raises(ValueError, match="recording="):
        run_scenario(scen, out_dir=tmp_path / "bad", recording="parquet")

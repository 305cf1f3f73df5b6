"""The lean master loop (orchestrator/lean.py) against the reference loop (RunOptions executor "reference"):
the same CSV bytes and the same run.json (without its volatile fields) on every kind of
schedule: multirate with a phase and a delay, jitter, Gauss-Seidel and Jacobi chains, a
continuous instance on a merged grid, a stop condition and failures inside the periodic part,
a shipped scenario through both backends; and the schedule's periodic part is found for every
shipped scenario (else the shipped runs would silently take the reference loop).

The compiled points on C FMUs (tests/fmus_generic/creal2.c; C_CASES, also run through the C
executor by tests/orchestrator/test_cexec.py) against the whole reference (RunOptions.reference()): direct
copies and histories, a pythonfmu FMU between C ones, several rates, a delay, both algorithms,
a stop condition, and every failure kind: fmi2SetReal, fmi2DoStep (Error, Fatal), fmi2GetReal
failing, the FMU's request to end the simulation (Discard with fmi2Terminated), a NaN output,
finite outputs whose sum overflows, huge finite outputs, Warnings."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator import RunOptions, algorithms, load_scenario, loop, run_scenario
from orchestrator.lean import compile_lean, schedule
from orchestrator.plan import make_plan
from orchestrator_support import generic_fmus, write_scenario
from orchestrator.runinfo import stable_info
from test_orchestrator_runs import FAIL
from test_orchestrator_timing import CHAIN, CLOCK, INTEG, JITTER

ROOT = Path(__file__).resolve().parents[2]

STOP = CHAIN + """
[[stop_when]]
expr = "b.y > 0.5 and abs(a.y) < 10"
after = 0.1
status = "crashed"
"""


@pytest.fixture(scope="module")
def fmus():
    return generic_fmus()


def _run(scen, out: Path, lean: bool, monkeypatch, **kw):
    compiled = []

    def spy(*a, **k):
        compiled.append(compile_lean(*a, **k))
        return compiled[-1]

    monkeypatch.setattr(loop, "compile_lean", spy)
    res = run_scenario(scen, out_dir=out, options=RunOptions(executor="compiled" if lean else "reference"), **kw)
    if lean:   # the periodic part did run compiled (else the comparison would prove nothing)
        assert compiled and compiled[0] is not None and compiled[0].cycles > 1
    files = {f.name: f.read_bytes() for f in sorted(out.glob("*.csv"))}
    return res, files, stable_info(json.loads((out / "run.json").read_text()))


def _same(scen, tmp_path, monkeypatch, **kw):
    a = _run(scen, tmp_path / "lean", True, monkeypatch, **kw)
    b = _run(scen, tmp_path / "ref", False, monkeypatch, **kw)
    assert a[1] and a[1] == b[1]
    assert a[2] == b[2]
    return a[0]


CASES = {"clock": (CLOCK, {"stop": 1.0}), "jitter": (JITTER.replace("{seed}", "3"), {}),
         "chain-gs": (CHAIN.replace("{algo}", "gauss-seidel"), {}),
         "chain-jacobi": (CHAIN.replace("{algo}", "jacobi"), {}),
         "continuous": (INTEG, {}), "stop-condition": (STOP.replace("{algo}", "gauss-seidel"), {}),
         "fails": (FAIL.replace("{mode}", "0"), {}), "raises": (FAIL.replace("{mode}", "1"), {}),
         "nan": (FAIL.replace("{mode}", "2"), {})}


@pytest.mark.parametrize("case", sorted(CASES))
def test_lean_equals_reference(fmus, tmp_path, monkeypatch, case):
    text, ov = CASES[case]
    scen = write_scenario(tmp_path, text.format(**{k: str(v) for k, v in fmus.items()}))
    res = _same(scen, tmp_path, monkeypatch, overrides=ov or None)
    if case in ("fails", "raises", "nan"):
        assert res.status == "failed" and res.t_end == 0.5
    if case == "stop-condition":
        assert res.status == "crashed" and res.t_end == 0.51


@pytest.mark.parametrize("backend", ["fmi", "python"])
def test_lean_equals_reference_shipped_flight_test(tmp_path, monkeypatch, backend):
    # two rates (250 / 150 Hz), a delayed jittered link, a continuous plant, stop conditions
    scen = ROOT / "scenarios" / "flight_test_asmc.toml"
    _same(scen, tmp_path, monkeypatch, overrides={"stop": 2.0}, backend=backend)


@pytest.mark.parametrize("scenario", sorted(p.name for p in (ROOT / "scenarios").glob("*.toml")))
def test_every_shipped_schedule_has_a_compiled_periodic_part(scenario):
    scen = load_scenario(ROOT / "scenarios" / scenario)
    plan = make_plan(scen, algorithms.get(scen.algorithm))
    sched = schedule(list(plan.insts.values()), plan.S, plan.E)
    assert sched is not None
    T, L, cycle, _, _ = sched
    # the periodic part starts within the first cycle and covers all but the last cycle or so
    assert T - plan.S <= L and len(cycle) >= 1


def test_too_short_run_takes_the_reference_loop(fmus):
    text = CHAIN.replace("{algo}", "gauss-seidel").format(**{k: str(v) for k, v in fmus.items()})
    import tomllib

    d = tomllib.loads(text)
    d["stop"] = 0.005    # half a period: no whole cycle
    scen = load_scenario(d)
    plan = make_plan(scen, algorithms.get(scen.algorithm))
    assert schedule(list(plan.insts.values()), plan.S, plan.E) is None


CCHAIN = """
stop = 1.0
algorithm = "{algo}"
[instances.src]
fmu = "{ClockSource}"
rate = 100
[instances.a]
fmu = "{CReal2}"
rate = 100
step_semantics = "{sem}"
[instances.b]
fmu = "{CReal2}"
rate = {rate_b}
step_semantics = "{sem}"
parameters = {{ mode = {mode}, fail_at = 0.5 }}
[instances.c]
fmu = "{CReal2}"
rate = 100
step_semantics = "{sem}"
[instances.d]
fmu = "{ClockConsumer}"
rate = 100
[instances.e]
fmu = "{CReal2}"
rate = 100
step_semantics = "{sem}"
[[connections]]
from = "src.time"
to = "a.u"
[[connections]]
from = "a.y"
to = "b.u"
[[connections]]
from = "b.y"
to = "c.u"
delay = {delay}
[[connections]]
from = "c.x"
to = "d.u"
[[connections]]
from = "d.y"
to = "e.u"
{extra}
"""

C_STOP = """
[[stop_when]]
expr = "e.x > 1.15"
after = 0.3
status = "crashed"
"""

# an instance the C helper cannot step (typed: an Integer recorded) reading a C one, and a stop
# condition reading both
C_TYPED = """
[instances.ty]
fmu = "{Typed2}"
rate = 100
record = ["y", "n"]
[[connections]]
from = "c.x"
to = "ty.u"
[[stop_when]]
expr = "ty.y > 100 or e.x > 1.25"
after = 0.3
status = "crashed"
"""

# name: (algorithm, step semantics, b's rate, b's failure mode, the b -> c delay, extra)
C_CASES = {"gs-direct": ("gauss-seidel", "start-of-step", 100, 0, 0.0, ""),
           "gs-histories": ("gauss-seidel", "standard", 100, 0, 0.0, ""),
           "jacobi": ("jacobi", "standard", 100, 0, 0.0, ""),
           "multirate-delay": ("gauss-seidel", "start-of-step", 50, 0, 0.03, ""),
           "jacobi-multirate-delay": ("jacobi", "start-of-step", 50, 0, 0.02, ""),
           "stop-condition": ("gauss-seidel", "start-of-step", 100, 0, 0.0, C_STOP),
           "dostep-error": ("gauss-seidel", "start-of-step", 100, 1, 0.0, ""),
           "dostep-error-jacobi": ("jacobi", "standard", 100, 1, 0.0, ""),
           "terminate-request": ("gauss-seidel", "start-of-step", 100, 2, 0.0, ""),
           "terminate-request-standard": ("gauss-seidel", "standard", 100, 2, 0.0, ""),
           "nan": ("gauss-seidel", "start-of-step", 100, 3, 0.0, ""),
           "nan-jacobi": ("jacobi", "start-of-step", 50, 3, 0.0, ""),
           "setreal-error": ("gauss-seidel", "start-of-step", 100, 4, 0.0, ""),
           "getreal-error": ("gauss-seidel", "start-of-step", 100, 5, 0.0, ""),
           "warnings": ("gauss-seidel", "start-of-step", 100, 6, 0.0, ""),
           "dostep-fatal": ("gauss-seidel", "start-of-step", 100, 7, 0.0, ""),
           "huge-finite": ("gauss-seidel", "start-of-step", 100, 8, 0.0, ""),
           "unrecorded": ("gauss-seidel", "start-of-step", 100, 0, 0.0, ""),
           "typed-between": ("gauss-seidel", "start-of-step", 100, 0, 0.0, C_TYPED),
           "unrecorded-typed-between": ("gauss-seidel", "start-of-step", 100, 0, 0.0, C_TYPED),
           "unrecorded-typed-between-jacobi": ("jacobi", "standard", 100, 0, 0.0, C_TYPED),
           "unrecorded-jacobi-multirate": ("jacobi", "start-of-step", 50, 0, 0.02, ""),
           "unrecorded-stop-condition": ("gauss-seidel", "start-of-step", 100, 0, 0.0, C_STOP),
           "unrecorded-dostep-error": ("gauss-seidel", "start-of-step", 100, 1, 0.0, ""),
           "unrecorded-nan": ("gauss-seidel", "start-of-step", 100, 3, 0.0, ""),
           "unrecorded-terminate-request": ("gauss-seidel", "standard", 100, 2, 0.0, ""),
           "sum-overflows": ("gauss-seidel", "start-of-step", 100, 9, 0.0, "")}


# "unrecorded*": the C instances record nothing
UNRECORDED = {f"{n}.record": [] for n in "abce"}


def _same_as_reference(scen, tmp_path, overrides=None):
    """The compiled points (the C executor off) against every reference path."""
    a = _run_with(scen, tmp_path / "fast", RunOptions(executor="compiled"), overrides)
    b = _run_with(scen, tmp_path / "ref", RunOptions.reference(), overrides)
    assert a[1] and a[1] == b[1]
    assert a[2] == b[2]
    assert (a[0].status, a[0].message, a[0].t_end) == (b[0].status, b[0].message, b[0].t_end)
    return a[0]


def _run_with(scen, out: Path, options, overrides):
    res = run_scenario(scen, out_dir=out, overrides=overrides, options=options)
    files = {f.name: f.read_bytes() for f in sorted(out.glob("*.csv"))}
    return res, files, stable_info(json.loads((out / "run.json").read_text()))


@pytest.mark.parametrize("case", sorted(C_CASES))
def test_compiled_points_equal_reference_c_fmus(fmus, tmp_path, case):
    if "CReal2" not in fmus:
        pytest.skip("no C compiler for the C test FMU")
    algo, sem, rate_b, mode, delay, extra = C_CASES[case]
    names = {k: str(v) for k, v in fmus.items()}
    text = CCHAIN.format(algo=algo, sem=sem, rate_b=rate_b, mode=mode, delay=delay,
                         extra=extra.format(**names), **names)
    res = _same_as_reference(write_scenario(tmp_path, text), tmp_path,
                             UNRECORDED if case.startswith("unrecorded") else None)
    expect = {0: "completed", 1: "failed", 2: "stopped", 3: "failed", 4: "failed", 5: "failed",
              6: "completed", 7: "failed", 8: "completed", 9: "failed"}[mode]
    if extra:
        expect = "crashed"
    assert res.status == expect, res.message
    call = {1: "fmi2DoStep", 3: "non-finite output", 4: "fmi2SetReal", 5: "fmi2GetReal", 7: "fmi2DoStep",
            9: "non-finite output"}
    if mode in call:
        assert res.message.startswith("b: ") and call[mode] in res.message, res.message
        assert "t=0.5" in res.message or "t=0.51" in res.message or mode == 4, res.message

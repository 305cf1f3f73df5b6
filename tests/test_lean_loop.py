"""The lean master loop (orchestrator/lean.py) against the reference loop (loop.LEAN = False):
the same CSV bytes and the same run.json (without its volatile fields) on every kind of
schedule: multirate with a phase and a delay, jitter, Gauss-Seidel and Jacobi chains, a
continuous instance on a merged grid, a stop condition and failures inside the periodic part,
a shipped scenario through both backends; and the schedule's periodic part is found for every
shipped scenario (else the shipped runs would silently take the reference loop)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator import algorithms, load_scenario, loop, run_scenario
from orchestrator.lean import _schedule, compile_lean
from orchestrator.plan import make_plan
from orchestrator_support import generic_fmus, write_scenario
from orchestrator.runinfo import stable_info
from test_orchestrator_runs import FAIL
from test_orchestrator_timing import CHAIN, CLOCK, INTEG, JITTER

ROOT = Path(__file__).resolve().parents[1]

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
    monkeypatch.setattr(loop, "LEAN", lean)
    compiled = []

    def spy(*a, **k):
        compiled.append(compile_lean(*a, **k))
        return compiled[-1]

    monkeypatch.setattr(loop, "compile_lean", spy)
    res = run_scenario(scen, out_dir=out, **kw)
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
    sched = _schedule(list(plan.insts.values()), plan.S, plan.E)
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
    assert _schedule(list(plan.insts.values()), plan.S, plan.E) is None

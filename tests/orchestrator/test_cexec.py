"""The C executor (orchestrator/cexec/) against the reference loop (RunOptions.reference()):
the same CSV bytes, the same run.json (without its volatile fields) and the same status on
every kind of schedule: Gauss-Seidel and Jacobi, continuous and discrete instances, both step
semantics, phases, a period that does not divide stop, delays, every link model
with both orders and age_to (cexec/linkmodel.c), stop conditions, every failure kind of a C FMU (fmi2SetReal / fmi2DoStep / fmi2GetReal errors, Fatal,
the FMU's request to end the simulation, NaN, a sum that overflows, huge finite outputs),
FMI 3.0 (the project's native-fmi3 FMUs, terminateSimulation); pythonfmu FMUs driven from C
under executor "auto" (the GIL held); the runs it must leave to the Python loop (typed
instances) say why; and the stop-expression machine against Python on values that make
Python raise."""
from __future__ import annotations

import ctypes
import json
import math
import random
from pathlib import Path

import numpy as np
import pytest

from orchestrator import RunOptions, run_scenario
from orchestrator.cexec import library
from orchestrator.cexec import planner as cplanner
from orchestrator.runinfo import stable_info
from orchestrator_support import generic_fmus, write_scenario
from test_lean_loop import C_CASES, C_TYPED, CASES, CCHAIN, UNRECORDED

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fmus():
    return generic_fmus()


def _run(scen, out: Path, options, **kw):
    res = run_scenario(scen, out_dir=out, options=options, **kw)
    files = {f.name: f.read_bytes() for f in sorted(out.glob("*.csv"))}
    info = json.loads((out / "run.json").read_text())
    return res, files, stable_info(info), info.get("executor")


def _same(scen, tmp_path, executor="auto", used="c", **kw):
    """The executor's run equals the reference loop's; ``used``: the loop that must have run."""
    a = _run(scen, tmp_path / "c", RunOptions(executor=executor), **kw)
    b = _run(scen, tmp_path / "ref", RunOptions.reference(), **kw)
    assert a[3]["used"] == used, a[3]
    assert b[3]["used"] == "reference"
    assert a[1] and a[1] == b[1]
    assert a[2] == b[2]
    assert (a[0].status, a[0].message, a[0].t_end) == (b[0].status, b[0].message, b[0].t_end)
    return a[0], a[3]


@pytest.mark.parametrize("case", sorted(C_CASES))
def test_c_fmus_equal_reference(fmus, tmp_path, case):
    """Every schedule and failure of the C chain (tests/fmus_generic/creal2.c), the pythonfmu
    clock source and consumer driven from C with the GIL held (executor "auto")."""
    algo, sem, rate_b, mode, delay, extra = C_CASES[case]
    names = {k: str(v) for k, v in fmus.items()}
    text = CCHAIN.format(algo=algo, sem=sem, rate_b=rate_b, mode=mode, delay=delay,
                         extra=extra.format(**names), **names)
    typed = extra is C_TYPED
    res, ex = _same(write_scenario(tmp_path, text), tmp_path, used="compiled" if typed else "c",
                    overrides=UNRECORDED if case.startswith("unrecorded") else None)
    if typed:
        assert "ty: not an FMI instance on the all-Real" in ex["reason"]
    expect = {0: "completed", 1: "failed", 2: "stopped", 3: "failed", 4: "failed", 5: "failed",
              6: "completed", 7: "failed", 8: "completed", 9: "failed"}[mode]
    assert res.status == ("crashed" if extra else expect), res.message


@pytest.mark.parametrize("case", sorted(CASES))
def test_generic_schedules_equal_reference(fmus, tmp_path, case):
    """The orchestrator's schedule kinds on the pythonfmu test FMUs (executor "auto"), jitter
    included (the connection's link model through cexec/linkmodel.c)."""
    text, ov = CASES[case]
    scen = write_scenario(tmp_path, text.format(**{k: str(v) for k, v in fmus.items()}))
    _same(scen, tmp_path, overrides=ov or None)


PHASES = """
stop = 0.237
algorithm = "{algo}"
[instances.src]
fmu = "{ClockSource}"
rate = 150
phase = 0.004
[instances.a]
fmu = "{CReal2}"
rate = 200
step_semantics = "standard"
phase = 0.001
[instances.b]
fmu = "{CReal2}"
rate = 250
step_semantics = "start-of-step"
[instances.e]
fmu = "{CReal2}"
continuous = true
[instances.c]
fmu = "{CReal2}"
rate = 150
phase = 0.002
[[connections]]
from = "src.time"
to = "a.u"
delay = 0.007
[[connections]]
from = "a.y"
to = "b.u"
[[connections]]
from = "b.y"
to = "e.u"
delay = 0.002
[[connections]]
from = "e.x"
to = "c.u"
"""


@pytest.mark.parametrize("algo", ["gauss-seidel", "jacobi"])
def test_phases_delays_and_a_period_that_does_not_divide_stop(fmus, tmp_path, algo):
    text = PHASES.format(algo=algo, **{k: str(v) for k, v in fmus.items()})
    res, ex = _same(write_scenario(tmp_path, text), tmp_path)
    assert res.status == "completed" and ex["points"] > 3


@pytest.mark.parametrize("flavour,scenario", [("native", "table1_asmc"), ("native", "spiral_pid_faults"),
                                               ("native-fmi3", "table1_smc"), ("native", "flight_test_mrac")])
def test_shipped_native_scenarios_run_in_c(tmp_path, flavour, scenario):
    """executor "auto" takes the C executor for the native flavours (FMI 2.0 and 3.0)."""
    from quadfmu.flavours import flavour_overrides

    path = ROOT / "scenarios" / f"{scenario}.toml"
    res, _ = _same(path, tmp_path, executor="auto", overrides=flavour_overrides(path, {"stop": 1.5}, flavour))
    assert res.status == "completed"


def test_python_flavour_runs_in_c_with_the_gil_held(tmp_path):
    """The pythonfmu FMUs (the python flavour) are driven from C too, the executor called with
    the GIL held (their binary takes it in every call)."""
    path = ROOT / "scenarios" / "table1_pid.toml"
    res, _ = _same(path, tmp_path, overrides={"stop": 0.3})
    assert res.status == "completed"


def test_fmi3_requested_end(fmus, tmp_path):
    if "Counter3" not in fmus:
        pytest.skip("no C compiler for the FMI 3.0 test FMU")
    text = (f'stop = 1.0\n[instances.g]\nfmu = "{fmus["Counter3"]}"\nrate = 10\n'
            'parameters = { stop_after = 3.0 }\n[[stop_when]]\nexpr = "g.n > 5"\n')
    res, _ = _same(write_scenario(tmp_path, text), tmp_path)
    assert res.status == "stopped" and res.t_end == 0.2 and "requested the end" in res.message


def test_signal_ends_the_run_between_batches(fmus, tmp_path, monkeypatch):
    """A SIGINT flag seen after a batch ends the run "interrupted" at the last point done,
    with every row of the points before it."""
    import signal

    from orchestrator import signals

    text = PHASES.format(algo="gauss-seidel", **{k: str(v) for k, v in fmus.items()})
    scen = write_scenario(tmp_path, text)
    from orchestrator.cexec import engine

    monkeypatch.setattr(engine, "BATCH", 7)
    seen = []

    def periodic_hook(t):
        seen.append(t)
        if len(seen) == 3:
            signal.raise_signal(signal.SIGINT)

    from orchestrator import observers

    monkeypatch.setattr(observers.CsvRecorder, "periodic", lambda self, t, orig=observers.CsvRecorder.periodic:
                        (orig(self, t), periodic_hook(t)))
    with pytest.raises(signals.RunInterrupted) as e:
        run_scenario(scen, out_dir=tmp_path / "r", options=RunOptions(executor="auto"))
    res = e.value.result
    assert res.status == "interrupted" and res.info["executor"]["used"] == "c"
    rows = res.load()
    t_end = res.t_end
    assert 0 < t_end < 0.237 and max(rows["b"]["time"]) <= t_end


# ---- the stop-expression machine against Python -------------------------------------------
EXPRS = ["x > 1 and y < 2", "x if y > 0 else -y", "x % y", "x // y", "x ** y", "x / y",
         "-x < y <= 3 < x + 5", "not (x or y)", "(x and y) * 2.5", "abs(x) - min(x, y, 0.5) + max(y, x)",
         "sqrt(x) + log(y)", "log10(x) > exp(y)", "atan2(x, y) + atan2(y, 0.0)", "floor(x) + ceil(y) * 0.5",
         "degrees(x) - radians(y)", "isnan(x) or isfinite(y)", "sin(x) * cos(y) + tan(x) + asin(y) + acos(x) + atan(y)",
         "x ** 2 + y ** -1", "-(x * y)", "x - -3", "pi * x + e - inf * 0.0"]
VALUES = [0.0, -0.0, 1.0, -1.0, 0.5, -2.5, 3.0, 1e308, -1e308, 1e-310, math.inf, -math.inf, math.nan, 7.25, -3.0]


def _machine(exprs):
    """An executor over one instance with outputs (x, y) and one condition per expression."""
    import ast

    lib = library()
    from orchestrator import cexec as cx
    from orchestrator.cexec.exprs import compile_expr

    out = np.zeros(2)
    inst = (cx.Instance * 1)()
    dummy = ctypes.cast(lib.cx_abi_version, ctypes.c_void_p).value
    inst[0].name, inst[0].fmi, inst[0].n_out, inst[0].out_buf = b"v", 2, 2, out.ctypes.data
    for n in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"):
        setattr(inst[0].f, n, dummy)
    ops, conds = [], []
    for e in exprs:
        tree = ast.parse(e, mode="eval").body
        src = ast.unparse(type("R", (ast.NodeTransformer,), {
            "visit_Name": lambda self, n: ast.Name(id={"x": "_a0", "y": "_a1"}.get(n.id, n.id), ctx=ast.Load())})()
            .visit(tree))
        code = compile_expr(f"lambda _a0, _a1: bool({src})", [("v", "x"), ("v", "y")],
                            {("v", "x"): (0, 0), ("v", "y"): (0, 1)})
        conds.append(cx.Cond(0, len(ops), len(code)))
        ops += [cx.ExprOp(o, i, k, 0, v) for o, i, k, v in code]
    p = cx.Plan()
    p.abi, p.n_inst, p.base, p.start, p.stop = cx.ABI, 1, 1, 0, 0
    keep = []
    for name, items, typ in (("conds", conds, cx.Cond), ("expr", ops, cx.ExprOp)):
        arr = (typ * len(items))(*items)
        keep.append(arr)
        setattr(p, name, ctypes.addressof(arr))
        setattr(p, f"n_{name}", len(items))
    err = ctypes.create_string_buffer(256)
    x = lib.cx_new(ctypes.addressof(p), ctypes.addressof(inst), err, 256)
    assert x, err.value
    return lib, x, out, (p, inst, keep)


def test_stop_expressions_evaluate_as_python():
    from orchestrator.conditions import SAFE_FUNCS

    lib, x, out, keep = _machine(EXPRS)
    rnd = random.Random(5)
    pairs = [(a, b) for a in VALUES for b in VALUES] + [(rnd.uniform(-5, 5), rnd.uniform(-5, 5)) for _ in range(300)]
    decided = 0
    try:
        for a, b in pairs:
            out[0], out[1] = a, b
            for k, e in enumerate(EXPRS):
                got = lib.cx_condition(x, k)
                try:
                    want = bool(eval(e, {"__builtins__": {}, **SAFE_FUNCS}, {"x": a, "y": b}))
                except (ArithmeticError, ValueError, TypeError):
                    want = None
                if want is None:
                    assert got == -1, (e, a, b, got)     # Python raises: the host decides
                elif got != -1:
                    assert got == int(want), (e, a, b, got, want)
                    decided += 1
    finally:
        lib.cx_free(x)
    assert decided > 0.9 * len(pairs) * len(EXPRS) * 0.8


@pytest.mark.parametrize("expr", ["hypot(plant.x, plant.y) > 1", "floor(plant.z) + 1 > 0",
                                  "(plant.z > 0) + (plant.x > 0) > 1", "-floor(plant.z) > 0",
                                  "plant.z > 9007199254740993"])
def test_expressions_it_does_not_compile(expr):
    from orchestrator.cexec.exprs import NotCompilable, compile_expr
    from orchestrator.conditions import compile_condition

    src, refs = compile_condition(expr, {"plant": {"x", "y", "z"}})
    with pytest.raises(NotCompilable):
        compile_expr(src, refs, {r: (0, k) for k, r in enumerate(refs)})


def test_rows_kept_as_lists_from_the_executor(fmus, tmp_path):
    """RunOptions(binary_rows=False) with the executor: its row blocks become the lists the
    reference path keeps (RowStore.append_block), the same bytes."""
    text = PHASES.format(algo="jacobi", **{k: str(v) for k, v in fmus.items()})
    scen = write_scenario(tmp_path, text)
    a = _run(scen, tmp_path / "lists", RunOptions(binary_rows=False))
    b = _run(scen, tmp_path / "ref", RunOptions.reference())
    assert a[3]["used"] == "c" and a[1] and a[1] == b[1] and a[2] == b[2]


@pytest.mark.parametrize("order", ["latest", "fifo"])
@pytest.mark.parametrize("name", ["fixed", "jitter", "bernoulli", "gilbert-elliott", "normal", "lognormal",
                                  "trace", "spikes"])
def test_link_models_equal_reference(fmus, tmp_path, name, order):
    """Every link model (test_links_probe's stamp source into a 1 kHz sink, with an
    age_to input), both orders, through cexec/linkmodel.c in the executor: the same bytes."""
    from test_links_probe import scenario

    _same(scenario(fmus, tmp_path, name, order), tmp_path)

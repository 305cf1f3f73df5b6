"""Step semantics (orchestrator/stepsemantics.py): an FMU without the annotation gets the FMI
standard's (outputs after doStep(t, h) valid at t + h, rows stamped so), the same values at the
same time stamps as fmpy.simulate_fmu; the project's FMUs declare start-of-step; a scenario
overrides it per instance."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator import ScenarioError, load_scenario, run_scenario
from orchestrator.fmuinfo import read_fmu_info
from orchestrator_support import c_fmus_or_skip, write_scenario


@pytest.fixture(scope="module")
def fmus():
    return c_fmus_or_skip()


ALONE = """
stop = 1.0
[instances.a]
fmu = "{fmu}"
rate = 100
record = ["x", "y"]
{extra}
"""


def _run(tmp_path, text, name="s"):
    res = run_scenario(write_scenario(tmp_path, text, f"{name}.toml"), out_dir=tmp_path / name, progress=False)
    assert res.status == "completed", res.message
    return res.load()


def test_declared_semantics(fmus, fmu_dir):
    assert read_fmu_info(fmus["Typed2"]).step_semantics == "standard"       # no annotation
    assert read_fmu_info(fmus["ClockSource"]).step_semantics == "start-of-step"
    assert read_fmu_info(fmu_dir / "SMC.fmu").step_semantics == "start-of-step"
    assert read_fmu_info(fmu_dir / "Sensor.fmu").step_semantics == "start-of-step"
    # the plant integrates over the step: its outputs after doStep(t, h) are the state at t + h
    assert read_fmu_info(fmu_dir / "QuadrotorPlant.fmu").step_semantics == "standard"
    for native in (fmu_dir / "native", fmu_dir / "native" / "fmi3"):   # the C twins, FMI 2.0 and 3.0
        if (native / "SMC.fmu").exists():
            assert read_fmu_info(native / "SMC.fmu").step_semantics == "start-of-step"
            assert read_fmu_info(native / "QuadrotorPlant.fmu").step_semantics == "standard"


def test_standard_semantics_equal_fmpy(fmus, tmp_path):
    """At 128 Hz both masters' times and step sizes are exact binary fractions: every value
    bit-identical at the same time stamps.  At 100 Hz fmpy's t = n * 0.01 and h = t_next - t
    differ from the exactly rounded k / 100 and 1 / 100 passed here in the last bits (the
    README's "Time"), so the values agree to a few ulps."""
    from fmpy import simulate_fmu

    fmu = fmus["Typed2"]
    for rate, exact in ((128, True), (100, False)):
        d = _run(tmp_path, ALONE.format(fmu=fmu, extra="").replace("rate = 100", f"rate = {rate}"),
                 f"r{rate}")["a"]
        ref = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1 / rate, output=["x", "y"])
        assert len(d["time"]) == len(ref) == rate + 1
        if exact:
            assert np.array_equal(d["time"], ref["time"])
            assert np.array_equal(d["x"], ref["x"]) and np.array_equal(d["y"], ref["y"])
        else:
            np.testing.assert_allclose(d["time"], ref["time"], rtol=0, atol=1e-15)
            np.testing.assert_allclose(d["x"], ref["x"], rtol=1e-15, atol=0)
            np.testing.assert_allclose(d["y"], ref["y"], rtol=1e-15, atol=0)
        h = 1 / rate
        assert d["x"][0] == 1.0 and d["x"][1] == 1.0 + h * (0.5 - 1.0)   # x(h) is stamped h


def test_start_of_step_override(fmus, tmp_path):
    fmu = fmus["Typed2"]
    std = _run(tmp_path, ALONE.format(fmu=fmu, extra=""), "std")["a"]
    sos = _run(tmp_path, ALONE.format(fmu=fmu, extra='step_semantics = "start-of-step"'), "sos")["a"]
    # the same values, each stamped one step earlier, and no row for the initial outputs
    assert len(sos["time"]) == 100 and sos["time"][0] == 0.0
    assert np.array_equal(sos["x"], std["x"][1:]) and np.array_equal(sos["time"], std["time"][:-1])


def test_connected_standard_instances_read_values_at_the_point(fmus, tmp_path):
    """a.x -> b.u, both standard: b's step from t reads a's value at t (a's previous step's
    output), as a fixed-step master does; recomputed here with the model's arithmetic."""
    fmu = fmus["Typed2"]
    text = f"""
stop = 0.5
[instances.a]
fmu = "{fmu}"
rate = 100
record = ["x"]
[instances.b]
fmu = "{fmu}"
rate = 100
record = ["x"]
[[connections]]
from = "a.x"
to = "b.u"
"""
    for algorithm in ("gauss-seidel", "jacobi"):
        d = _run(tmp_path, f'algorithm = "{algorithm}"\n' + text, algorithm)
        ax, bx = [1.0], [1.0]
        for _ in range(50):
            h = 0.01
            ax_new = ax[-1] + h * (0.5 - ax[-1])
            bx.append(bx[-1] + h * (ax[-1] - bx[-1]))
            ax.append(ax_new)
        assert list(d["a"]["x"]) == ax and list(d["b"]["x"]) == bx, algorithm


def test_standard_producer_breaks_a_loop_and_feeds_a_start_of_step_consumer(fmus, tmp_path):
    """ClockSource (start-of-step) -> Typed2 (standard) is no algebraic loop candidate, and
    a start-of-step consumer of Typed2 at t sees Typed2's value at t."""
    text = f"""
stop = 0.1
[instances.a]
fmu = "{fmus['Typed2']}"
rate = 100
record = ["x"]
[instances.c]
fmu = "{fmus['ClockConsumer']}"
rate = 100
[[connections]]
from = "a.x"
to = "c.u"
"""
    scen = load_scenario(write_scenario(tmp_path, text))
    assert scen.instances["a"].end_of_step and not scen.instances["c"].end_of_step
    assert scen.order == ["c"]


@pytest.mark.parametrize("extra, needle", [
    ('step_semantics = "late"', "step_semantics must be one of"),
    ('continuous = true\nstep_semantics = "start-of-step"', "a continuous instance has standard step semantics"),
])
def test_bad_step_semantics(fmus, tmp_path, extra, needle):
    text = ALONE.format(fmu=fmus["Typed2"], extra=extra).replace("rate = 100\n", "rate = 100\n" if "continuous" not in extra else "")
    with pytest.raises(ScenarioError) as e:
        load_scenario(write_scenario(tmp_path, text))
    assert any(needle in p for p in e.value.problems), e.value.problems


def test_standard_phase_and_a_period_that_does_not_divide_stop(fmus, tmp_path):
    """Defined (orchestrator/README "Step semantics"): a standard instance with phase p has its
    initial row at start + p (its own start time: setupExperiment's), then one row per step
    at t + P; the step from its last point before stop ends after stop, and that row is kept
    (stamped t + P > stop, less than one period after stop)."""
    fmu = fmus["Typed2"]
    text = ALONE.format(fmu=fmu, extra="phase = 0.005").replace("stop = 1.0", "stop = 0.05")
    d = _run(tmp_path, text, "phase")["a"]
    # points 0.005, 0.015, ..., 0.045 (< stop): rows at 0.005 (initial), then t + 0.01
    np.testing.assert_allclose(d["time"], [0.005, 0.015, 0.025, 0.035, 0.045, 0.055], rtol=0, atol=1e-15)
    assert d["time"][0] == 0.005 and d["x"][0] == 1.0 and d["x"][1] == 1.0 + 0.01 * (0.5 - 1.0)
    assert d["time"][-1] > 0.05


def test_ssp_export_notes_and_round_trips_step_semantics(fmus, tmp_path):
    """write_ssp notes a scenario's step_semantics override (an FMU's own declaration travels in
    the FMU); the archive read back gives every instance the same semantics."""
    from orchestrator.ssp import write_ssp

    text = ALONE.format(fmu=fmus["Typed2"], extra='step_semantics = "start-of-step"') + f"""
[instances.b]
fmu = "{fmus['Typed2']}"
rate = 100
"""
    toml = write_scenario(tmp_path, text, "two.toml")
    ssp = tmp_path / "two.ssp"
    notes = write_ssp(toml, ssp)
    assert [n for n in notes if n.startswith("step semantics set by the scenario (a start-of-step;")], notes
    back = load_scenario(ssp)
    assert back.instances["a"].step_semantics == "start-of-step"
    assert back.instances["b"].step_semantics == "standard"
    assert _run(tmp_path, text, "toml")["a"]["x"].tolist() == run_scenario(
        ssp, out_dir=tmp_path / "ssp", progress=False).load()["a"]["x"].tolist()


def test_discrete_plant_is_the_continuous_plant_on_the_same_grid(tmp_path):
    """The plant declares standard semantics (its outputs after doStep(t, h) are the state at
    t + h): run discrete at the controllers' 200 Hz it is stepped after them at each point and
    its rows are stamped t + h, exactly what the continuous plant of the shipped scenarios does
    on that grid: every CSV byte-identical."""
    from pathlib import Path

    hover = Path(__file__).parents[2] / "scenarios" / "hover.toml"
    runs = {}
    for name, extra in (("cont", {}), ("disc", {"plant.continuous": False, "plant.rate": 200})):
        res = run_scenario(hover, overrides={"stop": 1.0, **extra}, out_dir=tmp_path / name, progress=False)
        assert res.status == "completed", res.message
        runs[name] = res.out_dir
    assert load_scenario(hover, {"plant.continuous": False, "plant.rate": 200}).instances["plant"].step_semantics == "standard"
    csvs = sorted(p.name for p in runs["cont"].glob("*.csv"))
    assert "plant.csv" in csvs
    for c in csvs:
        assert (runs["cont"] / c).read_bytes() == (runs["disc"] / c).read_bytes(), c

"""Every shipped scenario through --flavour native and native-fmi3 gives the CSVs of the
Python flavour byte for byte.  A scenario that uses a component
without a C twin yet is skipped, naming it."""
from __future__ import annotations

from pathlib import Path

import pytest

from quadfmu.build import REPO

SCENARIOS = sorted((REPO / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_native_equals_python(fmu_dir, scenario, tmp_path):
    from orchestrator import run_scenario
    from orchestrator.problems import ScenarioError

    from quadfmu.flavours import flavour_overrides

    try:
        native = flavour_overrides(scenario, {}, "native")
    except ScenarioError as e:
        pytest.skip("no twin yet: " + "; ".join(p.split(":")[0] + " " + p.split(":")[1].split("(")[0].strip()
                                                 for p in e.problems))
    runs = {}
    for flavour, ov in (("python", {}), ("native", native),
                        ("native-fmi3", flavour_overrides(scenario, {}, "native-fmi3"))):
        res = run_scenario(scenario, overrides=ov, out_dir=tmp_path / flavour, progress=False)
        runs[flavour] = (res.status, res.t_end, {p.name: p.read_bytes()
                                                  for p in sorted((tmp_path / flavour).glob("*.csv"))})
    status, t_end, csvs = runs["python"]
    assert csvs, "no CSV written"
    for flavour in ("native", "native-fmi3"):
        assert runs[flavour][:2] == (status, t_end), (flavour, runs[flavour][:2], (status, t_end))
        for name, data in csvs.items():
            assert runs[flavour][2][name] == data, f"{scenario.stem}: {flavour} {name} differs from python"



@pytest.mark.parametrize("twin", [None, "native", "native/fmi3"])
def test_a_phased_instance_starts_its_own_time_at_its_first_point(fmu_dir, twin, tmp_path):
    """Both flavours refuse a first doStep later than the setupExperiment start (as the
    Reference FMUs do), so the orchestrator starts a phased discrete instance at start + phase
    (here the trajectory, python flavour and its native twins); its initial outputs are held
    until then."""
    from orchestrator import run_scenario

    ov = {"traj.phase": 0.001, "stop": 0.05}
    if twin:
        ov["traj.fmu"] = str(fmu_dir / twin / "Trajectory.fmu")
    res = run_scenario(REPO / "scenarios" / "table1_pid.toml", overrides=ov,
                       out_dir=tmp_path / "run", progress=False)
    assert res.status == "completed", res.message
    t = res.load()["traj"]["time"]
    assert 0.001 in t.tolist() and t[-1] > 0.04

"""The Python API (quadfmu/api.py): simulate, load, run_sweep; the example in docs/ runs."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import quadfmu
from orchestrator import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
HOVER = ROOT / "scenarios" / "hover.toml"


def test_docs_api_example_runs(fmu_dir, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "docs" / "api_example.py"), str(tmp_path / "ex")],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "sweep: 2 completed, 0 failed" in res.stdout
    assert (tmp_path / "ex" / "hover" / "run.json").exists()
    assert (tmp_path / "ex" / "sweep" / "results.csv").exists()


def test_simulate_a_dict_with_overrides_then_load_the_same_run(fmu_dir, tmp_path):
    scen = tomllib.loads(HOVER.read_text())
    run = quadfmu.simulate(scen, {"ctrl.mass_hat": 1.1}, stop_time=0.5, out_dir=tmp_path / "r",
                           base_dir=HOVER.parent, build=False)
    assert run.ok and run.status == "completed" and run.t_end == 0.5
    assert run.info["overrides"]["ctrl.mass_hat"] == 1.1
    again = quadfmu.load(tmp_path / "r")
    assert (again.status, again.t_end, again.exit_code) == (run.status, run.t_end, run.exit_code)
    for inst in run.instances:
        arr = again.array(inst)
        assert arr.dtype.names[0] == "time"
        for name, values in run[inst].items():
            assert np.array_equal(arr[name], values)
    assert again.metrics() == run.metrics()
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"pip install .quadfmu\[notebook\]."):
            run.frame("plant")
    else:
        assert list(run.frame("plant").index) == list(run["plant"]["time"])


def test_bad_input_is_a_scenario_error_and_a_missing_run_is_named(fmu_dir, tmp_path):
    with pytest.raises(ScenarioError) as e:
        quadfmu.simulate(HOVER, {"ctrl.no_such_gain": 1.0}, out_dir=tmp_path / "bad", build=False)
    assert any("no_such_gain" in p for p in e.value.problems)
    with pytest.raises(FileNotFoundError, match="no run.json"):
        quadfmu.load(tmp_path)
    run = quadfmu.simulate(HOVER, stop_time=0.1, out_dir=tmp_path / "ok", build=False)
    with pytest.raises(KeyError, match="recorded: traj, sensor, ctrl, faults, plant"):
        run["no_such_instance"]


def test_the_api_names_do_not_shadow_the_subpackages():
    """``from quadfmu import sweep`` is the package (quadfmu/sweep/), not an API function."""
    import importlib.util

    for name in quadfmu.__all__:
        assert importlib.util.find_spec(f"quadfmu.{name}") is None, name
    from quadfmu import sweep

    assert hasattr(sweep, "parse_sweep")

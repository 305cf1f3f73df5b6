"""Notebooks: Run.frame() of every instance on one time axis, Run.to_xarray(),
flavour= on simulate and run_sweep, typed sweep rows."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadfmu
from orchestrator import ScenarioError
from orchestrator.export import joined
from quadfmu.api import typed_row

REPO = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())   # the checkout
HOVER = REPO / "scenarios" / "hover.toml"


@pytest.fixture(scope="module")
def run(fmu_dir, tmp_path_factory):
    r = quadfmu.simulate(HOVER, stop_time=0.3, out_dir=tmp_path_factory.mktemp("nb") / "hover", flavour="native")
    assert r.ok and "native" in r.info["instances"]["plant"]["fmu"]      # the C twins ran
    return r


def test_frame_of_every_instance_on_one_time_axis(run):
    pd = pytest.importorskip("pandas")
    df = run.frame()
    times, cols, _ = joined(run.dir)                 # the same table as quadfmu export writes
    assert isinstance(df, pd.DataFrame) and df.index.name == "time"
    assert list(df.columns) == list(cols) and np.array_equal(df.index.to_numpy(), times)
    assert {"plant.z", "ctrl.T1", "sensor.z_m", "traj.z_ref"} <= set(df.columns)
    plant = run["plant"]
    assert np.array_equal(df.loc[plant["time"], "plant.z"].to_numpy(), plant["z"])   # own samples kept
    assert df.index.is_monotonic_increasing and df.index.is_unique
    one = run.frame("plant")                         # one instance: its own times, its own names
    assert list(one.columns) == [c for c in plant if c != "time"]


def test_to_xarray_carries_units(run):
    pytest.importorskip("xarray")
    ds = run.to_xarray()
    assert ds["plant.z"].attrs["units"] == "m" and ds["plant.phi"].attrs["units"] == "rad"
    assert ds["time"].attrs["units"] == "s" and ds.attrs["status"] == "completed"
    assert np.array_equal(ds["plant.z"].values, run.frame()["plant.z"].to_numpy(), equal_nan=True)
    assert run.units()["ctrl"]["T1"] == "N"


def test_flavour_names_and_a_bad_one(fmu_dir, tmp_path):
    with pytest.raises(ScenarioError, match="unknown flavour"):
        quadfmu.simulate(HOVER, stop_time=0.1, out_dir=tmp_path / "x", flavour="java")
    assert not (tmp_path / "x").exists()


def test_sweep_rows_are_typed():
    class _Run:   # a sweep run's values as the sweep file gives them (quadfmu.sweep.spec.Run)
        values = {"base": "table1_smc", "connections[sensor->ctrl].delay": 0.04, "seed": 3}
    row = {"key": "k", "controller": "SMC", "base": "table1_smc", "connections[sensor->ctrl].delay": "0.04",
           "seed": "3", "status": "completed", "t_end_s": "30.0", "reason": "", "rms_error_m": "0.05",
           "recovery_time_s": "", "path_error_pct": "nan", "wall_time_s": "1.5"}
    t = typed_row(row, _Run())
    assert t["connections[sensor->ctrl].delay"] == 0.04 and t["seed"] == 3 and t["t_end_s"] == 30.0
    assert t["rms_error_m"] == 0.05 and t["recovery_time_s"] is None and np.isnan(t["path_error_pct"])
    assert t["status"] == "completed" and t["reason"] == "" and t["wall_time_s"] == 1.5

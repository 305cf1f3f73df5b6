"""`quadfmu reproduce` in fast mode: the numbers in the report come from the runs."""
from __future__ import annotations

import json

from orchestrator import load_run

from quadfmu.analysis import flight_metrics
from quadfmu.reproduce import reproduce


def test_fast_reproduction_reports_numbers_recomputed_from_its_runs(fmu_dir, tmp_path):
    assert reproduce(tmp_path, only="asmc_faults", stop=10.0) == 0
    report = (tmp_path / "report.md").read_text()
    res = json.loads((tmp_path / "results.json").read_text())
    run = res["runs"]["spiral_asmc_faults"][0]
    again = flight_metrics(load_run(run["dir"]))          # regenerate from the run directory
    assert again == run["metrics"]
    assert f"RMS {again['rms_error_m']:.3f} m" in report
    assert "(figures/asmc_faults_trajectory3d.png)" in report and (tmp_path / "figures").is_dir()


def test_unknown_experiment_is_refused(fmu_dir, tmp_path, capsys):
    assert reproduce(tmp_path, only="no_such_thing") == 2
    assert "matches no experiment" in capsys.readouterr().err

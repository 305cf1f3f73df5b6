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


def test_claims_marked_reproduced_in_the_shipped_report_hold_in_a_fast_run(fmu_dir, tmp_path):
    """Every claim the shipped report (docs/reproduction) marks reproduced is reproduced again by
    a fast run (missions cut at 25 s: after the 17 s and 20 s propeller faults and the roll fault)."""
    from pathlib import Path

    from quadfmu.reproduce import CLAIM_SOURCES

    shipped = json.loads((Path(__file__).resolve().parent.parent / "docs" / "reproduction" /
                          "results.json").read_text())["claims"]
    held = {c for c, verdict, _ in shipped if verdict == "reproduced"}
    assert held and held <= set(CLAIM_SOURCES)
    experiments = sorted({e for c in held for e in CLAIM_SOURCES[c]})
    assert reproduce(tmp_path, only=",".join(experiments), stop=25.0) == 0
    fast = {c: verdict for c, verdict, _ in json.loads((tmp_path / "results.json").read_text())["claims"]}
    for claim in held:
        assert fast.get(claim) == "reproduced", (claim, fast.get(claim))


def test_seeds_give_a_mean_with_a_95_percent_interval_over_different_noise(fmu_dir, tmp_path):
    assert reproduce(tmp_path, only="smc_roll_fault", seeds=2, stop=8.0) == 0
    runs = json.loads((tmp_path / "results.json").read_text())["runs"]["spiral_smc_rollfault"]
    assert len(runs) == 2 and runs[0]["metrics"] != runs[1]["metrics"]   # another noise seed
    assert " ± " in (tmp_path / "report.md").read_text()


def test_the_experiment_registry_declares_each_name_and_claim_once():
    """The claims table and CLAIM_SOURCES come from the registry: every claim is declared by one
    experiment, an experiment's ``uses`` are registered before it, and a second registration of a
    name or a ``uses`` of something not yet registered is refused."""
    import pytest

    from quadfmu.reproduce import CLAIM_SOURCES, EXPERIMENTS, REGISTRY, experiment
    from quadfmu.reproduce.registry import Section

    names = [e.name for e in REGISTRY]
    assert len(names) == len(set(names)) and set(EXPERIMENTS) <= set(names)
    declared = [c for e in REGISTRY for c in e.claims.values()]
    assert len(declared) == len(set(declared)) == len(CLAIM_SOURCES)
    for e in REGISTRY:
        assert all(names.index(u) < names.index(e.name) for u in e.uses)
    with pytest.raises(ValueError, match="registered twice"):
        experiment(names[0], runs=1)(lambda R, sec: None)
    with pytest.raises(ValueError, match="not registered before it"):
        experiment("later_one", runs=1, uses=("no_such_experiment",))(lambda R, sec: None)
    assert [e.name for e in REGISTRY] == names       # refused registrations leave it unchanged
    sec = Section(REGISTRY[0])
    with pytest.raises(KeyError):
        sec.judge("not_a_declared_key", True, "")

"""`quadfmu reproduce` in fast mode: the numbers in the report come from the runs."""
from __future__ import annotations

import json

from orchestrator import load_run

from quadfmu.analysis import flight_metrics
from quadfmu.reproduce import reproduce


def test_fast_reproduction_reports_numbers_recomputed_from_its_runs(fmu_dir, tmp_path):
    assert reproduce(tmp_path, only="asmc_faults", stop=10.0, seeds=1) == 0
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
    a fast run (one seed, missions cut at 25 s: after the 17 s and 20 s propeller faults and the roll
    fault); a claim whose rule needs a later time (the flight test's 58 s motor fault) is not judged."""
    from pathlib import Path

    from quadfmu.reproduce import CLAIM_SOURCES, REGISTRY

    shipped = json.loads((Path(__file__).resolve().parents[2] / "docs" / "reproduction" /
                          "results.json").read_text())["claims"]
    held = {c["claim"] for c in shipped if c["result"] == "reproduced"}
    assert held and held <= set(CLAIM_SOURCES)
    until = {r.quote: r.until for e in REGISTRY for r in e.claims.values()}
    experiments = sorted({e for c in held for e in CLAIM_SOURCES[c]})
    assert reproduce(tmp_path, only=",".join(experiments), stop=25.0, seeds=1) == 0
    fast = {c["claim"]: c["result"] for c in json.loads((tmp_path / "results.json").read_text())["claims"]}
    for claim in held:
        assert fast.get(claim) == ("not judged" if until[claim] > 25.0 else "reproduced"), (claim, fast.get(claim))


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
    declared = [c.quote for e in REGISTRY for c in e.claims.values()]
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
        sec.judge("not_a_declared_key", [1.0], "")


def test_what_tuning_changed_reruns_each_run_of_the_controller_with_the_hand_chosen_gains(tmp_path, monkeypatch):
    """Section 9: every run of a controller is rerun with its other set: the hand-chosen one where the
    study's was adopted, else the study's best (only the gains that differ from the default, never one
    the scenario sets itself); a controller without a study is not rerun."""
    import re
    import shutil

    import controllers.common as cc
    from quadfmu.reproduce import Runner, studies

    for f in cc.GAINS_DIR.glob("*.toml"):   # the other controllers' files, as shipped
        shutil.copy(f, tmp_path / f.name)
    real = (cc.GAINS_DIR / "smc.toml").read_text()
    (tmp_path / "smc.toml").write_text(re.sub(r"(?m)^K_x = .*$", "K_x = 1.5", real))
    hand = re.sub(r"(?m)^K_x = .*$", "K_x = 0.8", real)
    (tmp_path / "smc_hand.toml").write_text(re.sub(r"(?m)^switching = .*$", "switching = 0.0", hand))
    from quadfmu.components import controller_fmus

    # the FMU adapters read the default gains when first imported (_controller_of imports them): here,
    # with the shipped files, else a later build in this process (the fmu_dir fixture) bakes this
    # test's gains into the FMUs (seen: `pytest -k "tuning or two_processes"` built SMC with K_x 1.5)
    controller_fmus()
    monkeypatch.setattr(cc, "GAINS_DIR", tmp_path)
    done = {"status": "completed", "t_end": 30.0, "metrics": {"rms_error_m": 0.1, "max_error_m": 0.2,
                                                               "chattering_N_per_s": 50.0}}

    class FakeRunner:
        seeds, total = 1, 0
        calls = {"flight_test_smc": ("flight_test_smc", {"stop": 40.0}), "flight_test_pid": ("flight_test_pid", {})}
        results = {"flight_test_smc": [done], "flight_test_pid": [done]}
        reruns = []
        spread = None
        run_many = Runner.run_many   # the reruns one after the other, through run()

        def run(self, scen, ov, tag):
            self.reruns.append((scen, ov, tag))
            return [done]

    R = FakeRunner()
    md = studies._tuned_against_hand(R, "smc", "SMC")
    # switching is set by the scenario itself: not overridden; the equal gains: not overridden
    assert R.reruns == [("flight_test_smc", {"stop": 40.0, "ctrl.K_x": 0.8}, "hand_flight_test_smc")]
    assert R.total == 1
    assert any(ln.startswith("| flight_test_smc | completed / completed | 0.100 / 0.100") for ln in md), md
    # no adopted set but a study's best (docs/tuning/smc/smc.toml): the runs are rerun with the study's set
    (tmp_path / "smc_hand.toml").unlink()
    (tmp_path / "smc.toml").write_text(real)                       # the default: the hand-chosen set
    study = re.sub(r"(?m)^K_x = .*$", "K_x = 1.5", real)
    (tmp_path / "study.toml").write_text(re.sub(r"(?m)^switching = .*$", "switching = 0.0", study))
    monkeypatch.setattr(studies, "_study_gains", lambda key: tmp_path / "study.toml")
    R.reruns.clear()
    md = studies._tuned_against_hand(R, "smc", "SMC")
    assert "was not adopted" in md[0] and "K_x 0.8000 -> 1.5000" in md[0], md[0]
    assert R.reruns == [("flight_test_smc", {"stop": 40.0, "ctrl.K_x": 1.5}, "tuned_flight_test_smc")]
    monkeypatch.setattr(studies, "_study_gains", lambda key: tmp_path / "none.toml")
    assert studies._tuned_against_hand(R, "pid", "PID")[0].startswith("**PID**: the hand-chosen set is the default; no study")


def test_experiments_on_two_processes_write_the_report_of_one(fmu_dir, tmp_path):
    """reproduce's experiments on forked workers (asmc_faults waits for mrac_faults, whose results
    it reads; tuning, the last, runs in the parent and spreads its reruns over the workers): the
    same report, results and figures as one process."""
    only = "mrac_faults,asmc_faults,smc_roll_fault,tuning"
    assert reproduce(tmp_path / "one", only=only, stop=2.0, workers=1, seeds=1) == 0
    assert reproduce(tmp_path / "two", only=only, stop=2.0, workers=2, seeds=1) == 0
    assert (tmp_path / "one" / "report.md").read_text() == (tmp_path / "two" / "report.md").read_text()
    res = [json.loads((tmp_path / d / "results.json").read_text()) for d in ("one", "two")]
    for r in res:
        for runs in r["runs"].values():
            for run in runs:
                run.pop("wall_time")
                run["dir"] = run["dir"].split("/runs/")[1]
    runs = ["spiral_smc_sign_rollfault", "spiral_smc_rollfault", "spiral_mrac_faults", "spiral_asmc_faults"]
    assert res[0] == res[1] and list(res[0]["runs"]) == list(res[1]["runs"]) and list(res[0]["runs"])[:4] == runs
    assert sorted(t.split("_", 1)[1] for t in list(res[0]["runs"])[4:]) == sorted(runs)   # tuning's reruns
    figs = sorted(p.name for p in (tmp_path / "one" / "figures").iterdir())
    assert figs and figs == sorted(p.name for p in (tmp_path / "two" / "figures").iterdir())
    assert all((tmp_path / "one" / "figures" / f).read_bytes() == (tmp_path / "two" / "figures" / f).read_bytes()
               for f in figs)


def _failing(rule):
    """A value on the wrong side of ``rule``'s threshold (the counter-example)."""
    step = max(1.0, abs(rule.threshold))
    return rule.threshold + step if rule.op in ("<", "<=") else rule.threshold - step


def test_every_claim_has_a_rule_that_can_fail_on_a_counter_example():
    """The pre-registered verdicts: every claim of every experiment is a Rule (the paper's words, the
    per-seed metric, a comparison and a finite threshold, why it separates); each rule fails on a value
    beyond its threshold and on a missing or NaN value, holds on the other side, and at the threshold
    itself exactly when the comparison is not strict. No simulation."""
    import math

    from quadfmu.reproduce import REGISTRY, UNTESTABLE

    rules = [r for e in REGISTRY for r in e.claims.values()]
    assert len(rules) >= 15
    for r in rules:
        assert r.quote and r.metric and r.why, r
        assert math.isfinite(r.threshold)
        bad, good = _failing(r), 2 * r.threshold - _failing(r)
        assert not r.holds(bad) and r.holds(good), r
        assert not r.holds(float("nan")) and not r.holds(None), r
        assert r.holds(r.threshold) == (r.op in ("<=", ">=")), r
        assert r.text().startswith(r.metric)
    quotes = [r.quote for r in rules] + [q for q, _ in UNTESTABLE]
    assert len(quotes) == len(set(quotes))
    assert all(why for _, why in UNTESTABLE)


def test_a_verdict_counts_the_seeds_its_rule_holds_on():
    import pytest

    from quadfmu.reproduce import REGISTRY, Rule, experiment
    from quadfmu.reproduce.registry import Section, verdict

    r = Rule("q", "m", ">=", 1.0, "w", until=30.0)
    assert verdict(r, [1.0] * 10) == ("reproduced", "10/10")
    assert verdict(r, [0.0] * 10) == ("not reproduced", "0/10")
    assert verdict(r, [1.0, 0.0, float("nan")]) == ("partly", "1/3")
    e = next(e for e in REGISTRY if e.claims)
    key, rule = next(iter(e.claims.items()))
    sec = Section(e)
    sec.judge(key, [_failing(rule)] * 3, "m")
    assert sec.claims[-1].result == "not reproduced" and sec.claims[-1].held == "0/3"
    with pytest.raises(ValueError, match="op"):
        Rule("q", "m", "==", 1.0)
    with pytest.raises(ValueError, match="finite"):
        Rule("q", "m", "<", float("inf"))
    with pytest.raises(ValueError, match="no Rule"):
        experiment("a_claim_without_rule", runs=1, claims={"k": "a sentence"})(lambda R, sec: None)
    long = next(r for e in REGISTRY for r in e.claims.values() if r.until > 25.0)
    owner = next(e for e in REGISTRY if long in e.claims.values())
    sec = Section(owner)
    sec.judge(next(k for k, v in owner.claims.items() if v is long), [1.0], "m", stop=25.0)
    assert sec.claims[-1].result == "not judged"


def test_each_ablation_reads_a_declared_claim_with_the_claims_own_value():
    from quadfmu.reproduce import REGISTRY, paper

    rules = {(e.name, k) for e in REGISTRY for k in e.claims}
    ablations = next(e for e in REGISTRY if e.name == "ablations")
    for what, exp, key, scen, ov, tag in paper.ABLATIONS:
        assert (exp, key) in rules and exp in ablations.uses, (exp, key)
        assert key in paper.ABLATION_VALUES and (exp, key) in paper.ABLATION_BASE
        assert ov and tag.startswith("abl_")
    assert len({a[-1] for a in paper.ABLATIONS}) == len(paper.ABLATIONS)


def test_gain_norms_and_the_range_factor():
    from quadfmu.reproduce import studies

    assert studies.outside_factor(50.0, 10.0, 100.0) == 1.0
    assert studies.outside_factor(1.0, 10.0, 100.0) == 10.0 and studies.outside_factor(200.0, 10.0, 100.0) == 2.0
    assert studies._norm([[3.0, 0.0], [0.0, -4.0]]) == 4.0   # the largest singular value
    norms = studies.gain_norms()
    assert set(norms) == set(studies.GAIN_RANGES) and all(v > 0 for d in norms.values() for v in d.values())


def test_the_claims_table_escapes_the_pipes_of_a_norm():
    """The paper writes norms as ||G||: in a markdown table cell the pipes are escaped, so each row
    keeps its five columns."""
    from quadfmu.reproduce import Claim, _claims_table

    md = _claims_table([Claim("a ||G|| b", "reproduced", "||G|| = 1", "||G|| <= 2", "1/1")])
    row = next(ln for ln in md if ln.startswith("| a"))
    assert row.count("|") - row.count("\\|") == 6

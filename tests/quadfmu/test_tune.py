"""`quadfmu tune`: bad tuning files refused before anything runs (one line per problem,
exit 2); a tiny study end to end on a 2-worker local cluster (a trial whose run fails is recorded
failed and the study goes on; the best gains file loads; a rerun resumes, a trial left running by
an interruption is marked failed)."""
from __future__ import annotations

import csv
import tomllib
from pathlib import Path

from controllers.common import load_gains
from quadfmu.cli import main

SCEN = Path(__file__).resolve().parents[2] / "scenarios"


def _write(tmp: Path, text: str, name: str = "tune.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def test_bad_tuning_files_are_refused_before_anything_runs(tmp_path, fmu_dir, capsys):
    p = _write(tmp_path, f"""
controller = "asmc"
colour = "red"
[gains]
K_zz = [1.0, 2.0]
K_phi = [8.0, 8.0]
Gamma_eta_11 = {{ low = 0.0, high = 10.0, log = true }}
[training]
scenarios = ["{SCEN / 'flight_test_asmc.toml'}", "no_such_scenario.toml"]
seeds = [101]
""")
    out = tmp_path / "out"
    assert main(["tune", str(p), "--out", str(out), "--trials", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 5, err
    assert any("colour: unknown key" in e for e in err)
    assert any("gains.K_zz: not a gain of asmc (did you mean K_z" in e for e in err)
    assert any("gains.K_phi: empty range [8.0, 8.0]" in e for e in err)
    assert any("gains.Gamma_eta_11: a log range needs low > 0" in e for e in err)
    assert any("no_such_scenario.toml': no such scenario file" in e for e in err)
    assert not out.exists()
    # scenario-level problems (found by load_scenario): an unknown override; a scenario whose
    # controller instance runs another controller
    p = _write(tmp_path, f"""
controller = "asmc"
[gains]
K_z = [1.0, 3.0]
[training]
scenarios = ["{SCEN / 'flight_test_asmc.toml'}", "{SCEN / 'flight_test_pid.toml'}"]
seeds = [101]
[training.set]
"ctrl.no_such_gain" = 1.0
""")
    assert main(["tune", str(p), "--out", str(out), "--trials", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2, err
    assert "no_such_gain" in err[0] and "flight_test_asmc" in err[0]
    assert "runs PID.fmu, not the asmc controller (ASMC.fmu)" in err[1]
    assert not (out / "study.db").exists()
    assert main(["tune", str(tmp_path / "missing.toml")]) == 2


def test_tiny_study_runs_fails_a_trial_and_resumes(tmp_path, fmu_dir, capsys):
    import optuna

    p = _write(tmp_path, f"""
name = "tiny"
controller = "asmc"
[sampler]
kind = "random"
seed = 3
pruning = false
[gains]
K_z = {{ choices = [3.0, -1.0] }}        # -1: the controller refuses it, the run fails
K_psi = [2.0, 4.0]
[training]
scenarios = ["{SCEN / 'hover.toml'}"]
seeds = [101, 102]
[training.set]
stop = 1.0
[objective]
chattering_weight = 0.001
[holdout]
scenarios = ["{SCEN / 'hover.toml'}"]
seeds = [201]
[holdout.set]
stop = 1.0
""")
    out = tmp_path / "out"
    assert main(["tune", str(p), "--out", str(out), "--trials", "4", "--workers", "2"]) == 0
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}")
    states = [t.state.name for t in study.trials]
    assert len(states) == 4 and "COMPLETE" in states and "FAIL" in states, states
    assert study.trials[0].user_attrs.get("hand_chosen") and study.trials[0].params["K_z"] == 3.0
    failed = [t for t in study.trials if t.state.name == "FAIL"]
    assert all(t.params["K_z"] == -1.0 and "K_z" in t.user_attrs["reason"] for t in failed)
    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["state"] for r in rows] == states
    gains = tomllib.loads((out / "asmc.toml").read_text())["gains"]
    best = study.best_trial
    assert gains["K_psi"] == best.params["K_psi"] and gains["K_z"] == 3.0
    assert gains["Gamma_eta_11"] == load_gains("asmc")["Gamma_eta_11"]   # untuned gains: the hand-chosen file's
    assert (out / "history.png").exists()
    summary = (out / "summary.md").read_text()
    assert "Held-out runs" in summary and "hover seed 201" in summary
    # an interruption leaves a trial RUNNING; the rerun marks it failed and fills the study up to 6
    study.ask()
    capsys.readouterr()
    assert main(["tune", str(p), "--out", str(out), "--trials", "6", "--workers", "2"]) == 0
    assert "5/6 trials done" in capsys.readouterr().err
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 6
    assert study.trials[4].state.name == "FAIL" and study.trials[4].user_attrs["reason"] == "interrupted"
    # the resumed sampler draws anew (seeded with the trials already held), it does not repeat
    assert study.trials[5].params["K_psi"] not in {t.params.get("K_psi") for t in study.trials[:5]}
    # another version of the tuning file: refused (the study is kept); --force starts it over
    p.write_text(p.read_text().replace("K_psi = [2.0, 4.0]", "K_psi = [2.0, 5.0]"))
    assert main(["tune", str(p), "--out", str(out), "--trials", "6", "--workers", "2"]) == 2
    err = capsys.readouterr().err
    assert "made with another version of tune.toml" in err and "--force" in err, err
    assert len(optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}").trials) == 6
    assert main(["tune", str(p), "--out", str(out), "--trials", "1", "--workers", "2", "--force"]) == 0
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 1 and study.trials[0].user_attrs.get("hand_chosen")
    # a folder that holds something else is never deleted, --force or not
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["tune", str(p), "--out", str(other), "--trials", "1", "--force"]) == 2
    assert "holds no study" in capsys.readouterr().err and (other / "notes.txt").exists()


def test_tune_folder_is_locked_and_sigterm_stops_a_study_that_resumes(tmp_path, fmu_dir):
    """A second writer is refused while a process holds the folder; SIGTERM mid-study: exit 143,
    the trials in flight recorded failed ('interrupted'), the lock released, the same command
    resumes the study."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import optuna

    p = _write(tmp_path, f"""
name = "term"
controller = "asmc"
[sampler]
kind = "random"
pruning = false
[gains]
K_psi = [2.0, 4.0]
[training]
scenarios = ["{SCEN / 'hover.toml'}"]
seeds = [101, 102]
[training.set]
stop = 2.0
""")
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from orchestrator.folderlock import "
                               "lock_folder; lock_folder(sys.argv[1], 'sweep'); print('held', flush=True); "
                               "time.sleep(60)", str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        r = subprocess.run([sys.executable, "-m", "quadfmu.cli", "tune", str(p), "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "in use by sweep pid" in r.stderr, r.stderr
    finally:
        holder.kill()
        holder.wait()
    cmd = [sys.executable, "-m", "quadfmu.cli", "tune", str(p), "--out", str(out), "--trials", "400",
           "--workers", "2"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    seen = ""
    import re

    while not any(int(n) >= 2 for n in re.findall(r" (\d+)/400 ", seen)):   # a few trials finished
        line = proc.stderr.readline()     # the progress lines (stderr is a pipe: whole lines)
        assert line, f"the study ended before SIGTERM: {seen}"
        seen += line
    os.kill(proc.pid, signal.SIGTERM)
    rest = proc.communicate(timeout=120)[1]
    assert proc.returncode == 143, seen + rest
    assert "terminated (SIGTERM)" in rest and "rerun the same command to resume" in rest
    study = optuna.load_study(study_name="term", storage=f"sqlite:///{out / 'study.db'}")
    done = len(study.trials)
    assert 2 <= done < 400 and all(t.state.name in ("COMPLETE", "FAIL") for t in study.trials)
    assert any(t.user_attrs.get("reason") == "interrupted" for t in study.trials)
    r = subprocess.run(cmd[:-4] + ["--trials", str(done + 1), "--workers", "1"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{done}/{done + 1} trials done" in r.stderr


def test_shipped_tuning_files_validate(fmu_dir):
    from quadfmu.tune import parse_tuning
    from quadfmu.tune.study import resolve_runs

    files = sorted((SCEN / "tuning").glob("*.toml"))
    assert {f.stem for f in files} >= {"asmc", "mrac", "smc", "pid"}
    for f in files:
        tu = parse_tuning(f)
        train, held = resolve_runs(tu, None)
        assert len(train) == 3 and held
        seeds = {int(r.label.rsplit(" ", 1)[1]) for r in train + held}
        assert not seeds & {1, 2, 3}, f      # the reproduction's seeds are never tuned on

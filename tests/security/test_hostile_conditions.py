"""Hostile stop expressions: huge powers and big integers refused at
load, type errors at load, a runtime domain error ends the run naming the condition and the
time (power is float power: no evaluation can outlast a signal)."""
from __future__ import annotations

import json
import pytest

from hostile_support import NATIVE, one_line_exit2, quadfmu, scenario


@pytest.fixture(scope="module")
def traj(fmu_dir):
    return NATIVE / "Trajectory.fmu"


def _stop(expr: str, after: float = 0.0) -> str:
    return f"[[stop_when]]\nexpr = {json.dumps(expr)}\nafter = {after}\nstatus = \"crashed\"\n"


@pytest.mark.parametrize("expr, needle", [
    ("traj.z_ref + 10**10**10 > 0", "OverflowError"),
    ("traj.z_ref + 9**9**9**9 > 0", "OverflowError"),
    ("traj.z_ref > " + "9" * 5000, "digits"),
    ('traj.z_ref > "a"', "constant 'a' not allowed"),
    ("min(traj.z_ref) > 0", "not iterable"),
    ("sqrt(traj.z_ref, 2) > 0", "argument"),
    ("traj.z_ref > 1 / 0", "ZeroDivisionError"),
    ("traj.z_ref > " + "(" * 300 + "1" + ")" * 300, ""),
])
def test_row5_6_refused_at_load(tmp_path, traj, expr, needle):
    from orchestrator import ScenarioError, load_scenario

    with pytest.raises(ScenarioError) as e:
        load_scenario(scenario(tmp_path / "s.toml", traj, _stop(expr)))
    assert len(e.value.problems) == 1 and "stop_when[0].expr" in e.value.problems[0], e.value.problems
    assert needle in e.value.problems[0], e.value.problems


def test_row5_huge_power_refused_by_the_command(tmp_path, traj):
    """The red-team command: it hung at the first evaluation, SIGTERM ignored."""
    res = quadfmu("run", scenario(tmp_path / "s.toml", traj, _stop("traj.z_ref + 10**10**10 > 0")),
                  "--out", tmp_path / "run", cwd=tmp_path, timeout=30)
    err = one_line_exit2(res)
    assert "stop_when[0].expr" in err and "OverflowError" in err, err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("expr, error", [
    ("1 / (traj.x_ref - traj.x_ref) > 0", "ZeroDivisionError"),
    ("sqrt(traj.z_ref - 1) > 0", "ValueError: math domain error"),
    ("log(traj.x_ref - 100) > 0", "ValueError: math domain error"),
    ("exp(traj.x_ref + 1000) > 0", "OverflowError"),
])
def test_row6_runtime_domain_error_names_condition_and_time(tmp_path, traj, expr, error):
    from orchestrator import run_scenario

    res = run_scenario(scenario(tmp_path / "s.toml", traj, _stop(expr, after=0.02)), out_dir=tmp_path / "run")
    assert res.exit_code == 1
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    msg = info["status"]["message"]
    assert info["status"]["state"] == "failed" and info["exit_code"] == 1
    assert expr in msg and error in msg and "t=0.02 s" in msg, msg


def test_row6_runtime_error_by_the_command_is_no_internal_error(tmp_path, traj):
    res = quadfmu("run", scenario(tmp_path / "s.toml", traj, _stop("sqrt(traj.z_ref - 1) > 0")), "--out",
                  tmp_path / "run", cwd=tmp_path, timeout=60)
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    assert "internal error" not in res.stderr and "math domain error" in res.stdout + res.stderr

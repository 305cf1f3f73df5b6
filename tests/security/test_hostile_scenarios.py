"""Hostile scenario files and --set values: one line naming the file
or the key, exit 2, nothing run."""
from __future__ import annotations

import pytest

from hostile_support import NATIVE, one_line_exit2, quadfmu, scenario


@pytest.fixture(scope="module")
def traj(fmu_dir):
    return NATIVE / "Trajectory.fmu"


def _problems(path, overrides=None) -> list[str]:
    from orchestrator import ScenarioError, load_scenario

    with pytest.raises(ScenarioError) as e:
        load_scenario(path, overrides)
    return e.value.problems


def test_row12_not_utf8(tmp_path, traj):
    p = scenario(tmp_path / "s.toml", traj)
    p.write_bytes(p.read_bytes().replace(b"stop", b"# caf\xe9\nstop", 1))
    (pr,) = _problems(p)
    assert "not UTF-8" in pr and "s.toml" in pr, pr


def test_row12_nested_100000_deep(tmp_path, traj):
    p = scenario(tmp_path / "s.toml", traj)
    p.write_text(p.read_text() + "x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    (pr,) = _problems(p)
    assert "nested too deeply" in pr, pr


def test_row12_huge_integer_in_the_file_and_in_set(tmp_path, traj):
    p = scenario(tmp_path / "s.toml", traj, body="seed = " + "7" * 5000)
    (pr,) = _problems(p)
    assert "cannot read a value" in pr, pr
    from orchestrator import ScenarioError, parse_set_args

    with pytest.raises(ScenarioError, match=r"--set traj.yaw: cannot read the value"):
        parse_set_args(["traj.yaw=" + "9" * 5000])


@pytest.mark.parametrize("override, needle", [
    ({"traj.rate": "1e400"}, "outside the usable range"),
    ({"traj.rate": 1e300}, "outside the usable range"),
    ({"traj.rate": "9" * 200}, "characters"),
    ({"stop": 1e300}, "outside the usable range"),
])
def test_row13_absurd_rates_refused_naming_the_key(tmp_path, traj, override, needle):
    (pr,) = _problems(scenario(tmp_path / "s.toml", traj), override)
    key = next(iter(override))
    assert key in pr and needle in pr, pr


def test_row13_a_period_below_the_time_resolution_at_stop(tmp_path, traj):
    (pr,) = _problems(scenario(tmp_path / "s.toml", traj, stop=1e12), {"traj.rate": 1e11})
    assert "below the resolution" in pr and "traj.rate" in pr, pr


def test_row12_13_through_the_command(tmp_path, traj):
    p = scenario(tmp_path / "s.toml", traj)
    res = quadfmu("run", p, "--set", 'traj.rate="1e400"', "--set", "traj.yaw=" + "9" * 5000, "--out",
                  tmp_path / "run", cwd=tmp_path)
    err = one_line_exit2(res)
    assert "--set traj.yaw" in err, err
    p.write_bytes(b"\xff\xfe" + p.read_bytes())
    err = one_line_exit2(quadfmu("run", p, "--out", tmp_path / "run", cwd=tmp_path))
    assert "not UTF-8" in err, err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("mass", [-1.0, float("nan"), float("inf")])
def test_a_parameter_the_fmu_refuses_at_initialisation_is_bad_input(tmp_path, fmu_dir, mass):
    """A NaN, inf or negative parameter refused by the FMU exits 2."""
    import json

    from orchestrator import run_scenario

    scen = scenario(tmp_path / "p.toml", NATIVE / "QuadrotorPlant.fmu", inst="plant")
    res = run_scenario(str(scen), overrides={"plant.mass": mass}, out_dir=tmp_path / "run")
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert res.exit_code == 2 and info["exit_code"] == 2, res.message
    assert "bad parameter: mass" in res.message and "fix: correct the value" in res.message, res.message

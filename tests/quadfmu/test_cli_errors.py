"""What reaches the user when a command meets an expected condition or an unexpected error:
a closed stdout pipe, a run folder with nothing to plot, an exception nobody
anticipated (one line and the file with the traceback), Ctrl-C outside a run."""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import quadfmu.build
from quadfmu.cli import main

QUADFMU = Path(sys.executable).parent / "quadfmu"


def test_closed_stdout_pipe_ends_quietly(fmu_dir):
    """`quadfmu info X | head`: the reader is gone before the command writes (its end of
    the pipe is closed at once), so the write fails with EPIPE every time."""
    p = subprocess.Popen([QUADFMU, "info", fmu_dir / "QuadrotorPlant.fmu"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 141, err
    assert err == ""


def _run_dir(path: Path, instances: dict) -> Path:
    path.mkdir()
    (path / "run.json").write_text(json.dumps({"status": {"state": "completed"}, "instances": instances}))
    return path


def test_plot_without_csvs_exits_2_and_writes_nothing(tmp_path, capsys):
    run = _run_dir(tmp_path / "run", {"plant": {"csv": "plant.csv"}, "ctrl": {"csv": "ctrl.csv"}})
    assert main(["plot", str(run)]) == 2
    assert "no recorded data" in capsys.readouterr().err
    assert sorted(p.name for p in run.iterdir()) == ["run.json"]


def test_plot_of_a_header_only_csv_exits_2(tmp_path, capsys):
    run = _run_dir(tmp_path / "run", {"plant": {"csv": "plant.csv"}})
    (run / "plant.csv").write_text("time [s],x [m],y [m],z [m]\n")
    assert main(["plot", str(run), "--out", str(tmp_path / "figs")]) == 2
    assert "no recorded data" in capsys.readouterr().err
    assert not (tmp_path / "figs").exists()


def test_plot_of_data_the_figures_do_not_use_exits_2(tmp_path, capsys):
    run = _run_dir(tmp_path / "run", {"clock": {"csv": "clock.csv"}})
    (run / "clock.csv").write_text("time [s],tick\n0.0,1.0\n0.1,2.0\n")
    assert main(["plot", str(run)]) == 2
    assert "nothing to plot" in capsys.readouterr().err
    assert not (run / "plots").exists()


def test_build_without_a_compiler_exits_2_with_the_fix(tmp_path, monkeypatch, capsys):
    """`quadfmu build` on a machine without the C compiler ($CC names none): one line naming the
    compiler and the fix (orchestrator.fmubuild.compile_c's CompilerMissing), exit 2, no FMU."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert main(["build", "--out", str(tmp_path / "fmus")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("quadfmu build: compiling quadfmu_pyboot.c for linux64 needs the C compiler "
                          f"{str(tmp_path / 'no-such-cc')!r}, which cannot be run"), err
    assert "fix: install gcc" in err and "or set CC" in err
    assert not list((tmp_path / "fmus").glob("*.fmu"))


def test_unexpected_error_is_one_line_and_a_traceback_file(tmp_path, monkeypatch, capsys):
    def boom(*a, **k):
        raise RuntimeError("something nobody anticipated\nsecond line of the message")

    monkeypatch.setattr(quadfmu.build, "build_all", boom)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert main(["build", "--out", str(tmp_path / "fmus")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("quadfmu: unexpected error: RuntimeError: something nobody anticipated (full traceback: ")
    (written,) = tmp_path.glob("quadfmu-traceback-*.txt")
    assert str(written) in err
    text = written.read_text()
    assert "Traceback (most recent call last)" in text and "second line of the message" in text


def test_ctrl_c_outside_a_run_exits_130(monkeypatch, capsys):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(quadfmu.build, "validate_all", interrupted)
    assert main(["validate"]) == 130
    assert capsys.readouterr().err == "quadfmu: interrupted\n"


@pytest.mark.parametrize("argv", [["--help"], ["nonsense"]])
def test_argparse_exits_pass_through(argv):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == (0 if argv == ["--help"] else 2)


FLIGHT = Path(__file__).resolve().parents[2] / "scenarios" / "flight_test_mrac.toml"


def _problems(capsys) -> list[str]:
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith("nothing was run."), err
    return err[:-1]


def test_a_grouped_connection_problem_is_one_line(tmp_path, fmu_dir, capsys):
    text = FLIGHT.read_text().replace("../build/fmus", str(fmu_dir))
    assert "delay = 0.02\n" in text   # the mocap -> ctrl group (six variables)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("delay = 0.02\n", "delay = -0.02\n", 1))
    assert main(["run", str(bad), "--quiet", "--out", str(tmp_path / "run")]) == 2
    (line,) = _problems(capsys)
    assert f"{bad}:" in line and "negative delay -0.02" in line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("key", ["connections[mocap->ctrl].delay", 'connections["mocap -> ctrl"].delay',
                                 "connections[4].delay", "connections[traj->ctrl].jitter"])
def test_a_bad_override_is_named_not_the_scenario_line(key, tmp_path, fmu_dir, capsys):
    assert main(["run", str(FLIGHT), "--quiet", "--set", f"{key}=-0.01", "--out", str(tmp_path / "r")]) == 2
    (line,) = _problems(capsys)
    assert f"{FLIGHT}: --set {key}:" in line and "negative" in line, line

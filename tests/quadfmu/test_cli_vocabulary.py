"""The command line's words and small promises: --engine and
--fmus with the old --backend / --flavour as aliases, --set errors listing the valid keys of the
kind meant, export-ssp defaulting to the native FMUs, the quick sweep, no .lock left behind."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from orchestrator.folderlock import FolderBusy, holder, lock_folder
from quadfmu.cli import build_parser, main

REPO = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())   # the checkout
HOVER = str(REPO / "scenarios" / "hover.toml")


@pytest.mark.parametrize("argv, backend, flavour, note", [
    (["run", HOVER], "fmi", "python", None),
    (["run", HOVER, "--engine", "inprocess", "--fmus", "pythonfmu"], "python", "python", None),
    (["run", HOVER, "--fmus", "native-fmi3"], "fmi", "native-fmi3", None),
    (["run", HOVER, "--backend", "python"], "python", "python", "--backend is deprecated"),
    (["run", HOVER, "--flavour", "native"], "fmi", "native", "--flavour is deprecated"),
    (["sweep", "x.toml", "--flavour", "python"], None, "python", "use --fmus pythonfmu"),
    (["reproduce", "--engine", "inprocess"], "python", "native", None),     # reproduce: native by default
    (["tune", "x.toml"], None, "native", None),
    (["export-ssp", HOVER], None, "native", None),
])
def test_engine_and_fmus_with_the_old_names_as_aliases(argv, backend, flavour, note, capsys):
    args = build_parser().parse_args(argv)
    assert args.flavour == flavour
    if backend is not None:
        assert args.backend == backend
    err = capsys.readouterr().err
    assert (note in err) if note else err == ""


def test_bad_engine_or_fmus_is_refused(capsys):
    for bad in (["run", HOVER, "--engine", "jvm"], ["run", HOVER, "--fmus", "java"]):
        with pytest.raises(SystemExit) as e:
            build_parser().parse_args(bad)
        assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_set_errors_list_the_valid_keys_of_their_kind(capsys):
    assert main(["run", HOVER, "--set", "connections[plant->ctrl].delay=0.1", "--set", "bogus=1",
                 "--set", "nosuch.rate=10", "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    conn = next(line for line in err if "connections[plant->ctrl]" in line)
    assert ("fix: use one of connections[plant->sensor]/[sensor->ctrl]/[traj->ctrl]/[ctrl->plant]/"
            "[faults->plant] or an index 0..4") in conn
    top = next(line for line in err if "--set bogus" in line)
    assert "seed" in top and "stop" in top and "INST.{continuous,fmu," in top and "ctrl" in top
    inst = next(line for line in err if "--set nosuch.rate" in line)
    assert "use one of the instances: traj, sensor, ctrl, faults, plant" in inst


def test_quick_sweep_has_six_runs_of_three_controllers(fmu_dir):
    from quadfmu.sweep import load_sweep

    sw = load_sweep(REPO / "scenarios" / "sweeps" / "quick.toml")
    assert len(sw.runs) == 6 and {r.controller for r in sw.runs} == {"SMC (boundary layer)", "MRAC", "ASMC"}
    assert "quick.toml" in (REPO / "README.md").read_text() + (REPO / "docs" / "guide" / "commands.md").read_text()


def test_a_released_lock_leaves_no_file_and_a_live_one_keeps_writers_out(tmp_path):
    folder = tmp_path / "f"
    with lock_folder(folder, "test"):
        assert (folder / ".lock").is_file()
    assert list(folder.iterdir()) == []
    # another process holds it: busy, named; once it ends normally the file is gone
    code = textwrap.dedent(f"""
        import sys, time
        from orchestrator.folderlock import lock_folder
        with lock_folder({str(folder)!r}, "holder"):
            print("locked", flush=True)
            sys.stdin.readline()
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         text=True, cwd=REPO)
    try:
        assert p.stdout.readline().strip() == "locked"
        with pytest.raises(FolderBusy, match="holder pid"):
            lock_folder(folder, "second", wait=0.1)
        assert holder(folder)["pid"] == p.pid
    finally:
        p.communicate("\n", timeout=30)
    assert p.returncode == 0 and list(folder.iterdir()) == [] and holder(folder) is None
    with lock_folder(folder, "third") as lk:       # the path names a new file: locked and recorded
        assert lk.record["what"] == "third" and holder(folder)["what"] == "third"

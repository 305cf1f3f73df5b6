"""The figures of a run: titled from the scenario and controller, rotor-fault
and payload-drop markers, T_i against T_max, attitude and rotor-speed figures, `quadfmu plot
RUNDIR --vars ... --format png|svg|pdf --dpi N`; ``fast`` an option of the plotting functions."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from quadfmu import analysis  # noqa: E402

from quadfmu import figures
from quadfmu.cli import main  # noqa: E402

T = np.round(np.arange(0.0, 4.0 + 1e-9, 0.01), 10)


def _run_dir(root: Path) -> Path:
    """A small flight: climb, rotor 1 at 50 % from 2 s, payload drop at 3 s (meta)."""
    eta1 = np.where(T >= 2.0, 0.5, 1.0)
    cols = {
        "plant": {"x": 0.1 * T, "y": 0.05 * T, "z": -T / 4, "phi": 0.01 * np.sin(T), "theta": 0.02 * np.cos(T),
                  "psi": 0.0 * T},
        "traj": {"x_ref": 0.1 * T, "y_ref": 0.05 * T, "z_ref": -T / 4, "psi_ref": 0.0 * T},
        "ctrl": {**{f"T{i}": 3.0 + 0.1 * i + np.sin(5 * T) for i in range(1, 5)},
                 **{f"u{i}": np.cos(T) for i in range(1, 5)}, "phi_ref": 0.0 * T, "theta_ref": 0.0 * T},
        "sensor": {"phi_m": 0.01 * np.sin(T) + 0.001, "theta_m": 0.02 * np.cos(T), "psi_m": 0.0 * T},
        "faults": {"eta1": eta1, "eta2": T * 0 + 1, "eta3": T * 0 + 1, "eta4": T * 0 + 1},
    }
    d = root / "run"
    d.mkdir()
    insts = {}
    for name, c in cols.items():
        names = list(c)
        rows = np.column_stack([T, *(c[n] for n in names)])
        (d / f"{name}.csv").write_text(",".join(["time", *names]) + "\n" +
                                       "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
        insts[name] = {"csv": f"{name}.csv", "recorded": names, "units": [None] * len(names),
                       "parameters": {"T_max": 9.0, "k_thrust": 1e-5} if name == "plant" else {}}
    insts["plant"]["units"] = ["m", "m", "m", "rad", "rad", "rad"]
    info = {"name": "flight_mini", "status": {"state": "completed"}, "instances": insts,
            "scenario": {"name": "flight_mini", "meta": {"controller": "ASMC", "drop_time": 3.0}}}
    (d / "run.json").write_text(json.dumps(info))
    return d


@pytest.fixture
def run_dir(tmp_path):
    return _run_dir(tmp_path)


def test_title_markers_and_constants_from_the_run(run_dir):
    from orchestrator import load_run, load_run_info

    info, run = load_run_info(run_dir), load_run(run_dir)
    assert figures.run_title(info) == "flight_mini: ASMC"
    assert figures.fault_events(run) == [(2.0, "rotor 1 at 50 %")]
    assert figures.run_events(info, run) == [(2.0, "rotor 1 at 50 %"), (3.0, "payload drop")]
    assert figures.plant_constants(info) == {"T_max": 9.0, "k_thrust": 1e-5}


def test_the_figures_carry_title_markers_and_t_max(run_dir, tmp_path):
    import matplotlib

    from orchestrator import load_run, load_run_info

    info, run = load_run_info(run_dir), load_run(run_dir)
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "x"}):   # text as <text> elements
        files = figures.plot_run(run, tmp_path / "svg", figures.run_title(info), fmt="svg",
                                  events=figures.run_events(info, run), constants=figures.plant_constants(info))
    names = [f.stem for f in files]
    assert names == ["trajectory3d", "altitude", "topview", "error", "inputs", "thrusts", "rotors", "attitude", "roll"]
    text = {f.stem: f.read_text() for f in files}
    assert all("flight_mini: ASMC" in t for t in text.values())
    for stem in ("altitude", "thrusts", "attitude", "roll"):
        assert "payload drop" in text[stem] and "rotor 1 at 50 %" in text[stem], stem
    assert "T_max" in text["thrusts"] and "Omega1 (rad/s)" in text["rotors"] and "theta (deg)" in text["attitude"]
    assert tuple(names) == figures.FIGURES
    # a chosen few; without the plant's constants there are no rotor speeds (k unknown)
    few = figures.plot_run(run, tmp_path / "few", figures=("thrusts", "rotors"), fmt="png", dpi=30)
    assert [f.name for f in few] == ["thrusts.png"]


def test_plot_command_formats_dpi_and_vars(run_dir, capsys):
    """--vars draws one figure (cheap); --format and --dpi apply to it as to the standard set."""
    out = run_dir / "plots"
    assert main(["plot", str(run_dir), "--vars", "plant.z,faults.eta1", "--format", "pdf"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out / 'variables.pdf'}"
    assert (out / "variables.pdf").read_bytes().startswith(b"%PDF")
    width = {}
    for dpi in (45, 180):
        assert main(["plot", str(run_dir), "--vars", "plant.z", "--dpi", str(dpi), "--out", str(out / str(dpi))]) == 0
        width[dpi] = int.from_bytes((out / str(dpi) / "variables.png").read_bytes()[16:20], "big")   # IHDR width
    assert width[180] == pytest.approx(4 * width[45], abs=4) and width[45] == pytest.approx(6.5 * 45, abs=2)
    capsys.readouterr()
    assert main(["plot", str(run_dir), "--vars", "plant.q,nosuch.x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--vars: plant.q, nosuch.x: not recorded; recorded: plant.x")
    assert main(["plot", str(run_dir), "--dpi", "0"]) == 2


def test_plant_constants_from_the_fmu_when_the_run_sets_none(fmu_dir):
    import tomllib

    repo = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
    vehicle = tomllib.loads((repo / "plant" / "vehicles" / "f450.toml").read_text())
    info = {"instances": {"plant": {"recorded": ["x", "y", "z"], "parameters": {"T_max": 8.0},
                                    "fmu": str(fmu_dir / "QuadrotorPlant.fmu")}}}
    assert figures.plant_constants(info) == {"T_max": 8.0, "k_thrust": vehicle["k_thrust"]}

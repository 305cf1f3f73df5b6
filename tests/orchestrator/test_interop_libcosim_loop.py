"""An independent master agrees with ours: libcosim (the Open Simulation Platform's, through
libcosimpy, in a subprocess) loads the SSP archive `quadfmu export-ssp` writes and runs the
closed loop (plant, sensor, trajectory, faults and one controller) at one common 200 Hz step;
the orchestrator runs the same archive in Jacobi mode (the plant discrete at 200 Hz, like
every instance) and gives the same trajectory.

Measured (2 s missions): the only difference is the step size.  libcosim counts time in
integer nanoseconds and passes h = t_{k+1} - t_k computed in floats from k * 5 000 000 ns,
which differs from 0.005 in the last bit at some steps; the orchestrator passes the exactly
rounded 0.005.  That shows in the plant's outputs from the second step on and stays below
1e-11 (max abs over every output of every instance; PID 1.8e-12, SMC 4.5e-12, MRAC 5.0e-12,
ASMC 5.7e-13).  Given libcosim's step sizes (the FMI backend's step wrapped), every output
of every instance is bit-identical at every step, for every controller.

By design the two masters differ on links between different rates: libcosim transfers a
value between instances of step counts a and b only every lcm(a, b) base steps; the last
test shows a 250 Hz producer feeding a 200 Hz consumer through a 50 Hz link there, while the
orchestrator hands the consumer the producer's latest sample at each of its steps.
"""
from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from orchestrator import load_scenario, run_scenario
from orchestrator.ssp import write_ssp
from quadfmu.components import controller_classes

HERE = Path(__file__).parents[1]
ROOT = HERE.parent
RUNNER = HERE / "libcosim_ssp_run.py"
CONTROLLERS = sorted(controller_classes())   # every controller of controllers/ (table1_<NAME>.toml each)
STOP = 2.0
STEP_NS = 5_000_000  # 1/200 s: exact in libcosim's nanoseconds
# every instance discrete at 200 Hz, fixed-step master semantics, every output of every instance
# recorded (the shipped scenarios record only what the analysis reads)
COMMON_STEP = {"stop": STOP, "plant.rate": 200, "plant.continuous": False, "algorithm": "jacobi",
               **{f"{inst}.record": "*" for inst in ("plant", "traj", "sensor", "ctrl", "faults")}}


def real_outputs(scen) -> dict[str, list]:
    return {n: [v for v in i.fmu.variables.values() if v.causality == "output" and v.type == "Real"]
            for n, i in scen.instances.items()}


def run_libcosim(ssp: Path, nsteps: int, outputs: dict[str, list[int]]) -> dict[str, np.ndarray]:
    spec = {"ssp": str(ssp), "nsteps": nsteps, "outputs": outputs}
    res = subprocess.run([sys.executable, str(RUNNER)], input=json.dumps(spec), capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, f"libcosim run failed:\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    return {n: np.array(rows) for n, rows in json.loads(res.stdout.strip().splitlines()[-1]).items()}


def run_ours(ssp: Path, out: Path, outs: dict[str, list]) -> dict[str, np.ndarray]:
    """Our rows after each step: a standard-semantics instance (the plant) also has the row of
    its initial outputs, stamped start (libcosim records none), its step rows are stamped
    t + h; a start-of-step instance's are stamped t: the same values, step by step."""
    res = run_scenario(ssp, out_dir=out)
    assert res.status == "completed", res.message
    data = res.load()
    scen = load_scenario(ssp)
    first = {n: 1 if i.end_of_step else 0 for n, i in scen.instances.items()}
    return {n: np.column_stack([data[n][v.name][first[n]:] for v in vs]) for n, vs in outs.items()}


def libcosim_step_sizes(monkeypatch):
    """Make the FMI backend pass libcosim's h = t_{k+1} - t_k (floats from integer ns)."""
    from orchestrator.backends import FmiInstance

    configure = FmiInstance.configure

    def patched(self, *args, **kwargs):
        result = configure(self, *args, **kwargs)
        step = self.step

        def step_ns(t, h):
            k = round(t * 1e9) // STEP_NS
            return step(t, (k + 1) * STEP_NS / 1e9 - k * STEP_NS / 1e9)

        self.step = step_ns
        return result

    monkeypatch.setattr(FmiInstance, "configure", patched)


@pytest.mark.parametrize("flavour", ["python", "native"])
@pytest.mark.parametrize("ctrl", CONTROLLERS)
def test_libcosim_runs_the_exported_closed_loop_like_our_jacobi_mode(fmu_dir, tmp_path, monkeypatch, ctrl,
                                                                    flavour):
    """flavour native: the SSP of `quadfmu export-ssp --flavour native` (the C twins inside)."""
    from orchestrator.problems import ScenarioError

    from quadfmu.flavours import flavour_overrides

    ssp = tmp_path / f"{ctrl}.ssp"
    toml = ROOT / "scenarios" / f"table1_{ctrl}.toml"
    try:
        overrides = flavour_overrides(toml, COMMON_STEP, flavour)
    except ScenarioError as e:
        pytest.skip(f"no twin yet: {e.problems[0].split(' (')[0]}")
    write_ssp(toml, ssp, overrides=overrides)
    scen = load_scenario(ssp)
    assert {(i.continuous, i.period) for i in scen.instances.values()} == {(False, Fraction(1, 200))}
    outs = real_outputs(scen)
    nsteps = round(STOP * 1e9 / STEP_NS)
    theirs = run_libcosim(ssp, nsteps, {n: [v.vr for v in vs] for n, vs in outs.items()})
    ours = run_ours(ssp, tmp_path / "ours", outs)
    for n in outs:
        assert theirs[n].shape == ours[n].shape == (nsteps, len(outs[n])), n
        assert np.all(np.isfinite(theirs[n]))
        worst = np.max(np.abs(theirs[n] - ours[n]))
        assert worst <= 1e-9, f"{ctrl}: {n} differs by {worst}"
    # instances whose arithmetic does not use the step size: bit-identical as they are
    for n in ("traj", "faults"):
        assert np.array_equal(theirs[n], ours[n]), n
    # with libcosim's step sizes: bit-identical everywhere
    libcosim_step_sizes(monkeypatch)
    same = run_ours(ssp, tmp_path / "ours_ns", outs)
    for n in outs:
        rows = np.flatnonzero(~np.all(theirs[n] == same[n], axis=1))
        assert rows.size == 0, f"{ctrl}: {n} differs from step {rows[0]}: {theirs[n][rows[0]]} vs {same[n][rows[0]]}"


def test_a_250_hz_to_200_hz_link_is_a_50_hz_link_in_libcosim(tmp_path):
    """ClockSource (time = t of its step) at 250 Hz feeds ClockConsumer (y = u as seen at t)
    at 200 Hz.  libcosim: base step 1 ms, the source steps every 4, the consumer every 5 base
    steps, a value crosses only every lcm(4, 5) = 20 base steps: y = the source's sample at
    16 ms from t = 20 ms to 35 ms, at 36 ms from 40 ms, ...  Orchestrator (Jacobi): y = the
    latest sample before t (4 ms older at most)."""
    from orchestrator_support import generic_fmus

    f = generic_fmus()
    toml = tmp_path / "link.toml"
    toml.write_text(f'stop = 0.1\nalgorithm = "jacobi"\n\n[instances.src]\nfmu = "{f["ClockSource"]}"\n'
                    f'rate = 250\n\n[instances.c]\nfmu = "{f["ClockConsumer"]}"\nrate = 200\n\n'
                    '[[connections]]\nfrom = "src.time"\nto = "c.u"\n')
    ssp = tmp_path / "link.ssp"
    notes = write_ssp(toml, ssp)
    assert any(n.startswith("mixed rates") for n in notes)
    scen = load_scenario(ssp)
    vr = {v.name: v.vr for v in scen.instances["c"].fmu.variables.values()}
    rows = run_libcosim(ssp, 100, {"c": [vr["t_step"], vr["y"]]})["c"]   # 100 base steps of 1 ms
    # the consumer's step m (at 5m ms) is observed when it completes, at base step 5(m+1)
    theirs = rows[4::5]
    ours_run = run_scenario(ssp, out_dir=tmp_path / "ours").load()["c"]
    ours = np.column_stack([ours_run["t_step"], ours_run["y"]])
    assert len(theirs) == len(ours) == 20
    for m in range(20):
        t_ms = 5 * m
        assert theirs[m][0] == ours[m][0] == t_ms / 1000
        latest = max((s for s in range(0, t_ms, 4)), default=None)            # orchestrator
        lcm_sample = max((s - 4 for s in range(20, t_ms + 1, 20)), default=None)  # libcosim
        assert ours[m][1] == (-1.0 if latest is None else latest / 1000), m
        assert theirs[m][1] == (-1.0 if lcm_sample is None else lcm_sample / 1000), m
    differ = [m for m in range(20) if theirs[m][1] != ours[m][1]]
    assert differ and all(5 * m % 20 for m in differ)   # they agree only at multiples of 20 ms

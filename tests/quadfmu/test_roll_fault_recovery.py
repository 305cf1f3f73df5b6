"""MRAC's roll-fault spiral (scenarios/spiral_mrac_faults.toml: roll fed back as 0 on [5, 9.8] s,
rotor 1 at 50 % from 20 s) completes on noise seeds that crashed with the per-rotor clip of the
allocation when the roll measurement returned (controllers/README.md, "Allocation under
saturation").  Native flavour (the same bytes as the python flavour, tests/quadfmu/test_native_scenarios.py),
cut at 22 s: past the fault's end and into the rotor fault."""
from __future__ import annotations

import pytest

from quadfmu.build import REPO

SCENARIO = REPO / "scenarios" / "spiral_mrac_faults.toml"
SEEDS = (1, 2, 4)   # crashed at 10.24-10.33 s with allocation = 0


def _run(tmp_path, seed, **ctrl):
    from orchestrator import run_scenario

    from quadfmu.flavours import flavour_overrides

    ov = {"stop": 22.0, "sensor.seed": seed, **{f"ctrl.{k}": v for k, v in ctrl.items()}}
    ov = flavour_overrides(SCENARIO, ov, "native")
    return run_scenario(SCENARIO, overrides=ov, out_dir=tmp_path / f"s{seed}-{len(ctrl)}", progress=False)


@pytest.mark.parametrize("seed", SEEDS)
def test_mrac_roll_fault_spiral_completes(fmu_dir, tmp_path, seed):
    res = _run(tmp_path, seed)
    assert res.status == "completed", res.message


def test_with_the_per_rotor_clip_the_same_seed_crashes_when_the_roll_returns(fmu_dir, tmp_path):
    res = _run(tmp_path, SEEDS[0], allocation=0.0)
    assert res.status == "crashed" and 9.8 < res.t_end < 11.0, (res.status, res.t_end)

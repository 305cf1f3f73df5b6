"""The projection operator (controllers/adaptation.py) and the bounded laws it gives ASMC and MRAC.

Operator: stays in the set, equals the raw law inside, the Lyapunov property
(theta - theta*)^T (Proj(theta, y) - y) <= 0 for theta* in Omega_0, the scalar form equals the
vector one, the RK4 step.  Closed loop (through the FMUs, 80 s each): the ASMC flight test recovers
within the paper's 8 s after the payload drop with its adapted parameters inside their intervals,
on several noise seeds; without projection the same law drifts out of them.
"""
from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from controllers.adaptation import ball_f, interval, proj, proj1, rk4_proj
from controllers.asmc import ASMCController
from controllers.mrac import MRACController

SCEN = Path(__file__).resolve().parents[2] / "scenarios"
EPS = 0.1


def test_proj_equals_the_raw_law_inside_omega_0():
    rng = random.Random(1)
    c, r = [1.0, -2.0, 0.5], 2.0
    for _ in range(200):
        th = [ci + rng.uniform(-1, 1) * r / math.sqrt(3 * (1 + EPS)) for ci in c]
        assert ball_f(th, c, r, EPS) <= 0.0
        y = [rng.gauss(0, 5) for _ in c]
        assert proj(th, y, c, r, EPS) == y


def test_lyapunov_property_for_theta_star_in_omega_0():
    rng = random.Random(2)
    c, r = [0.0, 3.0], 1.5
    worst = -math.inf
    n_active = 0
    for _ in range(2000):
        a = rng.uniform(0, 2 * math.pi)       # theta in the boundary layer Omega_1 minus Omega_0
        d = r * rng.uniform(1 / math.sqrt(1 + EPS), 1.0)
        th = [c[0] + d * math.cos(a), c[1] + d * math.sin(a)]
        ang = rng.uniform(0, 2 * math.pi)
        rad = rng.uniform(0, 1) * r / math.sqrt(1 + EPS)
        star = [c[0] + rad * math.cos(ang), c[1] + rad * math.sin(ang)]
        y = [rng.gauss(0, 1), rng.gauss(0, 1)]
        p = proj(th, y, c, r, EPS)
        n_active += p != y
        worst = max(worst, sum((a - b) * (pp - yy) for a, b, pp, yy in zip(th, star, p, y)))
    assert n_active > 500          # the property was exercised where the operator acts
    assert worst <= 1e-12


def test_ode_stays_in_omega_1_and_scalar_form_equals_vector_form():
    b = interval(-2.0, -0.5, EPS)
    th = -1.0
    for k in range(20000):                     # a law that pushes outward hard, then inward
        y = -50.0 if k < 15000 else 30.0
        th = rk4_proj(th, (y, y, y, y), 0.0, 0.0, b, 0.005)
        assert -2.0 <= th <= -0.5
    assert th > -2.0 + 0.1                     # and it comes back in when the law turns
    for t in np.linspace(-2.0, -0.5, 31):
        for y in (-3.0, 0.0, 2.5):
            assert proj1(t, y, b) == pytest.approx(proj([t], [y], [-1.25], 0.75, EPS)[0], rel=1e-12, abs=1e-12)


def test_rk4_proj_is_rk4_of_the_projected_ode_with_leakage():
    b = interval(0.0, 1.0, EPS)
    th, dt, lam = 0.97, 0.01, 0.5

    def f(x, r):
        return proj1(x, r - lam * (x - 0.3), b)
    rs = (2.0, 1.5, 1.0, 0.5)
    k1 = f(th, rs[0])
    k2 = f(th + dt / 2 * k1, rs[1])
    k3 = f(th + dt / 2 * k2, rs[2])
    k4 = f(th + dt * k3, rs[3])
    assert rk4_proj(th, rs, lam, 0.3, b, dt) == pytest.approx(th + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), rel=1e-15)


def test_empty_interval_and_bad_bounds_are_rejected():
    with pytest.raises(ValueError, match="empty"):
        interval(1.0, 1.0)
    with pytest.raises(ValueError, match="mass_factor"):
        ASMCController({"mass_factor": 1.0})
    with pytest.raises(ValueError, match="init_beliefs = false with projection = true"):
        ASMCController({"init_beliefs": 0.0})
    with pytest.raises(ValueError, match="Pi_Phi_max"):
        MRACController({"Pi_Phi_max": 0.0})
    with pytest.raises(ValueError, match="init_nominal = false with projection = true"):
        MRACController({"init_nominal": 0.0})
    ASMCController({"init_beliefs": 0.0, "projection": 0.0})   # the paper's law is still available


def _flight_test(tmp_path, seed, **ctrl):
    from orchestrator import run_scenario
    ov = {"seed": seed, "mocap.seed": seed, "attitude.seed": 1000 + seed}
    ov.update({f"ctrl.{k}": v for k, v in ctrl.items()})
    return run_scenario(SCEN / "flight_test_asmc.toml", overrides=ov, out_dir=tmp_path / f"s{seed}", backend="python")


@pytest.mark.parametrize("seed", [3, 7, 11])
def test_asmc_flight_test_recovers_within_8_s_with_bounded_parameters(fmu_dir, tmp_path, seed):
    from quadfmu.analysis import flight_metrics
    res = _flight_test(tmp_path, seed)
    assert res.status == "completed"
    run = res.load()
    m = flight_metrics(run, drop_time=17.0, hold_end=25.0)
    assert m["recovery_time_s"] <= 8.0               # the paper: about 8 s
    assert m["rms_error_m"] < 0.3
    C = run["ctrl"]
    mh, Ih = 0.91, 0.0075                            # the scenario's beliefs; gains file: factors 2 and 3
    assert np.all((C["Pi1_11"] >= -2 * mh) & (C["Pi1_11"] <= -mh / 2))
    assert np.all((C["Pi1_22"] >= Ih / 3) & (C["Pi1_22"] <= 3 * Ih))
    assert np.all(np.abs(C["d_z"]) <= 10.0)
    assert np.all(np.isfinite(C["u1"]))
    # the weight in the regressor (weight_regressor = 1): the mass estimate settles at the true mass,
    # 1.380 kg before the drop at 17 s and 1.016 kg after it, until the motor fault at 58 s
    t, m = C["time"], C["mass_est"]
    before, after = m[(t >= 10.0) & (t < 17.0)], m[(t >= 25.0) & (t < 58.0)]
    assert np.all(np.abs(before - 1.380) < 0.03 * 1.380), (before.min(), before.max())
    assert np.all(np.abs(after - 1.016) < 0.03 * 1.016), (after.min(), after.max())


def test_without_projection_the_same_law_drifts_out_of_the_intervals(fmu_dir, tmp_path):
    from orchestrator import run_scenario
    res = run_scenario(SCEN / "flight_test_asmc.toml", overrides={"stop": 30.0, "ctrl.projection": 0.0},
                       out_dir=tmp_path / "off", backend="python")
    C = res.load()["ctrl"]
    assert C["Pi1_11"].min() < -2 * 0.91 * 2      # the unbounded law: about -143 at 30 s with the same gains


def test_switches_and_choices_are_typed_gains():
    # one table gives the type: on/off switches Boolean, a choice among named laws Enumeration
    from controllers.smc import SlidingModeController
    from modelkit.schema import fmi_type

    kinds = {cls.NAME: {g.name: fmi_type(g.start) for g in cls.GAINS}
             for cls in (SlidingModeController, MRACController, ASMCController)}
    assert kinds["smc"]["switching"] == "Enumeration" and kinds["smc"]["ref_rates"] == "Boolean"
    for name in ("projection", "ref_rates", "init_beliefs", "weight_regressor"):
        assert kinds["asmc"][name] == "Boolean", name
    assert kinds["mrac"]["init_nominal"] == "Boolean" and kinds["mrac"]["allocation"] == "Enumeration"
    a = ASMCController({"projection": 1.0, "allocation": "clip", "ref_rates": 0})   # 0 / 1 and names accepted
    assert a.p["projection"] is True and a.p["allocation"] == 0 and a.p["ref_rates"] is False
    with pytest.raises(ValueError, match="projection = 0.5: must be true or false"):
        ASMCController({"projection": 0.5})
    with pytest.raises(ValueError, match="allocation = 'fast': not an item of Allocation"):
        MRACController({"allocation": "fast"})
    with pytest.raises(ValueError, match="switching = 2: must be 0"):
        SlidingModeController({"switching": 2})   # an Enumeration's range: the law's check

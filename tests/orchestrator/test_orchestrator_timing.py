"""Orchestrator timing semantics on generic test FMUs (no quadrotor)."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from orchestrator import load_run, load_scenario, run_scenario
from orchestrator_support import generic_fmus, write_scenario


@pytest.fixture(scope="session")
def fmus():
    return generic_fmus()


def latest_at_or_before(t: Fraction, period: Fraction, start: Fraction = Fraction(0)):
    """Exact time of the producer's latest point at or before t (None if t < start)."""
    if t < start:
        return None
    return start + period * math.floor((t - start) / period)


CLOCK = """
name = "clock"
stop = 10.0
seed = 1

[instances.src]
fmu = "{ClockSource}"
rate = 1000

[instances.src4]
fmu = "{ClockSource}"
rate = 250
phase = 0.0003

[instances.c150]
fmu = "{ClockConsumer}"
rate = 150

[instances.c200]
fmu = "{ClockConsumer}"
rate = 200

[instances.c250]
fmu = "{ClockConsumer}"
rate = 250

[instances.d200]
fmu = "{ClockConsumer}"
rate = 200

[[connections]]
from = "src.time"
to = "c150.u"

[[connections]]
from = "src.time"
to = "c200.u"
delay = 0.007

[[connections]]
from = "src.time"
to = "c250.u"

[[connections]]
from = "src4.time"
to = "d200.u"
"""


@pytest.fixture(scope="module")
def clock_run(fmus, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clock")
    scen = write_scenario(tmp, CLOCK.format(**{k: str(v) for k, v in fmus.items()}))
    res = run_scenario(scen, out_dir=tmp / "run")
    assert res.status == "completed", res.message
    return res, load_run(res.out_dir)


@pytest.mark.parametrize("consumer,rate,delay,producer,prate,pphase", [
    ("c150", 150, Fraction(0), "src", 1000, Fraction(0)),
    ("c200", 200, Fraction(7, 1000), "src", 1000, Fraction(0)),
    ("c250", 250, Fraction(0), "src", 1000, Fraction(0)),
    ("d200", 200, Fraction(0), "src4", 250, Fraction(3, 10000)),
])
def test_every_sample_is_the_latest_at_or_before_t_minus_d(clock_run, consumer, rate, delay, producer,
                                                          prate, pphase):
    res, data = clock_run
    c = data[consumer]
    n = len(c["time"])
    assert n == 10 * rate            # points k/rate < stop
    assert res.info["timebase"]["ticks_per_second"] == 30000
    for k in range(n):
        t = Fraction(k, rate)
        assert c["time"][k] == float(t)          # exact point rounded once
        assert c["t_step"][k] == float(t)        # the float handed to doStep
        p = latest_at_or_before(t - delay, Fraction(1, prate), pphase)
        expected = -1.0 if p is None else float(p)
        assert c["y"][k] == expected, (consumer, k, float(t))
    # the producer recorded its own points, exactly
    src = data[producer]["time"]
    assert np.array_equal(src, np.array([float(pphase + Fraction(k, prate)) for k in range(len(src))]))


def test_libcosim_pitfall_is_absent(clock_run):
    """A 250 Hz producer read at 200 Hz gives 200 fresh samples per second (not a 50 Hz link)."""
    _, data = clock_run
    y = data["d200"]["y"][1:]
    assert len(np.unique(y)) == len(y)


CHAIN = """
stop = 1.0
algorithm = "{algo}"
[instances.src]
fmu = "{ClockSource}"
rate = 100
[instances.a]
fmu = "{ClockConsumer}"
rate = 100
[instances.b]
fmu = "{ClockConsumer}"
rate = 100
[[connections]]
from = "a.y"
to = "b.u"
[[connections]]
from = "src.time"
to = "a.u"
"""


@pytest.mark.parametrize("algo", ["gauss-seidel", "jacobi"])
def test_gauss_seidel_has_no_hidden_delay_and_jacobi_has_one_step(fmus, tmp_path, algo):
    scen = write_scenario(tmp_path, CHAIN.format(algo=algo, **{k: str(v) for k, v in fmus.items()}))
    s = load_scenario(scen)
    assert s.order == ["src", "a", "b"]
    data = run_scenario(scen, out_dir=tmp_path / "run").load()
    t = data["b"]["time"]
    if algo == "gauss-seidel":
        assert np.array_equal(data["a"]["y"], t)
        assert np.array_equal(data["b"]["y"], t)
    else:
        # a sees src from the previous point (-1 = value after initialization), b one more
        assert data["a"]["y"][0] == -1.0 and np.array_equal(data["a"]["y"][1:], t[:-1])
        assert np.array_equal(data["b"]["y"][2:], t[:-2])


INTEG = """
stop = 2.0
[instances.x]
fmu = "{Integrator}"
continuous = true
parameters = {{ u = 1.0, x0 = 0.5 }}
[instances.c150]
fmu = "{ClockConsumer}"
rate = 150
[instances.c250]
fmu = "{ClockConsumer}"
rate = 250
[instances.late]
fmu = "{ClockConsumer}"
rate = 200
[[connections]]
from = "x.t_now"
to = "c150.u"
[[connections]]
from = "x.x"
to = "c250.u"
[[connections]]
from = "x.t_now"
to = "late.u"
delay = 0.007
"""


def test_continuous_component_is_advanced_to_every_consumer_point(fmus, tmp_path):
    scen = write_scenario(tmp_path, INTEG.format(**{k: str(v) for k, v in fmus.items()}))
    data = run_scenario(scen, out_dir=tmp_path / "run").load()
    # the integrator's own points: start, every consumer point, every delayed-consumer point - d, stop
    pts = {Fraction(0), Fraction(2)}
    for rate in (150, 250):
        pts |= {Fraction(k, rate) for k in range(2 * rate)}
    # the delayed consumer's grid shifted by -d, wherever it lies in [start, stop)
    pts |= {Fraction(k, 200) - Fraction(7, 1000) for k in range(402) if Fraction(k, 200) >= Fraction(7, 1000)}
    pts = sorted(pts)
    assert np.array_equal(data["x"]["time"], [float(p) for p in pts])
    # consumers read the state exactly at their own t (t_now is t + h from the FMU)
    for k, t in enumerate(data["c150"]["time"]):
        assert data["c150"]["y"][k] == pytest.approx(t, abs=1e-12)
    assert np.allclose(data["c250"]["y"], data["c250"]["time"] + 0.5, atol=1e-12, rtol=0)
    late = data["late"]
    exp = np.maximum(late["time"] - 0.007, 0.0)
    assert np.allclose(late["y"], exp, atol=1e-12, rtol=0)


JITTER = """
stop = 5.0
seed = {seed}
[instances.src]
fmu = "{ClockSource}"
rate = 1000
[instances.c]
fmu = "{ClockConsumer}"
rate = 250
[[connections]]
from = "src.time"
to = "c.u"
delay = 0.005
jitter = 0.003
"""


def _jitter_run(fmus, tmp_path, seed, tag):
    scen = write_scenario(tmp_path, JITTER.format(seed=seed, **{k: str(v) for k, v in fmus.items()}),
                          f"j{tag}.toml")
    return run_scenario(scen, out_dir=tmp_path / f"run{tag}").load()["c"]


def test_jitter_is_bounded_seeded_and_never_reorders(fmus, tmp_path):
    a = _jitter_run(fmus, tmp_path, 7, "a")
    b = _jitter_run(fmus, tmp_path, 7, "b")
    c = _jitter_run(fmus, tmp_path, 8, "c")
    assert np.array_equal(a["y"], b["y"])            # same seed: same samples
    assert not np.array_equal(a["y"], c["y"])        # another seed: others
    y, t = a["y"], a["time"]
    seen = y[y >= 0]
    assert np.all(np.diff(seen) >= 0)                # never reordered
    ts = t[y >= 0]
    age = ts - seen
    assert np.all(age >= 0.005 - 1e-12)               # at least the delay
    assert np.all(age <= 0.005 + 0.003 + 0.001 + 1e-12)  # at most delay + jitter + producer period
    assert len(np.unique(np.round(age, 9))) >= 3      # and it does vary


def test_stop_condition_stops_and_reports(fmus, tmp_path):
    text = CHAIN.format(algo="gauss-seidel", **{k: str(v) for k, v in fmus.items()}) + """
[[stop_when]]
expr = "b.y > 0.5 and abs(a.y) < 10"
after = 0.1
status = "crashed"
message = "went too far"
"""
    scen = write_scenario(tmp_path, text)
    res = run_scenario(scen, out_dir=tmp_path / "run")
    assert res.status == "crashed" and res.exit_code == 1
    assert res.t_end == 0.51
    assert "went too far" in res.message and "0.51" in res.message
    assert res.info["status"]["condition"]["expr"].startswith("b.y > 0.5")
    data = res.load()
    assert data["b"]["time"][-1] == 0.51


def test_overrides_apply_to_parameters_rates_delays_and_seed(fmus, tmp_path):
    scen = write_scenario(tmp_path, CLOCK.format(**{k: str(v) for k, v in fmus.items()}))
    s = load_scenario(scen, {"src.offset": 0.25, "c150.rate": 100, "connections[c200.u].delay": 0.01,
                             "seed": 9, "stop": 2})
    assert s.instances["src"].parameters["offset"] == 0.25
    assert s.instances["c150"].period == Fraction(1, 100)
    assert [c.delay for c in s.connections if c.dst == "c200"] == [Fraction(1, 100)]
    assert s.seed == 9 and s.stop == 2
    data = run_scenario(scen, {"src.offset": 0.25, "stop": 0.1}, out_dir=tmp_path / "run").load()
    # the producer outputs t + offset: the 250 Hz consumer sees it
    assert data["c250"]["y"][1] == 0.004 + 0.25

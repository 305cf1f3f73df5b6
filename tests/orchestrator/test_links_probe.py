"""Exact timing of the link models through real runs: a stamp source at 250 Hz (its output
is its send time) into a 1 kHz sink, for each model and both orders. Every delivered sample is seen
at the first sink point at or after its arrival, none early, none missed, and age_to is the sink's
time minus the held sample's send time. The expected holdings are computed here from the arrivals
by the definition of each order (not by the Ring's queue); then reproducibility: the same seed the
same CSV bytes, another seed other bytes."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator import load_scenario, run_scenario
from orchestrator.linkmodel import Arrivals, LinkParams, Stream
from orchestrator_support import generic_fmus, write_scenario

SCEN = """stop = 2.0
seed = {seed}

[instances.src]
fmu = "{ClockSource}"
rate = 250

[instances.sink]
fmu = "{StampSink}"
rate = 1000

[[connections]]
from = "src.time"
to = "sink.u"
delay = 0.002
age_to = "sink.age"
{keys}
"""

MODELS = {
    "fixed": "",
    "jitter": "jitter = 0.009",
    "bernoulli": "loss = 0.3",
    "gilbert-elliott": 'loss_model = "gilbert-elliott"\np_gb = 0.1\np_bg = 0.3',
    "normal": 'delay_dist = "normal"\ndelay_mean = 0.004\ndelay_std = 0.004',
    "lognormal": 'delay_dist = "lognormal"\ndelay_median = 0.003\ndelay_sigma = 1.0',
    "trace": 'delay_dist = "trace"\ndelay_trace = "trace.csv"',
    "spikes": "spike_p = 0.05\nspike_delay = 0.03\nspike_len = 4",
}
TRACE = "0.001\n0.0\n0.0125\n0.0\n0.006\n0.0005\n"


@pytest.fixture(scope="module")
def fmus():
    return generic_fmus()


def scenario(fmus, tmp_path, name, order, seed=1):
    (tmp_path / "trace.csv").write_text(TRACE)
    keys = MODELS[name] + (f'\norder = "{order}"' if order else "")
    return write_scenario(tmp_path, SCEN.format(seed=seed, keys=keys, **{k: str(v) for k, v in fmus.items()}))


def expected(link: LinkParams, jitter_ticks: float, seed: int, n_send: int, T: np.ndarray):
    """(stamp, send tick) the sink holds at each tick T, by the definitions: latest holds the
    newest-sent delivered sample arrived by T; fifo the newest whose every earlier delivered
    sample has arrived by T too. Ticks of 1 ms: the source sends at 4k, the link adds 2."""
    m = Arrivals(2, jitter_ticks, link, 1000, Stream(seed, 0))
    arr = np.array([np.inf if (a := m.arrival(4 * k)) is None else a for k in range(n_send)])
    if link.order == "fifo":                      # a late sample holds back those behind it
        ok = np.isfinite(arr)
        arr[ok] = np.maximum.accumulate(arr[ok])
    held = np.full(len(T), -1)
    for i, t in enumerate(T):
        ok = np.flatnonzero(arr <= t)
        held[i] = ok.max() if len(ok) else -1
    stamp = np.where(held >= 0, held * 4 / 1000, -1.0)
    sent = np.where(held >= 0, held * 4, 0)
    return stamp, sent, set(np.flatnonzero(np.isfinite(arr)).tolist())


@pytest.mark.parametrize("order", ["latest", "fifo"])
@pytest.mark.parametrize("name", MODELS)
def test_probe_exact_timing(fmus, tmp_path, name, order):
    path = scenario(fmus, tmp_path, name, order)
    res = run_scenario(path, out_dir=tmp_path / "run", backend="python", recording="memory")
    assert res.status == "completed", res.message
    sink = res.load()["sink"]
    T = np.rint(sink["time"] * 1000).astype(int)
    assert np.array_equal(T, np.arange(2000))
    link = load_scenario(path).connections[0].link
    stamp, sent, delivered = expected(link, 9.0 if name == "jitter" else 0.0, 1, 500, T)
    assert np.array_equal(sink["y"], stamp)
    assert np.array_equal(sink["age_y"], (T - sent) / 1000)
    # the consumer never goes back in time; a lost sample is never seen, and every sample is
    # either seen or lost or shadowed by a newer one visible at the same sink point
    assert np.all(np.diff(sink["y"]) >= 0)
    seen = set(np.rint(sink["y"][sink["y"] >= 0] * 250).astype(int).tolist())
    assert seen <= delivered
    assert (len(delivered) < 500) == (name in ("bernoulli", "gilbert-elliott"))
    if name == "fixed":
        assert seen == delivered


def test_same_seed_same_bytes_other_seed_differs(fmus, tmp_path):
    def csv(seed, tag):
        d = tmp_path / tag
        d.mkdir()
        path = scenario(fmus, d, "gilbert-elliott", None, seed)
        (d / "s.toml").write_text(path.read_text().replace('p_bg = 0.3', 'p_bg = 0.3\ndelay_dist = "lognormal"\n'
                                                           'delay_median = 0.003\ndelay_sigma = 1.0'))
        res = run_scenario(d / "s.toml", out_dir=d / "run", backend="python")
        assert res.status == "completed"
        return (d / "run" / "sink.csv").read_bytes()

    a, b, c = csv(4, "a"), csv(4, "b"), csv(5, "c")
    assert a == b
    assert a != c


def test_fmi_backend_delivers_the_same(fmus, tmp_path):
    """The fmi backend (the lean loop's C points between the histories) gives the python backend's rows."""
    path = scenario(fmus, tmp_path, "spikes", "latest")
    a = run_scenario(path, {"stop": 0.5}, out_dir=tmp_path / "a", backend="python", recording="memory").load()["sink"]
    b = run_scenario(path, {"stop": 0.5}, out_dir=tmp_path / "b", backend="fmi", recording="memory").load()["sink"]
    for k in ("time", "y", "age_y"):
        assert np.array_equal(a[k], b[k]), k

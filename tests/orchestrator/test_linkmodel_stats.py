"""Statistics of each link model on long runs with fixed seeds (orchestrator/linkmodel.py).

Every tolerance is 4 standard errors of the estimate for the sample size used (stated per test),
so a correct model fails with probability about 6e-5 per check, and the seeds are fixed (the
outcome is deterministic); a model off by a few standard errors fails."""
from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from orchestrator.linkmodel import Arrivals, LinkParams, Stream

N = 200_000
BASE = 1000   # ticks per second: a sample every tick


def extras(p: LinkParams, n: int, seed=3, index=0):
    """Each sample's drawn delay (s) (NaN: lost)."""
    m = Arrivals(0, 0.0, p, BASE, Stream(seed, index))
    out = np.empty(n)
    for k in range(n):
        a = m.arrival(k)
        out[k] = np.nan if a is None else (a - k) / BASE
    return out


def runs(mask):
    """Lengths of the runs of True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return np.flatnonzero(d == -1) - np.flatnonzero(d == 1)


def test_bernoulli_loss_rate():
    p = 0.1   # se of the rate: sqrt(p (1 - p) / N) = 6.7e-4
    lost = np.isnan(extras(LinkParams(loss=p), N))
    assert abs(lost.mean() - p) < 4 * math.sqrt(p * (1 - p) / N)
    # independent: mean run length 1 / (1 - p), se sqrt(p) / (1 - p) / sqrt(bursts)
    r = runs(lost)
    assert abs(r.mean() - 1 / (1 - p)) < 4 * math.sqrt(p) / (1 - p) / math.sqrt(len(r))


def test_gilbert_elliott_rate_and_burst_length():
    L, B = 0.05, 5.0      # the loss rate and mean burst length asked for
    p_bg = 1 / B
    p_gb = L / (B * (1 - L))
    lost = np.isnan(extras(LinkParams(loss_model="gilbert-elliott", p_gb=p_gb, p_bg=p_bg), N))
    # the rate of a two-state chain: variance pi (1 - pi) (1 + lam) / (1 - lam) / N, lam = 1 - p_gb - p_bg
    lam = 1 - p_gb - p_bg
    se = math.sqrt(L * (1 - L) * (1 + lam) / (1 - lam) / N)
    assert abs(lost.mean() - L) < 4 * se
    # bursts: geometric of mean 1 / p_bg, sd sqrt(1 - p_bg) / p_bg
    r = runs(lost)
    assert abs(r.mean() - B) < 4 * math.sqrt(1 - p_bg) / p_bg / math.sqrt(len(r))
    # burstier than Bernoulli at the same rate (whose mean run is 1 / (1 - L) = 1.05)
    assert r.mean() > 3


def test_gilbert_elliott_partial_losses():
    # loss_good = 0.01, loss_bad = 0.5: pi = p_gb / (p_gb + p_bg) = 0.2, rate 0.2 * 0.5 + 0.8 * 0.01
    p = LinkParams(loss_model="gilbert-elliott", p_gb=0.05, p_bg=0.2, loss_good=0.01, loss_bad=0.5)
    lost = np.isnan(extras(p, N))
    rate = p.stationary_loss()
    assert math.isclose(rate, 0.108)
    lam = 1 - 0.25
    # the state's variance bound (its share's, times the larger loss probability squared) plus Bernoulli's
    se = math.sqrt((0.2 * 0.8 * (1 + lam) / (1 - lam) * 0.49 ** 2 + rate * (1 - rate)) / N)
    assert abs(lost.mean() - rate) < 4 * se


def _quantile_check(z, qs):
    """Empirical quantiles of standard-normal draws z at qs within 4 se = 4 sqrt(q (1 - q) / n) / phi(z_q)."""
    n, nd = len(z), NormalDist()
    for q in qs:
        zq = nd.inv_cdf(q)
        se = math.sqrt(q * (1 - q) / n) / nd.pdf(zq)
        assert abs(np.quantile(z, q) - zq) < 4 * se, (q, np.quantile(z, q), zq)


def test_normal_quantiles_and_clamp():
    mean, std, n = 0.004, 0.003, 50_000
    x = extras(LinkParams(delay_dist="normal", delay_mean=mean, delay_std=std), n)
    assert np.all(x >= 0)
    # clamped at 0: the share at 0 is Phi(-mean / std) = 9.1 %, se sqrt(q (1 - q) / n)
    q0 = NormalDist().cdf(-mean / std)
    assert abs(np.mean(x == 0) - q0) < 4 * math.sqrt(q0 * (1 - q0) / n)
    # above the clamp the quantiles are the normal's (q relative to the whole sample)
    _quantile_check((x - mean) / std, [0.25, 0.5, 0.9, 0.99])


def test_lognormal_quantiles():
    median, sigma, n = 0.004, 0.8, 50_000
    x = extras(LinkParams(delay_dist="lognormal", delay_median=median, delay_sigma=sigma), n)
    assert np.all(x > 0)
    _quantile_check(np.log(x / median) / sigma, [0.01, 0.1, 0.5, 0.9, 0.99])


def test_trace_replayed_exactly_from_a_seeded_offset_wrapping():
    tr = (0.001, 0.0, 0.0125, 0.05, 0.002, 0.0031, 0.0)
    offsets = set()
    for seed in range(12):
        m = Arrivals(0, 0.0, LinkParams(delay_dist="trace", trace=tr), BASE, Stream(seed, 0))
        a = [m.arrival(k) for k in range(3 * len(tr) + 2)]
        off = next(o for o in range(len(tr)) if all(a[k] == k + tr[(o + k) % len(tr)] * BASE for k in range(len(a))))
        offsets.add(off)
    assert len(offsets) > 3    # drawn from the seed (12 seeds, 7 offsets)


def test_spike_rate_and_length():
    p, mean_len = 0.01, 5.0
    m = Arrivals(0, 0.0, LinkParams(spike_p=p, spike_delay=1.0, spike_len=mean_len), BASE, Stream(9, 1))
    starts, opportunities, lengths = 0, 0, []
    for k in range(N):
        before = m.spike_left
        a = m.arrival(k)
        if before == 0:
            opportunities += 1
            if a - k > 0.5 * BASE:
                starts += 1
                lengths.append(m.spike_left + 1)
        else:
            assert a - k == BASE     # inside a spike: spike_delay exactly
    # starts per opportunity: Bernoulli(p), se sqrt(p (1 - p) / opportunities)
    assert abs(starts / opportunities - p) < 4 * math.sqrt(p * (1 - p) / opportunities)
    # lengths: geometric on {1, 2, ...} of mean 5, sd sqrt(1 - 1/5) * 5
    q = 1 / mean_len
    assert abs(np.mean(lengths) - mean_len) < 4 * math.sqrt(1 - q) / q / math.sqrt(len(lengths))
    assert min(lengths) == 1


def test_streams_of_seeds_and_connections_are_independent():
    """A sweep's seeds (and two connections of one run) draw uncorrelated numbers: the
    correlation of 20 000 pairs within 4 / sqrt(n)."""
    n = 20_000
    seqs = [np.array([s.u() for _ in range(n)]) for s in
            (Stream(1, 0), Stream(2, 0), Stream(3, 0), Stream(1, 1), Stream(2, 1))]
    for i in range(len(seqs)):
        for j in range(i + 1, len(seqs)):
            assert abs(np.corrcoef(seqs[i], seqs[j])[0, 1]) < 4 / math.sqrt(n)

"""Signals from the first instant: a few tries at random
moments of start-up; the 50-try version is ``tests/security/stress_signals.py``."""
from __future__ import annotations

import random
import time

import pytest

from stress_signals import run_case, sweep_case, tries


@pytest.fixture
def rng():
    seed = int(time.time() * 1000) % 100000
    print(f"seed {seed}")
    return random.Random(seed)


def test_row7_run_signals_at_random_start_up_moments(tmp_path, rng, fmu_dir):
    res = tries(run_case, 3, tmp_path, rng, max_delay=0.6)
    bad = [t for t in res if not t.ok]
    assert not bad, [(t.signum, round(t.delay, 3), t.code, t.numpy_at_handler, t.run_json_code,
                      t.stderr[-300:]) for t in bad]
    # one line each, never a traceback
    assert all(len(t.stderr.strip().splitlines()) <= 2 for t in res), [t.stderr for t in res]


def test_row8_sweep_signals_while_the_cluster_starts(tmp_path, rng, fmu_dir):
    """The cluster's start (about 1-3 s after the handler): never lost, never a traceback."""
    res = tries(sweep_case, 1, tmp_path, rng, max_delay=3.0)
    bad = [t for t in res if not t.ok]
    assert not bad, [(t.signum, round(t.delay, 3), t.code, t.stderr[-300:]) for t in bad]

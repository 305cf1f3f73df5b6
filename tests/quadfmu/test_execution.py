"""The execution service (quadfmu.execution): cost order, results in submission order from map,
cancellation, a task's exception, and signals that only set a flag for the whole block. On an
in-process cluster of one worker thread (the dead-worker retry and the watchdog need worker
processes: tests/quadfmu/test_sweep_cluster.py and test_sweep_reliability.py)."""
from __future__ import annotations

import os
import signal
import time

import pytest

from quadfmu.execution import Interrupted, dask_config, open_service


@pytest.fixture(scope="module")
def client():
    import dask
    from dask.distributed import Client, LocalCluster

    with dask.config.set(dask_config()):   # worker-saturation 1.0: one task per worker at a time
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") \
                as cluster, Client(cluster) as c:
            yield c


def _nap(x, s=0.05):
    time.sleep(s)
    return x


def _fail(x):
    raise ValueError(f"bad {x}")


def test_the_costliest_waiting_task_starts_first_and_map_keeps_the_order(client):
    with open_service(client=client) as service:
        service.submit(_nap, "blocker", 0.3)   # holds the only worker while the others queue
        time.sleep(0.1)
        for cost in range(1, 9):               # cheapest first: submission order would be ascending
            service.submit(_nap, cost, cost=cost)
        order = [d.value for d in service.completed()]
        # the scheduler may hand the worker a task beyond the one it runs: the first one or two
        # submitted may run before the rest, which start costliest first
        assert order[0] == "blocker" and sorted(order[1:]) == list(range(1, 9)), order
        assert [x for x in order[1:] if x not in (1, 2)] == [8, 7, 6, 5, 4, 3], order
        done = service.map(_nap, [(i, 0.01) for i in range(5)], costs=[0, 4, 1, 3, 2])
        assert [d.value for d in done] == [0, 1, 2, 3, 4] and [d.tag for d in done] == [0, 1, 2, 3, 4]


def test_a_cancelled_task_is_never_yielded_and_an_exception_is_a_done_with_its_reason(client):
    with open_service(client=client) as service:
        keep = service.submit(_nap, "kept", 0.2)
        gone = [service.submit(_nap, f"gone{i}") for i in range(3)]
        bad = service.submit(_fail, 7)
        service.cancel(gone)
        done = {d.ticket.seq: d for d in service.completed()}
        assert set(done) == {keep.seq, bad.seq} and not service.busy
        assert done[keep.seq].ok and done[keep.seq].result() == "kept"
        assert not done[bad.seq].ok and done[bad.seq].reason == "ValueError: bad 7"
        with pytest.raises(ValueError, match="bad 7"):
            done[bad.seq].result()
        service.submit(_nap, 1)
        with pytest.raises(RuntimeError, match="other tasks are still out"):
            service.map(_nap, [(2,)])
        assert [d.value for d in service.completed()] == [1]


_SIGNALS_CHILD = r"""
import json, os, signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)   # a background job's child starts with it ignored
import dask
from dask.distributed import Client, LocalCluster
from quadfmu.execution import Interrupted, dask_config, open_service


def nap(x, s=0.2):
    time.sleep(s)
    return x


out = {}
with dask.config.set(dask_config()), LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                                  dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as c:
    before = signal.getsignal(signal.SIGTERM)
    got = []
    try:   # a signal outside the collection: only the flag; the collection's first look raises it
        with open_service(client=c) as service:
            for i in range(6):
                service.submit(nap, i)
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
            got.append("still here")
            for d in service.completed():
                got.append(d.value)
    except Interrupted as e:
        out["outside"] = [e.exit_code, got, signal.getsignal(signal.SIGTERM) is before]
    got = []
    try:   # during the collection: the results in hand first
        with open_service(client=c) as service:
            for i in range(6):
                service.submit(nap, i)
            for d in service.completed():
                got.append(d.value)
                if len(got) == 1:
                    os.kill(os.getpid(), signal.SIGINT)
    except Interrupted as e:
        out["during"] = [e.exit_code, got]
    with open_service(client=c) as service:
        out["fresh_busy"] = service.busy
    try:   # a block that never collects raises it on the way out
        with open_service(client=c):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    except Interrupted as e:
        out["never"] = e.exit_code
print(json.dumps(out))
"""


def test_a_signal_in_the_block_sets_a_flag_and_the_collection_raises_after_the_results_in_hand():
    """In a child process (its own signal handlers and no command flag left by other tests)."""
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _SIGNALS_CHILD], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["outside"] == [143, ["still here"], True], out   # raised at the collection's first look
    code, got = out["during"]
    assert code == 130 and 1 <= len(got) < 6, out
    assert out["fresh_busy"] is False and out["never"] == 130, out

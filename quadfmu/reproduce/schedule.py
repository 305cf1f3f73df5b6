"""The experiments on several processes: each experiment (its runs, figures and section) is one
task of a pool of forked worker processes; an experiment starts once the experiments it
``uses`` have ended and receives their results (without the recorded arrays: what the claims
read is the status and the metrics) and ``Runner.calls`` (``uses=EVERY_EARLIER``: all of them). Sections, claims and results are put back in
registration order, so the report is the one a single process writes (tested)."""
from __future__ import annotations

import multiprocessing
import sys
import time

from .registry import Experiment, Section
from .runner import Runner


def run_section(e: Experiment, R: Runner) -> Section:
    sec = Section(e)
    e.fn(R, sec)
    return sec


_TEMPLATE: Runner | None = None   # the parent's Runner, inherited by the forked workers


def _work(name: str, given: dict, calls: dict) -> tuple[Section, dict, dict, int]:
    """In a worker: one experiment with the results (and ``Runner.calls``) of those it uses; its
    section, its own results (without "data") and calls, and its number of runs."""
    from .registry import REGISTRY

    e = next(x for x in REGISTRY if x.name == name)
    T = _TEMPLATE
    R = Runner(T.out, T.seeds, T.backend, e.runs, T.stop, T.flavour)
    R.progress = False
    R.results, R.calls = dict(given), dict(calls)
    sec = run_section(e, R)
    own = {tag: [{k: v for k, v in r.items() if k != "data"} for r in runs]
           for tag, runs in R.results.items() if tag not in given}
    return sec, own, {t: c for t, c in R.calls.items() if t not in calls}, R.done


def run_sections(chosen: list[Experiment], R: Runner, workers: int) -> list[Section]:
    """Every experiment of ``chosen`` (registration order) into ``R``; its sections in that order.
    ``workers`` > 1 (and several experiments): on that many forked processes, longest first
    (by runs) among those whose ``uses`` have ended; else here, one after the other."""
    global _TEMPLATE

    if workers <= 1 or len(chosen) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [run_section(e, R) for e in chosen]
    names = {e.name for e in chosen}
    waiting = list(chosen)
    done: dict[str, tuple[Section, dict, dict]] = {}
    running: dict = {}
    _TEMPLATE = R
    t0 = time.time()
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(min(workers, len(chosen))) as pool:
        while waiting or running:
            ready = [e for e in waiting if all(u in done or u not in names for u in e.uses)]
            for e in sorted(ready, key=lambda x: -x.runs):
                given = {tag: runs for u in e.uses if u in done for tag, runs in done[u][1].items()}
                calls = {tag: c for u in e.uses if u in done for tag, c in done[u][2].items()}
                running[e.name] = pool.apply_async(_work, (e.name, given, calls))
                waiting.remove(e)
            time.sleep(0.05)
            for name, res in list(running.items()):
                if res.ready():
                    sec, own, calls, n = res.get()   # an experiment's exception is raised here
                    done[name] = (sec, own, calls)
                    del running[name]
                    R.done += n
                    sys.stderr.write(f"\r[{R.done}/{R.total}] {name:<40.40} {time.time() - t0:6.0f} s elapsed ")
                    sys.stderr.flush()
    _TEMPLATE = None
    for e in chosen:
        R.results.update(done[e.name][1])
        R.calls.update(done[e.name][2])
    return [done[e.name][0] for e in chosen]

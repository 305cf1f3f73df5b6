"""The experiments on several processes: each experiment (its runs, figures and section) is one
task of a pool of forked worker processes, started longest first (by ``Experiment.cost`` and the
costs of the experiments that wait for it) among those whose ``uses`` have ended; an experiment receives the results of those it uses (without the
recorded arrays: what the claims read is the status and the metrics) and ``Runner.calls``
(``uses=EVERY_EARLIER``: all of them). An experiment that is the only one left to start while
nothing runs (``tuning``: it reruns every earlier run) runs in this process instead, and its
``Runner.run_many`` spreads its runs over the pool one by one, longest first. Sections, claims and
results are put back in registration order, so the report is the one a single process writes
(tested)."""
from __future__ import annotations

import multiprocessing
import signal
import time

from .registry import Experiment, Section
from .runner import Runner


def run_section(e: Experiment, R: Runner) -> Section:
    sec = Section(e)
    e.fn(R, sec)
    return sec


_TEMPLATE: Runner | None = None   # the parent's Runner, inherited by the forked workers


def _runner(runs: int, given: dict, calls: dict) -> Runner:
    """A Runner like the parent's for one experiment (``runs`` per seed), with the results and
    calls it is given, without the progress line (the scheduler prints it)."""
    T = _TEMPLATE
    R = Runner(T.out, T.seeds, T.backend, runs, T.stop, T.flavour)
    R.progress = False
    R.results, R.calls = dict(given), dict(calls)
    return R


def _experiment(e: Experiment, R: Runner, given: dict, calls: dict) -> tuple[Section, dict, dict, int, int]:
    """One experiment in ``R``: its section, its own results (without "data") and calls, its number
    of runs and the runs it added to the progress total."""
    sec = run_section(e, R)
    own = {tag: [{k: v for k, v in r.items() if k != "data"} for r in runs]
           for tag, runs in R.results.items() if tag not in given}
    return sec, own, {t: c for t, c in R.calls.items() if t not in calls}, R.done, R.total - e.runs * R.seeds


def _work(name: str, given: dict, calls: dict):
    """In a worker: one experiment with the results (and ``Runner.calls``) of those it uses."""
    from .registry import REGISTRY

    e = next(x for x in REGISTRY if x.name == name)
    return _experiment(e, _runner(e.runs, given, calls), given, calls)


def _run_job(scenario: str, overrides: dict, tag: str) -> tuple[list[dict], tuple[str, dict]]:
    """In a worker: one job of ``Runner.run_many``: its runs (without "data") and its calls entry."""
    R = _runner(1, {}, {})
    runs = R.run(scenario, overrides, tag)
    return [{k: v for k, v in r.items() if k != "data"} for r in runs], R.calls[tag]


def _worker_signals() -> None:
    """A forked worker takes the default SIGTERM, so that the pool's terminate ends it, and ignores
    SIGINT (the parent handles Ctrl-C and terminates the pool): the pool forks a worker whenever it
    replaces one, possibly while the parent's main thread has a run's deferred-signal handler set,
    and a worker that inherited it ignored terminate() and the parent waited for it forever (seen:
    the two-process reproduce test hung in the pool's join)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _spreader(pool, R: Runner, Rx: Runner, extra: int):
    """``Rx.spread`` over ``pool``: the jobs started longest first, their results in job order
    (the progress line counts ``R``'s runs and ``Rx``'s, whose total has ``extra`` runs of R's)."""
    def spread(jobs, costs):
        order = sorted(range(len(jobs)), key=lambda i: -(costs[i] if costs else 0.0))
        pending = {i: pool.apply_async(_run_job, jobs[i]) for i in order}
        out = []
        for i, job in enumerate(jobs):
            out.append(pending[i].get())   # a run's exception is raised here
            R.report(R.done + Rx.done + i + 1, R.total + Rx.total - extra, job[2])
        return out
    return spread


def run_sections(chosen: list[Experiment], R: Runner, workers: int) -> list[Section]:
    """Every experiment of ``chosen`` (registration order) into ``R``; its sections in that order.
    ``workers`` > 1 (and several experiments): on that many forked processes (see the module's
    docstring); else here, one after the other."""
    global _TEMPLATE

    if workers <= 1 or len(chosen) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [run_section(e, R) for e in chosen]
    names = {e.name for e in chosen}
    rank: dict[str, float] = {}   # its cost and the longest chain of those waiting for it
    for e in reversed(chosen):    # (registration order: an experiment uses only earlier ones)
        rank[e.name] = e.cost + max((rank[d.name] for d in chosen if e.name in d.uses), default=0.0)
    waiting = list(chosen)
    done: dict[str, tuple[Section, dict, dict]] = {}
    running: dict = {}
    _TEMPLATE = R

    def finished(name, sec, own, calls, n, added):
        done[name] = (sec, own, calls)
        R.done += n
        R.total += added
        R.report(R.done, R.total, name)

    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(min(workers, len(chosen)), initializer=_worker_signals) as pool:
        while waiting or running:
            ready = sorted((e for e in waiting if all(u in done or u not in names for u in e.uses)),
                           key=lambda x: -rank[x.name])
            for e in ready:
                given = {tag: runs for u in e.uses if u in done for tag, runs in done[u][1].items()}
                calls = {tag: c for u in e.uses if u in done for tag, c in done[u][2].items()}
                waiting.remove(e)
                if not running and len(ready) == 1 and not waiting:   # the last one, alone: here
                    Rx = _runner(e.runs, given, calls)
                    Rx.spread = _spreader(pool, R, Rx, e.runs * R.seeds)
                    finished(e.name, *_experiment(e, Rx, given, calls))
                else:
                    running[e.name] = pool.apply_async(_work, (e.name, given, calls))
            time.sleep(0.05)
            for name, res in list(running.items()):
                if res.ready():
                    del running[name]
                    finished(name, *res.get())   # an experiment's exception is raised here
    _TEMPLATE = None
    for e in chosen:
        R.results.update(done[e.name][1])
        R.calls.update(done[e.name][2])
    return [done[e.name][0] for e in chosen]

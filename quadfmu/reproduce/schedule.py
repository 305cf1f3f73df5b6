"""The experiments on several processes: each experiment (its runs, figures and section) is one
task of the execution service (:mod:`quadfmu.execution`, a local cluster with one worker process per
core), started longest first (by ``Experiment.cost`` and the costs of the experiments that wait for
it) among those whose ``uses`` have ended; an experiment receives the results of those it uses
(without the recorded arrays: what the claims read is the status and the metrics) and
``Runner.calls`` (``uses=EVERY_EARLIER``: all of them). An experiment that is the only one left to
start while nothing runs (``tuning``: it reruns every earlier run) runs in this process instead, and
its ``Runner.run_many`` spreads its runs over the workers one by one, longest first. Sections, claims
and results are put back in registration order, so the report is the one a single process writes
(tested). The service's signal handling applies: SIGINT / SIGTERM stop the reproduction (its
Interrupted) once the experiments in hand have ended or been cancelled.
"""
from __future__ import annotations

import importlib.util
import sys


from .registry import Experiment, Section
from .runner import Runner


def run_section(e: Experiment, R: Runner) -> Section:
    sec = Section(e)
    e.fn(R, sec)
    return sec


def _template(R: Runner) -> dict:
    """What a worker needs to make a Runner like ``R`` (plain values: it travels to another process)."""
    return {"out": R.out, "seeds": R.seeds, "backend": R.backend, "stop": R.stop, "flavour": R.flavour}


def _runner(T: dict, runs: int, given: dict, calls: dict) -> Runner:
    """A Runner of template ``T`` for one experiment (``runs`` per seed), with the results and
    calls it is given, without the progress line (the scheduler prints it)."""
    R = Runner(T["out"], T["seeds"], T["backend"], runs, T["stop"], T["flavour"])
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


def _work(name: str, T: dict, given: dict, calls: dict):
    """In a worker: one experiment with the results (and ``Runner.calls``) of those it uses."""
    from .registry import REGISTRY

    e = next(x for x in REGISTRY if x.name == name)
    return _experiment(e, _runner(T, e.runs, given, calls), given, calls)


def _run_job(T: dict, scenario: str, overrides: dict, tag: str) -> tuple[list[dict], tuple[str, dict]]:
    """In a worker: one job of ``Runner.run_many``: its runs (without "data") and its calls entry."""
    R = _runner(T, 1, {}, {})
    runs = R.run(scenario, overrides, tag)
    return [{k: v for k, v in r.items() if k != "data"} for r in runs], R.calls[tag]


def _spreader(service, T: dict, R: Runner, Rx: Runner, extra: int):
    """``Rx.spread`` over ``service``: the jobs started longest first, their results in job order
    (the progress line counts ``R``'s runs and ``Rx``'s, whose total has ``extra`` runs of R's)."""
    def spread(jobs, costs):
        for i, job in enumerate(jobs):
            service.submit(_run_job, T, *job, cost=costs[i] if costs else 0.0, tag=i)
        out: list = [None] * len(jobs)
        for n, done in enumerate(service.completed(), 1):
            out[done.tag] = done.result()   # a run's exception is raised here
            R.report(R.done + Rx.done + n, R.total + Rx.total - extra, jobs[done.tag][2])
        return out
    return spread


class _Plan:
    """The experiments still waiting, in the order they may start (see the module's docstring)."""

    def __init__(self, chosen: list[Experiment]):
        self.names = {e.name for e in chosen}
        self.rank: dict[str, float] = {}   # its cost and the longest chain of those waiting for it
        for e in reversed(chosen):         # (registration order: an experiment uses only earlier ones)
            self.rank[e.name] = e.cost + max((self.rank[d.name] for d in chosen if e.name in d.uses), default=0.0)
        self.waiting = list(chosen)
        self.done: dict[str, tuple[Section, dict, dict]] = {}

    def inputs(self, e: Experiment) -> tuple[dict, dict]:
        """The results and calls of the experiments ``e`` uses."""
        given = {tag: runs for u in e.uses if u in self.done for tag, runs in self.done[u][1].items()}
        calls = {tag: c for u in e.uses if u in self.done for tag, c in self.done[u][2].items()}
        return given, calls

    def start(self, service, T: dict, here_ok: bool = True) -> Experiment | None:
        """Submit every experiment whose inputs are there, costliest first; the last experiment,
        when nothing else runs, is left waiting, or with ``here_ok`` returned (it runs here)."""
        ready = sorted((e for e in self.waiting if all(u in self.done or u not in self.names for u in e.uses)),
                       key=lambda x: -self.rank[x.name])
        if len(ready) == len(self.waiting) == 1 and not service.busy:
            if not here_ok:
                return None
            self.waiting.remove(ready[0])
            return ready[0]
        for e in ready:
            self.waiting.remove(e)
            service.submit(_work, e.name, T, *self.inputs(e), cost=self.rank[e.name], tag=e.name)
        return None


def run_sections(chosen: list[Experiment], R: Runner, workers: int) -> list[Section]:
    """Every experiment of ``chosen`` (registration order) into ``R``; its sections in that order.
    ``workers`` > 1 (and several experiments): on that many worker processes (see the module's
    docstring); else here, one after the other."""
    if workers > 1 and len(chosen) > 1 and importlib.util.find_spec("distributed") is None:
        print("reproduce: dask[distributed] is not installed, so the experiments run one after the other "
              "(fix: pip install 'quadfmu[sweep]' to use every core)", file=sys.stderr)
        workers = 1
    if workers <= 1 or len(chosen) < 2:
        return [run_section(e, R) for e in chosen]
    plan, T = _Plan(chosen), _template(R)

    def finished(name, sec, own, calls, n, added):
        plan.done[name] = (sec, own, calls)
        R.done += n
        R.total += added
        R.report(R.done, R.total, name)

    from quadfmu.execution import open_service

    with open_service(workers=min(workers, len(chosen))) as service:
        while plan.waiting or service.busy:
            here = plan.start(service, T)
            if here is not None:   # the last one, alone: here, its runs spread over the workers
                given, calls = plan.inputs(here)
                Rx = _runner(T, here.runs, given, calls)
                Rx.spread = _spreader(service, T, R, Rx, here.runs * R.seeds)
                finished(here.name, *_experiment(here, Rx, given, calls))
                continue
            for done in service.completed():
                finished(done.tag, *done.result())   # an experiment's exception is raised here
                plan.start(service, T, here_ok=False)
    for e in chosen:
        R.results.update(plan.done[e.name][1])
        R.calls.update(plan.done[e.name][2])
    return [plan.done[e.name][0] for e in chosen]

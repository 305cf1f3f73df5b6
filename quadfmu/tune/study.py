"""Running a tuning study: the training runs resolved through the sweep machinery, Optuna's
ask-and-tell loop with each trial's runs on the execution service, the held-out comparison.

* Runs: every (scenario, seed) of [training] and [holdout] is a one-base sweep with the seed as
  its axis (:func:`quadfmu.sweep.resolve`: checked with ``load_scenario``, the FMUs of the
  flavour asked for, :data:`DEFAULT_FLAVOUR` unless ``--flavour``, snapshotted into
  ``DIR/fmus/``); a trial's runs are those with the trial's gains as extra overrides, each one
  :func:`quadfmu.sweep.run_task` on the execution service (:mod:`quadfmu.execution`: a local
  cluster by default, ``--scheduler``).
* Objective of a run: its RMS tracking error (m) + chattering_weight x its chattering (N/s); a
  run that ended early (vehicle crashed) scores incomplete_penalty + the fraction of its
  duration it did not fly; the trial's J is the mean over its runs.  A run that failed (an
  exception, a dead worker) fails the trial (Optuna state FAIL, the reason kept); the study goes on.
* Pruning: as a trial's runs finish, the running mean is reported (step = runs done) and
  Optuna's MedianPruner may stop it (its remaining runs are cancelled).
* Concurrency: as many trials in flight as there are workers (TPE with the constant liar), so
  both cores stay busy while a trial waits for its last run.
* Storage: ``DIR/study.db`` (SQLite, WAL journal: :func:`sqlite_storage`).  A rerun resumes the study until it holds ``--trials``
  finished trials; trials left running by an interruption are marked FAIL ("interrupted").
  The hand-chosen gains (the controller's gains file) are enqueued as the first trial when they
  lie in the ranges, so the study measures them on the same runs.
"""
from __future__ import annotations

import math
import tomllib
import time
from dataclasses import dataclass
from pathlib import Path

from quadfmu.seeds import seed_overrides
from quadfmu.sweep import Sweep, SweepError, resolve

from .spec import RunSet, Tuning, TuningError

# the flavour a study runs by default: the C twins (FMI 2.0) give the python flavour's results
# byte for byte (tests/quadfmu/test_native_scenarios.py) at a fraction of the CPU time (README 'Tuning')
DEFAULT_FLAVOUR = "native"


@dataclass
class TrainRun:
    label: str        # "<scenario stem> seed N"
    spec: dict        # run_task spec without the gains
    stop: float       # the run's stop time (for the missing fraction)


def _sweep_for(tu: Tuning, scenario: Path, own: dict, rs: RunSet, seeds: list) -> Sweep:
    seed_keys = sorted(seed_overrides(scenario, 0))
    pts = [tuple(seed_overrides(scenario, s)[k] for k in seed_keys) for s in seeds]
    return Sweep(path=tu.path, name=tu.name, bases=[scenario], fixed={**rs.fixed, **own},
                 axes=[("seed", seed_keys, pts)], random_keys=[])


def resolve_runs(tu: Tuning, fmu_store: Path | None, flavour: str = DEFAULT_FLAVOUR
                 ) -> tuple[list[TrainRun], list[TrainRun]]:
    """(training runs, held-out runs), every one checked with load_scenario with the tuned gains at
    their lower bounds (so an unknown gain of the FMU or a bad override is reported); TuningError with
    every problem. ``flavour``: the FMUs of build/fmus swapped for their twins
    (``quadfmu.flavours.flavour_overrides``, through :func:`quadfmu.sweep.resolve`)."""
    from quadfmu.components import controller_fmus

    problems: list[str] = []
    want = controller_fmus().get(tu.controller, "")
    low = {f"{tu.instance}.{g.name}": (g.choices[0] if g.choices else g.low) for g in tu.gains if not g.same_as}
    out = []
    for rs in (tu.training, tu.holdout):
        runs = []
        for scen, own, seeds in (rs.scenarios if rs else []):
            raw = tomllib.loads(scen.read_text(encoding="utf-8"))
            fmu = {**rs.fixed, **own}.get(f"{tu.instance}.fmu") or raw.get("instances", {}).get(
                tu.instance, {}).get("fmu", "")
            if Path(str(fmu)).stem != want:
                problems.append(f"{tu.path}: {scen}: instance {tu.instance!r} runs {Path(str(fmu)).name or 'nothing'}, "
                                f"not the {tu.controller} controller ({want}.fmu); choose another scenario, "
                                f"instance = ..., or set \"{tu.instance}.fmu\"")
                continue
            sw = _sweep_for(tu, scen, {**own, **low}, rs, seeds or rs.seeds)
            try:
                resolve(sw, fmu_store=fmu_store, flavour=flavour)
            except SweepError as e:
                problems += [p for p in e.problems if p not in problems]
                continue
            for run in sw.runs:
                ov = {k: v for k, v in run.overrides.items() if k not in low}
                stop = float(ov.get("stop", run.scenario.get("stop", 0.0)))
                seed = run.values.get("seed")
                runs.append(TrainRun(f"{scen.stem} seed {seed}", {"key": run.key, "check": None,
                                     "scenario": run.scenario, "overrides": ov, "run_dir": None}, stop))
        out.append(runs)
    if problems:
        raise TuningError(problems)
    return out[0], out[1]


def run_objective(row: dict, stop: float, tu: Tuning) -> float | None:
    """J of one run (module docstring); None if the run failed."""
    st = row.get("status")
    if st == "failed":
        return None
    if st == "completed":
        rms, ch = row.get("rms_error_m", float("nan")), row.get("chattering_N_per_s", float("nan"))
        if not (math.isfinite(rms) and math.isfinite(ch)):
            return tu.incomplete_penalty + 1.0
        return rms + tu.chattering_weight * ch
    t_end = row.get("t_end_s") or 0.0
    missing = 1.0 - min(max(t_end / stop, 0.0), 1.0) if stop > 0 else 1.0
    return tu.incomplete_penalty + missing


def _sampler(tu: Tuning, n_before: int = 0):
    """The sampler, seeded with the file's seed plus the trials the study already holds: a resumed
    study continues with new draws instead of repeating the first ones (still reproducible)."""
    import optuna

    seed = tu.sampler_seed + n_before
    if tu.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=tu.startup_trials,
                                            warn_independent_sampling=False)
    if tu.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=tu.startup_trials,
                                      constant_liar=True, multivariate=True)


def _connect(db: Path):
    """A connection to the study's database in WAL mode with ``synchronous=NORMAL``: a commit is
    a write to the log, not an fsync (about 20 ms each on this machine, and a trial commits a
    dozen times: the client spent a third of a study's wall time there, workers idle); a commit
    survives a crash or a kill of the process (only a power loss can drop the last ones)."""
    import sqlite3

    con = sqlite3.connect(str(db), timeout=60.0, check_same_thread=False)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA synchronous=NORMAL")
    return con


def sqlite_storage(db: Path):
    """Optuna's RDB storage on ``db`` (SQLite) with :func:`_connect`'s connections."""
    import optuna

    db = Path(db).resolve()
    return optuna.storages.RDBStorage(f"sqlite:///{db}", engine_kwargs={"creator": lambda: _connect(db)})


def open_study(tu: Tuning, out: Path):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    pruner = (optuna.pruners.MedianPruner(n_startup_trials=max(tu.startup_trials, 5), n_warmup_steps=0)
              if tu.pruning else optuna.pruners.NopPruner())
    out.mkdir(parents=True, exist_ok=True)
    storage = sqlite_storage(out / "study.db")
    n_before = 0
    if (out / "study.db").exists():
        try:
            n_before = len(optuna.load_study(study_name=tu.name, storage=storage).trials)
        except KeyError:   # another study's database: create_study adds this one
            pass
    study = optuna.create_study(study_name=tu.name, storage=storage, sampler=_sampler(tu, n_before),
                                pruner=pruner, direction="minimize", load_if_exists=True)
    from optuna.trial import TrialState

    study_id = storage.get_study_id_from_name(tu.name)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):   # left by an interruption or a crash
        storage.set_trial_user_attr(storage.get_trial_id_from_study_id_trial_number(study_id, t.number),
                                    "reason", "interrupted")
        study.tell(t.number, state=TrialState.FAIL)
    if not study.trials:
        free = [g for g in tu.gains if not g.same_as]
        hand = {g.name: tu.hand_chosen[g.name] for g in free if g.name in tu.hand_chosen}
        if len(hand) == len(free) and all(g.contains(hand[g.name]) for g in free):
            study.enqueue_trial(hand, user_attrs={"hand_chosen": True})
    return study


def finished(study) -> int:
    from optuna.trial import TrialState

    return sum(t.state in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL) for t in study.trials)


class _Trials:
    """The trials in flight of :func:`run_trials`: each trial's runs submitted to the execution
    service, its running mean reported to Optuna as runs finish, the trial told once (complete,
    pruned or failed)."""

    def __init__(self, tu: Tuning, study, runs: list[TrainRun], n_trials: int, service, progress: bool):
        self.tu, self.study, self.runs, self.n_trials, self.service = tu, study, runs, n_trials, service
        self.bar = None               # the progress reporter (orchestrator.progress), if shown
        if progress:
            from orchestrator.progress import Progress

            self.bar = Progress(n_trials, desc=f"tune {tu.name}", unit="trial", log_every=2.0)
            self.bar.set(finished(study), postfix="no complete trial yet")
        self.t0 = time.perf_counter()
        self.stats = {"complete": 0, "pruned": 0, "failed": 0, "runs": 0}
        self.inflight: dict = {}      # trial number -> dict(trial, tickets, values, rows, t0)
        self.asked = 0

    def fill(self, todo: int) -> None:
        """New trials until ``todo`` were asked or one per worker is in flight."""
        while self.asked < todo and len(self.inflight) < self.service.workers:
            self.ask()
            self.asked += 1

    def ask(self) -> None:
        """A new trial: its gains suggested, its runs submitted (earlier trials first)."""
        from quadfmu.sweep import run_task

        tu, trial = self.tu, self.study.ask()
        gains: dict = {}
        for g in tu.gains:
            gains[g.name] = float(g.suggest(trial, gains))
        tickets = [self.service.submit(run_task, _with_gains(tu, r, gains, f"t{trial.number}"), tag=(trial.number, i))
                   for i, r in enumerate(self.runs)]
        self.inflight[trial.number] = {"trial": trial, "tickets": tickets, "values": {}, "rows": {},
                                       "t0": time.time()}

    def close(self, num: int, state, value=None, reason: str = "") -> None:
        """Tell Optuna how trial ``num`` ended (its runs still out cancelled, its figures kept)."""
        from optuna.trial import TrialState

        st = self.inflight.pop(num)
        self.service.cancel(st["tickets"])
        trial, rows = st["trial"], st["rows"]
        rms = [rows[i].get("rms_error_m", float("nan")) for i in sorted(rows)]
        ch = [rows[i].get("chattering_N_per_s", float("nan")) for i in sorted(rows)]
        trial.set_user_attr("runs_done", len(rows))
        trial.set_user_attr("mean_rms_m", float(sum(rms) / len(rms)) if rms else float("nan"))
        trial.set_user_attr("mean_chattering_N_per_s", float(sum(ch) / len(ch)) if ch else float("nan"))
        trial.set_user_attr("statuses", [rows[i].get("status") for i in sorted(rows)])
        trial.set_user_attr("wall_s", time.time() - st["t0"])
        if reason:
            trial.set_user_attr("reason", reason[:500])
        if state == TrialState.COMPLETE:
            self.study.tell(trial, value)
            self.stats["complete"] += 1
        else:
            self.study.tell(trial, state=state)
            self.stats["pruned" if state == TrialState.PRUNED else "failed"] += 1
        if self.bar is not None:
            _progress(self.bar, self.study, num, state, value, reason, finished(self.study), self.t0,
                      self.stats)

    def take(self, done) -> None:
        """One finished run: its row into its trial, which completes, is pruned, fails or goes on."""
        from optuna.trial import TrialState

        num, i = done.tag
        st = self.inflight.get(num)
        if st is None:
            return
        row = done.value if done.ok else {"status": "failed", "reason": done.reason}
        self.stats["runs"] += 1
        st["rows"][i] = row
        j = run_objective(row, self.runs[i].stop, self.tu)
        if j is None:
            self.close(num, TrialState.FAIL, reason=f"{self.runs[i].label}: {row.get('reason', 'failed')}")
            return
        st["values"][i] = j
        vals = list(st["values"].values())
        running = sum(vals) / len(vals)
        if len(vals) == len(self.runs):
            self.close(num, TrialState.COMPLETE, running)
        else:
            st["trial"].report(running, len(vals))
            if st["trial"].should_prune():
                self.close(num, TrialState.PRUNED, reason=f"running mean {running:.4g} after {len(vals)} runs")


def _with_gains(tu: Tuning, r: TrainRun, gains: dict, suffix: str) -> dict:
    """The run_task spec of ``r`` with ``gains`` (name -> value) set on the tuned instance."""
    ov = {**r.spec["overrides"], **{f"{tu.instance}.{k}": v for k, v in gains.items()}}
    return {**r.spec, "key": f"{r.spec['key']}-{suffix}", "overrides": ov}


def run_trials(tu: Tuning, study, runs: list[TrainRun], n_trials: int, service, progress=True) -> dict:
    """Ask-and-tell on ``service`` (:mod:`quadfmu.execution`) until the study holds n_trials finished
    trials, one in flight per worker; returns counts and wall time. A signal (the service's
    Interrupted) fails the trials in flight ("interrupted") and is raised on."""
    from optuna.trial import TrialState

    todo = n_trials - finished(study)
    if todo <= 0:
        return {"complete": 0, "pruned": 0, "failed": 0, "runs": 0, "wall_s": 0.0}
    tr = _Trials(tu, study, runs, n_trials, service, progress)
    try:
        tr.fill(todo)
        for done in service.completed():
            tr.take(done)
            tr.fill(todo)
    except KeyboardInterrupt:
        for num in list(tr.inflight):
            tr.close(num, TrialState.FAIL, reason="interrupted")
        raise
    finally:
        if tr.bar is not None:
            tr.bar.close()
    tr.stats["wall_s"] = time.perf_counter() - tr.t0
    return tr.stats


def _progress(bar, study, num, state, value, reason, done, t0, stats):
    from optuna.trial import TrialState

    try:
        best = study.best_trial
        b = f"best {best.value:.4g} (#{best.number})"
    except ValueError:
        b = "no complete trial yet"
    el = time.perf_counter() - t0
    what = f"J = {value:.4g}" if state == TrialState.COMPLETE else (
        "pruned" if state == TrialState.PRUNED else "FAILED")
    rate = stats["runs"] / el if el > 0 else 0.0
    if state == TrialState.FAIL:
        bar.note(f"  trial {num} failed: {reason}")
    bar.set(done, postfix=f"trial {num}: {what}, {b}; {stats['runs']} runs, {rate:.2f} runs/s")


def evaluate(tu: Tuning, runs: list[TrainRun], gains: dict, service) -> list[dict]:
    """Rows of runs (held-out or training) with the given gains (name -> value), on ``service``."""
    from quadfmu.sweep import run_task

    out = []
    for r, done in zip(runs, service.map(run_task, [(_with_gains(tu, r, gains, "eval"),) for r in runs])):
        row = done.value if done.ok else {"status": "failed", "reason": done.reason}
        out.append({**row, "label": r.label, "J": run_objective(row, r.stop, tu)})
    return out

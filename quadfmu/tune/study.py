"""Running a tuning study: the training runs resolved through the sweep machinery, Optuna's
ask-and-tell loop with each trial's runs as Dask tasks, the held-out comparison.

* Runs: every (scenario, seed) of [training] and [holdout] is a one-base sweep with the seed as
  its axis (:func:`quadfmu.sweep.resolve`: checked with ``load_scenario``, the FMUs of the
  flavour asked for, :data:`DEFAULT_FLAVOUR` unless ``--flavour``, snapshotted into
  ``DIR/fmus/``); a trial's runs are those with the trial's gains as extra overrides, each one
  :func:`quadfmu.sweep.run_task` on a worker (local cluster by default, ``--scheduler``).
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
import os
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

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        if t.state == TrialState.RUNNING:   # left by an interruption or a crash of this process
            study._storage.set_trial_user_attr(t._trial_id, "reason", "interrupted")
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


# the Ctrl-C / SIGTERM the command's handler received while trials run, as the exception to raise:
# the trial loop raises the first between two results.  (Raised from the handler itself it was lost
# inside a Dask future's __del__, or left a trial RUNNING when it came inside Optuna's calls: both
# seen in loaded full-suite runs.)
RAISED: list = []
_POLL_S = 0.05   # the trial loop's look at the signal flag while no result is ready


def _raise_pending() -> None:
    if RAISED:
        raise RAISED[0]


class _Trials:
    """The trials in flight of :func:`run_trials`: each trial's runs submitted as Dask tasks, its
    running mean reported to Optuna as runs finish, the trial told once (complete, pruned or failed)."""

    def __init__(self, tu: Tuning, study, runs: list[TrainRun], n_trials: int, client, progress: bool):
        from dask.distributed import as_completed

        self.tu, self.study, self.runs, self.n_trials, self.client = tu, study, runs, n_trials, client
        self.bar = None               # the progress reporter (orchestrator.progress), if shown
        if progress:
            from orchestrator.progress import Progress

            self.bar = Progress(n_trials, desc=f"tune {tu.name}", unit="trial", log_every=2.0)
            self.bar.set(finished(study), postfix="no complete trial yet")
        self.t0 = time.perf_counter()
        self.stats = {"complete": 0, "pruned": 0, "failed": 0, "runs": 0}
        self.inflight: dict = {}      # trial number -> dict(trial, futures, values, rows, t0)
        self.by_future: dict = {}     # future -> (trial number, run index)
        self.ac = as_completed()

    def ask(self) -> None:
        """A new trial: its gains suggested, its runs submitted (earlier trials first)."""
        from quadfmu.sweep import run_task

        tu, trial = self.tu, self.study.ask()
        gains: dict = {}
        for g in tu.gains:
            gains[g.name] = float(g.suggest(trial, gains))
        futs = []
        for i, r in enumerate(self.runs):
            ov = {**r.spec["overrides"], **{f"{tu.instance}.{k}": v for k, v in gains.items()}}
            spec = {**r.spec, "key": f"{r.spec['key']}-t{trial.number}", "overrides": ov}
            f = self.client.submit(run_task, spec, key=f"quadfmu-tune-{tu.name}-{os.getpid()}-{int(self.t0)}-"
                                   f"{trial.number}-{i}", pure=False, priority=-trial.number)
            self.by_future[f] = (trial.number, i)
            futs.append(f)
            self.ac.add(f)
        self.inflight[trial.number] = {"trial": trial, "futures": futs, "values": {}, "rows": {}, "t0": time.time()}

    def close(self, num: int, state, value=None, reason: str = "") -> None:
        """Tell Optuna how trial ``num`` ended (its runs still out cancelled, its figures kept)."""
        from optuna.trial import TrialState

        st = self.inflight.pop(num)
        for f in st["futures"]:
            if not f.done():
                f.cancel()
            self.by_future.pop(f, None)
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

    def take(self, fut) -> None:
        """One finished run: its row into its trial, which completes, is pruned, fails or goes on."""
        from distributed import KilledWorker
        from optuna.trial import TrialState

        if fut not in self.by_future:
            return      # a cancelled run of a pruned or failed trial
        num, i = self.by_future.pop(fut)
        st = self.inflight.get(num)
        if st is None:
            return
        try:
            row = fut.result()
        except KilledWorker as e:
            row = {"status": "failed", "reason": f"the worker process died while running it ({e})"}
        except Exception as e:  # noqa: BLE001 - a lost run fails its trial
            row = {"status": "failed", "reason": f"{type(e).__name__}: {e}"}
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


def run_trials(tu: Tuning, study, runs: list[TrainRun], n_trials: int, client, progress=True) -> dict:
    """Ask-and-tell until the study holds n_trials finished trials, as many in flight as there are
    workers; returns counts and wall time.  Ctrl-C fails the trials in flight ("interrupted")."""
    from optuna.trial import TrialState

    todo = n_trials - finished(study)
    if todo <= 0:
        return {"complete": 0, "pruned": 0, "failed": 0, "runs": 0, "wall_s": 0.0}
    n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    tr, asked = _Trials(tu, study, runs, n_trials, client, progress), 0
    try:
        while asked < todo and len(tr.inflight) < n_workers:
            tr.ask()
            asked += 1
        while tr.inflight or asked < todo:
            _raise_pending()
            if not tr.ac.has_ready():
                if tr.ac.is_empty():
                    break
                time.sleep(_POLL_S)
                continue
            for fut in tr.ac.next_batch(block=False):
                tr.take(fut)
                while asked < todo and len(tr.inflight) < n_workers:
                    tr.ask()
                    asked += 1
        _raise_pending()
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


def evaluate(tu: Tuning, runs: list[TrainRun], gains: dict, client) -> list[dict]:
    """Rows of runs (held-out or training) with the given gains (name -> value), on the cluster."""
    from quadfmu.sweep import run_task

    futs = []
    for i, r in enumerate(runs):
        ov = {**r.spec["overrides"], **{f"{tu.instance}.{k}": v for k, v in gains.items()}}
        futs.append(client.submit(run_task, {**r.spec, "key": f"{r.spec['key']}-eval", "overrides": ov},
                                  pure=False))
    out = []
    for r, f in zip(runs, futs):
        try:
            row = f.result()
        except Exception as e:  # noqa: BLE001
            row = {"status": "failed", "reason": f"{type(e).__name__}: {e}"}
        out.append({**row, "label": r.label, "J": run_objective(row, r.stop, tu)})
    return out
